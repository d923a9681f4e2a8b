//! A tracking filter in the robot frame: constant-velocity EKF, one update per range at its own time.
//!
//! State x = (p, w, b): the tag's horizontal position p in the robot frame, its velocity over the
//! ground w expressed in the robot frame, and optionally one range bias b_i per anchor. The tag height
//! is known (2-D, like the paper).
//!
//! ```text
//! predict over dt, robot twist (v, ω) from odometry (zero without):
//!   θ = ω dt,  R = Rot(−θ),  d = Rot(θ/2) v dt
//!   p' = R (p + w dt − d),  w' = R w,  b' = b
//!   Q  = q [dt³/3 I, dt²/2 I; dt²/2 I, dt I]       white-noise acceleration (Bar-Shalom et al.,
//!                                                 "Estimation with Applications to Tracking and
//!                                                 Navigation", 2001, §6.2.2)
//! update with range r_i of anchor a_i:
//!   r̂ = √(‖p − a_i,xy‖² + (h − a_i,z)²) + b_i,   ν = r − r̂,  S = H P Hᵀ + σ_i²
//!   |ν|/√S > gate → rejected;  > huber_k → σ_i² inflated as Huber's weight k/|z| asks
//!   σ_i = σ (1 + max(0, RX−FP − 6 dB) / 4 dB)    NLOS likelihood from the DW1000's levels (APS006)
//! ```
//!
//! Up to three motion modes run as an interacting multiple model (IMM; Blom & Bar-Shalom, "The interacting
//! multiple model algorithm for systems with Markovian switching coefficients", IEEE Trans. Autom.
//! Control 33(8), 1988; Bar-Shalom et al. 2001, §11.6): a person standing or creeping
//! (q = `slow_accel_psd`, off by default), a steady walk (q = `steady_accel_psd`) and a manoeuvre (q = `accel_psd`),
//! switching as a Markov chain with mean sojourns `slow_sojourn_s`, `steady_sojourn_s` and
//! `manoeuvre_sojourn_s`. Before each range's prediction the modes' estimates are mixed by their
//! switching probabilities; each mode updates with the range and is weighted by its innovation's
//! likelihood N(ν; 0, S); the estimate is the weighted mixture (its covariance including the spread
//! of the modes). A slow target is then smoothed over seconds, a walk over a fraction of one, and a
//! turn is followed as a manoeuvre, with one set of parameters.
//!
//! Ranges are processed in the order of their exchange times, each after a prediction to its time, so
//! the motion between the exchanges of one cycle is not smeared into one instant. The filter starts
//! (and starts again when half of its recent ranges were rejected, or a long gap) from the [`NonlinearLs`] fix of a
//! frame. Recording (for [`RtsSmoother`]) it keeps every step for the Rauch–Tung–Striebel smoother.

mod params;
mod smoother;

pub use params::EkfParams;
use params::MAX_MODES;
pub use smoother::{RtsSmoother, Smoother};

use nalgebra::{DMatrix, DVector, Matrix4, Vector2, Vector4};

use crate::math::{Matrix2, Point3, Real};
use crate::nlls::{NllsParams, NonlinearLs};
use crate::range_calibration::RangeCorrection;
use crate::{AnchorLayout, Estimate, Estimator, LocalizeError, Odometry, RangeFrame, SignalLevels};

/// Slack on time order, s: stamps that round differently may run a nanosecond backwards.
const TIME_TOLERANCE_S: Real = 1e-6;

/// One filter step kept for smoothing: the transition into it, the prediction and the result.
#[derive(Debug, Clone)]
pub(crate) struct Step {
    /// Transition from the previous step's state (None: the filter (re)started here).
    pub transition: Option<DMatrix<Real>>,
    pub predicted: (DVector<Real>, DMatrix<Real>),
    pub filtered: (DVector<Real>, DMatrix<Real>),
}

/// What became of one range in the last frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RangeVerdict {
    /// Used at full weight.
    Accepted,
    /// Used with its variance inflated by the robust (Huber) weight.
    DownWeighted,
    /// Outside the innovation gate: not used.
    Rejected,
}

