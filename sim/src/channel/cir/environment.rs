//! The diffuse tail of the channel impulse response: the IEEE 802.15.4a channel model (A. F. Molisch
//! et al., "A comprehensive standardized model for ultrawideband propagation channels", IEEE Trans.
//! Antennas Propag. 54(11), 2006; parameters from its Table I, as the task group's final report
//! IEEE 802.15-04-0662 lists them for its reference implementation).
//!
//! A modified Saleh–Valenzuela model: clusters arrive as a Poisson process of rate Λ, their number is
//! Poisson with mean L̄, each carries power exp(−T_l/Γ) with a log-normal spread σ_cluster; within a
//! cluster rays arrive as a mixture of two Poisson processes (rate λ₁ with probability β, else λ₂; or one
//! ray per tap for the industrial sets), each with mean power exp(−τ/γ_l)/γ_l, γ_l = k_γ·T_l + γ₀. NLOS
//! sets either start the first cluster late (an exponential wait of rate Λ) or let its power rise as
//! (1 − χ·e^(−τ/γ_rise))·e^(−τ/γ₁).
//!
//! Here the model gives only what the geometry does not: the geometric paths (direct or through
//! materials, around bodies and edges, reflected) are added to it as deterministic arrivals, and in a
//! line-of-sight set the model's first ray (the direct path) is left out. Its draws are in powers
//! relative to that first ray; the accumulator normalises them ([`super::Accumulator::add_tail`]). Small-scale fading
//! is Rayleigh (Nakagami m = 1; the sets' mean m lies between 0.8 and 1.2 but for the open outdoor
//! set's 2.6), and where rays arrive faster than one per two taps their sum over a tap is drawn as one
//! complex Gaussian of the expected power (many rays of random phase).

use rand::{Rng, RngCore};
use rand_distr::{Distribution, Exp, Poisson, StandardNormal};
use serde::{Deserialize, Serialize};

use super::pulse::TAP_S;

/// The environment classes of IEEE 802.15.4a.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Environment {
    /// Residential (CM1 LOS, CM2 NLOS).
    Residential,
    /// Indoor office (CM3 LOS, CM4 NLOS).
    #[default]
    Office,
    /// Outdoor suburban (CM5 LOS, CM6 NLOS).
    Outdoor,
    /// Industrial halls (CM7 LOS, CM8 NLOS).
    Industrial,
    /// Open outdoor, farm land (CM9, measured NLOS only). Line-of-sight links get no diffuse tail:
    /// an NLOS set's response carries the whole path gain, which beside an unobstructed direct path
    /// would add up to as much energy again; over open ground the traced ground bounce is their
    /// multipath.
    OpenOutdoor,
}

/// How rays arrive within a cluster.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rays {
    /// One Poisson process, rate per ns.
    Poisson(f64),
    /// Rate λ₁ with probability β, else λ₂, per ns.
    Mixed {
        lambda_1: f64,
        lambda_2: f64,
        beta: f64,
    },
    /// One ray per tap (tapped delay line).
    Tapped,
}

impl Rays {
    /// Mean time between rays, ns.
    fn mean_gap_ns(self) -> f64 {
        match self {
            Self::Poisson(l) => 1.0 / l,
            Self::Mixed {
                lambda_1,
                lambda_2,
                beta,
            } => beta / lambda_1 + (1.0 - beta) / lambda_2,
            Self::Tapped => TAP_S * 1e9,
        }
    }

    fn next_gap_ns<R: RngCore + ?Sized>(self, rng: &mut R) -> f64 {
        match self {
            Self::Poisson(l) => exp(l, rng),
            Self::Mixed {
                lambda_1,
                lambda_2,
                beta,
            } => {
                if rng.random::<f64>() < beta {
                    exp(lambda_1, rng)
                } else {
                    exp(lambda_2, rng)
                }
            }
            Self::Tapped => TAP_S * 1e9,
        }
    }
}

fn exp<R: RngCore + ?Sized>(rate: f64, rng: &mut R) -> f64 {
    Exp::new(rate).map_or(f64::INFINITY, |d| d.sample(rng))
}

