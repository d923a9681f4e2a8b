//! The channel impulse response of one exchange as the DW1000 accumulates it, and the diagnostics the
//! chip computes from it (DW1000 user manual §4.7, §7.2.18–7.2.22; Decawave APS006 Part 1).
//!
//! The accumulator holds complex taps every [`TAP_S`] (1.0016 ns). Into it go every geometric path the
//! channel found (direct or through materials, around bodies and edges, reflected), each as the
//! received pulse ([`pulse`], a Gaussian of the channel's bandwidth) at its delay with its power and carrier phase
//! −2π·f_c·L/c plus what its reflection (the co-polar Fresnel coefficient's argument) or diffracting
//! edge adds, so paths closer than a pulse add as fields (a floor bounce's two-ray nulls); the diffuse
//! tail of the world's environment class ([`environment`], IEEE 802.15.4a); and receiver noise.
//! Amplitudes are in the chip's units: a path of power P (dBm) accumulated over N preamble symbols
//! has Σ|h|² = N²·10^((P + A)/10) over its taps, A = 113.77 dB at 16 MHz PRF and 121.74 dB at 64 MHz,
//! so the user manual's level formulas read P back:
//!
//! ```text
//! FP level = 10·log10((F1² + F2² + F3²) / N²) − A        F_k = |h| at floor(FP_INDEX) + k
//! RX level = 10·log10(C · 2^17 / N²) − A                 C = CIR_PWR = Σ|h|² / 2^17
//! ```
//!
//! The receiver's gain control keeps the accumulator's peak near [`AGC_PEAK`] counts: stronger
//! responses are scaled down, so the level formulas read low above about −80 dBm, as the chip's do
//! (the user manual's RX-level compression). Noise is added after it: the input's thermal noise,
//! `noise_dbm − 10·log10 N` per tap (accumulating N symbols adds the signal coherently and the noise
//! in power), scaled with the signal, plus the receiver's dynamic-range floor, [`DYNAMIC_RANGE_DB`]
//! below the peak tap's power. The leading-edge detector takes the first tap whose
//! magnitude reaches NTM times the noise SD estimated from the taps before the first path (LDE_CFG1),
//! and the path whose pulse rises there is the first path: an attenuated direct path under the
//! threshold is missed and a later one taken, and a weak one above it is found even below the packet
//! sensitivity. The chip reports that edge (FP_INDEX, and the first-path amplitudes after it) not at
//! the threshold but where the rise reaches half the first path's peak ([`FP_INDEX_FRACTION`]), as
//! its accumulator dumps show.
//!
//! The accumulator is synthesised over a window of [`WINDOW_TAPS`] taps from [`WINDOW_START`],
//! with the direct path's delay at [`FIRST_PATH_TAP`] (where the chip places the first path: 745–753
//! in the Kolakowski logs) plus a sampling phase drawn afresh for each exchange
//! ([`sampling_phase`]); the earlier taps of the 1016 (992 at 16 MHz PRF) hold noise only.

pub mod environment;
pub mod features;
pub mod pulse;

use rand::RngCore;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use uwb_localize::SignalLevels;

pub use environment::{Environment, TailModel};
pub use pulse::TAP_S;
use pulse::{HALF_WIDTH, PulseTable};

use super::link_budget::Prf;
/// The generator of an accumulator's per-tap draws (xoshiro256++, Blackman & Vigna 2021: a few times
/// faster than the run's ChaCha8 over the ~900 draws of an exchange), seeded from the exchange's
/// stream with [`cir_rng`].
pub type CirRng = rand_xoshiro::Xoshiro256PlusPlus;

/// A [`CirRng`] seeded by one draw of `stream`.
pub fn cir_rng(stream: &mut dyn RngCore) -> CirRng {
    use rand::SeedableRng;
    CirRng::seed_from_u64(stream.next_u64())
}

/// Accumulator index of the direct path's delay.
pub const FIRST_PATH_TAP: usize = 745;
/// First accumulator index synthesised.
pub const WINDOW_START: usize = 713;
/// Taps synthesised: 288 ns, 86 m of excess path after the direct path.
pub const WINDOW_TAPS: usize = 288;
/// Taps at the window's start the noise SD is estimated from (before any path can arrive).
pub const NOISE_TAPS: usize = 24;

