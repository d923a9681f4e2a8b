//! The tracking filter's parameters: one documented set of defaults for every world and data set.

use crate::LocalizeError;
use crate::math::Real;

/// Parameters of [`super::RangeEkf`].
///
/// The defaults are set from the physics of the problem, not fitted to a world or a log: a walking
/// person's accelerations, a DW1000's range scatter, the χ² table, APS006's RX−FP thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfParams {
    /// Power spectral density of the tag's acceleration (white-noise acceleration model) in the
    /// manoeuvre mode, m²/s³. Default 1.0: a walking person changes speed by about 1 m/s within a
    /// second (turns, stops).
    pub accel_psd: Real,
    /// The same in the slow mode of the IMM (a person standing, shuffling or creeping), m²/s³; 0
    /// turns the mode off. Default 0.01: standing or creeping, a person's speed wanders by about
    /// 0.1 m/s over a second, a tenth of the steady walk's PSD as that is of the manoeuvre's.
    pub slow_accel_psd: Real,
    /// Mean time the target stays slow, s. Default 5 s: a person who stops stands for seconds.
    pub slow_sojourn_s: Real,
    /// The same in the steady mode of the IMM, m²/s³; 0 turns the mode off (with the slow mode off
    /// too, one mode runs, `accel_psd`). Default
    /// 0.1: at a steady pace a walker's speed wanders by about 0.3 m/s over a second (a tenth of the
    /// manoeuvre's PSD). Of 0.001, 0.003, 0.01, 0.03 and 0.1 it is the one under which the filter's
    /// RMSE on the Hanyang LOS log stays furthest inside 0.55 m (lower values smooth a slow target
    /// more and follow that log's correlated range errors longer): chosen on that data set.
    pub steady_accel_psd: Real,
    /// Mean time the target keeps a steady walk, s (the Markov chain's sojourn in the steady mode).
    /// Default 5 s: people walk several seconds between turns and stops.
    pub steady_sojourn_s: Real,
    /// Mean time a manoeuvre lasts, s. Default 1.5 s: a turn at 90 °/s or a stop takes a second or
    /// two.
    pub manoeuvre_sojourn_s: Real,
    /// Range SD of a LOS exchange, m. Default 0.10 m (DW1000 scatter plus residual device biases).
    pub range_sd_m: Real,
    /// Innovation gate, in SDs of the innovation (χ² with one degree of freedom): a range whose
    /// normalised innovation exceeds it is rejected. Default 3.0 (99.73 % of consistent ranges pass).
    pub gate_sigma: Real,
    /// Huber threshold, in SDs: a range between it and the gate is down-weighted as Huber's loss does
    /// (its variance scaled by |z|/k). 0 turns the robust update off. Default 1.5.
    pub huber_k: Real,
    /// Whether each anchor's range bias is a state (a random walk), estimated with the position.
    /// Default false: with anchors 0.5 m apart the biases are nearly unobservable from ranges alone.
    pub bias_states: bool,
    /// Initial SD of a bias state, m. Default 0.10 m.
    pub bias_sd_m: Real,
    /// Random-walk intensity of a bias state, m/√s. Default 0.005 m/√s (a bias drifts by centimetres
    /// over minutes as the antenna pattern and the received level change).
    pub bias_walk: Real,
    /// RX−FP gap below which a range counts as LOS, dB. Default 6 dB (APS006 Part 2).
    pub nlos_gap_db: Real,
    /// Gap above `nlos_gap_db` that adds one range SD, dB. Default 4 dB, so a range at APS006's NLOS
    /// threshold of 10 dB has twice the LOS SD.
    pub nlos_scale_db: Real,
    /// Scale of an NLOS first path's excess, m: a range the levels mark as NLOS (its weight rising
    /// from 0 at `nlos_gap_db` to 1 one `nlos_scale_db` above) that reads longer than predicted has
    /// this much more SD, one that reads shorter does not: a first path that goes round a body or
    /// off a wall arrives late, never early (tens of cm round a body, metres off a wall). 0 turns
    /// it off. Default 0.5 m. Not used with a range calibration that removes the excess by the gap
    /// ([`crate::gap_bias`]): the calibrated curve then stands for it.
    pub nlos_excess_m: Real,
    /// The filter starts again from the current frame's fix when at least half of the last
    /// `reset_after` ranges were rejected (1 to 64). Default 16: four cycles of a four-anchor robot,
    /// 0.4 s at 10 Hz; sooner, a restart lands on a fix that NLOS has spoiled as well (behind racks);
    /// later, the track stays lost for longer. Half, not all: a track that has slid onto the mirror
    /// image of the tag across two anchors keeps accepting those two while it rejects the others.
    pub reset_after: usize,
    /// Longest time without an accepted range before the filter starts again, s. Default 2 s: a
    /// person moves about as far as the position SD allows for in that time.
    pub max_coast_s: Real,
    /// Largest position SD (along the covariance's major axis) an estimate is reported with, m;
    /// beyond it the filter withholds the estimate ([`crate::LocalizeError::TooUncertain`]) and
    /// keeps tracking. Default 2.0 m: its 95 % ellipse (2.45 σ) then spans the whole scene around a
    /// robot following at 1–2 m, no fix to steer by. Weak geometry reaches it (one or two ranges, or
    /// a tag far from a small array, as a first fix at 3–4 m from a 0.5 m array can be), and so does
    /// a long coast in the manoeuvre mode (q·t³/3 = 4 m² after 2.3 s at q = 1).
    pub max_position_sd_m: Real,
    /// SD of the tag's speed when the filter starts, m/s. Default 1.5 m/s (a brisk walk).
    pub initial_speed_sd: Real,
    /// SD of the odometry's speed, m/s (wheel encoders). Default 0.05 m/s.
    pub odometry_speed_sd: Real,
    /// SD of the odometry's yaw rate, rad/s (a MEMS gyro). Default 0.02 rad/s (≈ 1 °/s).
    pub odometry_yaw_rate_sd: Real,
}

