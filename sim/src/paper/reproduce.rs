//! One seeded run of the paper's simulation, and the average over many.

use nalgebra::{Point3, Vector2};
use uwb_localize::range_calibration::FitOptions;
use uwb_localize::{
    AnchorLayout, Calibration, CalibrationPoint, ComponentWise, EkfParams, Estimator, LeastSquares,
    LocalizeError, ModifiedHyperbolic, NllsParams, NonlinearLs, RangeCalibration, RangeEkf,
    RangeFrame, RangeSample, ResidualWeighted,
};

use super::{GaussianRangeChannel, ReferencePath};

/// Why the paper's simulation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PaperError {
    /// An estimator or the calibration refused its input.
    #[error(transparent)]
    Localize(#[from] LocalizeError),
    /// Zero runs, or zero estimates per path, were asked for.
    #[error("nothing to summarise: {0}")]
    Empty(&'static str),
}
use crate::rng::{SimRng, stream_rng};
use crate::scenario::robot::PAPER_ANCHORS;
use crate::stats::ErrorStats;

/// Everything the paper fixes about its simulation (Sec. 3.1.1 and Reading note 5).
#[derive(Debug, Clone)]
pub struct PaperSetup {
    /// Anchors of Fig. 6: 0.502 m × 0.510 m rectangle, 0.594 m high.
    pub layout: AnchorLayout,
    /// Tag height, metres: equal to the anchors' (0.594 m), so ranges are already in the plane.
    pub tag_height: f64,
    /// Range errors of Table 1.
    pub channel: GaussianRangeChannel,
    /// Distance of the calibration points from the robot centre, metres (1 m).
    pub calibration_distance: f64,
    /// Directions of the calibration points, degrees (0°, 90°, 180°, 270°).
    pub calibration_directions_deg: Vec<f64>,
    /// Samples per calibration point: "collected for a minute"; at the 10 Hz rate of the paths
    /// (2000 samples over the 200 s square lap) that is 600.
    pub calibration_samples: usize,
    /// Estimates per path (2000).
    pub estimates_per_path: usize,
    /// Tag speed along the path, m/s (0.1).
    pub speed: f64,
    /// Parameters of the EKF beyond the paper (default: the documented defaults).
    pub ekf: EkfParams,
}

impl PaperSetup {
    /// The paper's setup.
    pub fn paper() -> Result<Self, LocalizeError> {
        Ok(Self {
            layout: AnchorLayout::new(
                PAPER_ANCHORS
                    .iter()
                    .map(|a| Point3::new(a[0], a[1], a[2]))
                    .collect(),
            )?,
            // The tag at the anchors' height (Sec. 3.1.1).
            tag_height: PAPER_ANCHORS[0][2],
            channel: GaussianRangeChannel::table1(),
            calibration_distance: 1.0,
            calibration_directions_deg: vec![0.0, 90.0, 180.0, 270.0],
            calibration_samples: 600,
            estimates_per_path: 2000,
            speed: 0.1,
            ekf: EkfParams::default(),
        })
    }

    fn tag_at(&self, xy: Vector2<f64>) -> Point3<f64> {
        Point3::new(xy.x, xy.y, self.tag_height)
    }

    /// Fills `frame` with simulated ranges for the tag at `xy` (anchor plane) at time `t`; `true_ranges`
    /// is scratch space. Buffers are reused so the per-frame loop does not allocate.
    pub fn measure(
        &self,
        t: f64,
        xy: Vector2<f64>,
        rng: &mut SimRng,
        true_ranges: &mut Vec<f64>,
        frame: &mut RangeFrame,
    ) {
        let tag = self.tag_at(xy);
        true_ranges.clear();
        true_ranges.extend(self.layout.anchors().iter().map(|a| (tag - a).norm()));
        frame.t = t;
        self.channel.measure(true_ranges, rng, &mut frame.ranges);
    }

    /// The initial calibration of Sec. 2.3.1 with the simulated channel: LS samples at each calibration
    /// point, averaged, then Eq. (10); and from the same ranges the per-anchor range calibration the
    /// estimators beyond the paper use (four bearings at one distance: it sees each anchor's constant
    /// bias, which is all Table 1's channel has).
    pub fn calibrate(
        &self,
        rng: &mut SimRng,
    ) -> Result<(Calibration, RangeCalibration), LocalizeError> {
        let mut ls = LeastSquares::planar(self.layout.clone(), self.tag_height)?;
        let mut scratch = Vec::new();
        let mut samples = Vec::new();
        let mut points = Vec::with_capacity(self.calibration_directions_deg.len());
        for &deg in &self.calibration_directions_deg {
            let truth = Vector2::new(deg.to_radians().cos(), deg.to_radians().sin())
                * self.calibration_distance;
            let frames: Vec<RangeFrame> = (0..self.calibration_samples)
                .map(|k| {
                    let mut frame = RangeFrame::default();
                    self.measure(k as f64 / 10.0, truth, rng, &mut scratch, &mut frame);
                    frame
                })
                .collect();
            let tag = self.tag_at(truth);
            for f in &frames {
                for (anchor, r) in f.ranges.iter().enumerate() {
                    if let Some(range) = *r {
                        samples.push(RangeSample {
                            anchor,
                            tag,
                            range,
                            levels: None,
                        });
                    }
                }
            }
            points.push(CalibrationPoint::collect(&mut ls, truth, &frames)?);
        }
        let ranges = RangeCalibration::fit(
            &self.layout,
            &samples,
            &FitOptions::default(),
            "the paper's calibration points",
        )?;
        Ok((Calibration::from_points(points)?, ranges))
    }
}

/// Error statistics (metres) of every output the paper tabulates, for one path.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MethodStats {
    /// T̃: least squares.
    pub ls: ErrorStats,
    /// T̃^C: after initial calibration.
    pub calibrated: ErrorStats,
    /// T̃^R: after radial correction.
    pub radial: ErrorStats,
    /// T̃^F: after the ICF, the proposed method.
    pub proposed: ErrorStats,
    /// RWLS.
    pub rwls: ErrorStats,
    /// M-HB.
    pub mhb: ErrorStats,
    /// Beyond the paper: nonlinear least squares.
    pub nlls: ErrorStats,
    /// Beyond the paper: the range EKF.
    pub ekf: ErrorStats,
}

