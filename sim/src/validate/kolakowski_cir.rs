//! The simulated channel impulse response against the DW1000's own: the three raw DecaRanging logs of
//! Kolakowski's furnished flat (`results/1.log` LOS, `6.log` NLOS, `3.log` NDP NLOS; EVK1000,
//! channel 2, 64 MHz PRF; CC BY 4.0, M. Kolakowski, doi:10.5281/zenodo.4742391) hold the whole
//! accumulator of every exchange beside the chip's first-path index (HLP). The same placements are
//! simulated in the transcribed flat with the CIR on, and the features NLOS detectors use
//! ([`CirFeatures`]) are compared per label, the medians over the exchanges.
//!
//! What was fitted on these logs, all on `1.log` (LOS): the accumulator's dynamic-range floor, the
//! fraction of the first path's peak at which the chip reports its index, and the flat's
//! `tail_time_scale` ([`fit_tail_time_scale`]); the pulse shape follows from the bandwidth and is
//! only compared with them (see `channel::cir::pulse`). The NLOS and NDP logs are held out.
//!
//! Each `RX OK` line also carries the chip's received and first-path levels (RSL, FSL: RX_POWER and
//! FP_POWER of the user manual §4.7), and their gap is compared with the simulated chip's, per log and
//! as each NLOS log's gap over the LOS log's: the flat's obstructions are described, so the gap an
//! obstruction adds can be checked here, which the Hanyang logs (obstruction undescribed) cannot.

use std::path::Path;

use nalgebra::Point3;

use super::DataError;
use crate::channel::cir::features::CirFeatures;
use crate::channel::cir::{NOISE_TAPS, WINDOW_START, WINDOW_TAPS};
use crate::channel::{Channel, Devices, LinkPoses};
use crate::rng::stream_rng;
use crate::scenario::Scenario;
use crate::world::World;
use uwb_localize::SignalLevels;

/// The logs and their labels (`results/labels.csv` of the data set).
const LOGS: [(u32, &str); 3] = [(1, "LOS"), (6, "NLOS"), (3, "NDP NLOS")];

/// The LOS log, on which the tail's time scale is fitted.
const FIT_LOG: u32 = 1;

/// Taps after the leading edge over which the power-delay profiles are compared: from past the first
/// path's pulse (and the floor bounce beside it) to where the measured profile reaches the
/// accumulator's floor.
pub const PDP_TAPS: std::ops::Range<usize> = 8..60;

/// The time scales tried, in steps of [`SCALE_STEP`]: from 0.40 to 1.00.
const SCALES: std::ops::RangeInclusive<u32> = 8..=20;
/// Step of the scales tried.
const SCALE_STEP: f64 = 0.05;

/// Accumulator length of a 64 MHz-PRF dump.
const DUMP_TAPS: usize = 1016;

/// One exchange of a log: the chip's first-path index, its levels and its accumulator.
#[derive(Debug, Clone)]
pub struct LoggedCir {
    /// HLP: the first-path index, taps.
    pub fp_index: f64,
    /// NTH: the leading-edge detection threshold, magnitude.
    pub threshold: f64,
    /// RSL and FSL: the received and first-path levels the chip reported, dBm.
    pub levels: SignalLevels,
    /// Magnitudes of the 1016 taps.
    pub magnitudes: Vec<f64>,
}

