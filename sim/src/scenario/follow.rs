//! `[robot.follow]`: the robot follows the person on an estimator's estimates (closed loop).

use serde::Deserialize;

use super::FieldError;

/// The estimator name that drives the robot on the true tag position (the reference run).
pub const TRUTH: &str = "truth";

/// How the robot follows: which estimates drive it, the set-point, the control law's gains and the
/// base's limits. The law is [`crate::follow::controller`]'s.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FollowConfig {
    /// The estimator whose estimates drive the robot: a name of the world's estimators, or "truth".
    pub estimator: String,
    /// Following distance set-point: tag to robot centre, horizontal, m (default 1.2).
    #[serde(default = "default_distance")]
    pub distance_m: f64,
    /// Bearing set-point of the tag in the robot frame, degrees, + to the left (default 0: ahead).
    #[serde(default)]
    pub bearing_deg: f64,
    /// Distance gain: commanded speed per metre of distance error, 1/s (default 2.0: a distance
    /// error decays with a 0.5 s time constant, five updates at 10 Hz, about as fast as a walker
    /// stops or starts).
    #[serde(default = "default_distance_gain")]
    pub distance_gain_per_s: f64,
    /// Bearing gain: commanded yaw rate per radian of bearing error, 1/s (default 2.0).
    #[serde(default = "default_bearing_gain")]
    pub bearing_gain_per_s: f64,
    /// Distance errors within ± this are not corrected, m (default 0.05).
    #[serde(default = "default_dead_band")]
    pub dead_band_m: f64,
    /// Bearing errors within ± this are not corrected, degrees (default 2).
    #[serde(default = "default_dead_band_deg")]
    pub dead_band_deg: f64,
    /// Feed the target's estimated motion forward (default true): without it a target walking at
    /// speed u is followed u / distance_gain behind the set-point.
    #[serde(default = "yes")]
    pub feedforward: bool,
    /// Time constant of the target-motion estimate fed forward, s (default 0.25: two and a half
    /// updates at 10 Hz, enough to average the differenced estimates' noise, short against the
    /// second a walker takes to stop, start or turn).
    #[serde(default = "default_feedforward_tau")]
    pub feedforward_time_constant_s: f64,
    /// Fastest forward speed, m/s (default 1.5).
    #[serde(default = "default_max_speed")]
    pub max_speed_mps: f64,
    /// Fastest reverse speed, m/s (default 0.3).
    #[serde(default = "default_max_reverse")]
    pub max_reverse_mps: f64,
    /// Largest change of speed, m/s² (default 1.5).
    #[serde(default = "default_max_accel")]
    pub max_accel_mps2: f64,
    /// Fastest turn, °/s (default 120).
    #[serde(default = "default_max_yaw_rate")]
    pub max_yaw_rate_deg_s: f64,
    /// Largest change of yaw rate, °/s² (default 360).
    #[serde(default = "default_max_yaw_accel")]
    pub max_yaw_accel_deg_s2: f64,
    /// Controller updates per second (default: the ranging update rate). At most the simulation's
    /// step rate (one step per exchange).
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// The robot keeps driving on the last estimate for this long before it stops, s (default 0.5).
    #[serde(default = "default_hold")]
    pub hold_s: f64,
    /// The target counts as lost while the tag is farther than this from the set-point, m
    /// (default 1.0); and while the driving estimator gives no estimate.
    #[serde(default = "default_lost_distance")]
    pub lost_distance_m: f64,
}

fn default_distance() -> f64 {
    1.2
}
fn default_distance_gain() -> f64 {
    2.0
}
fn default_bearing_gain() -> f64 {
    2.0
}
fn default_dead_band() -> f64 {
    0.05
}
fn default_dead_band_deg() -> f64 {
    2.0
}
fn yes() -> bool {
    true
}
fn default_feedforward_tau() -> f64 {
    0.25
}
fn default_max_speed() -> f64 {
    1.5
}
fn default_max_reverse() -> f64 {
    0.3
}
fn default_max_accel() -> f64 {
    1.5
}
fn default_max_yaw_rate() -> f64 {
    120.0
}
fn default_max_yaw_accel() -> f64 {
    360.0
}
fn default_hold() -> f64 {
    0.5
}
fn default_lost_distance() -> f64 {
    1.0
}

