//! The Hanyang static LOS measurements against the simulated DW1000 channel.
//!
//! Data (`hanyang-outdoor-uwb/Static_measurements/LOS/height_{50,100,200}cm/<D>m.csv`): a DWM1001 tag
//! fixed at 1.00 m, an anchor at height H, horizontal distance D = 2…60 m; true range √(D² + (H − 1)²)
//! (the authors' own ground truth, see the data's SOURCE.md). The simulation places the same two
//! antennas facing each other over an empty floor and draws as many exchanges per file as the file has
//! ranges, for several seeded sets of devices, through the full channel (link budget, level bias,
//! antennas, DS-TWR clocks, quantisation, jitter).

use std::path::Path;

use nalgebra::Point3;

use super::{DataError, read_column, read_columns};
use crate::channel::{Channel, Devices, LinkPoses};
use crate::rng::stream_rng;
use crate::scenario::Scenario;
use crate::scenario::channel::{ChannelConfig, NoiseModel, PairError, dw1000_link_budget};
use crate::stats::ErrorStats;
use crate::world::{Contents, World};

/// Anchor heights of the data set, m.
pub const HEIGHTS_M: [f64; 3] = [0.5, 1.0, 2.0];
/// Tag height, m.
pub const TAG_HEIGHT_M: f64 = 1.0;
/// Distance between neighbouring files of one height, m.
pub const FILE_STEP_M: u32 = 2;

/// The files' horizontal distances at each height, m: 2 to 60 every [`FILE_STEP_M`].
pub fn distances_m() -> impl Iterator<Item = u32> + Clone {
    (FILE_STEP_M..=60).step_by(FILE_STEP_M as usize)
}

/// Distance bands the comparison reports, m (inclusive).
pub const BANDS_M: [(u32, u32); 6] = [(2, 10), (12, 20), (22, 30), (32, 40), (42, 50), (52, 60)];

/// One band's figures, metres: mean of the per-file mean errors, and mean of the per-file SDs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BandFigures {
    /// Mean range error.
    pub mean_m: f64,
    /// Within-file SD of the range.
    pub sd_m: f64,
}

/// The comparison.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// (band, measured, simulated).
    pub bands: Vec<((u32, u32), BandFigures, BandFigures)>,
    /// Files used.
    pub files: usize,
    /// Measured ranges used.
    pub ranges: usize,
    /// Rows without a usable `Distance` (the data set has some truncated rows).
    pub unusable_rows: usize,
    /// Seeded device sets simulated.
    pub seeds: u64,
}

/// The outdoor world: nothing but the floor (the robot's chassis is parked far away, out of the way).
const OUTDOOR: &str = r#"
description = "Hanyang static LOS validation: two antennas over an empty floor"
[robot]
chassis_m = [0.01, 0.01, 0.01]
path = { kind = "static", position = [-1000.0, -1000.0] }
[person]
has_body = false
path = { kind = "static", position = [-1000.0, -1000.0] }
"#;

struct File {
    distance_m: u32,
    height_m: f64,
    errors: Vec<f64>,
}

/// Mean and (population) SD of a non-empty list.
fn stats(v: &[f64]) -> (f64, f64) {
    ErrorStats::of(v).map_or((f64::NAN, f64::NAN), |s| (s.mean, s.sd))
}

fn bands(files: impl Iterator<Item = (u32, f64, f64)> + Clone) -> Vec<BandFigures> {
    BANDS_M
        .iter()
        .map(|&(lo, hi)| {
            let sel: Vec<(f64, f64)> = files
                .clone()
                .filter(|(d, _, _)| (lo..=hi).contains(d))
                .map(|(_, m, s)| (m, s))
                .collect();
            let n = sel.len().max(1) as f64;
            BandFigures {
                mean_m: sel.iter().map(|x| x.0).sum::<f64>() / n,
                sd_m: sel.iter().map(|x| x.1).sum::<f64>() / n,
            }
        })
        .collect()
}