/// Reads the exchanges of a DecaRanging accumulator log, and counts the accumulators it holds without
/// an `RX OK` line before them (no first-path index: not used).
pub fn read_log(file: &Path) -> Result<(Vec<LoggedCir>, usize), DataError> {
    let text = std::fs::read_to_string(file).map_err(|source| DataError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    let bad = |line: usize, reason: &str| DataError::Format {
        file: file.to_path_buf(),
        line,
        reason: reason.to_string(),
    };
    let mut out = Vec::new();
    let mut skipped = 0;
    let mut fp: Option<(f64, f64, SignalLevels)> = None;
    let mut taps: Option<Vec<f64>> = None;
    for (i, line) in text.lines().enumerate() {
        if line.starts_with("RX OK") {
            let field = |key: &str| -> Result<&str, DataError> {
                let at = line
                    .find(&format!("{key}("))
                    .ok_or_else(|| bad(i + 1, &format!("RX OK line without {key}(…)")))?;
                let rest = &line[at + key.len() + 1..];
                let end = rest
                    .find(')')
                    .ok_or_else(|| bad(i + 1, &format!("unclosed {key}(…)")))?;
                Ok(rest[..end].trim())
            };
            let index = field("HLP")?
                .parse()
                .map_err(|_| bad(i + 1, "HLP is not a number"))?;
            let threshold = u32::from_str_radix(field("NTH")?, 16)
                .map_err(|_| bad(i + 1, "NTH is not a hexadecimal number"))?;
            let level = |key: &str| -> Result<f64, DataError> {
                field(key)?
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(i + 1, &format!("{key} is not a number")))
            };
            let levels = SignalLevels {
                rx_dbm: level("RSL")?,
                fp_dbm: level("FSL")?,
            };
            fp = Some((index, f64::from(threshold), levels));
        } else if let Some(n) = line.strip_prefix("Accum Len ") {
            if n.trim() != DUMP_TAPS.to_string() {
                return Err(bad(i + 1, "expected an accumulator of 1016 taps"));
            }
            taps = Some(Vec::with_capacity(DUMP_TAPS));
        } else if let Some(t) = taps.as_mut() {
            let Some((re, im)) = line.split_once(',') else {
                return Err(bad(i + 1, "expected a tap \"re, im\""));
            };
            let (re, im): (f64, f64) = match (re.trim().parse(), im.trim().parse()) {
                (Ok(re), Ok(im)) => (re, im),
                _ => return Err(bad(i + 1, "a tap is not two numbers")),
            };
            t.push(re.hypot(im));
            if t.len() == DUMP_TAPS {
                let magnitudes = taps.take().unwrap_or_default();
                match fp.take() {
                    Some((fp_index, threshold, levels)) => out.push(LoggedCir {
                        fp_index,
                        threshold,
                        levels,
                        magnitudes,
                    }),
                    None => skipped += 1,
                }
            }
        }
    }
    if taps.is_some() {
        return Err(bad(
            text.lines().count(),
            "the last accumulator is cut short",
        ));
    }
    Ok((out, skipped))
}

/// The features of a window of magnitudes starting at accumulator index [`WINDOW_START`], its edge at
/// accumulator index `fp_index`; the noise from the window's first [`NOISE_TAPS`], as the simulated
/// chip estimates it.
fn features(window: &[f64], fp_index: f64) -> Option<CirFeatures> {
    let noise = window[..NOISE_TAPS].iter().map(|m| m * m).sum::<f64>() / NOISE_TAPS as f64;
    CirFeatures::of(window, fp_index - WINDOW_START as f64, noise)
}

/// Medians of the features of one label, measured and simulated.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LabelCir {
    /// Label as in the data set.
    pub label: String,
    /// Exchanges in the log.
    pub exchanges: usize,
    /// Accumulators in the log without a first-path index (not used).
    pub skipped: usize,
    /// Medians of the log's features.
    pub measured: CirFeatures,
    /// Medians of the simulated exchanges' features.
    pub simulated: CirFeatures,
    /// Median RX − FP level gap the chip reported (RSL − FSL), dB.
    pub measured_gap_db: f64,
    /// Median RX − FP level gap of the simulated chip, dB.
    pub simulated_gap_db: f64,
}

/// The median RX − FP gap of `levels`, dB (NaN without any).
fn median_gap(levels: impl Iterator<Item = SignalLevels>) -> f64 {
    let mut v: Vec<f64> = levels.map(|l| l.gap_db()).collect();
    uwb_localize::math::median(&mut v).unwrap_or(f64::NAN)
}

fn medians(f: &[CirFeatures]) -> CirFeatures {
    let m = |g: fn(&CirFeatures) -> f64| {
        let mut v: Vec<f64> = f.iter().map(g).collect();
        uwb_localize::math::median(&mut v).unwrap_or(f64::NAN)
    };
    CirFeatures {
        fp_to_peak: m(|f| f.fp_to_peak),
        rise_time_ns: m(|f| f.rise_time_ns),
        rms_delay_spread_ns: m(|f| f.rms_delay_spread_ns),
    }
}