/// One motion mode's estimate: state, covariance, its acceleration PSD and its probability.
#[derive(Debug, Clone)]
struct Mode {
    x: DVector<Real>,
    p: DMatrix<Real>,
    accel_psd: Real,
    weight: Real,
}

/// The constant-velocity range EKF (see the module documentation).
#[derive(Debug, Clone)]
pub struct RangeEkf {
    layout: AnchorLayout,
    tag_height: Real,
    params: EkfParams,
    start: NonlinearLs,
    /// The motion modes' estimates (one, or two for the IMM); `None` until the first fix.
    state: Option<Vec<Mode>>,
    /// Time of the state, s.
    t: Real,
    /// Time of the last accepted range, s.
    last_accepted: Real,
    /// The last verdicts, newest in bit 0 (1 = rejected), and how many of them are held.
    recent: u64,
    recent_len: usize,
    /// Robot twist (vx, vy, ω) from the latest odometry; `None` without odometry.
    twist: Option<(Vector2<Real>, Real)>,
    /// Each range's verdict in the last frame.
    verdicts: Vec<Option<RangeVerdict>>,
    history: Option<Vec<Step>>,
    /// Per-anchor range biases to remove, at the predicted position.
    correction: Option<RangeCorrection>,
    /// Index in `history` of each frame's final step (`None`: the frame gave no estimate).
    frame_steps: Vec<Option<usize>>,
    scratch_ph: DVector<Real>,
    /// Scratch of the IMM mixing: each mode's mixed state and covariance.
    mix_x: Vec<DVector<Real>>,
    mix_p: Vec<DMatrix<Real>>,
}

impl RangeEkf {
    /// The filter on `layout` with the tag at `tag_height` (metres, robot frame).
    pub fn new(
        layout: AnchorLayout,
        tag_height: Real,
        params: EkfParams,
    ) -> Result<Self, LocalizeError> {
        params.validate()?;
        let start = NonlinearLs::planar(
            layout.clone(),
            tag_height,
            NllsParams {
                range_sd_m: params.range_sd_m,
                ..NllsParams::default()
            },
        )?;
        let n = 4 + if params.bias_states { layout.len() } else { 0 };
        Ok(Self {
            verdicts: vec![None; layout.len()],
            layout,
            tag_height,
            params,
            start,
            state: None,
            t: Real::NEG_INFINITY,
            last_accepted: Real::NEG_INFINITY,
            recent: 0,
            recent_len: 0,
            twist: None,
            history: None,
            correction: None,
            frame_steps: Vec::new(),
            scratch_ph: DVector::zeros(n),
            mix_x: Vec::new(),
            mix_p: Vec::new(),
        })
    }

    /// The same filter removing each range's bias ([`crate::range_calibration`]) at the predicted tag
    /// position before its update (and in the fixes it starts from).
    pub fn with_correction(mut self, correction: RangeCorrection) -> Self {
        self.start = self.start.with_correction(correction.clone());
        self.correction = Some(correction);
        self
    }

    /// The same filter keeping every step, for [`RtsSmoother`]: one motion mode, the manoeuvre's
    /// (the RTS recursion is that of a single linear-Gaussian model).
    pub(crate) fn recording(mut self) -> Self {
        self.history = Some(Vec::new());
        self.params.steady_accel_psd = 0.0;
        self.params.slow_accel_psd = 0.0;
        self
    }

    /// The mixture of the modes: mean and covariance.
    fn combined(&self) -> Option<(DVector<Real>, DMatrix<Real>)> {
        let modes = self.state.as_ref()?;
        if let [only] = modes.as_slice() {
            return Some((only.x.clone(), only.p.clone()));
        }
        let mut x = DVector::zeros(modes[0].x.len());
        for m in modes {
            x += &m.x * m.weight;
        }
        let mut p = DMatrix::zeros(x.len(), x.len());
        for m in modes {
            let d = &m.x - &x;
            p += (&m.p + &d * d.transpose()) * m.weight;
        }
        Some((x, p))
    }