/// The static LOS files under `data_dir`, with the rows without a `Distance` value counted.
fn read_files(data_dir: &Path) -> Result<(Vec<File>, usize), DataError> {
    let root = data_dir.join("hanyang-outdoor-uwb/Static_measurements/LOS");
    let mut files = Vec::new();
    let mut unusable_rows = 0;
    for h in HEIGHTS_M {
        for d in distances_m() {
            let file = root.join(format!("height_{:.1}cm/{d}m.csv", h * 100.0));
            let (ranges, unusable) = read_column(&file, "Distance")?;
            if ranges.is_empty() {
                return Err(DataError::Format {
                    file,
                    line: 2,
                    reason: "no usable Distance values".into(),
                });
            }
            unusable_rows += unusable;
            let truth = (f64::from(d).powi(2) + (h - TAG_HEIGHT_M).powi(2)).sqrt();
            files.push(File {
                distance_m: d,
                height_m: h,
                errors: ranges.iter().map(|r| r - truth).collect(),
            });
        }
    }
    Ok((files, unusable_rows))
}

/// The outdoor scenario, its channel the dw1000 preset with `channel`'s overrides.
pub(super) fn outdoor(channel: ChannelConfig) -> Result<Scenario, DataError> {
    let mut scenario =
        Scenario::from_text(OUTDOOR.to_string(), Path::new("hanyang-validation.toml"))
            .map_err(|e| DataError::Simulation(e.to_string()))?;
    scenario.config.channel = channel;
    Ok(scenario)
}

/// Where an exchange is simulated: the anchor's height, the horizontal distance, and how many
/// exchanges in a row.
pub(super) type Placement = (f64, u32, usize);

/// Simulates `placements` in order over the outdoor floor for each of `seeds` device sets (random
/// stream `stream`), an exchange every 0.1 s, and gives each outcome to `visit` with its seed and
/// placement index.
pub(super) fn exchanges(
    scenario: &Scenario,
    seeds: u64,
    stream: u64,
    placements: &[Placement],
    visit: &mut dyn FnMut(u64, usize, &crate::channel::LinkOutcome),
) -> Result<(), DataError> {
    let world = World::build_with(scenario, Contents::RobotOnly)
        .map_err(|e| DataError::Simulation(e.to_string()))?;
    for seed in 0..seeds {
        let mut channel = Channel::for_scenario(&scenario.config);
        let mut rng = stream_rng(seed, 0, stream);
        let mut devices = Devices::draw(channel.params(), 3, &mut rng);
        let mut t = 0.0;
        for (k, &(height_m, distance_m, count)) in placements.iter().enumerate() {
            let poses = LinkPoses::facing(
                Point3::new(0.0, 0.0, height_m),
                Point3::new(f64::from(distance_m), 0.0, TAG_HEIGHT_M),
            );
            for _ in 0..count {
                t += 0.1;
                let o = channel.exchange(&world, 0, &poses, t, &mut devices, &mut rng);
                visit(seed, k, &o);
            }
        }
    }
    Ok(())
}

/// Per file of `files`, (distance, mean error, SD) of the simulated ranges: `seeds` device sets, at
/// most `per_file` exchanges each (all the file has without a limit).
fn simulate(
    scenario: &Scenario,
    files: &[&File],
    seeds: u64,
    per_file: Option<usize>,
) -> Result<Vec<(u32, f64, f64)>, DataError> {
    let placements: Vec<Placement> = files
        .iter()
        .map(|f| {
            let n = per_file.map_or(f.errors.len(), |k| k.min(f.errors.len()));
            (f.height_m, f.distance_m, n)
        })
        .collect();
    let mut errors = vec![vec![Vec::new(); files.len()]; seeds as usize];
    exchanges(scenario, seeds, 0, &placements, &mut |seed, k, o| {
        errors[seed as usize][k].extend(o.range_m.map(|r| r - o.true_range_m));
    })?;
    Ok(errors
        .iter()
        .flat_map(|per_file| per_file.iter().zip(files))
        .filter(|(e, _)| !e.is_empty())
        .map(|(e, f)| {
            let (m, s) = stats(e);
            (f.distance_m, m, s)
        })
        .collect())
}

/// Per file, (distance, mean error, SD) of the measured ranges.
fn measured(files: &[&File]) -> Vec<(u32, f64, f64)> {
    files
        .iter()
        .map(|f| {
            let (m, s) = stats(&f.errors);
            (f.distance_m, m, s)
        })
        .collect()
}

fn side_by_side(
    measured: Vec<BandFigures>,
    simulated: Vec<BandFigures>,
) -> Vec<((u32, u32), BandFigures, BandFigures)> {
    BANDS_M
        .iter()
        .copied()
        .zip(measured)
        .zip(simulated)
        .map(|((b, m), s)| (b, m, s))
        .collect()
}

