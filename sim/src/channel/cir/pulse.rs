//! The received pulse as the DW1000's accumulator sees it, sampled every [`TAP_S`]: a Gaussian whose
//! −10 dB bandwidth is the channel's bandwidth B, the definition of a UWB signal's bandwidth (FCC
//! 02-48, §15.503), so σ_t = √(ln 10)/(π·B): 0.97 ns on the 499.2 MHz channels. Its leading edge has
//! no precursor ringing (a raised cosine would put 12 % of the peak three taps early), as in the
//! chip's accumulator dumps (the test below compares it with the Kolakowski logs).

/// The accumulator's tap spacing: half a chip of the 499.2 MHz chipping clock, 1/(2·499.2 MHz) =
/// 1.0016 ns (DW1000 user manual §7.2.37, ACC_MEM).
pub const TAP_S: f64 = 1.0 / (2.0 * 499.2e6);

/// Taps either side of a pulse's centre that a stamp covers: beyond ±4 taps the pulse is below
/// 2·10⁻⁴ of its peak.
pub const HALF_WIDTH: usize = 4;

/// Phases a pulse's centre is rounded to, per tap: 1/64 tap is 4.7 mm of path.
const PHASES: usize = 64;

/// The pulse's SD in time for a channel of bandwidth `bandwidth_hz`, s.
pub fn pulse_sd_s(bandwidth_hz: f64) -> f64 {
    std::f64::consts::LN_10.sqrt() / (std::f64::consts::PI * bandwidth_hz)
}

/// The pulse (1 at its centre) at `t_s` from its centre, for SD `sd_s`.
pub fn pulse(t_s: f64, sd_s: f64) -> f64 {
    (-0.5 * (t_s / sd_s).powi(2)).exp()
}

/// The pulse sampled on the tap grid for every centre phase, each stamp scaled to unit energy over
/// its taps, so that a path of power P puts P into the sum of its taps' squared magnitudes.
#[derive(Debug, Clone, PartialEq)]
pub struct PulseTable {
    /// `PHASES` stamps of `2·HALF_WIDTH + 1` taps; stamp `k` has its centre `k/PHASES` of a tap after
    /// its middle tap.
    stamps: Vec<[f64; 2 * HALF_WIDTH + 1]>,
}

impl PulseTable {
    /// The stamps of the pulse of a channel of bandwidth `bandwidth_hz`.
    pub fn new(bandwidth_hz: f64) -> Self {
        let sd_s = pulse_sd_s(bandwidth_hz);
        let stamps = (0..PHASES)
            .map(|k| {
                let phase = k as f64 / PHASES as f64;
                let mut s = [0.0; 2 * HALF_WIDTH + 1];
                for (i, v) in s.iter_mut().enumerate() {
                    let taps = i as f64 - HALF_WIDTH as f64 - phase;
                    *v = pulse(taps * TAP_S, sd_s);
                }
                let norm = s.iter().map(|v| v * v).sum::<f64>().sqrt();
                s.map(|v| v / norm)
            })
            .collect();
        Self { stamps }
    }

    /// The stamp of a pulse centred at tap position `at` (fractional), and the index of the tap its
    /// first value falls on (may be negative).
    pub fn stamp(&self, at: f64) -> (isize, &[f64; 2 * HALF_WIDTH + 1]) {
        let base = at.floor();
        let mut k = ((at - base) * PHASES as f64).round() as usize;
        let mut base = base as isize;
        if k == PHASES {
            k = 0;
            base += 1;
        }
        (base - HALF_WIDTH as isize, &self.stamps[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pulse_is_minus_10_db_at_the_band_edges() {
        // The spectrum of exp(−t²/2σ²) is ∝ exp(−2π²σ²f²); its power at f = ±B/2 is 10^(−1).
        for b in [499.2e6, 1331.2e6] {
            let sd = pulse_sd_s(b);
            let power = (-4.0 * std::f64::consts::PI.powi(2) * sd * sd * (b / 2.0).powi(2)).exp();
            assert!((power - 0.1).abs() < 1e-12, "{power}");
        }
        assert!((pulse_sd_s(499.2e6) - 0.9673e-9).abs() < 1e-12);
        assert_eq!(pulse(0.0, 1e-9), 1.0);
        assert!((pulse(1e-9, 1e-9) - (-0.5f64).exp()).abs() < 1e-15);
    }

    /// A stamp is the sampled pulse over √(Σ samples²), and for a Gaussian of σ ≈ 0.97 taps that sum is
    /// √π·σ/Ts whatever the phase (Poisson summation: the first alias term is e^(−π²σ²/Ts²) ≈ 1e-4), so
    /// every stamp value is exp(−(k − φ)²/2σ²)/(π^(1/4)·√(σ/Ts)) to 1e-4 of the peak, and none of the
    /// pulse's energy is lost beyond ±HALF_WIDTH taps.
    #[test]
    fn every_stamp_is_the_sampled_pulse_at_its_phase() {
        let table = PulseTable::new(499.2e6);
        let sd = pulse_sd_s(499.2e6) / TAP_S;
        let norm = std::f64::consts::PI.powf(0.25) * sd.sqrt();
        for k in 0..PHASES {
            let phase = k as f64 / PHASES as f64;
            let (first, s) = table.stamp(10.0 + phase);
            assert_eq!(first, 10 - HALF_WIDTH as isize);
            for (i, v) in s.iter().enumerate() {
                let t = i as f64 - HALF_WIDTH as f64 - phase;
                let expected = (-0.5 * (t / sd).powi(2)).exp() / norm;
                assert!(
                    (v - expected).abs() < 1e-4,
                    "phase {phase}, tap {i}: {v} vs {expected}"
                );
            }
        }
        // A centre that rounds up to the next tap takes that tap's phase-0 stamp.
        assert_eq!(table.stamp(3.999).0, 4 - HALF_WIDTH as isize);
    }

    /// The leading edge against the DW1000's own: the median magnitude one, two and three taps before
    /// the first path's peak, relative to it, in the three Kolakowski accumulator logs (`1.log` LOS,
    /// `6.log` NLOS, `3.log` NDP NLOS; 253, 133 and 280 dumps) is 0.81, 0.57, 0.61 one tap before,
    /// 0.20, 0.13, 0.18 two taps and 0.014, 0.008, 0.011 three taps before. Averaged over the sampling
    /// phase (the peak tap lies within half a tap of the pulse's centre) the pulse lies within that
    /// spread (its limits widened by 0.02): 0.61, 0.14, 0.012.
    #[test]
    fn the_leading_edge_matches_the_chips() {
        let sd_taps = pulse_sd_s(499.2e6) / TAP_S;
        let measured: [[f64; 3]; 3] = [
            [0.81, 0.57, 0.61],
            [0.20, 0.13, 0.18],
            [0.014, 0.008, 0.011],
        ];
        for (k, m) in measured.iter().enumerate() {
            let n = 64;
            let mean: f64 = (0..n)
                .map(|i| {
                    let phase = (i as f64 + 0.5) / n as f64 - 0.5;
                    let at = |taps: f64| (-0.5 * (taps / sd_taps).powi(2)).exp();
                    at(-(k as f64 + 1.0) - phase) / at(-phase)
                })
                .sum::<f64>()
                / n as f64;
            let (lo, hi) = (
                m.iter().cloned().fold(1.0, f64::min),
                m.iter().cloned().fold(0.0, f64::max),
            );
            assert!(
                (lo - 0.02..=hi + 0.02).contains(&mean),
                "{} taps before: {mean} vs {m:?}",
                k + 1
            );
        }
    }
}
