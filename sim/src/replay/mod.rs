//! `uwbsim replay`: the estimators run on ranges that were not simulated now: an uwbsim recording (to
//! re-estimate it, e.g. after changing an estimator), a user's CSV log, or the Hanyang dynamic dataset.
//!
//! A recording replays through exactly the estimators and calibration of its run (from its metadata),
//! so its error table is the run's own, digit for digit. Logs from hardware replay through the same
//! estimators on their anchor layout; the component-wise method is uncalibrated unless a calibration
//! file is given.

pub mod input;
mod log_report;
pub mod output;
pub mod recorded;

use nalgebra::Point3;
use uwb_localize::RangeBiasTable;
use uwb_localize::range_calibration::FitOptions;
use uwb_localize::registry::{self, Built, EstimatorSpec, Setup};
use uwb_localize::{
    AnchorLayout, Calibration, Estimate, LocalizeError, Odometry, RangeCalibration, RangeFrame,
    RangeSample,
};

pub use log_report::LogReport;
pub use output::ReplayRecorder;
pub use recorded::{RecordedRun, read_recorded};

use crate::record::RecordError;
use crate::run::{RunReport, UpdateResult};
use input::RangeLog;

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// An estimator name that does not exist, or named twice.
    #[error("estimators: {0}")]
    UnknownEstimator(String),
    /// The estimators refused the layout, or a frame.
    #[error("{source}: {0}", source = .1)]
    Localize(LocalizeError, String),
    /// Writing the replay's recording failed.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// A tag moving faster than this between frames is a gap in the track, not motion, m/s.
const MAX_TRACK_SPEED_M_S: f64 = 10.0;

/// Each range of `log` paired with the tag where it was at the range's own time: the frame's truth
/// moved on by the track's velocity from the neighbouring frames (frames without truth, or where the
/// track jumps, give none).
pub fn ranges_against_truth(log: &RangeLog) -> Vec<RangeSample> {
    let frames = &log.frames;
    let mut samples = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let Some(p) = f.truth_in_robot else { continue };
        let neighbour = |j: Option<usize>| {
            j.and_then(|j| frames.get(j))
                .and_then(|g| g.truth_in_robot.map(|q| (g.t_s, q)))
        };
        let velocity = match (neighbour(k.checked_sub(1)), neighbour(Some(k + 1))) {
            (Some((t0, p0)), Some((t1, p1))) if t1 > t0 && t1 - t0 < 1.0 => {
                let v = (p1 - p0) / (t1 - t0);
                (v.norm() <= MAX_TRACK_SPEED_M_S).then_some(v)
            }
            _ => None,
        };
        let Some(v) = velocity else { continue };
        for (anchor, r) in f.ranges.iter().enumerate() {
            if let Some(range) = *r {
                let t = f.times.get(anchor).copied().unwrap_or(f.t_s);
                samples.push(RangeSample {
                    anchor,
                    tag: p + v * (t - f.t_s),
                    range,
                    levels: f.levels.get(anchor).copied().flatten(),
                });
            }
        }
    }
    samples
}

/// Fits a per-anchor range calibration from a log's ranges against its truth. Each range is paired
/// with the tag where it was at the range's own time: the frame's truth moved on by the track's
/// velocity from the neighbouring frames. With `level_bias` (the chip's range bias against the
/// first-path level) it is removed by each range's level before the fit, and kept in the calibration.
pub fn fit_range_calibration(
    log: &RangeLog,
    level_bias: Option<RangeBiasTable>,
    gap_bias: bool,
) -> Result<RangeCalibration, ReplayError> {
    let fail = |e: LocalizeError| ReplayError::Localize(e, log.source.clone());
    let layout = AnchorLayout::new(log.anchors.clone()).map_err(fail)?;
    let samples = ranges_against_truth(log);
    if samples.is_empty() {
        return Err(fail(LocalizeError::InvalidParameter {
            name: "range calibration",
            reason: "the log has no ranges with a truth position to fit against".into(),
        }));
    }
    RangeCalibration::fit(
        &layout,
        &samples,
        &FitOptions {
            level_bias,
            gap_bias,
            ..FitOptions::default()
        },
        log.source.clone(),
    )
    .map_err(fail)
}

/// The specs called `names` among `available` (all of them when `names` is empty), else built-ins.
pub fn select_estimators(
    available: &[EstimatorSpec],
    names: &[String],
) -> Result<Vec<EstimatorSpec>, ReplayError> {
    crate::run::select_specs(available, names).map_err(ReplayError::UnknownEstimator)
}

