//! Range-based localization of a UWB tag relative to a robot that carries the anchors.
//!
//! This crate holds the estimators of uwbsim and nothing else: no physics, no IO. Every estimator takes
//! a [`RangeFrame`] (one optional range per anchor, in metres) and returns an [`Estimate`] of the tag
//! position in the robot frame, through the one-method [`Estimator`] trait.
//!
//! The methods are those compared by Bae et al., "Component-Wise Error Correction Method for UWB-Based
//! Localization in Target-Following Mobile Robot", Sensors 2022, 22, 1180 (called "the paper" below):
//!
//! - [`LeastSquares`]: the linear least-squares fix of the paper's Eq. (3)–(4), in 2-D with a known tag
//!   height or in 3-D, for any anchor layout; [`paper_closed_form`] is its Eq. (5);
//! - [`ResidualWeighted`]: RWLS, the paper's ref. 27 (residual weighting over anchor subsets);
//! - [`ModifiedHyperbolic`]: M-HB, the paper's ref. 28 (two-circle intersection, a third anchor picks);
//! - [`ComponentWise`]: the paper's proposed method, initial calibration ([`Calibration`], Eq. 10–11),
//!   radial correction (Eq. 12) and the iterative complementary filter ([`ComplementaryFilter`], Eq. 13–15),
//!   with every stage observable through [`ComponentWise::stages`].
//!
//! And methods beyond the paper:
//!
//! - [`NonlinearLs`]: Levenberg–Marquardt on the range residuals from the linear fix, with the geometry's
//!   dilution of precision and covariance; degenerate geometry is refused, not returned as a far fix;
//! - [`RangeEkf`]: a constant-velocity EKF in the robot frame, one χ²-gated, Huber-robust update per
//!   range at its own exchange time, optional per-anchor bias states, RX−FP NLOS weighting and
//!   ego-motion from [`Odometry`];
//! - [`RtsSmoother`]: the Rauch–Tung–Striebel smoother over that filter, offline ([`Smoother`]).
//!
//! - [`RangeCalibration`]: per-anchor range biases as a function of bearing and distance, fitted from a
//!   calibration walk or a log with truth, removed by the methods above ([`RangeCorrected`] wraps any
//!   other estimator in it).
//!
//! [`registry`] names every method once and builds one from a name and parameters.
//!
//! ```
//! use uwb_localize::{AnchorLayout, Estimator, LeastSquares, RangeFrame};
//! use nalgebra::Point3;
//!
//! let layout = AnchorLayout::rectangle(0.502, 0.510, 0.594)?;
//! let tag = Point3::new(2.0, 1.0, 0.594);
//! let frame = RangeFrame::new(0.0, layout.anchors().iter().map(|a| Some((tag - a).norm())).collect());
//! let mut ls = LeastSquares::planar(layout, 0.594)?;
//! let fix = ls.estimate(&frame)?;
//! assert!((fix.position - tag).norm() < 1e-9);
//! # Ok::<(), uwb_localize::LocalizeError>(())
//! ```

pub mod component_wise;
mod corrected;
mod error;
mod estimate;
mod estimator;
mod frame;
pub mod gap_bias;
mod layout;
pub mod level_bias;
pub mod ls;
pub mod math;
mod mhb;
pub mod nlls;
mod observation;
pub mod range_calibration;
pub mod registry;
mod rwls;
mod subset_solver;
pub mod tracking;

pub use component_wise::{
    Calibration, CalibrationPoint, ComplementaryFilter, ComponentWise, Stages,
};
pub use corrected::RangeCorrected;
pub use error::LocalizeError;
pub use estimate::Estimate;
pub use estimator::Estimator;
pub use frame::{Odometry, RangeFrame, SignalLevels};
pub use layout::{AnchorLayout, MAX_ANCHORS};
pub use level_bias::RangeBiasTable;
pub use ls::{LeastSquares, paper_closed_form};
pub use mhb::{ModifiedHyperbolic, Triple};
pub use nlls::{NllsParams, NonlinearLs};
pub use range_calibration::{RangeCalibration, RangeCorrection, RangeSample};
pub use registry::{Built, EstimatorSpec, ParamValue, Setup};
pub use rwls::ResidualWeighted;
pub use tracking::{EkfParams, RangeEkf, RangeVerdict, RtsSmoother, Smoother};