/// Reads the data under `data_dir` and compares it with `seeds` simulated device sets.
pub fn compare(data_dir: &Path, seeds: u64) -> Result<Comparison, DataError> {
    let (files, unusable_rows) = read_files(data_dir)?;
    let all: Vec<&File> = files.iter().collect();
    let scenario = outdoor(ChannelConfig::default())?;
    let simulated = simulate(&scenario, &all, seeds, None)?;
    Ok(Comparison {
        bands: side_by_side(
            bands(measured(&all).into_iter()),
            bands(simulated.into_iter()),
        ),
        files: files.len(),
        ranges: files.iter().map(|f| f.errors.len()).sum(),
        unusable_rows,
        seeds,
    })
}

/// Per distance band, the median RX − FP level gap: measured in LOS, simulated in LOS (paths summed
/// in power, and from the channel impulse response), measured in NLOS, dB.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LevelGaps {
    /// One row per distance band.
    pub bands: Vec<GapBand>,
}

/// The median gaps of one distance band, dB.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GapBand {
    /// Distances, m.
    pub band_m: (u32, u32),
    /// Measured in LOS.
    pub measured_los: f64,
    /// Simulated in LOS, the paths summed in power.
    pub simulated_los: f64,
    /// Simulated in LOS, from the channel impulse response.
    pub from_cir: f64,
    /// Measured in NLOS.
    pub measured_nlos: f64,
}

/// The environment class of the Hanyang static site for the CIR's tail: open ground with no
/// building near the links.
pub const SITE_ENVIRONMENT: crate::channel::cir::Environment =
    crate::channel::cir::Environment::OpenOutdoor;

/// The dw1000 preset with the channel impulse response on, its tail the site's.
pub(super) fn site_cir_channel() -> ChannelConfig {
    ChannelConfig {
        cir: Some(crate::channel::cir::CirConfig {
            environment: SITE_ENVIRONMENT,
            ..Default::default()
        }),
        ..ChannelConfig::default()
    }
}

/// The median RX − FP gap per band of the Hanyang static files (`RSSI(dBm)` − `RSSI_fp(dBm)`), LOS
/// and NLOS, and of the dw1000 preset over the outdoor floor with `seeds` device sets. The NLOS
/// obstruction of the data set is not described, so only the measured NLOS gap is given.
pub fn level_gaps(data_dir: &Path, seeds: u64) -> Result<LevelGaps, DataError> {
    let root = data_dir.join("hanyang-outdoor-uwb/Static_measurements");
    let mut measured: [Vec<Vec<f64>>; 2] = Default::default();
    for (k, condition) in ["LOS", "NLOS"].iter().enumerate() {
        measured[k] = vec![Vec::new(); BANDS_M.len()];
        for h in HEIGHTS_M {
            for d in distances_m() {
                let file = root.join(format!("{condition}/height_{:.1}cm/{d}m.csv", h * 100.0));
                if !file.exists() && *condition == "NLOS" {
                    // The NLOS set has no 2 m files.
                    continue;
                }
                let (rows, _) = read_columns(&file, &["RSSI(dBm)", "RSSI_fp(dBm)"])?;
                if let Some(b) = BANDS_M.iter().position(|&(lo, hi)| (lo..=hi).contains(&d)) {
                    measured[k][b].extend(rows.iter().map(|r| r[0] - r[1]));
                }
            }
        }
    }
    let mut placements: Vec<Placement> = Vec::new();
    let mut band_of = Vec::new();
    for h in HEIGHTS_M {
        for (b, &(lo, hi)) in BANDS_M.iter().enumerate() {
            for d in (lo..=hi).step_by(FILE_STEP_M as usize) {
                placements.push((h, d, 1));
                band_of.push(b);
            }
        }
    }
    let mut simulated = vec![Vec::new(); BANDS_M.len()];
    exchanges(
        &outdoor(ChannelConfig::default())?,
        seeds,
        1,
        &placements,
        &mut |_, k, o| simulated[band_of[k]].extend(o.levels.map(|l| l.gap_db())),
    )?;
    let mut from_cir = vec![Vec::new(); BANDS_M.len()];
    exchanges(
        &outdoor(site_cir_channel())?,
        seeds,
        1,
        &placements,
        &mut |_, k, o| from_cir[band_of[k]].extend(o.levels.map(|l| l.gap_db())),
    )?;
    let median = |v: &[f64]| uwb_localize::math::median(&mut v.to_vec()).unwrap_or(f64::NAN);
    Ok(LevelGaps {
        bands: BANDS_M
            .iter()
            .enumerate()
            .map(|(b, &band_m)| GapBand {
                band_m,
                measured_los: median(&measured[0][b]),
                simulated_los: median(&simulated[b]),
                from_cir: median(&from_cir[b]),
                measured_nlos: median(&measured[1][b]),
            })
            .collect(),
    })
}