    /// IMM mixing over `dt`: each mode starts its prediction from the mixture of the modes weighted
    /// by the probability that the chain was in each of them, given that it is in this one now
    /// (Bar-Shalom et al. 2001, §11.6.6, step 1).
    fn mix(&mut self, dt: Real) {
        let mut sojourns = [0.0; MAX_MODES];
        for (slot, (_, tau)) in sojourns.iter_mut().zip(self.params.modes()) {
            *slot = tau;
        }
        let Some(modes) = self.state.as_mut() else {
            return;
        };
        let k = modes.len();
        if k < 2 || !(dt > 0.0) {
            return;
        }
        // Mode i is left at rate 1/τ_i, to each other mode alike: over dt it stays with probability
        // e^(−dt/τ_i). The chain's stationary probabilities are then τ_i / Σ τ.
        let mut to = [[0.0; MAX_MODES]; MAX_MODES];
        for (i, row) in to.iter_mut().enumerate().take(k) {
            let stay = (-dt / sojourns[i]).exp();
            for (j, p) in row.iter_mut().enumerate().take(k) {
                *p = if i == j {
                    stay
                } else {
                    (1.0 - stay) / (k - 1) as Real
                };
            }
        }
        let mut c = [0.0; MAX_MODES];
        for (j, cj) in c.iter_mut().enumerate().take(k) {
            *cj = (0..k).map(|i| to[i][j] * modes[i].weight).sum();
        }
        // μ_i|j: the probability that the chain was in mode i given that it is in mode j now.
        let share = |i: usize, j: usize, weight: Real| {
            if c[j] > 0.0 {
                to[i][j] * weight / c[j]
            } else {
                Real::from(u8::from(i == j))
            }
        };
        let (xs, ps) = (&mut self.mix_x, &mut self.mix_p);
        if k == 2 {
            // Two components, weights (1 − β_j, β_j) with β_j = μ_1|j: mean x0 + β d, covariance
            // P0 + β (P1 − P0) + β (1 − β) d dᵀ, with d = x1 − x0. In place, through one scratch
            // vector and matrix.
            let beta = [share(1, 0, modes[1].weight), share(1, 1, modes[1].weight)];
            let (first, second) = modes.split_at_mut(1);
            let (m0, m1) = (&mut first[0], &mut second[0]);
            let n = m0.x.len();
            let (d, diff) = (&mut xs[0], &mut ps[0]);
            d.copy_from(&m1.x);
            *d -= &m0.x;
            diff.copy_from(&m1.p);
            *diff -= &m0.p;
            for (m, beta, from_first) in [(m0, beta[0], true), (m1, beta[1], false)] {
                // From mode 0 the step is +β toward mode 1; from mode 1 it is −(1 − β) back to 0.
                let step = if from_first { beta } else { beta - 1.0 };
                let spread = beta * (1.0 - beta);
                for r in 0..n {
                    m.x[r] += step * d[r];
                    for col in 0..n {
                        m.p[(r, col)] += step * diff[(r, col)] + spread * d[r] * d[col];
                    }
                }
            }
        } else {
            for j in 0..k {
                let (x, p) = (&mut xs[j], &mut ps[j]);
                x.fill(0.0);
                for (i, m) in modes.iter().enumerate() {
                    x.axpy(share(i, j, m.weight), &m.x, 1.0);
                }
                p.fill(0.0);
                for (i, m) in modes.iter().enumerate() {
                    let w = share(i, j, m.weight);
                    if w == 0.0 {
                        continue;
                    }
                    p.zip_apply(&m.p, |a, b| *a += w * b);
                    let n = x.len();
                    for r in 0..n {
                        let dr = m.x[r] - x[r];
                        for col in 0..n {
                            p[(r, col)] += w * dr * (m.x[col] - x[col]);
                        }
                    }
                }
            }
            for (j, m) in modes.iter_mut().enumerate() {
                std::mem::swap(&mut m.x, &mut xs[j]);
                std::mem::swap(&mut m.p, &mut ps[j]);
            }
        }
        for (m, cj) in modes.iter_mut().zip(c) {
            m.weight = cj;
        }
    }

    /// The parameters.
    pub fn params(&self) -> &EkfParams {
        &self.params
    }

    /// What became of each range of the last frame (`None`: no range, or the filter (re)started on it).
    pub fn verdicts(&self) -> &[Option<RangeVerdict>] {
        &self.verdicts
    }