/// Every estimate of every frame ([frame][method]) by the estimators `specs`: causal ones frame by
/// frame, offline ones over the whole log.
fn estimate_all(
    specs: &[EstimatorSpec],
    setup: &Setup<'_>,
    frames: &[RangeFrame],
    odometry: &[Option<Odometry>],
    source: &str,
) -> Result<Vec<Vec<Option<Estimate>>>, ReplayError> {
    let fail = |e: LocalizeError| ReplayError::Localize(e, source.to_string());
    registry::check_specs(specs).map_err(fail)?;
    let mut out = vec![vec![None; specs.len()]; frames.len()];
    for (m, spec) in specs.iter().enumerate() {
        match registry::build(spec, setup).map_err(fail)? {
            Built::Causal(mut e) => {
                for (k, frame) in frames.iter().enumerate() {
                    if let Some(Some(o)) = odometry.get(k) {
                        e.odometry(o).map_err(fail)?;
                    }
                    out[k][m] = e.estimate(frame).ok();
                }
            }
            Built::Offline(mut s) => {
                let results = s.smooth(frames, odometry).map_err(fail)?;
                for (k, r) in results.into_iter().enumerate() {
                    out[k][m] = r.ok();
                }
            }
        }
    }
    Ok(out)
}

fn names(specs: &[EstimatorSpec]) -> Vec<String> {
    specs.iter().map(|s| s.name.clone()).collect()
}

/// Re-estimates a recording: the same table as the run's when its own estimators are selected.
pub fn replay_recorded(
    run: &RecordedRun,
    specs: &[EstimatorSpec],
    mut out: Option<&mut ReplayRecorder>,
) -> Result<RunReport, ReplayError> {
    let frames: Vec<RangeFrame> = run
        .updates
        .iter()
        .map(|u| {
            RangeFrame::new(u.t_s, u.links.iter().map(|l| l.range_m).collect())
                .with_times(u.links.iter().map(|l| l.t).collect())
                .with_levels(u.links.iter().map(|l| l.levels).collect())
        })
        .collect();
    let odometry: Vec<Option<Odometry>> = run.updates.iter().map(|u| u.odometry).collect();
    let estimates = estimate_all(
        specs,
        &Setup {
            layout: &run.layout,
            tag_height: run.tag_height_m,
            calibration: &run.calibration,
            range_calibration: run.range_calibration.as_ref(),
        },
        &frames,
        &odometry,
        &run.world_file,
    )?;
    let mut report = RunReport::for_methods(names(specs));
    let mut update = UpdateResult {
        t: 0.0,
        truth_in_robot: Point3::origin(),
        classes: Vec::new(),
        estimates: Vec::new(),
        covariances: Vec::new(),
        odometry: None,
        following: None,
    };
    for (u, estimates) in run.updates.iter().zip(estimates) {
        for l in &u.links {
            report.add_link(l);
        }
        update.estimates = estimates.iter().map(|e| e.map(|e| e.position)).collect();
        update.covariances = estimates
            .iter()
            .map(|e| e.and_then(|e| e.covariance))
            .collect();
        update.t = u.t_s;
        update.truth_in_robot = u.truth_in_robot;
        update.classes = u.links.iter().map(|l| l.class).collect();
        update.odometry = u.odometry;
        report.add_update(&update);
        if let Some(out) = out.as_deref_mut() {
            out.frame(&update, Some(u.truth_in_robot))?;
        }
    }
    Ok(report)
}

/// The estimates of `specs` on every frame of a log: `[frame][estimator]`.
pub fn estimate_log(
    log: &RangeLog,
    specs: &[EstimatorSpec],
    calibration: &Calibration,
    range_calibration: Option<&RangeCalibration>,
) -> Result<Vec<Vec<Option<Estimate>>>, ReplayError> {
    let layout = AnchorLayout::new(log.anchors.clone())
        .map_err(|e| ReplayError::Localize(e, log.source.clone()))?;
    let frames: Vec<RangeFrame> = log.frames.iter().map(|f| f.range_frame()).collect();
    estimate_all(
        specs,
        &Setup {
            layout: &layout,
            tag_height: log.tag_height_m,
            calibration,
            range_calibration,
        },
        &frames,
        &[],
        &log.source,
    )
}

/// Runs the estimators `specs` on a log.
pub fn replay_log(
    log: &RangeLog,
    specs: &[EstimatorSpec],
    calibration: Calibration,
    range_calibration: Option<RangeCalibration>,
    mut out: Option<&mut ReplayRecorder>,
) -> Result<LogReport, ReplayError> {
    let estimates = estimate_log(log, specs, &calibration, range_calibration.as_ref())?;
    let mut report = LogReport::new(names(specs));
    let mut update = UpdateResult {
        t: 0.0,
        truth_in_robot: Point3::origin(),
        classes: Vec::new(),
        estimates: Vec::new(),
        covariances: Vec::new(),
        odometry: None,
        following: None,
    };
    for (f, estimates) in log.frames.iter().zip(estimates) {
        update.estimates = estimates.iter().map(|e| e.map(|e| e.position)).collect();
        update.covariances = estimates
            .iter()
            .map(|e| e.and_then(|e| e.covariance))
            .collect();
        update.t = f.t_s;
        update.truth_in_robot = f.truth_in_robot.unwrap_or_else(Point3::origin);
        report.add(&update.estimates, f.truth_in_robot);
        if let Some(out) = out.as_deref_mut() {
            out.frame(&update, f.truth_in_robot)?;
        }
    }
    Ok(report)
}