impl LevelGaps {
    /// The gaps as a Markdown table, dB.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| distance band | measured LOS | simulated LOS | Δ | from the CIR | Δ | measured NLOS | measured NLOS − LOS |\n|---|---|---|---|---|---|---|---|\n",
        );
        for b in &self.bands {
            let ((lo, hi), m, sim, cir, nlos) = (
                b.band_m,
                b.measured_los,
                b.simulated_los,
                b.from_cir,
                b.measured_nlos,
            );
            s += &format!(
                "| {lo}–{hi} m | {m:.2} dB | {sim:.2} dB | {:+.2} dB | {cir:.2} dB | {:+.2} dB | {nlos:.2} dB | {:+.2} dB |\n",
                sim - m,
                cir - m,
                nlos - m
            );
        }
        s
    }
}

/// The dw1000 preset's four fitted values.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Fit {
    /// Received level at 1 m at boresight, dBm.
    pub power_at_1m_dbm: f64,
    /// Path-loss exponent.
    pub exponent: f64,
    /// Constant range offset, m.
    pub offset_m: f64,
    /// Leading-edge jitter SD, m.
    pub jitter_sd_m: f64,
}

impl Fit {
    /// The `[channel]` of the dw1000 preset with these values.
    pub fn channel(&self) -> ChannelConfig {
        ChannelConfig {
            link_budget: Some(dw1000_link_budget(self.power_at_1m_dbm, self.exponent)),
            pair_error: Some(PairError {
                common_bias_m: self.offset_m,
                ..PairError::default()
            }),
            noise: Some(NoiseModel {
                sd_m: self.jitter_sd_m,
                ..NoiseModel::default()
            }),
            ..ChannelConfig::default()
        }
    }
}

/// Candidate levels at 1 m of the fit, dBm.
const FIT_POWERS_DBM: std::ops::RangeInclusive<i32> = -62..=-46;
/// Candidate exponents of the fit, in hundredths.
const FIT_EXPONENTS: std::ops::RangeInclusive<i32> = 130..=300;
/// Step of the exponents tried, hundredths.
const FIT_EXPONENT_STEP: usize = 5;
/// Candidate jitter SDs of the fit, mm.
const FIT_JITTER_MM: std::ops::RangeInclusive<i32> = 10..=45;
/// Exchanges simulated per file while fitting (one device set): the fit compares per-file means,
/// which settle well within this many.
const FIT_EXCHANGES_PER_FILE: usize = 200;

/// The preset fitted on some heights and checked on the one left out.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HeldOut {
    /// The values fitted.
    pub fit: Fit,
    /// Anchor heights fitted on, m.
    pub fitted_on_m: Vec<f64>,
    /// The height left out, m.
    pub held_out_m: f64,
    /// Its bands: (band, measured, simulated with the fit).
    pub bands: Vec<((u32, u32), BandFigures, BandFigures)>,
    /// Seeded device sets simulated for the check.
    pub seeds: u64,
}