/// How the first cluster starts.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FirstCluster {
    /// At the direct path's delay, its first ray being the direct path (LOS sets).
    AtDirect,
    /// After an exponential wait of rate Λ.
    Delayed,
    /// At the direct path's delay, rising: (1 − χ·e^(−τ/γ_rise))·e^(−τ/γ₁).
    Rising {
        gamma_rise: f64,
        gamma_1: f64,
        chi: f64,
    },
}

/// One parameter set (times in ns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailModel {
    cluster_rate: f64,
    clusters_mean: f64,
    rays: Rays,
    cluster_decay: f64,
    ray_decay: f64,
    k_gamma: f64,
    sigma_cluster_db: f64,
    first: FirstCluster,
    single_cluster: bool,
    /// Power of each ray of a tapped set over the set's: a tapped line keeps one ray per tap when
    /// its delays are scaled, so its rays carry 1/scale to keep the energy (1 for the other sets).
    tap_gain: f64,
}

impl Environment {
    /// The parameter set of this environment in line of sight (`los`) or not (Molisch et al. 2006,
    /// Table I); `None` where the class has no line-of-sight set and the link is in line of sight.
    pub fn tail(self, los: bool) -> Option<TailModel> {
        let m =
            |cluster_rate, clusters_mean, rays, cluster_decay, ray_decay, k_gamma, sigma, first| {
                TailModel {
                    cluster_rate,
                    clusters_mean,
                    rays,
                    cluster_decay,
                    ray_decay,
                    k_gamma,
                    sigma_cluster_db: sigma,
                    first,
                    single_cluster: false,
                    tap_gain: 1.0,
                }
            };
        let mixed = |lambda_1, lambda_2, beta| Rays::Mixed {
            lambda_1,
            lambda_2,
            beta,
        };
        use FirstCluster::*;
        Some(match (self, los) {
            (Self::Residential, true) => m(
                0.047,
                3.0,
                mixed(1.54, 0.15, 0.095),
                22.61,
                12.53,
                0.0,
                2.75,
                AtDirect,
            ),
            (Self::Residential, false) => m(
                0.12,
                3.5,
                mixed(1.77, 0.15, 0.045),
                26.27,
                17.5,
                0.0,
                2.93,
                Delayed,
            ),
            (Self::Office, true) => m(
                0.016,
                5.4,
                mixed(0.19, 2.97, 0.0184),
                14.6,
                6.4,
                0.0,
                3.0,
                AtDirect,
            ),
            (Self::Office, false) => m(
                0.19,
                3.1,
                mixed(0.11, 2.09, 0.0096),
                19.8,
                11.2,
                0.0,
                3.0,
                Rising {
                    gamma_rise: 15.21,
                    gamma_1: 11.84,
                    chi: 0.78,
                },
            ),
            (Self::Outdoor, true) => m(
                0.0448,
                13.6,
                mixed(0.13, 2.41, 0.0078),
                31.7,
                3.7,
                0.0,
                3.0,
                AtDirect,
            ),
            (Self::Outdoor, false) => m(
                0.0243,
                10.5,
                mixed(0.15, 1.13, 0.062),
                104.7,
                9.3,
                0.0,
                3.0,
                Delayed,
            ),
            (Self::Industrial, true) => {
                m(0.0709, 4.75, Rays::Tapped, 3.1, 0.15, 0.21, 4.32, AtDirect)
            }
            (Self::Industrial, false) => TailModel {
                single_cluster: true,
                ..m(
                    0.089,
                    1.0,
                    Rays::Tapped,
                    5.83,
                    0.3,
                    0.44,
                    2.88,
                    Rising {
                        gamma_rise: 4.0,
                        gamma_1: 19.7,
                        chi: 0.99,
                    },
                )
            },
            (Self::OpenOutdoor, true) => return None,
            (Self::OpenOutdoor, false) => m(
                0.0305,
                3.31,
                Rays::Poisson(0.0225),
                56.0,
                0.92,
                0.0,
                3.0,
                Delayed,
            ),
        })
    }
}

/// Where a tail's power goes: per tap as expected power (dense rays) or as single rays.
pub trait TailSink {
    /// Expected power `p` (relative units) arriving within the tap at `tap` (dense rays).
    fn dense(&mut self, tap: usize, p: f64);
    /// One ray of expected power `p` at fractional tap position `at`.
    fn ray(&mut self, at: f64, p: f64);
}

