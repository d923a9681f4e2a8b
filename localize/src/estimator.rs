//! The one capability every localizer shares.

use crate::{Estimate, LocalizeError, Odometry, RangeFrame};

/// Turns a frame of ranges into a position estimate.
///
/// One required method, in the manner of parry's `RayCast` or argmin's `Solver`. Stateful methods
/// (filters) keep their state inside and take frames in time order; stateless ones ignore the order.
///
/// Implementations validate their input: a frame with a NaN, infinite or negative range, of the wrong
/// size, or with too few ranges gives a [`LocalizeError`], never a panic or a non-finite position.
pub trait Estimator {
    /// Estimates the tag position from one frame of ranges.
    fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError>;

    /// The robot's motion since the previous increment, given before the frame whose ranges it spans.
    /// Estimators that keep no state in the robot frame ignore it (the default).
    fn odometry(&mut self, odometry: &Odometry) -> Result<(), LocalizeError> {
        odometry.validate()
    }
}

impl<E: Estimator + ?Sized> Estimator for Box<E> {
    fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        (**self).estimate(frame)
    }
    fn odometry(&mut self, odometry: &Odometry) -> Result<(), LocalizeError> {
        (**self).odometry(odometry)
    }
}
