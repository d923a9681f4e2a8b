//! What an estimator returns.

use crate::math::{Matrix2, Point3};
use crate::observation::rms_residual;
use crate::{AnchorLayout, LocalizeError, RangeFrame};

/// A tag position estimate in the robot frame, with the quality figure every method shares.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Estimate {
    /// Timestamp of the frame the estimate came from, seconds.
    pub t: f64,
    /// Tag position in the robot frame, metres. For 2-D methods z is the known tag height.
    pub position: Point3,
    /// Root-mean-square of (distance from `position` to anchor − measured range) over the anchors used,
    /// metres. Large values flag inconsistent ranges (NLOS, outliers).
    pub rms_residual: f64,
    /// Number of ranges in the frame that `rms_residual` was computed over.
    pub ranges_used: usize,
    /// Covariance of the horizontal position (x, y), m², from methods that have one (the nonlinear
    /// least squares from its geometry and range noise, the tracking filter from its state).
    pub covariance: Option<Matrix2>,
    /// Horizontal dilution of precision of the anchors that answered, from methods that compute it: the
    /// position SD per metre of range SD.
    pub dop: Option<f64>,
}

impl Estimate {
    /// The estimate at `position` for `frame`, with its residual; refuses a position or residual that is
    /// not finite (absurd ranges can overflow the arithmetic), so no estimator ever returns one.
    pub(crate) fn checked(
        layout: &AnchorLayout,
        frame: &RangeFrame,
        position: Point3,
    ) -> Result<Self, LocalizeError> {
        let (rms_residual, ranges_used) = rms_residual(layout, frame, &position);
        if position.coords.iter().all(|c| c.is_finite()) && rms_residual.is_finite() {
            Ok(Self {
                t: frame.t,
                position,
                rms_residual,
                ranges_used,
                covariance: None,
                dop: None,
            })
        } else {
            Err(LocalizeError::DegenerateGeometry(
                "the ranges give no finite position",
            ))
        }
    }
}
