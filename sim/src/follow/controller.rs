//! The following law: distance and bearing control with dead bands and target-motion
//! feed-forward, within a differential base's speed, acceleration and yaw-rate limits.
//!
//! With the tag at range ρ and bearing β in the robot frame, set-points ρ* and β*, errors
//! e_ρ = ρ − ρ* and e_β = β − β* (wrapped), the commands are
//!
//! ```text
//! v = (v_t + k_ρ · dz(e_ρ, δ_ρ)) · max(cos e_β, 0)     ω = ω_t + k_β · dz(e_β, δ_β)
//! ```
//!
//! where dz is the dead-band function (0 inside ±δ, e ∓ δ outside), v_t is the target's speed
//! along the line of sight (range rate plus the robot's own speed along it) and ω_t the line of
//! sight's turn rate (bearing rate plus the robot's own yaw rate), both low-passed with time constant
//! τ. This is the distance/bearing law of person-following bases (e.g. Gockley et al., "Natural
//! person-following behavior for social robots", HRI 2007, with velocity feed-forward as in
//! Siciliano et al., *Robotics*, §8.5): the feed-forward removes the lag a proportional law has
//! behind a walking target, u / k_ρ for a target walking at u. At steady state behind a target
//! walking straight at constant speed, the robot runs at the target's speed and the distance
//! error settles at the edge of the dead band, δ_ρ (δ_ρ + u / k_ρ without feed-forward). The
//! commands are then clamped to the speed and yaw-rate limits and rate-limited by the acceleration
//! limits over the tick.

use nalgebra::Point2;

use crate::scenario::follow::FollowConfig;

/// A velocity command of a differential base: forward speed and yaw rate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Forward speed, m/s.
    pub v_mps: f64,
    /// Yaw rate, rad/s (+ counter-clockwise).
    pub w_radps: f64,
}

/// The law's parameters, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law {
    /// Range set-point ρ*, m.
    pub distance_m: f64,
    /// Bearing set-point β*, rad.
    pub bearing_rad: f64,
    /// k_ρ, 1/s.
    pub distance_gain: f64,
    /// k_β, 1/s.
    pub bearing_gain: f64,
    /// δ_ρ, m.
    pub dead_band_m: f64,
    /// δ_β, rad.
    pub dead_band_rad: f64,
    /// Feed the target's motion forward.
    pub feedforward: bool,
    /// τ of the feed-forward's low-pass, s.
    pub feedforward_tau_s: f64,
    /// Base limits.
    pub limits: Limits,
    /// How long the last target is driven on without a new one, s.
    pub hold_s: f64,
}

/// A differential base's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Fastest forward speed, m/s.
    pub max_speed_mps: f64,
    /// Fastest reverse speed (positive), m/s.
    pub max_reverse_mps: f64,
    /// Largest |dv/dt|, m/s².
    pub max_accel_mps2: f64,
    /// Largest |ω|, rad/s.
    pub max_yaw_rate_radps: f64,
    /// Largest |dω/dt|, rad/s².
    pub max_yaw_accel_radps2: f64,
}

impl Law {
    /// The law a world's `[robot.follow]` describes.
    pub fn of(c: &FollowConfig) -> Self {
        Self {
            distance_m: c.distance_m,
            bearing_rad: c.bearing_deg.to_radians(),
            distance_gain: c.distance_gain_per_s,
            bearing_gain: c.bearing_gain_per_s,
            dead_band_m: c.dead_band_m,
            dead_band_rad: c.dead_band_deg.to_radians(),
            feedforward: c.feedforward,
            feedforward_tau_s: c.feedforward_time_constant_s,
            limits: Limits {
                max_speed_mps: c.max_speed_mps,
                max_reverse_mps: c.max_reverse_mps,
                max_accel_mps2: c.max_accel_mps2,
                max_yaw_rate_radps: c.max_yaw_rate_deg_s.to_radians(),
                max_yaw_accel_radps2: c.max_yaw_accel_deg_s2.to_radians(),
            },
            hold_s: c.hold_s,
        }
    }

    /// The set-point as a point in the robot frame, m.
    pub fn setpoint(&self) -> Point2<f64> {
        Point2::new(
            self.distance_m * self.bearing_rad.cos(),
            self.distance_m * self.bearing_rad.sin(),
        )
    }
}

