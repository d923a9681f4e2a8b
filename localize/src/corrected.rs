//! Any estimator fed ranges with their per-anchor bias removed ([`crate::range_calibration`]).
//!
//! The bias depends on where the tag is, which is what the estimator is to find; the wrapper takes its
//! own previous estimate as the guess (a tag moves a few centimetres between updates, and the bias
//! varies over tens of degrees of bearing), or the linear fix of the raw frame when it has none recent.

use crate::math::{Point3, Real};
use crate::range_calibration::RangeCorrection;
use crate::{Estimate, Estimator, LeastSquares, LocalizeError, Odometry, RangeFrame};

/// A previous estimate older than this is not used as the guess, s.
const GUESS_MAX_AGE_S: Real = 1.0;

/// `inner` on bias-corrected ranges.
pub struct RangeCorrected {
    inner: Box<dyn Estimator>,
    correction: RangeCorrection,
    start: LeastSquares,
    last: Option<(Real, Point3)>,
    /// The corrected frame, its buffers reused from frame to frame.
    scratch: RangeFrame,
}

impl RangeCorrected {
    /// Wraps `inner`; `start` gives the first guess (the linear fix on the same layout).
    pub fn new(
        inner: Box<dyn Estimator>,
        correction: RangeCorrection,
        start: LeastSquares,
    ) -> Self {
        Self {
            inner,
            correction,
            start,
            last: None,
            scratch: RangeFrame::default(),
        }
    }
}

impl std::fmt::Debug for RangeCorrected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RangeCorrected").finish_non_exhaustive()
    }
}

impl Estimator for RangeCorrected {
    fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        frame.validate(self.start.layout().len())?;
        let guess = match self.last {
            Some((t, p)) if (frame.t - t).abs() <= GUESS_MAX_AGE_S => Some(p),
            _ => self.start.estimate(frame).ok().map(|e| e.position),
        };
        let result = match guess {
            Some(g) => {
                self.correction.correct_into(frame, &g, &mut self.scratch);
                self.inner.estimate(&self.scratch)
            }
            None => self.inner.estimate(frame),
        };
        if let Ok(e) = &result {
            self.last = Some((frame.t, e.position));
        }
        result
    }

    fn odometry(&mut self, odometry: &Odometry) -> Result<(), LocalizeError> {
        self.inner.odometry(odometry)
    }
}
