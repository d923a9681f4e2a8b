//! Ranging firmware that reports the mean of a pair's last N ranges instead of each exchange's own
//! (`[ranging] average_of`), as the Hanyang data set's devices do: their logged distances sit on a
//! one-third grid of the chip's raw steps and an outlier comes back in three successive reports.
//!
//! The mean is taken as stamped at its window's centre, where a pipeline that knows the average puts
//! it (the Hanyang reader's range delay does so for the real logs). Centred, the mean of a smooth
//! term (the true range, antenna group delay, level bias, clock drift) differs from its centre value
//! only at second order in the window's span: for a tag passing at speed v and distance r the range
//! curves by at most r'' = v²/r, and the mean of three samples h apart sits r''·h²/3 off the centre
//! one, 1.5 mm at 1.5 m/s, 5 m and 10 Hz. What the average does change is the exchange-to-exchange
//! randomness: the leading-edge jitter, the timestamp rounding and
//! the pair's noise draw are reported as their means over the window, which keeps their statistics
//! (a moving average of N independent draws: variance / N, correlated over N − 1 reports) whichever
//! end of the window is simulated. A change of first path inside the window is reported at once,
//! where the firmware would spread it over N reports.

use std::collections::VecDeque;

use super::components::PairError;
use super::twr::TwrOutcome;

/// The random parts of one exchange's error, m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct RandomParts {
    pub jitter_m: f64,
    pub quantisation_m: f64,
    pub pair_noise_m: f64,
}

/// One pair's last N exchanges' random parts.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Window(VecDeque<RandomParts>);

impl Window {
    /// Adds this exchange's `parts` and returns their means over the last `n` successful exchanges
    /// (fewer while the pair has had fewer). `n` ≤ 1 returns `parts` and keeps nothing.
    pub fn report(&mut self, parts: RandomParts, n: usize) -> RandomParts {
        if n <= 1 {
            return parts;
        }
        self.0.push_back(parts);
        while self.0.len() > n {
            self.0.pop_front();
        }
        let k = self.0.len() as f64;
        let sum = self
            .0
            .iter()
            .fold(RandomParts::default(), |s, p| RandomParts {
                jitter_m: s.jitter_m + p.jitter_m,
                quantisation_m: s.quantisation_m + p.quantisation_m,
                pair_noise_m: s.pair_noise_m + p.pair_noise_m,
            });
        RandomParts {
            jitter_m: sum.jitter_m / k,
            quantisation_m: sum.quantisation_m / k,
            pair_noise_m: sum.pair_noise_m / k,
        }
    }

    /// Forgets the last exchange added: one lost after the channel (interference), which the
    /// firmware never received.
    pub fn forget_last(&mut self) {
        self.0.pop_back();
    }