/// 0 inside ±`band`, the excess beyond it outside.
fn dead_band(e: f64, band: f64) -> f64 {
    if e > band {
        e - band
    } else if e < -band {
        e + band
    } else {
        0.0
    }
}

/// `a` − `b` wrapped to (−π, π].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// What the controller remembers between ticks.
#[derive(Debug, Clone)]
pub struct Controller {
    law: Law,
    command: Command,
    last_tick_s: Option<f64>,
    /// The last target seen: time, range, bearing.
    last_target: Option<(f64, f64, f64)>,
    /// Low-passed target speed along the line of sight and line-of-sight turn rate.
    target_motion: Option<(f64, f64)>,
}

impl Controller {
    /// A controller at rest.
    pub fn new(law: Law) -> Self {
        Self {
            law,
            command: Command::default(),
            last_tick_s: None,
            last_target: None,
            target_motion: None,
        }
    }

    /// The law.
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// The command in force.
    pub fn command(&self) -> Command {
        self.command
    }

    /// One tick at time `t_s`: `target` is the tag's position in the robot frame (`None`: no
    /// estimate this tick), `robot` the base's measured motion since the last tick. Returns the new
    /// command, within the limits.
    pub fn tick(&mut self, t_s: f64, target: Option<Point2<f64>>, robot: Command) -> Command {
        let dt = self.last_tick_s.map_or(0.0, |t0| (t_s - t0).max(0.0));
        self.last_tick_s = Some(t_s);
        let law = self.law;
        let wanted = match target {
            Some(p) => {
                let (range, bearing) = (p.coords.norm(), p.y.atan2(p.x));
                self.observe(t_s, range, bearing, robot);
                Some((range, bearing))
            }
            // Without a new estimate the robot drives on the last target for `hold_s`, as if it
            // were still where it was last seen, then stops.
            None => self
                .last_target
                .filter(|(t0, _, _)| t_s - t0 <= law.hold_s)
                .map(|(_, r, b)| (r, b)),
        };
        let raw = match wanted {
            Some((range, bearing)) => {
                let (v_t, w_t) = if law.feedforward {
                    self.target_motion.unwrap_or((0.0, 0.0))
                } else {
                    (0.0, 0.0)
                };
                let e_range = range - law.distance_m;
                let e_bearing = angle_diff(bearing, law.bearing_rad);
                let v = (v_t + law.distance_gain * dead_band(e_range, law.dead_band_m))
                    * e_bearing.cos().max(0.0);
                let w = w_t + law.bearing_gain * dead_band(e_bearing, law.dead_band_rad);
                Command {
                    v_mps: v,
                    w_radps: w,
                }
            }
            None => Command::default(),
        };
        self.command = limit(raw, self.command, dt, &law.limits);
        self.command
    }

    /// Updates the target-motion estimate with a new sighting.
    fn observe(&mut self, t_s: f64, range: f64, bearing: f64, robot: Command) {
        if let Some((t0, r0, b0)) = self.last_target {
            let dt = t_s - t0;
            if dt > 0.0 {
                // Target speed along the line of sight: the range rate plus the robot's own speed
                // along it; the line of sight's turn rate: the bearing rate plus the robot's yaw rate
                // (the robot's sideways motion across the line of sight turns it by v·sin β / ρ,
                // which the bearing rate already contains).
                let v_t = (range - r0) / dt + robot.v_mps * bearing.cos();
                let w_t = angle_diff(bearing, b0) / dt + robot.w_radps;
                let a = dt / (self.law.feedforward_tau_s + dt);
                self.target_motion = Some(match self.target_motion {
                    None => (v_t, w_t),
                    Some((v, w)) => (v + a * (v_t - v), w + a * (w_t - w)),
                });
            }
        }
        self.last_target = Some((t_s, range, bearing));
    }
}

