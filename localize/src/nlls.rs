//! Nonlinear least squares on the range residuals (Levenberg–Marquardt), started from the linear fix.
//!
//! The linear LS of Eq. (4) treats ‖T‖² as an unknown of its own; with three ranges in 2-D it is exactly
//! determined, so one bad range moves the fix anywhere along a poorly conditioned direction. Minimising
//! Σ (‖T − A_i‖ − r_i)² over T alone keeps the redundancy of the third range and weighs every range in
//! metres. The Jacobian at the solution gives the geometry's dilution of precision and, with the range
//! SD, the fix's covariance (Kaplan & Hegarty, *Understanding GPS/GNSS*, 3rd ed., §11.2).
//!
//! Levenberg–Marquardt as in Madsen, Nielsen & Tingleff, *Methods for Non-Linear Least Squares
//! Problems* (2004), §3.2: damping μ on the diagonal, raised when a step does not lower the cost.

use nalgebra::{SMatrix, SVector};

use crate::ls::{Dimension, LeastSquares};
use crate::math::{Matrix2, Point3, Real};
use crate::range_calibration::RangeCorrection;
use crate::{AnchorLayout, Estimate, Estimator, LocalizeError, RangeFrame};

/// Parameters of [`NonlinearLs`], with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NllsParams {
    /// Range SD assumed for the covariance, m. Default 0.10 m: a DW1000's LOS scatter (≈ 3 cm) plus
    /// the antenna and bias errors a calibrated robot still has.
    pub range_sd_m: Real,
    /// Largest horizontal dilution of precision accepted; a fix whose geometry is worse is refused as
    /// degenerate. Default 1000: a 0.5 m array sees a tag at 50 m with DOP ≈ 200, while a frame whose
    /// answering anchors are (nearly) in one line seen from above has DOP in the thousands and more.
    pub max_dop: Real,
    /// Iteration limit. Default 30 (convergence from the linear fix takes 3–6).
    pub max_iterations: usize,
}

impl Default for NllsParams {
    fn default() -> Self {
        Self {
            range_sd_m: 0.10,
            max_dop: 1000.0,
            max_iterations: 30,
        }
    }
}

impl NllsParams {
    /// Refuses values outside their meaning.
    pub fn validate(&self) -> Result<(), LocalizeError> {
        if !(self.range_sd_m > 0.0 && self.range_sd_m.is_finite()) {
            return Err(LocalizeError::invalid(
                "range_sd_m",
                "must be positive and finite",
            ));
        }
        if !(self.max_dop >= 1.0) {
            return Err(LocalizeError::invalid("max_dop", "must be at least 1"));
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return Err(LocalizeError::invalid(
                "max_iterations",
                "must be between 1 and 1000",
            ));
        }
        Ok(())
    }
}

/// A solved fix: position, horizontal covariance per unit range variance ((JᵀJ)⁻¹'s x–y block), DOP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Solution {
    pub position: Point3,
    pub unit_covariance: Matrix2,
    pub dop: Real,
}

/// One range in the solver's space: anchor coordinates in the unknowns' space, the squared offset in the
/// fixed coordinates (the height difference in 2-D), and the range.
#[derive(Debug, Clone, Copy)]
struct Term<const D: usize> {
    anchor: SVector<Real, D>,
    fixed_sq: Real,
    range: Real,
}

/// Cost ½ Σ e² and, when asked, JᵀJ and Jᵀe at `p`.
fn linearise<const D: usize>(
    terms: &[Term<D>],
    p: &SVector<Real, D>,
) -> (Real, SMatrix<Real, D, D>, SVector<Real, D>) {
    let mut jtj = SMatrix::<Real, D, D>::zeros();
    let mut jte = SVector::<Real, D>::zeros();
    let mut cost = 0.0;
    for t in terms {
        let delta = p - t.anchor;
        let d = (delta.norm_squared() + t.fixed_sq).sqrt();
        let e = d - t.range;
        cost += 0.5 * e * e;
        // At d = 0 the direction is undefined; that range then constrains nothing to first order.
        let j = if d > 0.0 { delta / d } else { SVector::zeros() };
        jtj += j * j.transpose();
        jte += j * e;
    }
    (cost, jtj, jte)
}