/// Where within a tap the accumulator samples an exchange's arrivals, 0 to 1, drawn uniformly per
/// exchange. The receiver's sampling clock runs free of the transmitter's: crystals a few ppm apart
/// shift it by microseconds (thousands of taps) over the 0.1 s between two exchanges, so the phase
/// at which a path's pulse is sampled is new each time, even on a link that does not move. The
/// chip's dumps show it: FP_INDEX of a standing link falls in every tenth of a tap (the test
/// `the_chip_samples_a_standing_link_at_every_phase`).
pub fn sampling_phase(draws: &mut CirRng) -> f64 {
    use rand::Rng;
    draws.random()
}

/// The accumulator magnitude the gain control holds the largest tap at, counts: the DWM1001's
/// FirstPathAmp2 reads 15,070–15,210 (median per distance) at every distance up to 18 m of the
/// Hanyang static LOS logs, where the reported RX level stays at −79 to −81 dBm.
pub const AGC_PEAK: f64 = 15_000.0;

/// Noise floor of the accumulator below its peak tap's power, dB: the ratio of the mean noise power
/// per tap to the peak tap's in the Kolakowski LOS accumulator dumps (`1.log`, median −41.0 dB; the
/// NLOS logs −42 to −44), the same as the Hanyang DWM1001 logs at 2 m (−41.3 dB, from STD_NOISE and
/// FirstPathAmp2). It puts the leading-edge threshold at 7–12 % of the peak, as the logs' NTH does.
pub const DYNAMIC_RANGE_DB: f64 = 41.0;

/// The fraction of the first path's peak magnitude at which the chip reports its leading edge,
/// FP_INDEX: a constant-fraction point on the rise, below which the threshold only detects. Fitted
/// on the Kolakowski LOS accumulator dumps (`1.log`: the magnitude at HLP, interpolated, over the
/// first local maximum after the NTH crossing, median 0.49, 5–95 % 0.44–0.58); the NLOS and NDP
/// logs (`6.log`, `3.log`), with thresholds at 7 % of the peak instead of 12 %, give 0.52 and 0.52,
/// and there HLP lies within 0.04 taps (median) of the half-maximum point so found.
pub const FP_INDEX_FRACTION: f64 = 0.5;

/// Taps after the leading edge within which its pulse's peak is looked for.
const PEAK_SEARCH_TAPS: usize = 6;
/// How far before a geometric path's pulse centre the leading edge may lie for the edge to be that
/// path's, taps. The threshold can sit 21.7 dB under the peak tap (the dynamic-range floor: the
/// test `an_attenuated_first_path_is_missed_and_the_next_taken`), and a path overlapping a strong
/// first path raises the peak tap above that path's own peak (4.3 dB for one 3.8 dB weaker within
/// a tap and in phase, as on the Kolakowski LOS placement): the threshold is then 5 % of the first
/// path's peak, which its pulse crosses √(2·ln 20) = 2.45 SDs, 2.4 taps, before its centre;
/// interpolating linearly between taps puts the crossing up to 0.3 tap earlier still, and the
/// noise estimate scatters: 3 taps.
const EDGE_LEAD_TAPS: f64 = 3.0;
/// How far after its pulse centre the edge may lie for the edge to be that path's, taps (noise).
const EDGE_LAG_TAPS: f64 = 0.5;

/// Bounds of `tail_time_scale`: from a closet to a hall ten times the class's buildings.
pub const MIN_TAIL_TIME_SCALE: f64 = 0.05;
/// See [`MIN_TAIL_TIME_SCALE`].
pub const MAX_TAIL_TIME_SCALE: f64 = 10.0;

/// `[channel.cir]`: the channel impulse response per exchange.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CirConfig {
    /// Synthesise the CIR and detect the first path from it (default true when the table is given).
    pub enabled: bool,
    /// The IEEE 802.15.4a environment class of the diffuse tail (default "office").
    pub environment: Environment,
    /// Preamble symbols accumulated, RXPACC (default 230, as the Hanyang DWM1001 logs report).
    pub rxpacc: u32,
    /// Thermal noise per tap of one preamble symbol, referred to the input, dBm: default −111.2, the
    /// floor STD_NOISE settles at (36 counts at RXPACC 230, −84 to −92 dBm RX) from 20 to 60 m in the
    /// Hanyang static logs, where the dynamic-range floor is far below it.
    pub noise_dbm: f64,
    /// Leading-edge threshold in noise SDs, NTM (default 13, the user manual's LDE_CFG1 setting).
    pub ntm: f64,
    /// The site's delays over the environment class's: the diffuse tail's arrival and decay times
    /// are the class's times this (default 1, the published set; below 1 for a site smaller or more
    /// absorbent than the buildings the class was measured in). See [`TailModel::time_scaled`].
    pub tail_time_scale: f64,
}