    /// Replaces an exchange's random parts in `twr` and `pair` by their means over the window (with
    /// this exchange added), and `twr.range_m` by the range that follows, so that the error
    /// components still add up to the error.
    pub fn average(&mut self, twr: &mut TwrOutcome, pair: &mut PairError, n: usize) {
        let own = RandomParts {
            jitter_m: twr.jitter_m,
            quantisation_m: twr.quantisation_m,
            pair_noise_m: pair.noise_m,
        };
        let mean = self.report(own, n);
        twr.range_m += mean.jitter_m - own.jitter_m + mean.quantisation_m - own.quantisation_m;
        twr.jitter_m = mean.jitter_m;
        twr.quantisation_m = mean.quantisation_m;
        pair.noise_m = mean.pair_noise_m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::components::{PathDelays, assemble};
    use crate::channel::twr::{self, DeviceClock, SPEED_OF_LIGHT, TwrScheme, TwrTiming};
    use crate::rng::stream_rng;
    use rand::Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn parts(j: f64) -> RandomParts {
        RandomParts {
            jitter_m: j,
            quantisation_m: 0.5 * j,
            pair_noise_m: -j,
        }
    }

    #[test]
    fn one_exchange_is_reported_as_it_is() {
        let mut w = Window::default();
        for j in [0.3, -0.1, 0.7] {
            assert_eq!(w.report(parts(j), 1), parts(j));
        }
        assert!(w.0.is_empty());
    }

    /// By hand: the means of 1, 2 and then always the last 3 values.
    #[test]
    fn the_mean_runs_over_the_last_n() {
        let mut w = Window::default();
        let got: Vec<f64> = [3.0, 6.0, 9.0, 0.0, 3.0]
            .into_iter()
            .map(|j| w.report(parts(j), 3).jitter_m)
            .collect();
        assert_eq!(got, [3.0, 4.5, 6.0, 5.0, 4.0]);
    }

    /// An exchange lost after the channel leaves the window as it was: the next report is the mean of
    /// the last three received.
    #[test]
    fn a_lost_exchange_is_forgotten() {
        let mut w = Window::default();
        for j in [3.0, 6.0, 9.0] {
            w.report(parts(j), 3);
        }
        w.report(parts(300.0), 3);
        w.forget_last();
        assert_eq!(w.report(parts(0.0), 3).jitter_m, 5.0);
    }

    /// Averaged exchanges still satisfy range − true range = the components' total, and report the
    /// jitter, rounding and pair noise as the means of the last three exchanges' own: DS-TWR with
    /// drifting clocks on the DW1000's tick, random jitter and pair noise, over 200 exchanges.
    #[test]
    fn averaged_components_add_up_to_the_error() {
        let timing = TwrTiming {
            scheme: TwrScheme::DsTwr,
            reply_time_s: 290e-6,
            final_reply_time_s: 290e-6,
            tick_s: 15.65e-12,
        };
        let (tag, anchor) = (
            DeviceClock::new(12e-6, 3e-10),
            DeviceClock::new(-7e-6, -2e-10),
        );
        let mut rng = stream_rng(3, 0, 0);
        let (mut w, mut raw) = (Window::default(), Vec::new());
        for k in 0..200 {
            let true_range = 6.0 + 0.01 * k as f64;
            let delays = PathDelays {
                length_m: true_range,
                antenna_m: 0.03,
                level_bias_m: -0.05,
                ..PathDelays::default()
            };
            let jitter: [f64; 3] = std::array::from_fn(|_| rng.random_range(-2e-10..2e-10));
            let mut out = twr::exchange(
                &timing,
                &tag,
                &anchor,
                delays.one_way_m() / SPEED_OF_LIGHT,
                &jitter,
            )
            .unwrap();
            let mut pair = PairError {
                bias_m: 0.02,
                noise_m: rng.random_range(-0.05..0.05),
            };
            raw.push([out.jitter_m, out.quantisation_m, pair.noise_m]);
            w.average(&mut out, &mut pair, 3);
            let (range, c) = assemble(true_range, &delays, &out, pair);
            assert!(
                (range - true_range - c.total()).abs() < 1e-9,
                "exchange {k}"
            );
            let last = &raw[raw.len().saturating_sub(3)..];
            let mean = |i: usize| last.iter().map(|r| r[i]).sum::<f64>() / last.len() as f64;
            assert!((c.jitter_m - mean(0)).abs() < 1e-12, "exchange {k}");
            assert!((c.quantisation_m - mean(1)).abs() < 1e-12, "exchange {k}");
            assert!((c.pair_noise_m - mean(2)).abs() < 1e-12, "exchange {k}");
        }
    }

    /// A moving average of N independent unit draws has variance 1/N and lag-k autocorrelation
    /// (N − k)/N (k < N), 0 beyond: over 200,000 seeded draws, within 0.01.
    #[test]
    fn a_moving_average_of_white_noise_has_its_closed_form_statistics() {
        let mut rng = stream_rng(11, 0, 0);
        for n in [2usize, 3, 5] {
            let mut w = Window::default();
            let x: Vec<f64> = (0..200_000)
                .map(|_| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    w.report(parts(z), n).jitter_m
                })
                .skip(n)
                .collect();
            let var = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
            assert!((var - 1.0 / n as f64).abs() < 0.01, "n {n}: variance {var}");
            for k in 1..=n + 1 {
                let c = x.iter().zip(&x[k..]).map(|(a, b)| a * b).sum::<f64>()
                    / (x.len() - k) as f64
                    / var;
                let expected = n.saturating_sub(k) as f64 / n as f64;
                assert!(
                    (c - expected).abs() < 0.01,
                    "n {n}, lag {k}: {c} vs {expected}"
                );
            }
        }
    }
}
