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
//! Ranges are processed in the order of their exchange times, each after a prediction to its time, so
//! the motion between the exchanges of one cycle is not smeared into one instant. The filter starts
//! (and starts again when half of its recent ranges were rejected, or a long gap) from the [`NonlinearLs`] fix of a
//! frame. With [`RangeEkf::recording`] it keeps every step for the Rauch–Tung–Striebel smoother.

mod params;
mod smoother;

pub use params::EkfParams;
pub use smoother::{RtsSmoother, Smoother};

use nalgebra::{DMatrix, DVector, Matrix4, Vector2, Vector4};

use crate::math::{Matrix2, Point3, Real};
use crate::nlls::{NllsParams, NonlinearLs};
use crate::range_calibration::RangeCorrection;
use crate::{AnchorLayout, Estimate, Estimator, LocalizeError, Odometry, RangeFrame};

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

/// The constant-velocity range EKF (see the module documentation).
#[derive(Debug, Clone)]
pub struct RangeEkf {
    layout: AnchorLayout,
    tag_height: Real,
    params: EkfParams,
    start: NonlinearLs,
    /// State and covariance; `None` until the first fix.
    state: Option<(DVector<Real>, DMatrix<Real>)>,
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
        })
    }

    /// The same filter removing each range's bias ([`crate::range_calibration`]) at the predicted tag
    /// position before its update (and in the fixes it starts from).
    pub fn with_correction(mut self, correction: RangeCorrection) -> Self {
        self.start = self.start.with_correction(correction.clone());
        self.correction = Some(correction);
        self
    }

    /// The same filter keeping every step, for [`RtsSmoother`].
    pub(crate) fn recording(mut self) -> Self {
        self.history = Some(Vec::new());
        self
    }

    /// The parameters.
    pub fn params(&self) -> &EkfParams {
        &self.params
    }

    /// What became of each range of the last frame (`None`: no range, or the filter (re)started on it).
    pub fn verdicts(&self) -> &[Option<RangeVerdict>] {
        &self.verdicts
    }

    /// The range biases the filter holds (zeros without bias states), m.
    pub fn biases(&self) -> Vec<Real> {
        match (&self.state, self.params.bias_states) {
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
        self.state = Some((x, p));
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
        let (g, shift) = self.transition(dt);
        let q = self.params.accel_psd;
        let odometry_var = self.twist.map(|_| {
            let (sv, sw) = (
                self.params.odometry_speed_sd,
                self.params.odometry_yaw_rate_sd,
            );
            (sv * sv, sw * sw)
        });
        let bias_var = self.params.bias_walk * self.params.bias_walk * dt;
        let recording = self.history.is_some();
        let Some((x, p)) = self.state.as_mut() else {
            return;
        };
        let n = x.len();
        // (p, w) block: x' = G x + shift.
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
        if recording {
            let mut full = DMatrix::identity(n, n);
            full.view_mut((0, 0), (4, 4)).copy_from(&g);
            let predicted = (x.clone(), p.clone());
            if let Some(h) = self.history.as_mut() {
                h.push(Step {
                    transition: Some(full),
                    predicted: predicted.clone(),
                    filtered: predicted,
                });
            }
        }
        self.t = t;
    }

    /// Updates with anchor `i`'s range `r`; the verdict.
    fn update(&mut self, i: usize, r: Real, gap_db: Option<Real>) -> RangeVerdict {
        let params = self.params;
        let a = self.layout.anchors()[i];
        let dz = self.tag_height - a.z;
        let bias_index = params.bias_states.then_some(4 + i);
        let Some((x, p)) = self.state.as_mut() else {
            return RangeVerdict::Rejected;
        };
        let n = x.len();
        let (dx, dy) = (x[0] - a.x, x[1] - a.y);
        let d = (dx * dx + dy * dy + dz * dz).sqrt();
        let bias = bias_index.map_or(0.0, |b| x[b])
            + self.correction.as_ref().map_or(0.0, |c| {
                c.bias(i, &Point3::new(x[0], x[1], self.tag_height))
            });
        let (hx, hy) = if d > 0.0 {
            (dx / d, dy / d)
        } else {
            (0.0, 0.0)
        };
        // P Hᵀ: H has entries at x, y and the anchor's bias.
        let ph = &mut self.scratch_ph;
        for j in 0..n {
            ph[j] = p[(j, 0)] * hx + p[(j, 1)] * hy + bias_index.map_or(0.0, |b| p[(j, b)]);
        }
        let hph = ph[0] * hx + ph[1] * hy + bias_index.map_or(0.0, |b| ph[b]);
        let nlos = gap_db.map_or(1.0, |g| {
            1.0 + (g - params.nlos_gap_db).max(0.0) / params.nlos_scale_db
        });
        let sigma = params.range_sd_m * nlos;
        let s = hph + sigma * sigma;
        let innovation = r - (d + bias);
        let z = innovation.abs() / s.sqrt();
        if !(z <= params.gate_sigma) {
            return RangeVerdict::Rejected;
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
        if let Some(h) = self.history.as_mut()
            && let Some(last) = h.last_mut()
        {
            last.filtered = (x.clone(), p.clone());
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
        let Some((x, p)) = &self.state else {
            return Err(LocalizeError::TooFewRanges {
                available: frame.present(),
                needed: 3,
            });
        };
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
            let verdict = self.update(i, r, frame.levels_of(i).map(|l| l.gap_db()));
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