/// A step shorter than this ends the iteration, m: a nanometre is far below any range's resolution,
/// and with noisy ranges (a non-zero residual) convergence near the minimum is only linear, so a
/// tolerance relative to machine precision costs tens of iterations that move nothing.
const STEP_TOLERANCE_M: Real = 1e-9;

/// Levenberg–Marquardt from `start`; returns the minimiser and JᵀJ there.
fn minimise<const D: usize>(
    terms: &[Term<D>],
    start: SVector<Real, D>,
    max_iterations: usize,
) -> (SVector<Real, D>, SMatrix<Real, D, D>) {
    let mut p = start;
    let (mut cost, mut jtj, mut jte) = linearise(terms, &p);
    let mut mu = 1e-3 * (0..D).map(|i| jtj[(i, i)]).fold(0.0, Real::max);
    let mut nu = 2.0;
    for _ in 0..max_iterations {
        let mut damped = jtj;
        for i in 0..D {
            damped[(i, i)] += mu;
        }
        let Some(step) = damped.cholesky().map(|c| c.solve(&(-jte))) else {
            mu = mu.max(1e-12) * nu;
            nu *= 2.0;
            continue;
        };
        if step.norm() <= STEP_TOLERANCE_M {
            break;
        }
        let candidate = p + step;
        let (c_cost, c_jtj, c_jte) = linearise(terms, &candidate);
        // Gain ratio: actual over predicted decrease (Madsen et al. eq. 2.18).
        let predicted = 0.5 * step.dot(&(step * mu - jte));
        let rho = (cost - c_cost) / predicted.max(Real::MIN_POSITIVE);
        if c_cost < cost && rho > 0.0 {
            p = candidate;
            cost = c_cost;
            jtj = c_jtj;
            jte = c_jte;
            mu *= (1.0 / 3.0 as Real).max(1.0 - (2.0 * rho - 1.0).powi(3));
            nu = 2.0;
            if jte.norm() <= 1e-14 * (1.0 + cost) {
                break;
            }
        } else {
            mu *= nu;
            nu *= 2.0;
        }
    }
    (p, jtj)
}

/// The inverse of `jtj` and the horizontal DOP (√ of the x–y trace of the inverse), or why not.
fn geometry<const D: usize>(
    jtj: &SMatrix<Real, D, D>,
    max_dop: Real,
) -> Result<(Matrix2, Real), LocalizeError> {
    let inverse = jtj
        .cholesky()
        .map(|c| c.inverse())
        .ok_or(LocalizeError::DegenerateGeometry(
            "the anchors with ranges do not fix the position",
        ))?;
    let cov = Matrix2::new(
        inverse[(0, 0)],
        inverse[(0, 1)],
        inverse[(1, 0)],
        inverse[(1, 1)],
    );
    let dop = (cov[(0, 0)] + cov[(1, 1)]).sqrt();
    if !(dop <= max_dop) {
        return Err(LocalizeError::DegenerateGeometry(
            "the geometry of the anchors with ranges dilutes the fix beyond max_dop",
        ));
    }
    Ok((cov, dop))
}

/// Nonlinear least squares: 2-D with a known tag height or 3-D, for any layout.
#[derive(Debug, Clone)]
pub struct NonlinearLs {
    linear: LeastSquares,
    params: NllsParams,
    correction: Option<RangeCorrection>,
}

impl NonlinearLs {
    /// 2-D with the tag at `tag_height` (metres, robot frame).
    pub fn planar(
        layout: AnchorLayout,
        tag_height: Real,
        params: NllsParams,
    ) -> Result<Self, LocalizeError> {
        params.validate()?;
        Ok(Self {
            linear: LeastSquares::planar(layout, tag_height)?,
            params,
            correction: None,
        })
    }