impl TailModel {
    /// True when rays arrive at least once per two taps on average: their sum per tap is then drawn
    /// as one Gaussian.
    pub fn is_dense(&self) -> bool {
        self.rays.mean_gap_ns() <= 2.0 * TAP_S * 1e9
    }

    /// The set with every delay `scale` times as long: arrival rates over `scale`, decay times
    /// (Γ, γ₀, γ_rise, γ₁) times it; k_γ, the cluster count and the shadowing unchanged, so the
    /// response is the set's compressed (or stretched) in delay, with the same energy relative to
    /// its first ray. Room electromagnetics ties the decay to the room (Sabine's 4V/(c·η·A): a
    /// smaller or more absorbent room decays faster), so a site unlike the class's buildings keeps
    /// the class's structure on its own time scale. The tapped industrial sets keep one ray per tap,
    /// each carrying 1/scale of its power; where a decay time falls under a tap, the taps no longer
    /// sample the decay and the energy is only approximately kept.
    pub fn time_scaled(self, scale: f64) -> Self {
        let tap_gain = match self.rays {
            Rays::Tapped => self.tap_gain / scale,
            _ => self.tap_gain,
        };
        let rays = match self.rays {
            Rays::Poisson(l) => Rays::Poisson(l / scale),
            Rays::Mixed {
                lambda_1,
                lambda_2,
                beta,
            } => Rays::Mixed {
                lambda_1: lambda_1 / scale,
                lambda_2: lambda_2 / scale,
                beta,
            },
            Rays::Tapped => Rays::Tapped,
        };
        let first = match self.first {
            FirstCluster::Rising {
                gamma_rise,
                gamma_1,
                chi,
            } => FirstCluster::Rising {
                gamma_rise: gamma_rise * scale,
                gamma_1: gamma_1 * scale,
                chi,
            },
            other => other,
        };
        Self {
            cluster_rate: self.cluster_rate / scale,
            rays,
            cluster_decay: self.cluster_decay * scale,
            ray_decay: self.ray_decay * scale,
            first,
            tap_gain,
            ..self
        }
    }

    /// True for the line-of-sight sets, whose first ray is the direct path.
    pub fn starts_with_the_direct_path(&self) -> bool {
        self.first == FirstCluster::AtDirect
    }