impl MethodStats {
    /// Field-by-field average over runs.
    fn average(runs: &[MethodStats]) -> Option<Self> {
        let field = |f: fn(&MethodStats) -> ErrorStats| {
            ErrorStats::average(&runs.iter().map(f).collect::<Vec<_>>())
        };
        Some(Self {
            ls: field(|m| m.ls)?,
            calibrated: field(|m| m.calibrated)?,
            radial: field(|m| m.radial)?,
            proposed: field(|m| m.proposed)?,
            rwls: field(|m| m.rwls)?,
            mhb: field(|m| m.mhb)?,
            nlls: field(|m| m.nlls)?,
            ekf: field(|m| m.ekf)?,
        })
    }
}

/// Random stream of the calibration of a run on `path`, and of the path's own ranges.
fn streams(path: ReferencePath) -> (u64, u64) {
    match path {
        ReferencePath::Square => (0, 1),
        ReferencePath::Circle => (2, 3),
    }
}

/// The six outputs of the paper's tables for one frame and the two estimators beyond it, as errors
/// against the truth (metres), in the order ls, calibrated, radial, proposed, rwls, mhb, nlls, ekf.
pub type FrameErrors = [f64; 8];

/// The whole per-frame pipeline of the paper's comparison: simulated ranges in, every method's error out.
#[derive(Debug, Clone)]
pub struct Pipeline<'a> {
    setup: &'a PaperSetup,
    proposed: ComponentWise,
    rwls: ResidualWeighted,
    mhb: ModifiedHyperbolic,
    nlls: NonlinearLs,
    ekf: RangeEkf,
    true_ranges: Vec<f64>,
    frame: RangeFrame,
}