/// Fits the preset's level at 1 m, exponent, offset and jitter to the files of every height but
/// `held_out_m`, then compares that height's bands with `seeds` simulated device sets.
///
/// The fit: on a grid of levels (1 dB) and exponents (0.05), the offset that removes the mean
/// difference of the per-file mean errors, keeping the pair with the least squared difference left;
/// then the jitter SD (1 mm steps) whose mean per-file SD is nearest the measured one. The simulated
/// exchanges share one seed across the grid, so the comparison is between parameters, not draws.
pub fn held_out(data_dir: &Path, held_out_m: f64, seeds: u64) -> Result<HeldOut, DataError> {
    let (files, _) = read_files(data_dir)?;
    let (fit_files, test_files): (Vec<&File>, Vec<&File>) = files
        .iter()
        .partition(|f| (f.height_m - held_out_m).abs() > 1e-9);
    if test_files.is_empty() {
        return Err(DataError::Simulation(format!(
            "no Hanyang static files at the height {held_out_m} m to hold out"
        )));
    }
    let target = measured(&fit_files);
    let mut best: Option<(f64, Fit)> = None;
    for p in FIT_POWERS_DBM {
        for e in FIT_EXPONENTS.step_by(FIT_EXPONENT_STEP) {
            let mut fit = Fit {
                power_at_1m_dbm: f64::from(p),
                exponent: f64::from(e) / 100.0,
                offset_m: 0.0,
                jitter_sd_m: NoiseModel::default().sd_m,
            };
            let sim = simulate(
                &outdoor(fit.channel())?,
                &fit_files,
                1,
                Some(FIT_EXCHANGES_PER_FILE),
            )?;
            if sim.len() != target.len() {
                continue;
            }
            let diffs: Vec<f64> = target.iter().zip(&sim).map(|(m, s)| m.1 - s.1).collect();
            let offset = diffs.iter().sum::<f64>() / diffs.len() as f64;
            let cost: f64 = diffs.iter().map(|d| (d - offset).powi(2)).sum();
            fit.offset_m = offset;
            if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                best = Some((cost, fit));
            }
        }
    }
    let Some((_, mut fit)) = best else {
        return Err(DataError::Simulation(
            "no fit simulated every file of the fitted heights".into(),
        ));
    };
    let measured_sd = target.iter().map(|f| f.2).sum::<f64>() / target.len() as f64;
    let mut best_sd: Option<(f64, f64)> = None;
    for mm in FIT_JITTER_MM {
        let trial = Fit {
            jitter_sd_m: f64::from(mm) / 1000.0,
            ..fit
        };
        let sim = simulate(
            &outdoor(trial.channel())?,
            &fit_files,
            1,
            Some(FIT_EXCHANGES_PER_FILE),
        )?;
        let sd = sim.iter().map(|f| f.2).sum::<f64>() / sim.len().max(1) as f64;
        let miss = (sd - measured_sd).abs();
        if best_sd.is_none_or(|(m, _)| miss < m) {
            best_sd = Some((miss, trial.jitter_sd_m));
        }
    }
    if let Some((_, sd)) = best_sd {
        fit.jitter_sd_m = sd;
    }
    let simulated = simulate(&outdoor(fit.channel())?, &test_files, seeds, None)?;
    let mut fitted_on_m: Vec<f64> = HEIGHTS_M
        .iter()
        .copied()
        .filter(|h| (h - held_out_m).abs() > 1e-9)
        .collect();
    fitted_on_m.dedup();
    Ok(HeldOut {
        fit,
        fitted_on_m,
        held_out_m,
        bands: side_by_side(
            bands(measured(&test_files).into_iter()),
            bands(simulated.into_iter()),
        ),
        seeds,
    })
}

impl Comparison {
    /// The comparison as a Markdown table, cm.
    pub fn markdown(&self) -> String {
        markdown(&self.bands)
    }
}

impl HeldOut {
    /// The held-out height's comparison as a Markdown table, cm.
    pub fn markdown(&self) -> String {
        markdown(&self.bands)
    }
}

/// Bands side by side as a Markdown table, cm.
fn markdown(bands: &[((u32, u32), BandFigures, BandFigures)]) -> String {
    let mut s = String::from(
        "| distance band | measured mean | simulated mean | Δ mean | measured SD | simulated SD | Δ SD |\n|---|---|---|---|---|---|---|\n",
    );
    for ((lo, hi), m, sim) in bands {
        s += &format!(
            "| {lo}–{hi} m | {:+.1} cm | {:+.1} cm | {:+.1} cm | {:.1} cm | {:.1} cm | {:+.0} % |\n",
            m.mean_m * 100.0,
            sim.mean_m * 100.0,
            (sim.mean_m - m.mean_m) * 100.0,
            m.sd_m * 100.0,
            sim.sd_m * 100.0,
            100.0 * (sim.sd_m - m.sd_m) / m.sd_m
        );
    }
    s
}