/// Reads the three logs under `data_dir` and compares their features with `seeds` simulated runs of
/// the same placements in `flat` (the flat's scenario text), with the CIR on.
pub fn compare(data_dir: &Path, flat: &str, seeds: u64) -> Result<Vec<LabelCir>, DataError> {
    let dir = data_dir.join("kolakowski-uwb-cirs-2018");
    let placements = super::kolakowski::placements_by_file(&dir)?;
    let (scenario, world) = flat_with_cir(flat)?;
    let mut rows = Vec::new();
    for (id, label) in LOGS {
        let file = dir.join("results").join(format!("{id}.log"));
        let (logged, skipped) = read_log(&file)?;
        let measured: Vec<CirFeatures> = logged
            .iter()
            .filter_map(|c| {
                features(
                    &c.magnitudes[WINDOW_START..WINDOW_START + WINDOW_TAPS],
                    c.fp_index,
                )
            })
            .collect();
        let poses = placement_poses(&dir, &placements, id)?;
        let mut simulated = Vec::new();
        let mut simulated_levels = Vec::new();
        simulate(
            &scenario,
            &world,
            id,
            &poses,
            logged.len(),
            seeds,
            |mag, fp, levels| {
                simulated.extend(features(mag, fp));
                simulated_levels.push(levels);
            },
        );
        rows.push(LabelCir {
            label: label.to_string(),
            exchanges: measured.len(),
            skipped,
            measured: medians(&measured),
            simulated: medians(&simulated),
            measured_gap_db: median_gap(logged.iter().map(|c| c.levels)),
            simulated_gap_db: median_gap(simulated_levels.into_iter()),
        });
    }
    Ok(rows)
}

/// The flat of the TOML text `flat` with its CIR on, and its world.
fn flat_with_cir(flat: &str) -> Result<(Scenario, World), DataError> {
    let mut scenario = Scenario::from_text(
        flat.to_string(),
        Path::new("worlds/validation/kolakowski_flat.toml"),
    )
    .map_err(|e| DataError::Simulation(e.to_string()))?;
    scenario.config.channel.enable_cir();
    let world = World::build(&scenario).map_err(|e| DataError::Simulation(e.to_string()))?;
    Ok((scenario, world))
}

/// The anchor and tag of log `id`'s placement (`placements` read from the data set in `dir`), the
/// antennas facing each other at the flat's height.
fn placement_poses(
    dir: &Path,
    placements: &super::kolakowski::LogPlacements,
    id: u32,
) -> Result<LinkPoses, DataError> {
    let (anchor, tag) = placements
        .get(&id)
        .copied()
        .ok_or_else(|| DataError::Format {
            file: dir.join("results").join("pairs.csv"),
            line: 0,
            reason: format!("no placement for file {id}"),
        })?;
    Ok(LinkPoses::facing(
        Point3::new(anchor[0], anchor[1], super::kolakowski::HEIGHT_M),
        Point3::new(tag[0], tag[1], super::kolakowski::HEIGHT_M),
    ))
}

/// Runs `seeds` × `exchanges` exchanges of the placement of log `id` at `poses`, handing each
/// simulated accumulator's window magnitudes, its FP_INDEX (accumulator index) and the chip's levels
/// to `each`.
fn simulate(
    scenario: &Scenario,
    world: &World,
    id: u32,
    poses: &LinkPoses,
    exchanges: usize,
    seeds: u64,
    mut each: impl FnMut(&[f64], f64, SignalLevels),
) {
    let mut mag = Vec::new();
    for seed in 0..seeds {
        let mut channel = Channel::for_scenario(&scenario.config);
        let mut rng = stream_rng(seed, 2, u64::from(id));
        let mut devices = Devices::draw(channel.params(), 1, &mut rng);
        for k in 0..exchanges {
            let o = channel.exchange(world, 0, poses, 0.1 * k as f64, &mut devices, &mut rng);
            if let Some(cir) = o.cir.as_deref() {
                mag.clear();
                mag.extend(cir.taps.iter().map(|[re, im]| f64::from(re.hypot(*im))));
                each(&mag, cir.diagnostics.fp_index, cir.diagnostics.levels);
            }
        }
    }
}

/// The mean power-delay profile of exchanges from their leading edge on, each exchange's power
/// relative to its own peak tap.
#[derive(Default)]
struct MeanPdp {
    sum: Vec<f64>,
    n: usize,
}

