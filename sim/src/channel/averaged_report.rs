//! Ranging firmware that reports the mean of a pair's last N ranges instead of each exchange's own
//! (`[ranging] average_of`), as the Hanyang data set's devices do: their logged distances sit on a
//! one-third grid of the chip's raw steps and an outlier comes back in three successive reports.
//!
//! The mean is taken as stamped at its window's centre, where a pipeline that knows the average puts
//! it (the Hanyang reader's range delay does so for the real logs). Centred, the mean of a smooth
//! term (the true range, antenna group delay, level bias, clock drift) is its centre value to second
//! order in the window's span: for a tag passing at speed v and distance r, the range curves by at
//! most v²/r, so a 0.2 s window at 1.5 m/s and 5 m moves it by under 0.2 mm. What the average does
//! change is the exchange-to-exchange randomness: the leading-edge jitter, the timestamp rounding and
//! the pair's noise draw are reported as their means over the window, which keeps their statistics
//! (a moving average of N independent draws: variance / N, correlated over N − 1 reports) whichever
//! end of the window is simulated. A change of first path inside the window is reported at once,
//! where the firmware would spread it over N reports.

use std::collections::VecDeque;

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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;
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