impl<'a> Pipeline<'a> {
    /// The estimators of the comparison, the proposed method with `calibration`, the estimators beyond
    /// the paper with `ranges`.
    pub fn new(
        setup: &'a PaperSetup,
        calibration: Calibration,
        ranges: &RangeCalibration,
    ) -> Result<Self, LocalizeError> {
        let correction = ranges.for_layout(&setup.layout)?;
        Ok(Self {
            setup,
            proposed: ComponentWise::new(setup.layout.clone(), setup.tag_height, calibration)?,
            rwls: ResidualWeighted::new(setup.layout.clone(), setup.tag_height)?,
            mhb: ModifiedHyperbolic::paper(setup.layout.clone(), setup.tag_height)?,
            nlls: NonlinearLs::planar(
                setup.layout.clone(),
                setup.tag_height,
                NllsParams::default(),
            )?
            .with_correction(correction.clone()),
            ekf: RangeEkf::new(setup.layout.clone(), setup.tag_height, setup.ekf)?
                .with_correction(correction),
            true_ranges: Vec::with_capacity(setup.layout.len()),
            frame: RangeFrame::default(),
        })
    }

    /// One frame: four noisy ranges for the tag at `truth` (anchor plane, metres), every method's error.
    pub fn step(
        &mut self,
        t: f64,
        truth: Vector2<f64>,
        rng: &mut SimRng,
    ) -> Result<FrameErrors, LocalizeError> {
        self.setup
            .measure(t, truth, rng, &mut self.true_ranges, &mut self.frame);
        let frame = &self.frame;
        let stages = self.proposed.stages(frame)?;
        let planar_error = |p: Point3<f64>| (p.xy().coords - truth).norm();
        Ok([
            (stages.ls - truth).norm(),
            (stages.calibrated - truth).norm(),
            (stages.radial - truth).norm(),
            (stages.filtered - truth).norm(),
            planar_error(self.rwls.estimate(frame)?.position),
            planar_error(self.mhb.estimate(frame)?.position),
            planar_error(self.nlls.estimate(frame)?.position),
            planar_error(self.ekf.estimate(frame)?.position),
        ])
    }
}

/// One run: calibrate, walk the path once, and summarise every method's errors against the true path.
pub fn run_path(
    setup: &PaperSetup,
    path: ReferencePath,
    seed: u64,
    run: u64,
) -> Result<MethodStats, PaperError> {
    let (calibration_stream, path_stream) = streams(path);
    let (calibration, ranges) = setup.calibrate(&mut stream_rng(seed, run, calibration_stream))?;
    let mut rng = stream_rng(seed, run, path_stream);
    let mut pipeline = Pipeline::new(setup, calibration, &ranges)?;

    let n = setup.estimates_per_path;
    let mut errors: [Vec<f64>; 8] = std::array::from_fn(|_| Vec::with_capacity(n));
    for (t, truth) in path.samples(n, setup.speed) {
        for (list, e) in errors.iter_mut().zip(pipeline.step(t, truth, &mut rng)?) {
            list.push(e);
        }
    }
    let stats = |v: &[f64]| ErrorStats::of(v).ok_or(PaperError::Empty("zero estimates per path"));
    Ok(MethodStats {
        ls: stats(&errors[0])?,
        calibrated: stats(&errors[1])?,
        radial: stats(&errors[2])?,
        proposed: stats(&errors[3])?,
        rwls: stats(&errors[4])?,
        mhb: stats(&errors[5])?,
        nlls: stats(&errors[6])?,
        ekf: stats(&errors[7])?,
    })
}

/// The reproduction of Tables 2–5: every figure averaged over `seeds` runs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Reproduction {
    /// The square path (Tables 2 and 4).
    pub square: MethodStats,
    /// The circular path (Tables 3 and 5).
    pub circle: MethodStats,
}

/// Runs `runs` seeded runs of both paths (run indices 0..runs under `seed`) and averages them.
pub fn reproduce(setup: &PaperSetup, seed: u64, runs: u64) -> Result<Reproduction, PaperError> {
    let average = |path| -> Result<MethodStats, PaperError> {
        let per_run = (0..runs)
            .map(|run| run_path(setup, path, seed, run))
            .collect::<Result<Vec<_>, _>>()?;
        MethodStats::average(&per_run).ok_or(PaperError::Empty("zero runs"))
    };
    Ok(Reproduction {
        square: average(ReferencePath::Square)?,
        circle: average(ReferencePath::Circle)?,
    })
}