    /// Draws one realisation of the tail over `taps` taps after the direct path's tap position
    /// `direct_at`, in powers relative to the set's first ray (the direct path of a line-of-sight
    /// set), into `sink`.
    pub fn draw<R: RngCore + ?Sized, S: TailSink + ?Sized>(
        &self,
        direct_at: f64,
        taps: usize,
        rng: &mut R,
        sink: &mut S,
    ) {
        let tap_ns = TAP_S * 1e9;
        let end_ns = (taps as f64 - direct_at) * tap_ns;
        let clusters = if self.single_cluster {
            1
        } else {
            Poisson::new(self.clusters_mean)
                .map_or(1.0, |d: Poisson<f64>| d.sample(rng))
                .max(1.0) as usize
        };
        // A ray's mean power is its cluster's over γ: scaled by γ₀, the first ray of a unit cluster at
        // the direct path has unit power.
        let scale = self.ray_decay;
        let mut start = match self.first {
            FirstCluster::Delayed => exp(self.cluster_rate, rng),
            _ => 0.0,
        };
        let dense = self.is_dense();
        let density = tap_ns / self.rays.mean_gap_ns();
        for l in 0..clusters {
            if start >= end_ns {
                break;
            }
            let first = l == 0;
            let shadow: f64 = if first && self.first == FirstCluster::AtDirect {
                // The line-of-sight cluster's power is the reference of the scale.
                0.0
            } else {
                let z: f64 = StandardNormal.sample(rng);
                z * self.sigma_cluster_db
            };
            let power = (-start / self.cluster_decay).exp() * 10f64.powf(shadow / 10.0) * scale;
            let (gamma, rise) = match (first, self.first) {
                (
                    true,
                    FirstCluster::Rising {
                        gamma_rise,
                        gamma_1,
                        chi,
                    },
                ) => {
                    let norm =
                        (gamma_1 + gamma_rise) / gamma_1 / (gamma_1 + gamma_rise * (1.0 - chi));
                    (gamma_1, Some((gamma_rise, chi, norm)))
                }
                _ => (self.k_gamma * start + self.ray_decay, None),
            };
            let mean_at = |tau: f64| -> f64 {
                match rise {
                    Some((gr, chi, norm)) => {
                        power * (1.0 - chi * (-tau / gr).exp()) * (-tau / gamma).exp() * norm
                    }
                    None => power / gamma * (-tau / gamma).exp(),
                }
            };
            let span = (10.0 * gamma).min(end_ns - start);
            if dense {
                // Taps whose centre lies after the cluster's start, each with the rays expected in
                // it; the exponentials advance by one tap's factor.
                let first_tap = (direct_at + start / tap_ns).ceil().max(0.0) as usize;
                let tau0 = (first_tap as f64 - direct_at) * tap_ns - start;
                let (mut fall, fall_step) = ((-tau0 / gamma).exp(), (-tap_ns / gamma).exp());
                let (mut rising, rise_step) = match rise {
                    Some((gr, _, _)) => ((-tau0 / gr).exp(), (-tap_ns / gr).exp()),
                    None => (0.0, 1.0),
                };
                let mut tau = tau0;
                for tap in first_tap..taps {
                    if tau > span {
                        break;
                    }
                    let mean = match rise {
                        Some((_, chi, norm)) => power * (1.0 - chi * rising) * fall * norm,
                        None => power / gamma * fall,
                    };
                    let skip_direct = first && self.first == FirstCluster::AtDirect && tau < tap_ns;
                    let p = mean
                        * density
                        * self.tap_gain
                        * if skip_direct { tau / tap_ns } else { 1.0 };
                    sink.dense(tap, p);
                    fall *= fall_step;
                    rising *= rise_step;
                    tau += tap_ns;
                }
            } else {
                let mut tau = if first && self.first == FirstCluster::AtDirect {
                    self.rays.next_gap_ns(rng)
                } else {
                    0.0
                };
                while tau < span {
                    sink.ray(direct_at + (start + tau) / tap_ns, mean_at(tau));
                    tau += self.rays.next_gap_ns(rng);
                }
            }
            start += exp(self.cluster_rate, rng);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;

    #[derive(Default)]
    struct Collect {
        dense: Vec<(usize, f64)>,
        rays: Vec<(f64, f64)>,
    }

    impl TailSink for Collect {
        fn dense(&mut self, tap: usize, p: f64) {
            self.dense.push((tap, p));
        }
        fn ray(&mut self, at: f64, p: f64) {
            self.rays.push((at, p));
        }
    }

    /// The industrial NLOS set (one cluster, a ray every tap) follows Molisch et al.'s first-cluster
    /// shape (1 − χ·e^(−τ/γ_rise))·e^(−τ/γ₁) with χ = 0.99, γ_rise = 4 ns, γ₁ = 19.7 ns.
    #[test]
    fn the_rising_first_cluster_follows_its_closed_form() {
        let model = Environment::Industrial.tail(false).unwrap();
        assert!(model.is_dense() && !model.starts_with_the_direct_path());
        let mut sink = Collect::default();
        model.draw(10.0, 200, &mut stream_rng(1, 0, 0), &mut sink);
        assert_rising_cluster(&sink, 6..60, 4.0, 19.7);
        assert!(sink.rays.is_empty());
    }

    /// The taps `taps` of a tail drawn after a direct path at tap 10, relative to tap 5's, follow
    /// (1 − 0.99·e^(−τ/γ_rise))·e^(−τ/γ₁) to 1e-12.
    fn assert_rising_cluster(
        sink: &Collect,
        taps: std::ops::Range<usize>,
        gamma_rise: f64,
        gamma_1: f64,
    ) {
        let shape = |tau: f64| (1.0 - 0.99 * (-tau / gamma_rise).exp()) * (-tau / gamma_1).exp();
        let tau = |t: usize| (t as f64 - 10.0) * TAP_S * 1e9;
        let (t0, p0) = sink.dense[5];
        for &(tap, p) in &sink.dense[taps] {
            let expected = shape(tau(tap)) / shape(tau(t0));
            assert!(
                (p / p0 - expected).abs() < 1e-12 * expected.max(1.0),
                "tap {tap}"
            );
        }
    }

    /// A time-scaled set is the set compressed in delay: the industrial NLOS cluster at scale 0.5
    /// follows the closed form with γ_rise = 2 ns and γ₁ = 9.85 ns, with the energy of the
    /// unscaled cluster (a tapped line's sum over taps of e^(−τ/γ) is γ/Δ + 1/2: 2.4 % short of
    /// double at twice γ); the residential NLOS set, drawn from the same stream, gives the same rays
    /// at half their delays with the same powers (exponential gaps and waits scale with their means).
    #[test]
    fn a_time_scaled_set_is_the_set_compressed_in_delay() {
        let industrial = Environment::Industrial.tail(false).unwrap();
        let mut sink = Collect::default();
        industrial
            .time_scaled(0.5)
            .draw(10.0, 200, &mut stream_rng(1, 0, 0), &mut sink);
        assert_rising_cluster(&sink, 6..40, 2.0, 9.85);
        let mut unscaled = Collect::default();
        industrial.draw(10.0, 400, &mut stream_rng(1, 0, 0), &mut unscaled);
        let energy = |c: &Collect| c.dense.iter().map(|(_, p)| p).sum::<f64>();
        let ratio = energy(&sink) / energy(&unscaled);
        assert!((ratio - 1.0).abs() < 0.04, "energy ratio {ratio}");

        let rays = |scale: f64| {
            let model = Environment::Residential.tail(false).unwrap();
            let mut sink = Collect::default();
            model
                .time_scaled(scale)
                .draw(10.0, 100_000, &mut stream_rng(4, 0, 0), &mut sink);
            sink.rays
        };
        let (full, half) = (rays(1.0), rays(0.5));
        assert!(full.len() > 20, "{} rays", full.len());
        assert_eq!(full.len(), half.len());
        for ((a, p), (b, q)) in full.iter().zip(&half) {
            assert!(
                ((b - 10.0) - 0.5 * (a - 10.0)).abs() < 1e-9 * a,
                "{a} → {b}"
            );
            assert!((q - p).abs() < 1e-9 * p, "{p} → {q}");
        }
    }

    /// Ray gaps of the mixed Poisson process average β/λ₁ + (1 − β)/λ₂ (residential LOS: 6.09 ns), and
    /// that set's rays are drawn one by one.
    #[test]
    fn rays_arrive_at_the_mixed_poisson_rate() {
        let rays = Rays::Mixed {
            lambda_1: 1.54,
            lambda_2: 0.15,
            beta: 0.095,
        };
        let mut rng = stream_rng(2, 0, 0);
        let n = 200_000;
        let mean = (0..n).map(|_| rays.next_gap_ns(&mut rng)).sum::<f64>() / n as f64;
        let expected = 0.095 / 1.54 + 0.905 / 0.15;
        assert!(
            (mean - expected).abs() / expected < 0.01,
            "{mean} vs {expected}"
        );
        assert!(!Environment::Residential.tail(true).unwrap().is_dense());
        assert!(Environment::Office.tail(true).unwrap().is_dense());
        assert!(Environment::OpenOutdoor.tail(true).is_none());
    }

    /// Line-of-sight clusters start at the direct path and leave its ray out; the mean number of
    /// clusters is the set's L̄ where the window holds them all (residential LOS: 3).
    #[test]
    fn clusters_are_poisson_in_number() {
        let model = Environment::Residential.tail(true).unwrap();
        let mut rng = stream_rng(3, 0, 0);
        let (mut first, mut runs) = (f64::INFINITY, 0);
        let mut total = 0usize;
        while runs < 2000 {
            let mut sink = Collect::default();
            model.draw(10.0, 100_000, &mut rng, &mut sink);
            // Clusters start where a ray's delay drops back: count the restarts.
            let mut starts = 1;
            for w in sink.rays.windows(2) {
                if w[1].0 < w[0].0 {
                    starts += 1;
                }
            }
            total += starts;
            first = first.min(sink.rays.first().map_or(f64::INFINITY, |r| r.0));
            runs += 1;
        }
        assert!(first > 10.0, "the direct path's own ray is left out");
        let mean = total as f64 / runs as f64;
        // Poisson(3) floored at 1: E = 3 + P(0)·1 = 3 + e^−3 = 3.05; 2000 runs: SE 0.04.
        assert!((mean - (3.0 + (-3f64).exp())).abs() < 0.15, "{mean}");
    }
}