impl Default for CirConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            environment: Environment::default(),
            rxpacc: 230,
            noise_dbm: -111.2,
            ntm: 13.0,
            tail_time_scale: 1.0,
        }
    }
}

impl CirConfig {
    /// Checks the values, naming the field that is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=4096).contains(&self.rxpacc) {
            return Err("rxpacc: must be within 1..4096 symbols".into());
        }
        if !(self.noise_dbm.is_finite() && (-200.0..0.0).contains(&self.noise_dbm)) {
            return Err("noise_dbm: must be finite and within −200..0 dBm".into());
        }
        if !(self.ntm.is_finite() && self.ntm > 0.0 && self.ntm <= 100.0) {
            return Err("ntm: must be within (0, 100]".into());
        }
        if !(self.tail_time_scale.is_finite()
            && (MIN_TAIL_TIME_SCALE..=MAX_TAIL_TIME_SCALE).contains(&self.tail_time_scale))
        {
            return Err(format!(
                "tail_time_scale: must be within {MIN_TAIL_TIME_SCALE}..{MAX_TAIL_TIME_SCALE}"
            ));
        }
        Ok(())
    }

    /// Noise power per tap after accumulation, dBm referred to the input.
    pub fn tap_noise_dbm(&self) -> f64 {
        self.noise_dbm - 10.0 * (self.rxpacc as f64).log10()
    }
}

/// The level constant A of the user manual's formulas, dB.
pub fn level_constant_db(prf: Prf) -> f64 {
    match prf {
        Prf::Mhz16 => 113.77,
        Prf::Mhz64 => 121.74,
    }
}

/// A level by the user manual's formulas: `energy` (F1² + F2² + F3², or C·2^17) accumulated over
/// `rxpacc` symbols at `prf`, dBm.
pub fn level_dbm(energy: f64, rxpacc: u32, prf: Prf) -> f64 {
    10.0 * (energy / (rxpacc as f64).powi(2)).log10() - level_constant_db(prf)
}

/// The registers the DW1000 fills from its accumulator, as it computes them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CirDiagnostics {
    /// FP_INDEX: the leading edge as the chip reports it, accumulator taps (fractional): where the
    /// rise to the first path's peak passes [`FP_INDEX_FRACTION`] of it.
    pub fp_index: f64,
    /// Where the magnitude first crosses the detection threshold NTM × STD_NOISE, accumulator taps
    /// (fractional): what decides which path the edge is (not a register).
    #[serde(skip)]
    pub threshold_index: f64,
    /// FP_AMPL1..3: magnitudes at floor(FP_INDEX) + 1, + 2, + 3.
    pub fp_ampl: [f64; 3],
    /// CIR_PWR: Σ|h|² / 2^17 from the leading edge on.
    pub cir_power: f64,
    /// RXPACC: preamble symbols accumulated.
    pub rxpacc: u32,
    /// STD_NOISE: noise SD per component, estimated before the first path.
    pub std_noise: f64,
    /// Where the edge's pulse peaks, accumulator taps (fractional).
    pub peak_index: f64,
    /// Magnitude at that peak's tap.
    pub peak_amplitude: f64,
    /// RX and first-path levels by the user manual's formulas, dBm.
    pub levels: SignalLevels,
}

impl CirDiagnostics {
    /// Window position of the peak the leading edge rises to.
    pub fn peak_position(&self) -> f64 {
        self.peak_index - WINDOW_START as f64
    }

    /// True when a path whose pulse is centred at window position `at` may be the one the edge
    /// belongs to: its centre lies within the lead of a pulse's threshold crossing after the
    /// crossing.
    pub fn is_edge_of(&self, at: f64) -> bool {
        let edge = self.threshold_index - WINDOW_START as f64;
        (edge - EDGE_LAG_TAPS..=edge + EDGE_LEAD_TAPS).contains(&at)
    }
}

/// One exchange's accumulator window and its diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct CirRecord {
    /// The registers.
    pub diagnostics: CirDiagnostics,
    /// Taps from [`WINDOW_START`], (re, im) in the chip's units.
    pub taps: Vec<[f32; 2]>,
}