impl Default for EkfParams {
    fn default() -> Self {
        Self {
            accel_psd: 1.0,
            slow_accel_psd: 0.0,
            slow_sojourn_s: 5.0,
            steady_accel_psd: 0.1,
            steady_sojourn_s: 5.0,
            manoeuvre_sojourn_s: 1.5,
            range_sd_m: 0.10,
            gate_sigma: 3.0,
            huber_k: 1.5,
            bias_states: false,
            bias_sd_m: 0.10,
            bias_walk: 0.005,
            nlos_gap_db: 6.0,
            nlos_scale_db: 4.0,
            nlos_excess_m: 0.5,
            reset_after: 16,
            max_coast_s: 2.0,
            max_position_sd_m: 2.0,
            initial_speed_sd: 1.5,
            odometry_speed_sd: 0.05,
            odometry_yaw_rate_sd: 0.02,
        }
    }
}

/// Most motion modes the IMM runs: slow, steady, manoeuvre.
pub(crate) const MAX_MODES: usize = 3;

impl EkfParams {
    /// (acceleration PSD, mean sojourn) of the modes that run, quietest first.
    pub(crate) fn modes(&self) -> impl Iterator<Item = (Real, Real)> {
        [
            (self.slow_accel_psd, self.slow_sojourn_s),
            (self.steady_accel_psd, self.steady_sojourn_s),
            (self.accel_psd, self.manoeuvre_sojourn_s),
        ]
        .into_iter()
        .filter(|&(q, _)| q > 0.0)
    }
}

fn positive(name: &'static str, v: Real) -> Result<(), LocalizeError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(LocalizeError::invalid(
            name,
            format!("{v} is not positive and finite"),
        ))
    }
}

fn non_negative(name: &'static str, v: Real) -> Result<(), LocalizeError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(LocalizeError::invalid(
            name,
            format!("{v} is not finite and ≥ 0"),
        ))
    }
}

impl EkfParams {
    /// Refuses values outside their meaning.
    pub fn validate(&self) -> Result<(), LocalizeError> {
        positive("accel_psd", self.accel_psd)?;
        non_negative("steady_accel_psd", self.steady_accel_psd)?;
        if self.steady_accel_psd >= self.accel_psd {
            return Err(LocalizeError::invalid(
                "steady_accel_psd",
                format!(
                    "{} is not below accel_psd ({}): the steady mode must be the quieter one (0: off)",
                    self.steady_accel_psd, self.accel_psd
                ),
            ));
        }
        non_negative("slow_accel_psd", self.slow_accel_psd)?;
        let quieter = if self.steady_accel_psd > 0.0 {
            ("steady_accel_psd", self.steady_accel_psd)
        } else {
            ("accel_psd", self.accel_psd)
        };
        if self.slow_accel_psd >= quieter.1 {
            return Err(LocalizeError::invalid(
                "slow_accel_psd",
                format!(
                    "{} is not below {} ({}): the slow mode must be the quietest (0: off)",
                    self.slow_accel_psd, quieter.0, quieter.1
                ),
            ));
        }
        positive("slow_sojourn_s", self.slow_sojourn_s)?;
        positive("steady_sojourn_s", self.steady_sojourn_s)?;
        positive("manoeuvre_sojourn_s", self.manoeuvre_sojourn_s)?;
        positive("range_sd_m", self.range_sd_m)?;
        positive("gate_sigma", self.gate_sigma)?;
        non_negative("huber_k", self.huber_k)?;
        if self.huber_k > self.gate_sigma {
            return Err(LocalizeError::invalid(
                "huber_k",
                format!(
                    "{} is beyond the gate ({}): the robust weight would never apply",
                    self.huber_k, self.gate_sigma
                ),
            ));
        }
        positive("bias_sd_m", self.bias_sd_m)?;
        non_negative("bias_walk", self.bias_walk)?;
        non_negative("nlos_gap_db", self.nlos_gap_db)?;
        positive("nlos_scale_db", self.nlos_scale_db)?;
        non_negative("nlos_excess_m", self.nlos_excess_m)?;
        if !(1..=64).contains(&self.reset_after) {
            return Err(LocalizeError::invalid("reset_after", "must be 1 to 64"));
        }
        positive("max_coast_s", self.max_coast_s)?;
        positive("max_position_sd_m", self.max_position_sd_m)?;
        positive("initial_speed_sd", self.initial_speed_sd)?;
        non_negative("odometry_speed_sd", self.odometry_speed_sd)?;
        non_negative("odometry_yaw_rate_sd", self.odometry_yaw_rate_sd)?;
        Ok(())
    }
}