    /// The probabilities of the motion modes, quietest first: slow, steady, manoeuvre, less those
    /// turned off (one entry with a single mode; empty before the first fix).
    pub fn mode_probabilities(&self) -> Vec<Real> {
        self.state
            .as_ref()
            .map_or_else(Vec::new, |modes| modes.iter().map(|m| m.weight).collect())
    }

    /// The range biases the filter holds (zeros without bias states), m.
    pub fn biases(&self) -> Vec<Real> {
        match (self.combined(), self.params.bias_states) {
            (Some((x, _)), true) => x.iter().skip(4).copied().collect(),
            _ => vec![0.0; self.layout.len()],
        }
    }

    /// Forgets the track.
    pub fn reset(&mut self) {
        self.state = None;
        self.recent = 0;
        self.recent_len = 0;
    }

    fn dimension(&self) -> usize {
        4 + if self.params.bias_states {
            self.layout.len()
        } else {
            0
        }
    }

    /// Starts the track from `frame`'s fix.
    fn initialise(&mut self, frame: &RangeFrame) -> Result<(), LocalizeError> {
        let fix = self.start.solve(frame, None)?;
        let n = self.dimension();
        let mut x = DVector::zeros(n);
        x[0] = fix.position.x;
        x[1] = fix.position.y;
        let mut p = DMatrix::zeros(n, n);
        let var = self.params.range_sd_m * self.params.range_sd_m;
        // The fix's own covariance, its variances floored at one range variance so a lucky geometry
        // does not make the start overconfident.
        for r in 0..2 {
            for c in 0..2 {
                p[(r, c)] = fix.unit_covariance[(r, c)] * var;
            }
            p[(r, r)] = p[(r, r)].max(var);
        }
        let sv = self.params.initial_speed_sd * self.params.initial_speed_sd;
        p[(2, 2)] = sv;
        p[(3, 3)] = sv;
        for i in 4..n {
            p[(i, i)] = self.params.bias_sd_m * self.params.bias_sd_m;
        }
        if let Some(h) = self.history.as_mut() {
            h.push(Step {
                transition: None,
                predicted: (x.clone(), p.clone()),
                filtered: (x.clone(), p.clone()),
            });
        }
        // The modes start at the chain's stationary probabilities, τ_i / Σ τ.
        let total: Real = self.params.modes().map(|(_, tau)| tau).sum();
        self.state = Some(
            self.params
                .modes()
                .map(|(accel_psd, tau)| Mode {
                    x: x.clone(),
                    p: p.clone(),
                    accel_psd,
                    weight: tau / total,
                })
                .collect(),
        );
        let k = self.params.modes().count();
        self.mix_x = vec![x.clone(); k];
        self.mix_p = vec![p.clone(); k];
        self.t = frame.t;
        self.last_accepted = frame.t;
        self.recent = 0;
        self.recent_len = 0;
        Ok(())
    }

    /// The 4 × 4 transition of (p, w) over `dt` and the displacement term, with the current twist.
    fn transition(&self, dt: Real) -> (Matrix4<Real>, Vector4<Real>) {
        let (v, omega) = self.twist.unwrap_or((Vector2::zeros(), 0.0));
        let theta = omega * dt;
        let (s, c) = (-theta).sin_cos();
        let rot = nalgebra::Matrix2::new(c, -s, s, c);
        let (hs, hc) = (0.5 * theta).sin_cos();
        let d = nalgebra::Matrix2::new(hc, -hs, hs, hc) * v * dt;
        let mut g = Matrix4::zeros();
        g.fixed_view_mut::<2, 2>(0, 0).copy_from(&rot);
        g.fixed_view_mut::<2, 2>(0, 2).copy_from(&(rot * dt));
        g.fixed_view_mut::<2, 2>(2, 2).copy_from(&rot);
        let shift = -(rot * d);
        (g, Vector4::new(shift.x, shift.y, 0.0, 0.0))
    }