/// The accumulator of the exchange being evaluated (scratch; no physics kept between exchanges but
/// the pulse table).
#[derive(Debug, Clone)]
pub struct Accumulator {
    pulse: PulseTable,
    bandwidth_hz: f64,
    taps: Vec<[f64; 2]>,
    /// Expected tail power per tap from dense rays, and single rays (position, expected power),
    /// before they are drawn.
    dense: Vec<f64>,
    rays: Vec<(f64, f64)>,
    /// The dense tail's draws per tap before the pulse's band limit.
    white: Vec<[f64; 2]>,
    /// |h|² and |h| per tap, for the leading-edge search.
    powers: Vec<f64>,
    magnitudes: Vec<f64>,
    /// Amplitude per √mW: N·10^(A/20).
    scale: f64,
}

impl Default for Accumulator {
    fn default() -> Self {
        let bandwidth_hz = 499.2e6;
        Self {
            pulse: PulseTable::new(bandwidth_hz),
            bandwidth_hz,
            taps: vec![[0.0; 2]; WINDOW_TAPS],
            dense: vec![0.0; WINDOW_TAPS],
            rays: Vec::new(),
            white: vec![[0.0; 2]; WINDOW_TAPS + 2 * HALF_WIDTH],
            powers: Vec::with_capacity(WINDOW_TAPS),
            magnitudes: Vec::with_capacity(WINDOW_TAPS),
            scale: 0.0,
        }
    }
}

/// Where the tail's draws go before they are scaled: the expected power per tap (dense rays) or
/// single rays.
struct Sink<'a> {
    dense: &'a mut [f64],
    rays: &'a mut Vec<(f64, f64)>,
}

impl environment::TailSink for Sink<'_> {
    fn dense(&mut self, tap: usize, p: f64) {
        self.dense[tap] += p;
    }
    fn ray(&mut self, at: f64, p: f64) {
        self.rays.push((at, p));
    }
}

/// The fractional position where the magnitude rises through `level` between taps `at − 1` and `at`
/// (`mag(at) ≥ level`), interpolated linearly.
fn interpolate(at: usize, level: f64, mag: &impl Fn(usize) -> f64) -> f64 {
    let (below, above) = (mag(at - 1), mag(at));
    if above > below {
        (at - 1) as f64 + ((level - below) / (above - below)).clamp(0.0, 1.0)
    } else {
        at as f64
    }
}

/// The leading edge of an accumulator as the chip finds and reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeadingEdge {
    /// Where the magnitude first reaches the detection threshold, taps (fractional).
    pub crossing: f64,
    /// The first local maximum after the crossing (within [`PEAK_SEARCH_TAPS`]): the peak of the
    /// pulse whose edge it is, tap.
    pub peak: usize,
    /// FP_INDEX: where the rise to that peak passes [`FP_INDEX_FRACTION`] of it, taps (fractional),
    /// searched back from the peak through the taps at or above that level.
    pub fp_index: f64,
}

impl LeadingEdge {
    /// The edge of magnitudes `mag` (one per tap) against `threshold`, searched from tap `from`
    /// (at least 1); `None` when no tap reaches it.
    pub fn find(mag: &[f64], from: usize, threshold: f64) -> Option<Self> {
        let from = from.max(1);
        let edge = (from..mag.len()).find(|&i| mag[i] >= threshold)?;
        let at = |i: usize| mag[i];
        let mut peak = edge;
        while peak + 1 < mag.len().min(edge + PEAK_SEARCH_TAPS) && mag[peak + 1] > mag[peak] {
            peak += 1;
        }
        let level = FP_INDEX_FRACTION * mag[peak];
        let mut rise = peak;
        while rise > from && mag[rise - 1] >= level {
            rise -= 1;
        }
        Some(Self {
            crossing: interpolate(edge, threshold, &at),
            peak,
            fp_index: interpolate(rise, level, &at),
        })
    }
}

fn gaussian_pair(rng: &mut impl rand::Rng) -> (f64, f64) {
    let re: f64 = StandardNormal.sample(rng);
    let im: f64 = StandardNormal.sample(rng);
    (re, im)
}

/// Adds a pulse of complex amplitude `a` centred at tap position `at`.
fn stamp(taps: &mut [[f64; 2]], pulse: &PulseTable, at: f64, a: [f64; 2]) {
    let (first, s) = pulse.stamp(at);
    for (k, v) in s.iter().enumerate() {
        let i = first + k as isize;
        if i >= 0 && (i as usize) < taps.len() {
            let t = &mut taps[i as usize];
            t[0] += a[0] * v;
            t[1] += a[1] * v;
        }
    }
}

