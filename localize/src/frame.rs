//! One update's worth of ranges, each with its own time and, where the radio reports them, its levels.

use crate::LocalizeError;
use crate::math::Real;

/// What a DW1000 reports beside a range (Decawave APS006 Part 2; DW1000 user manual §4.7): the total
/// received level and the first-path level, dBm. Their gap grows when the first path is weak beside the
/// later energy, as behind a body or an obstacle: APS006 takes a gap under 6 dB as likely LOS and over
/// 10 dB as likely NLOS.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SignalLevels {
    /// Received level RX_POWER, dBm.
    pub rx_dbm: Real,
    /// First-path level FP_POWER, dBm.
    pub fp_dbm: Real,
}

impl SignalLevels {
    /// RX − FP, dB.
    pub fn gap_db(&self) -> Real {
        self.rx_dbm - self.fp_dbm
    }
}

/// The ranges of one update: one optional range per anchor, in layout order.
///
/// A missing range (`None`) is normal: exchanges drop out. Present ranges are checked by the estimators
/// (finite, non-negative) so that a bad value is reported, not averaged in.
///
/// `times` and `levels` are optional per-range extras: empty means "every range at `t`" and "no levels".
/// When given they have one entry per anchor; a tracking filter uses each range at its own time.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RangeFrame {
    /// Timestamp of the frame (its last range), seconds.
    pub t: f64,
    /// Range to each anchor, metres, in the order of the layout's anchors.
    pub ranges: Vec<Option<f64>>,
    /// Exchange time of each range, seconds (empty: all at `t`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub times: Vec<f64>,
    /// Received and first-path levels of each range, where known (empty: none known).
    #[cfg_attr(feature = "serde", serde(default))]
    pub levels: Vec<Option<SignalLevels>>,
}

impl RangeFrame {
    /// A frame at time `t` (seconds) with the given ranges (metres), all taken at `t`.
    pub fn new(t: f64, ranges: Vec<Option<f64>>) -> Self {
        Self {
            t,
            ranges,
            times: Vec::new(),
            levels: Vec::new(),
        }
    }

    /// A frame where every anchor has a range.
    pub fn complete(t: f64, ranges: &[f64]) -> Self {
        Self::new(t, ranges.iter().copied().map(Some).collect())
    }

    /// The same frame with each range's own exchange time (one per anchor, seconds).
    pub fn with_times(mut self, times: Vec<f64>) -> Self {
        self.times = times;
        self
    }

    /// The same frame with each range's signal levels (one per anchor).
    pub fn with_levels(mut self, levels: Vec<Option<SignalLevels>>) -> Self {
        self.levels = levels;
        self
    }

    /// Number of ranges present.
    pub fn present(&self) -> usize {
        self.ranges.iter().filter(|r| r.is_some()).count()
    }

    /// The exchange time of anchor `i`'s range, seconds (the frame time when none was given).
    pub fn time_of(&self, i: usize) -> f64 {
        self.times.get(i).copied().unwrap_or(self.t)
    }

    /// The signal levels of anchor `i`'s range, if known.
    pub fn levels_of(&self, i: usize) -> Option<SignalLevels> {
        self.levels.get(i).copied().flatten()
    }

    /// Checks the frame against a layout of `anchors` anchors: right size, present ranges finite and
    /// non-negative, times (if given) finite and one per anchor, levels (if given) finite and one per
    /// anchor.
    pub fn validate(&self, anchors: usize) -> Result<(), LocalizeError> {
        if self.ranges.len() != anchors {
            return Err(LocalizeError::FrameSizeMismatch {
                expected: anchors,
                got: self.ranges.len(),
            });
        }
        if !self.t.is_finite() {
            return Err(LocalizeError::invalid(
                "frame time",
                format!("{} is not finite", self.t),
            ));
        }
        for (anchor, range) in self.ranges.iter().enumerate() {
            if let Some(value) = *range {
                if !value.is_finite() {
                    return Err(LocalizeError::NonFiniteRange { anchor, value });
                }
                if value < 0.0 {
                    return Err(LocalizeError::NegativeRange { anchor, value });
                }
            }
        }
        if !self.times.is_empty() {
            if self.times.len() != anchors {
                return Err(LocalizeError::invalid(
                    "range times",
                    format!("{} times for {anchors} anchors", self.times.len()),
                ));
            }
            if let Some(i) = self.times.iter().position(|t| !t.is_finite()) {
                return Err(LocalizeError::invalid(
                    "range times",
                    format!("the time of anchor {i}'s range is not finite"),
                ));
            }
        }
        if !self.levels.is_empty() {
            if self.levels.len() != anchors {
                return Err(LocalizeError::invalid(
                    "signal levels",
                    format!("{} levels for {anchors} anchors", self.levels.len()),
                ));
            }
            if let Some(i) = self
                .levels
                .iter()
                .position(|l| l.is_some_and(|l| !(l.rx_dbm.is_finite() && l.fp_dbm.is_finite())))
            {
                return Err(LocalizeError::invalid(
                    "signal levels",
                    format!("the levels of anchor {i}'s range are not finite"),
                ));
            }
        }
        Ok(())
    }
}

/// The robot's own motion over an interval, as wheel odometry and a gyro give it: the pose of the
/// robot frame at `t1` seen from the robot frame at `t0`.
///
/// Estimators that track the tag in the robot frame use it to move their state with the robot (a tag
/// standing still in the world moves in the robot frame whenever the robot drives or turns).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Odometry {
    /// Start of the interval, seconds.
    pub t0: f64,
    /// End of the interval, seconds (> `t0`).
    pub t1: f64,
    /// Translation of the robot over the interval, in the robot frame at `t0`: forward, metres.
    pub dx: f64,
    /// Translation to the left, metres.
    pub dy: f64,
    /// Rotation about z (counter-clockwise positive), radians.
    pub dyaw: f64,
}

impl Odometry {
    /// Checks the increment: finite values, `t1 > t0`.
    pub fn validate(&self) -> Result<(), LocalizeError> {
        let values = [self.t0, self.t1, self.dx, self.dy, self.dyaw];
        if !values.iter().all(|v| v.is_finite()) {
            return Err(LocalizeError::invalid("odometry", "a value is not finite"));
        }
        if !(self.t1 > self.t0) {
            return Err(LocalizeError::invalid(
                "odometry",
                format!(
                    "interval end {} is not after its start {}",
                    self.t1, self.t0
                ),
            ));
        }
        Ok(())
    }
}