impl MeanPdp {
    /// Adds the window `mag` (from accumulator index [`WINDOW_START`]) whose edge is at accumulator
    /// index `fp_index`.
    fn add(&mut self, mag: &[f64], fp_index: f64) {
        let edge = fp_index - WINDOW_START as f64;
        let peak = mag.iter().cloned().fold(0.0, f64::max);
        if !(edge >= 0.0) || !(peak > 0.0) || edge as usize + PDP_TAPS.end > mag.len() {
            return;
        }
        self.sum.resize(PDP_TAPS.end, 0.0);
        let base = edge.floor() as usize;
        for (k, s) in self.sum.iter_mut().enumerate() {
            *s += (mag[base + k] / peak).powi(2);
        }
        self.n += 1;
    }

    /// The mean over [`PDP_TAPS`], dB; `None` without an exchange.
    fn db(&self) -> Option<Vec<f64>> {
        (self.n > 0).then(|| {
            self.sum[PDP_TAPS]
                .iter()
                .map(|s| 10.0 * (s / self.n as f64).log10())
                .collect()
        })
    }
}

/// How well a tail time scale fits the LOS log: the RMS, over the taps of [`PDP_TAPS`], of the
/// simulated mean power-delay profile less the measured one, dB.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ScaleFit {
    /// `tail_time_scale`.
    pub scale: f64,
    /// RMS difference, dB.
    pub misfit_db: f64,
}

impl ScaleFit {
    /// The fit of least misfit among `fits`.
    pub fn best(fits: &[ScaleFit]) -> Option<ScaleFit> {
        fits.iter()
            .copied()
            .min_by(|a, b| a.misfit_db.total_cmp(&b.misfit_db))
    }
}