impl FollowConfig {
    /// The defaults, driven by `estimator`.
    pub fn driven_by(estimator: &str) -> Self {
        Self {
            estimator: estimator.to_string(),
            distance_m: default_distance(),
            bearing_deg: 0.0,
            distance_gain_per_s: default_distance_gain(),
            bearing_gain_per_s: default_bearing_gain(),
            dead_band_m: default_dead_band(),
            dead_band_deg: default_dead_band_deg(),
            feedforward: true,
            feedforward_time_constant_s: default_feedforward_tau(),
            max_speed_mps: default_max_speed(),
            max_reverse_mps: default_max_reverse(),
            max_accel_mps2: default_max_accel(),
            max_yaw_rate_deg_s: default_max_yaw_rate(),
            max_yaw_accel_deg_s2: default_max_yaw_accel(),
            rate_hz: None,
            hold_s: default_hold(),
            lost_distance_m: default_lost_distance(),
        }
    }

    /// Checks the numbers and the estimator's name against `estimators` (the world's), with the
    /// simulation's step rate `step_hz`.
    pub(crate) fn validate(&self, estimators: &[String], step_hz: f64) -> Result<(), FieldError> {
        if self.estimator != TRUTH && !estimators.contains(&self.estimator) {
            return Err(FieldError::new(
                "estimator",
                format!(
                    "unknown estimator {:?}; this world has: {}, {TRUTH}",
                    self.estimator,
                    estimators.join(", ")
                ),
            ));
        }
        let within = |v: f64, lo: f64, hi: f64, open: bool| {
            v.is_finite() && v <= hi && if open { v > lo } else { v >= lo }
        };
        let checks: [(&str, f64, f64, f64, bool); 15] = [
            ("distance_m", self.distance_m, 0.0, 20.0, true),
            ("bearing_deg", self.bearing_deg, -180.0, 180.0, false),
            (
                "distance_gain_per_s",
                self.distance_gain_per_s,
                0.0,
                50.0,
                true,
            ),
            (
                "bearing_gain_per_s",
                self.bearing_gain_per_s,
                0.0,
                50.0,
                true,
            ),
            ("dead_band_m", self.dead_band_m, 0.0, 5.0, false),
            ("dead_band_deg", self.dead_band_deg, 0.0, 90.0, false),
            (
                "feedforward_time_constant_s",
                self.feedforward_time_constant_s,
                0.0,
                60.0,
                true,
            ),
            ("max_speed_mps", self.max_speed_mps, 0.0, 10.0, true),
            ("max_reverse_mps", self.max_reverse_mps, 0.0, 10.0, false),
            ("max_accel_mps2", self.max_accel_mps2, 0.0, 50.0, true),
            (
                "max_yaw_rate_deg_s",
                self.max_yaw_rate_deg_s,
                0.0,
                1800.0,
                true,
            ),
            (
                "max_yaw_accel_deg_s2",
                self.max_yaw_accel_deg_s2,
                0.0,
                36000.0,
                true,
            ),
            ("rate_hz", self.rate_hz.unwrap_or(1.0), 0.0, step_hz, true),
            ("hold_s", self.hold_s, 0.0, 60.0, false),
            ("lost_distance_m", self.lost_distance_m, 0.0, 100.0, true),
        ];
        for (field, v, lo, hi, open) in checks {
            if !within(v, lo, hi, open) {
                let low = if open { ">" } else { "≥" };
                return Err(FieldError::new(
                    field,
                    format!("must be {low} {lo} and ≤ {hi} (got {v})"),
                ));
            }
        }
        Ok(())
    }
}