    /// 3-D; needs anchors that are not coplanar.
    pub fn spatial(layout: AnchorLayout, params: NllsParams) -> Result<Self, LocalizeError> {
        params.validate()?;
        Ok(Self {
            linear: LeastSquares::spatial(layout)?,
            params,
            correction: None,
        })
    }

    /// The same solver removing each range's bias ([`crate::range_calibration`]): it solves the raw
    /// ranges, corrects them at that fix, and solves again from there.
    pub fn with_correction(mut self, correction: RangeCorrection) -> Self {
        self.correction = Some(correction);
        self
    }

    /// The parameters.
    pub fn params(&self) -> &NllsParams {
        &self.params
    }

    /// The layout.
    pub fn layout(&self) -> &AnchorLayout {
        self.linear.layout()
    }

    /// The fix of `frame`, starting from `start` when given (a tracker's prediction), else from the
    /// linear fix (else from the best of a ring of starts around the anchors).
    pub(crate) fn solve(
        &mut self,
        frame: &RangeFrame,
        start: Option<Point3>,
    ) -> Result<Solution, LocalizeError> {
        frame.validate(self.linear.layout().len())?;
        let first = self.solve_ranges(frame, start, None)?;
        if self.correction.is_none() {
            return Ok(first);
        }
        self.solve_ranges(frame, Some(first.position), Some(first.position))
    }

    /// The fix of `frame`'s ranges, each less its bias at `corrected_at` when given.
    fn solve_ranges(
        &mut self,
        frame: &RangeFrame,
        start: Option<Point3>,
        corrected_at: Option<Point3>,
    ) -> Result<Solution, LocalizeError> {
        match self.linear.dimension() {
            Dimension::Planar { tag_height } => {
                self.solve_planar(frame, tag_height, start, corrected_at)
            }
            Dimension::Spatial => self.solve_spatial(frame, start, corrected_at),
        }
    }

    /// Anchor `i`'s range `r` in `frame`, less its bias at `at` and at its levels when asked and a
    /// correction is set.
    fn range(&self, frame: &RangeFrame, i: usize, r: Real, at: Option<&Point3>) -> Real {
        match (&self.correction, at) {
            (Some(c), Some(p)) => {
                (r - c.bias(i, p) - c.level_bias(frame.levels_of(i).as_ref())).max(0.0)
            }
            _ => r,
        }
    }

    fn solve_planar(
        &mut self,
        frame: &RangeFrame,
        tag_height: Real,
        start: Option<Point3>,
        corrected_at: Option<Point3>,
    ) -> Result<Solution, LocalizeError> {
        let anchors = self.linear.layout().anchors();
        let mut terms = [Term::<2> {
            anchor: SVector::zeros(),
            fixed_sq: 0.0,
            range: 0.0,
        }; crate::MAX_ANCHORS];
        let mut n = 0;
        for (i, (r, a)) in frame.ranges.iter().zip(anchors).enumerate() {
            if let Some(r) = *r {
                let dz = tag_height - a.z;
                terms[n] = Term {
                    anchor: SVector::<Real, 2>::new(a.x, a.y),
                    fixed_sq: dz * dz,
                    range: self.range(frame, i, r, corrected_at.as_ref()),
                };
                n += 1;
            }
        }
        let terms = &terms[..n];
        if n < 3 {
            return Err(LocalizeError::TooFewRanges {
                available: n,
                needed: 3,
            });
        }
        if collinear(terms) {
            // Two mirror-image positions fit the ranges equally well.
            return Err(LocalizeError::DegenerateGeometry(
                "the anchors with ranges are in one line seen from above",
            ));
        }
        let start = match start {
            Some(p) => SVector::<Real, 2>::new(p.x, p.y),
            None => match self.linear.planar_fix(frame) {
                Ok(fix) => SVector::<Real, 2>::new(fix.position.x, fix.position.y),
                Err(_) => ring_start(terms),
            },
        };
        let (p, jtj) = minimise(terms, start, self.params.max_iterations);
        let (unit_covariance, dop) = geometry(&jtj, self.params.max_dop)?;
        Ok(Solution {
            position: Point3::new(p.x, p.y, tag_height),
            unit_covariance,
            dop,
        })
    }