impl Accumulator {
    /// Starts an exchange: empty taps, the pulse of a channel of bandwidth `bandwidth_hz`, amplitudes
    /// for `rxpacc` symbols at `prf`.
    pub fn start(&mut self, bandwidth_hz: f64, prf: Prf, rxpacc: u32) {
        if bandwidth_hz != self.bandwidth_hz {
            self.pulse = PulseTable::new(bandwidth_hz);
            self.bandwidth_hz = bandwidth_hz;
        }
        self.taps.iter_mut().for_each(|t| *t = [0.0; 2]);
        self.dense.iter_mut().for_each(|p| *p = 0.0);
        self.rays.clear();
        self.scale = rxpacc as f64 * 10f64.powf(level_constant_db(prf) / 20.0);
    }

    /// Window position (fractional taps) of a path `excess_m` longer (electrically) than the direct
    /// path: the direct path at [`FIRST_PATH_TAP`] plus the exchange's `sampling_phase` (0 to 1, see
    /// [`sampling_phase`]).
    pub fn position(sampling_phase: f64, excess_m: f64) -> f64 {
        let c_tap = super::twr::SPEED_OF_LIGHT * TAP_S;
        (FIRST_PATH_TAP - WINDOW_START) as f64 + sampling_phase + excess_m / c_tap
    }

    /// Adds a path of power `power_dbm` with carrier phase `phase_rad` at window position `at`.
    pub fn add_path(&mut self, at: f64, power_dbm: f64, phase_rad: f64) {
        let a = self.scale * 10f64.powf(power_dbm / 20.0);
        let (s, c) = phase_rad.sin_cos();
        stamp(&mut self.taps, &self.pulse, at, [a * c, a * s]);
    }

    /// Adds a realisation of the diffuse tail `model` after the direct path at window position
    /// `direct_at`. The model's response is normalised to the power `reference_dbm` of the direct
    /// path as the receiver's room sees it, as the model normalises its impulse responses to the
    /// path gain (the caller's: unobstructed where a body or an opaque obstacle blocks the direct
    /// line, whose scattered energy goes round them; through the walls it crosses otherwise): in a
    /// line-of-sight set the multipath gets its share beside the model's first ray (whose place the
    /// geometric direct path takes), in an NLOS set all of it. The traced reflections, `traced_mw`
    /// (mW), are part of that multipath: the tail carries the rest.
    pub fn add_tail(
        &mut self,
        model: &TailModel,
        direct_at: f64,
        reference_dbm: f64,
        traced_mw: f64,
        rng: &mut CirRng,
    ) {
        let mut sink = Sink {
            dense: &mut self.dense,
            rays: &mut self.rays,
        };
        model.draw(direct_at, WINDOW_TAPS, rng, &mut sink);
        let total: f64 =
            self.dense.iter().sum::<f64>() + self.rays.iter().map(|(_, p)| p).sum::<f64>();
        if total <= 0.0 {
            return;
        }
        let first_ray = if model.starts_with_the_direct_path() {
            1.0
        } else {
            0.0
        };
        let reference_mw = 10f64.powf(reference_dbm / 10.0);
        let multipath_mw = reference_mw * total / (first_ray + total);
        let tail_mw = (multipath_mw - traced_mw).max(0.0);
        let unit = self.scale * (tail_mw / total).sqrt();
        // Each tap's dense rays as one complex Gaussian, band-limited by the pulse (one convolution);
        // taps 60 dB under the tail's strongest are left out, far under the accumulator's floor.
        let strongest = self.dense.iter().cloned().fold(0.0, f64::max);
        if strongest > 0.0 {
            // `white` holds HALF_WIDTH zero taps either side of the window.
            let white = &mut self.white;
            white.iter_mut().for_each(|w| *w = [0.0; 2]);
            for (w, &p) in white[HALF_WIDTH..].iter_mut().zip(&self.dense) {
                if p > strongest * 1e-6 {
                    let (re, im) = gaussian_pair(rng);
                    let a = (p / 2.0).sqrt() * unit;
                    *w = [a * re, a * im];
                }
            }
            // The kernel at phase 0 is symmetric: taps[i] += Σ_k white[i + k]·kernel[k].
            let (_, kernel) = self.pulse.stamp(0.0);
            let first = white.iter().position(|w| *w != [0.0; 2]).unwrap_or(0);
            let last = white.iter().rposition(|w| *w != [0.0; 2]).unwrap_or(0);
            // Window taps first − 2·HALF_WIDTH ..= last see a drawn tap.
            let from = first.saturating_sub(2 * HALF_WIDTH);
            let to = (last + 1).min(WINDOW_TAPS);
            for (t, w) in self.taps[from..to]
                .iter_mut()
                .zip(white[from..].windows(2 * HALF_WIDTH + 1))
            {
                let (mut re, mut im) = (0.0, 0.0);
                for (w, v) in w.iter().zip(kernel) {
                    re += w[0] * v;
                    im += w[1] * v;
                }
                t[0] += re;
                t[1] += im;
            }
        }
        for k in 0..self.rays.len() {
            let (at, p) = self.rays[k];
            let (re, im) = gaussian_pair(rng);
            let a = (p / 2.0).sqrt() * unit;
            stamp(&mut self.taps, &self.pulse, at, [a * re, a * im]);
        }
    }