    /// Moves the state to time `t`.
    fn predict(&mut self, t: Real) {
        let dt = t - self.t;
        if !(dt > 0.0) {
            return;
        }
        self.mix(dt);
        let (g, shift) = self.transition(dt);
        let odometry_var = self.twist.map(|_| {
            let (sv, sw) = (
                self.params.odometry_speed_sd,
                self.params.odometry_yaw_rate_sd,
            );
            (sv * sv, sw * sw)
        });
        let bias_var = self.params.bias_walk * self.params.bias_walk * dt;
        let Some(modes) = self.state.as_mut() else {
            return;
        };
        for m in modes.iter_mut() {
            predict_mode(m, &g, &shift, dt, odometry_var, bias_var);
        }
        if let (Some(h), [m]) = (self.history.as_mut(), modes.as_slice()) {
            let n = m.x.len();
            let mut full = DMatrix::identity(n, n);
            full.view_mut((0, 0), (4, 4)).copy_from(&g);
            let predicted = (m.x.clone(), m.p.clone());
            h.push(Step {
                transition: Some(full),
                predicted: predicted.clone(),
                filtered: predicted,
            });
        }
        self.t = t;
    }

    /// Updates with anchor `i`'s range `r`; the verdict (of the mode most probable before it).
    fn update(&mut self, i: usize, r: Real, levels: Option<SignalLevels>) -> RangeVerdict {
        let gap_db = levels.map(|l| l.gap_db());
        let params = self.params;
        let a = self.layout.anchors()[i];
        let nlos = gap_db.map_or(1.0, |g| {
            1.0 + (g - params.nlos_gap_db).max(0.0) / params.nlos_scale_db
        });
        let sigma = params.range_sd_m * nlos;
        // How NLOS the levels say the range is, 0 (gap at the LOS threshold) to 1 (one scale above).
        let nlos_weight = gap_db.map_or(0.0, |g| {
            ((g - params.nlos_gap_db) / params.nlos_scale_db).clamp(0.0, 1.0)
        });
        // A correction that removes the excess by the gap leaves none for the long side to carry.
        let excess_m = if self.correction.as_ref().is_some_and(|c| c.corrects_gap()) {
            0.0
        } else {
            params.nlos_excess_m
        };
        let long_sd = nlos_weight * excess_m;
        let level_bias = self
            .correction
            .as_ref()
            .map_or(0.0, |c| c.level_bias(levels.as_ref()));
        let Some(modes) = self.state.as_mut() else {
            return RangeVerdict::Rejected;
        };
        let leading = (0..modes.len())
            .max_by(|&j, &k| modes[j].weight.total_cmp(&modes[k].weight))
            .unwrap_or(0);
        let mut verdict = RangeVerdict::Rejected;
        let mut total = 0.0;
        for (j, m) in modes.iter_mut().enumerate() {
            let bias = self.correction.as_ref().map_or(0.0, |c| {
                let tag = Point3::new(m.x[0], m.x[1], self.tag_height);
                c.bias_facing(i, &tag, facing(&m.x)) + level_bias
            });
            let (v, likelihood) = update_mode(
                m,
                &mut self.scratch_ph,
                &a,
                self.tag_height,
                params.bias_states.then_some(4 + i),
                bias,
                r,
                (sigma, long_sd),
                &params,
            );
            if j == leading {
                verdict = v;
            }
            m.weight *= likelihood;
            total += m.weight;
        }
        if modes.len() > 1 {
            if total > 0.0 && total.is_finite() {
                modes.iter_mut().for_each(|m| m.weight /= total);
            } else {
                // Every mode found the range impossible: keep the weights as they were mixed.
                let n = modes.len() as Real;
                modes.iter_mut().for_each(|m| m.weight = 1.0 / n);
            }
        }
        if let (Some(h), [m]) = (self.history.as_mut(), modes.as_slice())
            && let Some(last) = h.last_mut()
        {
            last.filtered = (m.x.clone(), m.p.clone());
        }
        verdict
    }

    /// Remembers the last step as the current frame's estimate (when recording for the smoother).
    fn mark_frame(&mut self) {
        let index = self.history.as_ref().map(|h| h.len().wrapping_sub(1));
        if self.history.is_some() {
            self.frame_steps.push(index);
        }
    }