    fn solve_spatial(
        &mut self,
        frame: &RangeFrame,
        start: Option<Point3>,
        corrected_at: Option<Point3>,
    ) -> Result<Solution, LocalizeError> {
        let anchors = self.linear.layout().anchors();
        let terms: Vec<Term<3>> = frame
            .ranges
            .iter()
            .zip(anchors)
            .enumerate()
            .filter_map(|(i, (r, a))| {
                r.map(|range| Term {
                    anchor: a.coords,
                    fixed_sq: 0.0,
                    range: self.range(frame, i, range, corrected_at.as_ref()),
                })
            })
            .collect();
        if terms.len() < 4 {
            return Err(LocalizeError::TooFewRanges {
                available: terms.len(),
                needed: 4,
            });
        }
        let start = match start {
            Some(p) => p.coords,
            None => self.linear.estimate(frame)?.position.coords,
        };
        let (p, jtj) = minimise(&terms, start, self.params.max_iterations);
        let (unit_covariance, _) = geometry(&jtj, Real::INFINITY)?;
        let dop = (unit_covariance[(0, 0)] + unit_covariance[(1, 1)]).sqrt();
        if !(dop <= self.params.max_dop) {
            return Err(LocalizeError::DegenerateGeometry(
                "the geometry of the anchors with ranges dilutes the fix beyond max_dop",
            ));
        }
        Ok(Solution {
            position: Point3::from(p),
            unit_covariance,
            dop,
        })
    }
}

/// Whether the anchors of `terms` lie on one line in the plane: the smaller eigenvalue of their scatter
/// matrix is a vanishing fraction of the larger.
fn collinear(terms: &[Term<2>]) -> bool {
    let n = terms.len() as Real;
    let centre = terms.iter().map(|t| t.anchor).sum::<SVector<Real, 2>>() / n;
    let scatter = terms
        .iter()
        .map(|t| (t.anchor - centre) * (t.anchor - centre).transpose())
        .sum::<SMatrix<Real, 2, 2>>();
    let (a, b, c) = (scatter[(0, 0)], scatter[(0, 1)], scatter[(1, 1)]);
    let mean = 0.5 * (a + c);
    let spread = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (small, large) = (mean - spread, mean + spread);
    !(small > COLLINEAR_TOLERANCE * large)
}

/// Ratio of the scatter matrix's eigenvalues under which anchors count as one line: 1e-6 is a sideways
/// offset of 1 mm over a 1 m line.
const COLLINEAR_TOLERANCE: Real = 1e-6;

/// A start for frames the linear model refuses: of eight points around the anchors' centroid at the
/// mean range, the one with the lowest cost.
fn ring_start(terms: &[Term<2>]) -> SVector<Real, 2> {
    let n = terms.len() as Real;
    let centre = terms.iter().map(|t| t.anchor).sum::<SVector<Real, 2>>() / n;
    let radius = terms.iter().map(|t| t.range).sum::<Real>() / n;
    (0..8)
        .map(|k| {
            let a = Real::from(k) * std::f64::consts::FRAC_PI_4;
            centre + SVector::<Real, 2>::new(a.cos(), a.sin()) * radius
        })
        .map(|p| (linearise(terms, &p).0, p))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(centre, |(_, p)| p)
}

impl Estimator for NonlinearLs {
    fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        let s = self.solve(frame, None)?;
        let mut e = Estimate::checked(self.linear.layout(), frame, s.position)?;
        let var = self.params.range_sd_m * self.params.range_sd_m;
        e.covariance = Some(s.unit_covariance * var);
        e.dop = Some(s.dop);
        Ok(e)
    }
}