    /// Applies the gain control to the paths and tail added so far, then adds thermal noise of
    /// `tap_noise_dbm` per tap (before the gain) and the dynamic-range floor.
    pub fn add_noise(&mut self, tap_noise_dbm: f64, rng: &mut CirRng) {
        let peak2 = self
            .taps
            .iter()
            .map(|[re, im]| re * re + im * im)
            .fold(0.0, f64::max);
        let gain = if peak2 > AGC_PEAK * AGC_PEAK {
            AGC_PEAK / peak2.sqrt()
        } else {
            1.0
        };
        for t in &mut self.taps {
            t[0] *= gain;
            t[1] *= gain;
        }
        let thermal = self.scale * self.scale * 10f64.powf(tap_noise_dbm / 10.0) * gain * gain;
        let floor = peak2 * gain * gain * 10f64.powf(-DYNAMIC_RANGE_DB / 10.0);
        let sd = ((thermal + floor) / 2.0).sqrt();
        for t in &mut self.taps {
            let (re, im) = gaussian_pair(rng);
            t[0] += sd * re;
            t[1] += sd * im;
        }
    }

    /// The leading edge and the registers, as the chip computes them; `None` when no tap reaches the
    /// threshold.
    pub fn diagnose(&mut self, config: &CirConfig, prf: Prf) -> Option<CirDiagnostics> {
        self.powers.clear();
        self.powers
            .extend(self.taps.iter().map(|[re, im]| re * re + im * im));
        self.magnitudes.clear();
        self.magnitudes.extend(self.powers.iter().map(|p| p.sqrt()));
        let (powers, mags) = (&self.powers, &self.magnitudes);
        let mag = |i: usize| mags[i];
        let noise_power: f64 = powers[..NOISE_TAPS].iter().sum();
        let std_noise = (noise_power / (2.0 * NOISE_TAPS as f64)).sqrt();
        let LeadingEdge {
            crossing,
            peak,
            fp_index: fp,
        } = LeadingEdge::find(mags, NOISE_TAPS, config.ntm * std_noise)?;
        let peak_amplitude = mag(peak);
        let peak_index = if peak > 0 && peak + 1 < WINDOW_TAPS {
            // The vertex of the parabola through the peak and its neighbours.
            let (l, c, r) = (mag(peak - 1), mag(peak), mag(peak + 1));
            let d = l - 2.0 * c + r;
            peak as f64 + if d < 0.0 { 0.5 * (l - r) / d } else { 0.0 }
        } else {
            peak as f64
        };
        let base = fp.floor() as usize;
        let fp_ampl = std::array::from_fn(|k| {
            let i = base + k + 1;
            if i < WINDOW_TAPS { mag(i) } else { 0.0 }
        });
        let energy: f64 = powers[crossing.floor() as usize..].iter().sum();
        let fp_energy: f64 = fp_ampl.iter().map(|f| f * f).sum();
        Some(CirDiagnostics {
            fp_index: WINDOW_START as f64 + fp,
            threshold_index: WINDOW_START as f64 + crossing,
            fp_ampl,
            cir_power: energy / 131_072.0,
            rxpacc: config.rxpacc,
            std_noise,
            peak_index: WINDOW_START as f64 + peak_index,
            peak_amplitude,
            levels: SignalLevels {
                fp_dbm: level_dbm(fp_energy, config.rxpacc, prf),
                rx_dbm: level_dbm(energy, config.rxpacc, prf),
            },
        })
    }