    fn output(&self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        let Some((x, p)) = self.combined() else {
            return Err(LocalizeError::TooFewRanges {
                available: frame.present(),
                needed: 3,
            });
        };
        // The SD along the covariance's major axis: the larger eigenvalue of the 2 × 2 block.
        let (a, b, d) = (p[(0, 0)], p[(0, 1)], p[(1, 1)]);
        let major_sd = (0.5 * (a + d) + (0.25 * (a - d) * (a - d) + b * b).sqrt()).sqrt();
        if major_sd > self.params.max_position_sd_m {
            return Err(LocalizeError::TooUncertain {
                sd_m: major_sd,
                max_m: self.params.max_position_sd_m,
            });
        }
        let position = Point3::new(x[0], x[1], self.tag_height);
        let mut e = Estimate::checked(&self.layout, frame, position)?;
        e.covariance = Some(Matrix2::new(p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]));
        Ok(e)
    }

    fn process(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        frame.validate(self.layout.len())?;
        let earliest = (0..frame.ranges.len())
            .filter(|&i| frame.ranges[i].is_some())
            .map(|i| frame.time_of(i))
            .fold(frame.t, Real::min);
        if self.state.is_some() && earliest < self.t - TIME_TOLERANCE_S {
            return Err(LocalizeError::invalid(
                "range times",
                format!(
                    "a range at {earliest} s is earlier than the filter's time {} s: frames must come in time order",
                    self.t
                ),
            ));
        }
        self.verdicts.iter_mut().for_each(|v| *v = None);
        if self.state.is_some() && earliest - self.last_accepted > self.params.max_coast_s {
            self.state = None;
        }
        if self.state.is_none() {
            self.initialise(frame)?;
            return self.output(frame);
        }
        let mut order: [(Real, usize); crate::MAX_ANCHORS] = [(0.0, 0); crate::MAX_ANCHORS];
        let mut n = 0;
        for (i, r) in frame.ranges.iter().enumerate() {
            if r.is_some() {
                order[n] = (frame.time_of(i), i);
                n += 1;
            }
        }
        let order = &mut order[..n];
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(t, i) in order.iter() {
            let Some(r) = frame.ranges[i] else { continue };
            self.predict(t.max(self.t));
            let verdict = self.update(i, r, frame.levels_of(i));
            self.verdicts[i] = Some(verdict);
            let rejected = verdict == RangeVerdict::Rejected;
            if !rejected {
                self.last_accepted = t;
            }
            let window = self.params.reset_after;
            self.recent = ((self.recent << 1) | u64::from(rejected)) & (u64::MAX >> (64 - window));
            self.recent_len = (self.recent_len + 1).min(window);
        }
        self.predict(frame.t);
        let window = self.params.reset_after;
        if self.recent_len == window && 2 * self.recent.count_ones() as usize >= window {
            // The track has lost the tag (or started on a bad fix): start again if this frame allows.
            if self.initialise(frame).is_ok() {
                self.verdicts.iter_mut().for_each(|v| *v = None);
            }
        }
        self.output(frame)
    }
}

/// Slowest walk whose direction tells which way the person faces, m/s.
const FACING_SPEED_MPS: Real = 0.3;

/// Which way the person faces in the robot frame, rad, from a state's velocity over the ground (a
/// walker faces where they walk); `None` below [`FACING_SPEED_MPS`].
fn facing(x: &DVector<Real>) -> Option<Real> {
    let (wx, wy) = (x[2], x[3]);
    (wx.hypot(wy) >= FACING_SPEED_MPS).then(|| wy.atan2(wx))
}

