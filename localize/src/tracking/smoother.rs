//! The Rauch–Tung–Striebel smoother over the range EKF: offline, every estimate uses the whole log.
//!
//! Rauch, Tung & Striebel, "Maximum likelihood estimates of linear dynamic systems", AIAA J. 3(8),
//! 1965; in the form of Särkkä, *Bayesian Filtering and Smoothing* (2013), Theorem 8.2:
//!
//! ```text
//! C_k   = P_k Fᵀ (P⁻_{k+1})⁻¹
//! x^s_k = x_k + C_k (x^s_{k+1} − x⁻_{k+1})
//! P^s_k = P_k + C_k (P^s_{k+1} − P⁻_{k+1}) C_kᵀ
//! ```
//!
//! A filter restart ends one smoothed segment and begins the next: nothing is smoothed across it.

use nalgebra::{DMatrix, DVector};

use super::{EkfParams, RangeEkf, Step};
use crate::math::{Matrix2, Point3, Real};
use crate::range_calibration::RangeCorrection;
use crate::{AnchorLayout, Estimate, Estimator, LocalizeError, Odometry, RangeFrame};

/// An estimator that needs the whole log before it answers (offline).
pub trait Smoother {
    /// Estimates of every frame, in order. `odometry` is empty or holds, per frame, the robot's motion
    /// given before it (as [`Estimator::odometry`] takes it).
    fn smooth(
        &mut self,
        frames: &[RangeFrame],
        odometry: &[Option<Odometry>],
    ) -> Result<Vec<Result<Estimate, LocalizeError>>, LocalizeError>;
}

/// RTS smoothing of [`RangeEkf`].
#[derive(Debug, Clone)]
pub struct RtsSmoother {
    layout: AnchorLayout,
    tag_height: Real,
    params: EkfParams,
    correction: Option<RangeCorrection>,
}

impl RtsSmoother {
    /// The smoother of the filter with these parameters.
    pub fn new(
        layout: AnchorLayout,
        tag_height: Real,
        params: EkfParams,
    ) -> Result<Self, LocalizeError> {
        RangeEkf::new(layout.clone(), tag_height, params)?;
        Ok(Self {
            layout,
            tag_height,
            params,
            correction: None,
        })
    }

    /// The same smoother over a filter that removes each range's bias ([`RangeEkf::with_correction`]).
    pub fn with_correction(mut self, correction: RangeCorrection) -> Self {
        self.correction = Some(correction);
        self
    }
}

/// The smoothed states of `steps` (each step's filtered state carried back through the transitions).
fn smooth_steps(steps: &[Step]) -> Vec<(DVector<Real>, DMatrix<Real>)> {
    let mut out: Vec<(DVector<Real>, DMatrix<Real>)> =
        steps.iter().map(|s| s.filtered.clone()).collect();
    for k in (0..steps.len().saturating_sub(1)).rev() {
        let Some(f) = &steps[k + 1].transition else {
            continue; // k ends a segment: its smoothed state is its filtered state.
        };
        let (xp, pp) = &steps[k + 1].predicted;
        let (xf, pf) = &steps[k].filtered;
        let Some(pp_inv) = pp.clone().cholesky().map(|c| c.inverse()) else {
            continue;
        };
        let gain = pf * f.transpose() * pp_inv;
        let (xs_next, ps_next) = out[k + 1].clone();
        let xs = xf + &gain * (xs_next - xp);
        let ps = pf + &gain * (ps_next - pp) * gain.transpose();
        out[k] = (xs, ps);
    }
    out
}

impl Smoother for RtsSmoother {
    fn smooth(
        &mut self,
        frames: &[RangeFrame],
        odometry: &[Option<Odometry>],
    ) -> Result<Vec<Result<Estimate, LocalizeError>>, LocalizeError> {
        if !odometry.is_empty() && odometry.len() != frames.len() {
            return Err(LocalizeError::invalid(
                "odometry",
                format!(
                    "{} odometry entries for {} frames",
                    odometry.len(),
                    frames.len()
                ),
            ));
        }
        let mut filter = RangeEkf::new(self.layout.clone(), self.tag_height, self.params)?;
        if let Some(c) = &self.correction {
            filter = filter.with_correction(c.clone());
        }
        let mut filter = filter.recording();
        let mut filtered = Vec::with_capacity(frames.len());
        for (k, frame) in frames.iter().enumerate() {
            if let Some(Some(o)) = odometry.get(k) {
                filter.odometry(o)?;
            }
            filtered.push(filter.estimate(frame));
        }
        let steps = filter.history.take().unwrap_or_default();
        let smoothed = smooth_steps(&steps);
        Ok(filtered
            .into_iter()
            .zip(&filter.frame_steps)
            .zip(frames)
            .map(|((result, step), frame)| {
                let estimate = result?;
                let Some((x, p)) = step.and_then(|s| smoothed.get(s)) else {
                    return Ok(estimate);
                };
                let position = Point3::new(x[0], x[1], self.tag_height);
                let mut e = Estimate::checked(&self.layout, frame, position)?;
                e.covariance = Some(Matrix2::new(p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]));
                Ok(e)
            })
            .collect())
    }
}