    /// The window's taps, for a record.
    pub fn record(&self, diagnostics: CirDiagnostics) -> CirRecord {
        CirRecord {
            diagnostics,
            taps: self
                .taps
                .iter()
                .map(|[re, im]| [*re as f32, *im as f32])
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;

    /// The formulas against the chips' own logs: the first Kolakowski LOS exchange (`1.log`: taps
    /// 746–748 of its dump, floor(HLP 745.3125) + 1…3, are 15716, 18566, 11780 in magnitude; PSC 274;
    /// logged FSL −81.7507 dBm) and a Hanyang static row (`LOS/height_50.0cm/58m.csv`: Max Growth CIR
    /// 1842, Rx Preamble Count 230, RSSI −85.15 dBm), both at 64 MHz PRF.
    #[test]
    fn the_level_formulas_read_the_chips_logs() {
        let f: f64 = [15716.0f64, 18566.0, 11780.0].iter().map(|a| a * a).sum();
        // 0.11 dB apart: the dump's taps are what the register values are computed from, rounded.
        assert!((level_dbm(f, 274, Prf::Mhz64) + 81.7507).abs() < 0.15);
        assert!((level_dbm(1842.0 * 131_072.0, 230, Prf::Mhz64) + 85.15).abs() < 0.01);
        // 16 MHz PRF reads 7.97 dB higher for the same accumulator.
        assert!(
            (level_dbm(f, 274, Prf::Mhz16) - level_dbm(f, 274, Prf::Mhz64) - 7.97).abs() < 1e-9
        );
    }

    fn config() -> CirConfig {
        CirConfig::default()
    }

    /// An accumulator holding `paths` (window position, dBm) and its noise, seeded.
    fn accumulate(paths: &[(f64, f64)], seed: u64) -> Accumulator {
        let mut acc = Accumulator::default();
        acc.start(499.2e6, Prf::Mhz16, config().rxpacc);
        for &(at, p) in paths {
            acc.add_path(at, p, 0.0);
        }
        acc.add_noise(
            config().tap_noise_dbm(),
            &mut cir_rng(&mut stream_rng(seed, 0, 0)),
        );
        acc
    }

    /// A lone path reads back its power: RX all of it (the noise adds 0.1 dB), FP the share of the
    /// pulse's energy in the three taps after floor(FP_INDEX), from the Gaussian's closed form.
    #[test]
    fn a_lone_path_reads_back_its_power() {
        let (at, p) = (32.3, -80.0);
        let mut acc = accumulate(&[(at, p)], 1);
        let d = acc.diagnose(&config(), Prf::Mhz16).unwrap();
        assert!((d.levels.rx_dbm - p).abs() < 0.3, "{:?}", d.levels);
        let sd = pulse::pulse_sd_s(499.2e6) / TAP_S;
        let g = |k: f64| (-((k - at) / sd).powi(2)).exp();
        let base = (d.fp_index - WINDOW_START as f64).floor();
        let all: f64 = (-20..=20).map(|k| g(at.floor() + k as f64)).sum();
        let share: f64 = (1..=3).map(|k| g(base + k as f64)).sum::<f64>() / all;
        assert!(
            (d.levels.fp_dbm - (p + 10.0 * share.log10())).abs() < 0.3,
            "{:?} vs share {share}",
            d.levels
        );
        assert_eq!(d.rxpacc, 230);
    }

    /// FP_INDEX is the half-maximum point of a lone pulse's rise: where a·exp(−(t − c)²/2σ²) falls to
    /// half the largest tap's magnitude p, t = c − σ·√(2·ln(a / (p/2))), interpolated linearly
    /// between the two taps around it, to within the noise's share.
    #[test]
    fn the_reported_edge_is_where_the_pulse_reaches_half_its_peak() {
        let sd = pulse::pulse_sd_s(499.2e6) / TAP_S;
        for (seed, at) in [(1, 32.0), (2, 40.25), (3, 51.5), (4, 60.75), (5, 44.9)] {
            let mut acc = accumulate(&[(at, -82.0)], seed);
            let d = acc.diagnose(&config(), Prf::Mhz16).unwrap();
            let g = |t: f64| (-0.5 * ((t - at) / sd).powi(2)).exp();
            let peak = g(at.round());
            let exact = at - sd * (2.0 * (1.0 / (0.5 * peak)).ln()).sqrt();
            let below = exact.floor();
            let interpolated = below + (0.5 * peak - g(below)) / (g(below + 1.0) - g(below));
            let edge = d.fp_index - WINDOW_START as f64;
            assert!(
                (edge - interpolated).abs() < 0.05,
                "{at}: FP_INDEX {edge} vs {interpolated}"
            );
            assert!(
                (edge - exact).abs() < 0.15,
                "{at}: FP_INDEX {edge} vs {exact}"
            );
            assert!(d.threshold_index < d.fp_index);
        }
    }

    /// The detection threshold is where the pulse a·exp(−(t − c)²/2σ²) crosses NTM × STD_NOISE: between the two
    /// taps around t = c − σ·√(2·ln(a / threshold)), interpolated linearly (on the pulse's convex foot
    /// that falls up to a third of a tap early at these levels, 0.21–0.35 tap for a/threshold
    /// 10–300), to within the noise's share.
    #[test]
    fn the_leading_edge_is_where_the_pulse_crosses_the_threshold() {
        let sd = pulse::pulse_sd_s(499.2e6) / TAP_S;
        for (seed, at) in [(1, 32.0), (2, 40.25), (3, 51.5), (4, 60.75)] {
            let p = -82.0;
            let mut acc = accumulate(&[(at, p)], seed);
            let d = acc.diagnose(&config(), Prf::Mhz16).unwrap();
            let norm: f64 = (-20..=20)
                .map(|k| (-((at.floor() + k as f64 - at) / sd).powi(2)).exp())
                .sum::<f64>()
                .sqrt();
            let a = acc.scale * 10f64.powf(p / 20.0) / norm;
            let threshold = config().ntm * d.std_noise;
            let crossing = at - sd * (2.0 * (a / threshold).ln()).sqrt();
            let g = |t: f64| a * (-0.5 * ((t - at) / sd).powi(2)).exp();
            let below = crossing.floor();
            let interpolated = below + (threshold - g(below)) / (g(below + 1.0) - g(below));
            let edge = d.threshold_index - WINDOW_START as f64;
            assert!(
                (edge - interpolated).abs() < 0.1,
                "{at}: edge {edge} vs {interpolated}"
            );
            assert!(
                (edge - crossing).abs() < 0.4,
                "{at}: edge {edge} vs {crossing}"
            );
            assert!(d.is_edge_of(at));
        }
    }

    /// The threshold sits 20·log10(13) − 41 dB − 3 dB = −21.7 dB under the peak tap (NTM = 13 times
    /// the per-component noise SD, whose complex noise power is 41 dB under the peak's): a first path 25 dB under a later one is
    /// missed and the later one taken; 15 dB under it, it is found.
    #[test]
    fn an_attenuated_first_path_is_missed_and_the_next_taken() {
        let relative = 20.0 * config().ntm.log10() - DYNAMIC_RANGE_DB - 10.0 * 2f64.log10();
        assert!((relative + 21.7).abs() < 0.05, "{relative}");
        let (weak, strong) = (32.0, 42.0);
        for (below_db, found) in [(25.0, false), (15.0, true)] {
            let mut acc = accumulate(&[(weak, -80.0 - below_db), (strong, -80.0)], 5);
            let d = acc.diagnose(&config(), Prf::Mhz16).unwrap();
            assert_eq!(d.is_edge_of(weak), found, "{below_db} dB: {d:?}");
            assert_eq!(d.is_edge_of(strong), !found, "{below_db} dB: {d:?}");
        }
    }

    /// The gain control holds the peak at AGC_PEAK counts, so a strong link's levels read low, as the
    /// DW1000's do (Hanyang, 2–18 m: RX −79 to −81 dBm where the link budget gives −60 to −78).
    #[test]
    fn strong_responses_are_held_at_the_gain_controls_peak() {
        let mut acc = accumulate(&[(32.0, -60.0)], 6);
        let d = acc.diagnose(&config(), Prf::Mhz16).unwrap();
        assert!(
            (d.peak_amplitude - AGC_PEAK).abs() / AGC_PEAK < 0.05,
            "{d:?}"
        );
        let unscaled = acc.scale * 10f64.powf(-60.0 / 20.0) * 0.76;
        assert!(d.levels.rx_dbm < -60.0 - 20.0 * (unscaled / AGC_PEAK).log10() + 0.5);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |c: CirConfig| c.validate().unwrap_err();
        assert!(
            bad(CirConfig {
                rxpacc: 0,
                ..config()
            })
            .starts_with("rxpacc")
        );
        assert!(
            bad(CirConfig {
                noise_dbm: f64::NAN,
                ..config()
            })
            .starts_with("noise_dbm")
        );
        assert!(
            bad(CirConfig {
                ntm: -1.0,
                ..config()
            })
            .starts_with("ntm")
        );
        assert!(config().validate().is_ok());
    }
}