/// Fits the flat's `tail_time_scale` on the LOS log alone: for each scale from 0.40 to 1.00 in
/// steps of 0.05, the misfit of the simulated mean power-delay profile (`seeds` × the log's
/// exchanges) to the log's; the fits in that order.
pub fn fit_tail_time_scale(
    data_dir: &Path,
    flat: &str,
    seeds: u64,
) -> Result<Vec<ScaleFit>, DataError> {
    let dir = data_dir.join("kolakowski-uwb-cirs-2018");
    let file = dir.join("results").join(format!("{FIT_LOG}.log"));
    let (logged, _) = read_log(&file)?;
    let mut measured = MeanPdp::default();
    for c in &logged {
        measured.add(
            &c.magnitudes[WINDOW_START..WINDOW_START + WINDOW_TAPS],
            c.fp_index,
        );
    }
    let measured = measured.db().ok_or_else(|| DataError::Format {
        file: file.clone(),
        line: 0,
        reason: "no accumulator with a first-path index".into(),
    })?;
    let placements = super::kolakowski::placements_by_file(&dir)?;
    let poses = placement_poses(&dir, &placements, FIT_LOG)?;
    let (mut scenario, world) = flat_with_cir(flat)?;
    let mut fits = Vec::new();
    for step in SCALES {
        let scale = f64::from(step) * SCALE_STEP;
        if let Some(cir) = scenario.config.channel.cir.as_mut() {
            cir.tail_time_scale = scale;
        }
        let mut simulated = MeanPdp::default();
        simulate(
            &scenario,
            &world,
            FIT_LOG,
            &poses,
            logged.len(),
            seeds,
            |m, fp, _| simulated.add(m, fp),
        );
        let simulated = simulated
            .db()
            .ok_or_else(|| DataError::Simulation("no simulated exchange was received".into()))?;
        let n = measured.len() as f64;
        let misfit_db = (measured
            .iter()
            .zip(&simulated)
            .map(|(m, s)| (s - m).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        fits.push(ScaleFit { scale, misfit_db });
    }
    Ok(fits)
}

/// The comparison as a Markdown table.
pub fn markdown(rows: &[LabelCir]) -> String {
    let mut s = String::from(
        "| label | exchanges | first path / peak, measured | simulated | Δ | rise time, measured | simulated | Δ | RMS delay spread, measured | simulated | Δ |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let d = |sim: f64, meas: f64| 100.0 * (sim - meas) / meas;
    for r in rows {
        let (m, sim) = (&r.measured, &r.simulated);
        s += &format!(
            "| {} | {} | {:.2} | {:.2} | {:+.0} % | {:.1} ns | {:.1} ns | {:+.0} % | {:.1} ns | {:.1} ns | {:+.0} % |\n",
            r.label,
            r.exchanges,
            m.fp_to_peak,
            sim.fp_to_peak,
            d(sim.fp_to_peak, m.fp_to_peak),
            m.rise_time_ns,
            sim.rise_time_ns,
            d(sim.rise_time_ns, m.rise_time_ns),
            m.rms_delay_spread_ns,
            sim.rms_delay_spread_ns,
            d(sim.rms_delay_spread_ns, m.rms_delay_spread_ns),
        );
    }
    s
}

/// The level gaps as a Markdown table: each log's RX − FP, measured and simulated, and each log's gap
/// over the LOS log's (what the obstruction adds), measured and simulated.
pub fn gap_markdown(rows: &[LabelCir]) -> String {
    let mut s = String::from(
        "| label | RX − FP, measured | simulated | Δ | over the LOS log's, measured | simulated | Δ |\n|---|---|---|---|---|---|---|\n",
    );
    let los = rows.iter().find(|r| r.label == "LOS");
    for r in rows {
        let (m, sim) = (r.measured_gap_db, r.simulated_gap_db);
        s += &format!(
            "| {} | {m:.2} dB | {sim:.2} dB | {:+.2} dB |",
            r.label,
            sim - m
        );
        match los.filter(|l| l.label != r.label) {
            Some(l) => {
                let (dm, ds) = (m - l.measured_gap_db, sim - l.simulated_gap_db);
                s += &format!(" {dm:+.2} dB | {ds:+.2} dB | {:+.2} dB |\n", ds - dm);
            }
            None => s += " – | – | – |\n",
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::LinkClass;
    use crate::channel::cir::LeadingEdge;

    /// A log of one exchange whose `RX OK` line ends in `levels`, its accumulator all ones.
    fn one_exchange_log(levels: &str) -> String {
        let mut log = format!(
            "RX OK WInd(0735), HLP(0748.9531), PSC(0279), NTH(060C), T(81BF), {levels}\nAccum Len {DUMP_TAPS}\n"
        );
        log += &"1, 0\n".repeat(DUMP_TAPS);
        log
    }

    fn read_text(name: &str, text: &str) -> Result<(Vec<LoggedCir>, usize), DataError> {
        let file = std::env::temp_dir().join(format!("uwbsim-{}-{name}.log", std::process::id()));
        std::fs::write(&file, text).unwrap();
        let read = read_log(&file);
        std::fs::remove_file(&file).unwrap();
        read
    }

    /// The levels of an `RX OK` line are read as the chip wrote them, and a line without one, or with
    /// one that is not a number, is refused with its line named.
    #[test]
    fn the_logged_levels_are_read_and_a_missing_one_is_refused() {
        let (logged, skipped) = read_text(
            "ok",
            &one_exchange_log("RSL(-079.0133), FSL(-088.9400), RSMPL(3D)"),
        )
        .unwrap();
        assert_eq!((logged.len(), skipped), (1, 0));
        assert_eq!(logged[0].levels.rx_dbm, -79.0133);
        assert_eq!(logged[0].levels.fp_dbm, -88.94);
        let missing = read_text("missing", &one_exchange_log("RSL(-079.0133), RSMPL(3D)"))
            .unwrap_err()
            .to_string();
        assert!(
            missing.ends_with(":1: RX OK line without FSL(…)"),
            "{missing}"
        );
        let garbled = read_text("garbled", &one_exchange_log("RSL(-7x), FSL(-088.9400)"))
            .unwrap_err()
            .to_string();
        assert!(garbled.ends_with(":1: RSL is not a number"), "{garbled}");
        let nan = read_text("nan", &one_exchange_log("RSL(NaN), FSL(-088.9400)"))
            .unwrap_err()
            .to_string();
        assert!(nan.ends_with(":1: RSL is not a number"), "{nan}");
    }

    /// The chip's reported first-path index (HLP) against the leading edge the simulated chip finds
    /// on the same accumulator with the chip's own threshold (NTH): in each of the three logs (LOS,
    /// NLOS, NDP NLOS; the fraction was read off the LOS one) HLP lies within 0.1 tap of it in the
    /// median and within 0.3 tap in 90 % of the exchanges, whereas the threshold crossing itself lies
    /// 0.8–1.3 taps before HLP.
    #[test]
    fn the_reported_edge_is_the_chips_first_path_index() {
        let dir = super::super::default_data_dir().join("kolakowski-uwb-cirs-2018/results");
        for (id, label) in LOGS {
            let (logged, _) = read_log(&dir.join(format!("{id}.log"))).unwrap();
            let mut off: Vec<f64> = Vec::new();
            let mut crossing: Vec<f64> = Vec::new();
            for c in &logged {
                let edge = LeadingEdge::find(&c.magnitudes, WINDOW_START, c.threshold).unwrap();
                off.push((c.fp_index - edge.fp_index).abs());
                crossing.push(c.fp_index - edge.crossing);
            }
            off.sort_by(f64::total_cmp);
            let median = off[off.len() / 2];
            let p90 = off[off.len() * 9 / 10];
            let early = uwb_localize::math::median(&mut crossing).unwrap();
            assert!(
                median <= 0.1 && p90 <= 0.3,
                "{label}: |HLP − edge| median {median}, p90 {p90}"
            );
            assert!(
                (0.7..=1.4).contains(&early),
                "{label}: crossing {early} taps before HLP"
            );
        }
    }

    /// How the first-path indices of `fp` spread over a tap: the largest share any tenth of a tap
    /// holds, over the uniform share (1: evenly; 10: all in one tenth).
    fn crowding(fp: impl Iterator<Item = f64>) -> f64 {
        let mut deciles = [0usize; 10];
        let mut n = 0;
        for x in fp {
            deciles[((x - x.floor()) * 10.0).min(9.0) as usize] += 1;
            n += 1;
        }
        *deciles.iter().max().unwrap() as f64 * 10.0 / n as f64
    }

    /// A standing link is sampled at a new phase each exchange: in each of the three logs (the
    /// devices stand still for a whole file) the chip's first-path index falls in every tenth of a
    /// tap, none holding more than twice the even share; the simulated chip on the LOS file's
    /// placement spreads its indices the same way (all in one tenth, were the phase fixed by the
    /// link's length), and at every phase the edge it finds is the direct path's.
    #[test]
    fn the_chip_samples_a_standing_link_at_every_phase() {
        let data = super::super::default_data_dir();
        let dir = data.join("kolakowski-uwb-cirs-2018");
        for (id, label) in LOGS {
            let (logged, _) = read_log(&dir.join("results").join(format!("{id}.log"))).unwrap();
            let c = crowding(logged.iter().map(|c| c.fp_index));
            assert!(
                c <= 2.0,
                "{label}: the fullest tenth of a tap holds {c}× its share"
            );
        }
        let placements = super::super::kolakowski::placements_by_file(&dir).unwrap();
        let (anchor, tag) = placements[&1];
        let mut scenario = Scenario::from_text(
            super::super::kolakowski::FLAT.to_string(),
            Path::new("worlds/validation/kolakowski_flat.toml"),
        )
        .unwrap();
        scenario.config.channel.enable_cir();
        let world = World::build(&scenario).unwrap();
        let height = super::super::kolakowski::HEIGHT_M;
        let poses = LinkPoses::facing(
            Point3::new(anchor[0], anchor[1], height),
            Point3::new(tag[0], tag[1], height),
        );
        let mut channel = Channel::for_scenario(&scenario.config);
        let mut rng = stream_rng(7, 0, 0);
        let mut devices = Devices::draw(channel.params(), 1, &mut rng);
        let received: Vec<(f64, LinkClass)> = (0..400)
            .filter_map(|k| {
                let o = channel.exchange(&world, 0, &poses, 0.1 * k as f64, &mut devices, &mut rng);
                o.cir.map(|c| (c.diagnostics.fp_index, o.class))
            })
            .collect();
        assert!(
            received.len() > 350,
            "{} of 400 exchanges received",
            received.len()
        );
        let c = crowding(received.iter().map(|r| r.0));
        assert!(
            c <= 2.0,
            "simulated: the fullest tenth of a tap holds {c}× its share"
        );
        // Whatever the phase, the edge is the direct path's: the placement is line of sight.
        let taken_later = received.iter().filter(|r| r.1 != LinkClass::Los).count();
        assert_eq!(
            taken_later, 0,
            "exchanges whose edge was not the direct path's"
        );
    }
}