/// `raw` clamped to the speed and yaw-rate limits and moved from `previous` by no more than the
/// acceleration limits allow over `dt` (the first tick, `dt` = 0, keeps the base at rest).
pub fn limit(raw: Command, previous: Command, dt: f64, l: &Limits) -> Command {
    let v = raw.v_mps.clamp(-l.max_reverse_mps, l.max_speed_mps);
    let w = raw
        .w_radps
        .clamp(-l.max_yaw_rate_radps, l.max_yaw_rate_radps);
    let dv = l.max_accel_mps2 * dt;
    let dw = l.max_yaw_accel_radps2 * dt;
    Command {
        v_mps: v.clamp(previous.v_mps - dv, previous.v_mps + dv),
        w_radps: w.clamp(previous.w_radps - dw, previous.w_radps + dw),
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::follow::unicycle;
    use crate::world::trajectory::PlanarPose;

    fn law(feedforward: bool) -> Law {
        let mut config = FollowConfig::driven_by("truth");
        config.feedforward = feedforward;
        Law::of(&config)
    }

    /// A target at the set-point, robot at rest: the command is exactly zero, tick after tick.
    #[test]
    fn a_target_at_the_set_point_gives_no_command() {
        let mut c = Controller::new(law(true));
        let at = Point2::new(1.2, 0.0);
        for k in 0..50 {
            let cmd = c.tick(0.1 * k as f64, Some(at), Command::default());
            assert_eq!(cmd, Command::default(), "tick {k}");
        }
    }

    /// The robot behind a target walking straight at u, in closed loop with the base: at steady
    /// state it runs at u and trails the set-point by the law's lag, δ with feed-forward and
    /// δ + u / k without.
    fn steady_lag(feedforward: bool, u: f64) -> (f64, f64) {
        let l = law(feedforward);
        let mut c = Controller::new(l);
        let dt = 0.1;
        let mut robot = PlanarPose {
            position: Point2::new(0.0, 0.0),
            heading: 0.0,
        };
        let mut command = Command::default();
        let mut range = 0.0;
        for k in 0..600 {
            let t = k as f64 * dt;
            let target_x = 1.5 + u * t;
            let rel = Point2::new(target_x - robot.position.x, -robot.position.y);
            range = rel.coords.norm();
            command = c.tick(t, Some(rel), command);
            robot = unicycle(robot, command, dt);
        }
        (range - l.distance_m, command.v_mps)
    }

    #[test]
    fn a_target_walking_straight_is_trailed_by_the_laws_lag() {
        let l = law(true);
        for u in [0.5, 1.0, 1.4] {
            let (lag, v) = steady_lag(true, u);
            assert!(
                (lag - l.dead_band_m).abs() < 1e-3,
                "u {u}: lag {lag} vs δ {}",
                l.dead_band_m
            );
            assert!((v - u).abs() < 1e-6, "u {u}: v {v}");
            let (lag, v) = steady_lag(false, u);
            let want = l.dead_band_m + u / l.distance_gain;
            assert!(
                (lag - want).abs() < 1e-3,
                "u {u}: lag {lag} vs {want} without feed-forward"
            );
            assert!((v - u).abs() < 1e-6, "u {u}: v {v}");
        }
    }

    proptest! {
        #![proptest_config(crate::proptest_config::seeded(500))]
        /// Whatever the targets (jumping about, vanishing, at any range and bearing) and the
        /// measured motion, the commands stay within the speed and yaw-rate limits and change by no
        /// more than the acceleration limits allow over each tick.
        #[test]
        fn commands_never_exceed_the_limits(
            targets in proptest::collection::vec(
                proptest::option::weighted(0.9, (-8.0f64..8.0, -8.0f64..8.0)), 1..80),
            periods in proptest::collection::vec(0.01f64..0.5, 80),
            measured in (-2.0f64..2.0, -3.0f64..3.0),
        ) {
            let l = law(true).limits;
            let mut c = Controller::new(law(true));
            let (mut t, mut last) = (0.0, Command::default());
            for (k, target) in targets.iter().enumerate() {
                let dt = periods[k];
                t += dt;
                let cmd = c.tick(t, target.map(|(x, y)| Point2::new(x, y)), Command {
                    v_mps: measured.0,
                    w_radps: measured.1,
                });
                let eps = 1e-12;
                prop_assert!(cmd.v_mps <= l.max_speed_mps + eps && cmd.v_mps >= -l.max_reverse_mps - eps);
                prop_assert!(cmd.w_radps.abs() <= l.max_yaw_rate_radps + eps);
                let first = k == 0;
                let (dv, dw) = if first { (0.0, 0.0) } else { (l.max_accel_mps2 * dt, l.max_yaw_accel_radps2 * dt) };
                prop_assert!((cmd.v_mps - last.v_mps).abs() <= dv + eps, "dv {} over {dt}", cmd.v_mps - last.v_mps);
                prop_assert!((cmd.w_radps - last.w_radps).abs() <= dw + eps);
                last = cmd;
            }
        }
    }
}
