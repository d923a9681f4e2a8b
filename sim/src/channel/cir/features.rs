//! Features of a channel impulse response that NLOS detectors use, computed the same way from a
//! simulated accumulator and from a chip's dump (I. Güvenç, C.-C. Chong, F. Watanabe, "NLOS
//! identification and mitigation for UWB localization systems", IEEE WCNC 2007; S. Maranò et al.,
//! "NLOS identification and mitigation for localization based on UWB experimental data", IEEE JSAC
//! 28(7), 2010):
//!
//! - first-path-to-peak ratio: the largest of the three first-path amplitudes over the largest tap;
//! - rise time: from the leading edge to the first tap reaching [`RISE_FRACTION`] of the largest;
//! - RMS delay spread: the SD of delay weighted by the power above the noise, from the leading edge
//!   to the window's end.

use serde::Serialize;

use super::TAP_S;

/// The fraction of the largest tap the rise time runs to (Güvenç et al.'s β).
pub const RISE_FRACTION: f64 = 0.6;

/// The features of one response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CirFeatures {
    /// max(F1, F2, F3) / max |h|.
    pub fp_to_peak: f64,
    /// ns.
    pub rise_time_ns: f64,
    /// ns.
    pub rms_delay_spread_ns: f64,
}

impl CirFeatures {
    /// The features of magnitudes `mag` (one per tap) whose leading edge is at `fp` (taps from the
    /// first, fractional), with noise power `noise_power` per tap (the mean |h|² of noise). `None`
    /// when the edge is outside the taps.
    pub fn of(mag: &[f64], fp: f64, noise_power: f64) -> Option<Self> {
        if !(fp >= 0.0) || fp as usize + 3 >= mag.len() {
            return None;
        }
        let base = fp.floor() as usize;
        let first = mag[base + 1].max(mag[base + 2]).max(mag[base + 3]);
        let peak = mag.iter().cloned().fold(0.0, f64::max);
        let high = mag[base..]
            .iter()
            .position(|m| *m >= RISE_FRACTION * peak)?
            + base;
        let (mut w, mut wt, mut wt2) = (0.0, 0.0, 0.0);
        for (i, m) in mag.iter().enumerate().skip(base) {
            let p = (m * m - noise_power).max(0.0);
            let t = i as f64;
            w += p;
            wt += p * t;
            wt2 += p * t * t;
        }
        let mean = wt / w;
        let spread = (wt2 / w - mean * mean).max(0.0).sqrt();
        Some(Self {
            fp_to_peak: first / peak,
            rise_time_ns: (high as f64 - fp).max(0.0) * TAP_S * 1e9,
            rms_delay_spread_ns: spread * TAP_S * 1e9,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_equal_paths_have_the_closed_form_spread() {
        // Two taps of equal power d taps apart: mean delay in the middle, SD d/2 taps.
        let mut mag = vec![0.0; 64];
        mag[10] = 100.0;
        mag[30] = 100.0;
        let f = CirFeatures::of(&mag, 9.5, 0.0).unwrap();
        assert!((f.rms_delay_spread_ns - 10.0 * TAP_S * 1e9).abs() < 1e-9);
        assert_eq!(f.fp_to_peak, 1.0);
        // The peak is the first path: the rise is from the edge to it, half a tap.
        assert!((f.rise_time_ns - 0.5 * TAP_S * 1e9).abs() < 1e-9);
        // A later path twice as strong: the first path is half the peak, the rise runs to it.
        mag[30] = 200.0;
        let f = CirFeatures::of(&mag, 9.5, 0.0).unwrap();
        assert_eq!(f.fp_to_peak, 0.5);
        assert!((f.rise_time_ns - 20.5 * TAP_S * 1e9).abs() < 1e-9);
        // Powers 1 and 4 at 0 and 20 taps: mean 16, SD √(0.2·0.8)·20 = 8 taps.
        assert!((f.rms_delay_spread_ns - 8.0 * TAP_S * 1e9).abs() < 1e-9);
        assert!(CirFeatures::of(&mag, 62.0, 0.0).is_none());
    }
}