/// One mode's prediction over `dt`: x' = G x + shift, P' = G P Gᵀ + Q (+ odometry and bias noise).
fn predict_mode(
    m: &mut Mode,
    g: &Matrix4<Real>,
    shift: &Vector4<Real>,
    dt: Real,
    odometry_var: Option<(Real, Real)>,
    bias_var: Real,
) {
    let (x, p, q) = (&mut m.x, &mut m.p, m.accel_psd);
    let n = x.len();
    let head = g * Vector4::new(x[0], x[1], x[2], x[3]) + shift;
    let range_sq = head[0] * head[0] + head[1] * head[1];
    for i in 0..4 {
        x[i] = head[i];
    }
    let pp = p.fixed_view::<4, 4>(0, 0).into_owned();
    let mut pp = g * pp * g.transpose();
    let (a, b, c) = (dt * dt * dt / 3.0, dt * dt / 2.0, dt);
    for k in 0..2 {
        pp[(k, k)] += q * a;
        pp[(k, k + 2)] += q * b;
        pp[(k + 2, k)] += q * b;
        pp[(k + 2, k + 2)] += q * c;
    }
    if let Some((sv, sw)) = odometry_var {
        // Odometry errors move the tag in the robot frame: a speed error shifts it, a yaw-rate
        // error turns it about the robot's centre by an arc proportional to its distance.
        let extra = (sv + sw * range_sq) * dt * dt;
        pp[(0, 0)] += extra;
        pp[(1, 1)] += extra;
    }
    p.fixed_view_mut::<4, 4>(0, 0).copy_from(&pp);
    for j in 4..n {
        let col = g * Vector4::new(p[(0, j)], p[(1, j)], p[(2, j)], p[(3, j)]);
        for i in 0..4 {
            p[(i, j)] = col[i];
            p[(j, i)] = col[i];
        }
        p[(j, j)] += bias_var;
    }
}

/// One mode's update with range `r` of the anchor at `a` (its bias state at `bias_index`, `bias`
/// the calibration's), range SD `sigma.0`, and `sigma.1` more when the range is longer than predicted
/// (an NLOS first path arrives late, never early): the verdict and the innovation's likelihood
/// N(ν; 0, S).
#[allow(clippy::too_many_arguments)]
fn update_mode(
    m: &mut Mode,
    ph: &mut DVector<Real>,
    a: &Point3,
    tag_height: Real,
    bias_index: Option<usize>,
    bias: Real,
    r: Real,
    (sigma, long_sd): (Real, Real),
    params: &EkfParams,
) -> (RangeVerdict, Real) {
    let (x, p) = (&mut m.x, &mut m.p);
    let n = x.len();
    let dz = tag_height - a.z;
    let (dx, dy) = (x[0] - a.x, x[1] - a.y);
    let d = (dx * dx + dy * dy + dz * dz).sqrt();
    let bias = bias_index.map_or(0.0, |b| x[b]) + bias;
    let (hx, hy) = if d > 0.0 {
        (dx / d, dy / d)
    } else {
        (0.0, 0.0)
    };
    // P Hᵀ: H has entries at x, y and the anchor's bias.
    for j in 0..n {
        ph[j] = p[(j, 0)] * hx + p[(j, 1)] * hy + bias_index.map_or(0.0, |b| p[(j, b)]);
    }
    let hph = ph[0] * hx + ph[1] * hy + bias_index.map_or(0.0, |b| ph[b]);
    let innovation = r - (d + bias);
    let late = if innovation > 0.0 {
        long_sd * long_sd
    } else {
        0.0
    };
    let s = hph + sigma * sigma + late;
    let z = innovation.abs() / s.sqrt();
    let likelihood = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI * s).sqrt();
    if !(z <= params.gate_sigma) {
        return (RangeVerdict::Rejected, likelihood);
    }
    let (s, verdict) = if params.huber_k > 0.0 && z > params.huber_k {
        (s * z / params.huber_k, RangeVerdict::DownWeighted)
    } else {
        (s, RangeVerdict::Accepted)
    };
    for j in 0..n {
        x[j] += ph[j] / s * innovation;
    }
    for r_ in 0..n {
        for c in 0..n {
            p[(r_, c)] -= ph[r_] * ph[c] / s;
        }
    }
    (verdict, likelihood)
}

impl Estimator for RangeEkf {
    fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
        let result = self.process(frame);
        if result.is_ok() {
            self.mark_frame();
        } else if self.history.is_some() {
            self.frame_steps.push(None);
        }
        result
    }

    fn odometry(&mut self, odometry: &Odometry) -> Result<(), LocalizeError> {
        odometry.validate()?;
        let dt = odometry.t1 - odometry.t0;
        self.twist = Some((
            Vector2::new(odometry.dx, odometry.dy) / dt,
            odometry.dyaw / dt,
        ));
        Ok(())
    }
}
