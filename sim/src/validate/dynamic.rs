//! Sim-to-real at the position level: a Hanyang dynamic case's walk simulated in
//! `worlds/validation/hanyang_dynamic.toml` (its anchors, its RTK track replayed as the tag's path),
//! and the position errors of the same estimators on the simulated and on the real ranges compared per
//! band of the tag's horizontal distance from the array's centre: median and p95 of the horizontal
//! error. This tells whether an estimator study in uwbsim predicts what the hardware does.
//!
//! Both sides run without a range calibration and without the component-wise method's initial bias
//! calibration; the real side's truth is the track interpolated at each frame (see
//! [`crate::replay::input::hanyang`]), the simulated side's the tag's true position at each update.
//!
//! The `dw1000` preset's antenna-delay offset was fitted on the static data set's devices, not on
//! these; a case of the same devices (another trajectory or condition) can stand in for the
//! antenna-delay calibration a user makes: the offset is moved by the difference between that case's
//! real and simulated median range error, and the compared case is left out of the fit.

use std::path::{Path, PathBuf};

use nalgebra::{Point2, Point3};
use uwb_localize::Calibration;
use uwb_localize::registry::EstimatorSpec;

use super::DataError;
use crate::replay::input::hanyang::read_hanyang;
use crate::run::report::ErrorSummary;
use crate::run::{Observer, Simulation, UpdateResult};
use crate::scenario::Scenario;
use crate::world::World;
use crate::world::recorded_path::RecordedPath;
use crate::world::trajectory::PathConfig;

/// Width of the distance bands, m.
pub const BAND_M: f64 = 10.0;
/// The estimators compared: plain LS (the goal's) and the tracking filter.
pub const METHODS: [&str; 2] = ["ls", "ekf"];
/// The world the walk is simulated in, relative to the repository.
pub const WORLD: &str = "worlds/validation/hanyang_dynamic.toml";
/// Its text, built in (its own path to the walk is replaced by the case's).
const WORLD_TEXT: &str = include_str!("../../../worlds/validation/hanyang_dynamic.toml");

/// One band's errors, real and simulated, per method.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Lower edge, m (the band is [lo, lo + BAND_M)).
    pub lo_m: f64,
    /// Per method: the real ranges' error summary.
    pub real: Vec<Option<ErrorSummary>>,
    /// Per method: the simulated ranges' error summary (all seeds pooled).
    pub simulated: Vec<Option<ErrorSummary>>,
}

/// The antenna-delay offset fitted on another case of the same devices.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOutOffset {
    /// The case it was fitted on.
    pub case: PathBuf,
    /// That case's median range error against its track, m.
    pub real_median_m: f64,
    /// The same of its walk simulated with the preset, m.
    pub simulated_median_m: f64,
    /// The preset's offset, m.
    pub preset_m: f64,
    /// The offset the compared case is simulated with, m.
    pub offset_m: f64,
}

/// A case compared.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicComparison {
    /// The case folder.
    pub case: PathBuf,
    /// Simulated runs (seeds 1…).
    pub seeds: u64,
    /// Seconds of walk simulated per run.
    pub duration_s: f64,
    /// The methods, in the order of each band's lists.
    pub methods: Vec<String>,
    /// Bands with data on either side, ascending.
    pub bands: Vec<Band>,
    /// The offset held out, when it was fitted on another case.
    pub offset: Option<HeldOutOffset>,
    /// Exchanges each simulated range is the mean of (the world's `[ranging] average_of`).
    pub average_of: usize,
}

/// Every simulated range's error (range − true range), m.
#[derive(Debug, Default)]
struct RangeErrors(Vec<f64>);

impl Observer for RangeErrors {
    fn link(&mut self, link: &crate::channel::LinkOutcome, _: &crate::channel::LinkPoses) {
        if let Some(r) = link.range_m {
            self.0.push(r - link.true_range_m);
        }
    }

    fn update(&mut self, _: &UpdateResult, _: &World) {}
}

/// Errors by band: `[band][method]` → horizontal errors, m.
#[derive(Debug, Default)]
struct Banded {
    centre: Point2<f64>,
    errors: Vec<Vec<Vec<f64>>>,
}

impl Banded {
    fn add(&mut self, truth: &Point3<f64>, estimates: impl Iterator<Item = Option<Point3<f64>>>) {
        let band = ((truth.xy() - self.centre).norm() / BAND_M).floor() as usize;
        if self.errors.len() <= band {
            self.errors
                .resize(band + 1, vec![Vec::new(); METHODS.len()]);
        }
        for (m, e) in estimates.enumerate() {
            if let Some(p) = e {
                self.errors[band][m].push((p.xy() - truth.xy()).norm());
            }
        }
    }
}

impl Observer for Banded {
    fn link(&mut self, _: &crate::channel::LinkOutcome, _: &crate::channel::LinkPoses) {}

    fn update(&mut self, u: &UpdateResult, _: &World) {
        self.add(&u.truth_in_robot, u.estimates.iter().copied());
    }
}

fn specs() -> Vec<EstimatorSpec> {
    METHODS.iter().map(|m| EstimatorSpec::named(m)).collect()
}

/// The walk of the case in `case_dir` (its anchors and track) in [`WORLD`], with the antenna-delay
/// offset `offset_m` instead of the preset's when given.
fn scenario_of(
    case_dir: &Path,
    anchors: &[Point3<f64>],
    offset_m: Option<f64>,
) -> Result<Scenario, DataError> {
    let track = case_dir.join("trajectory.csv");
    let path = RecordedPath::read(&track).map_err(DataError::Simulation)?;
    let mut config: crate::scenario::ScenarioConfig =
        toml::from_str(WORLD_TEXT).map_err(|e| DataError::Simulation(format!("{WORLD}: {e}")))?;
    config.robot.anchors = anchors.iter().map(|a| [a.x, a.y, a.z]).collect();
    config.robot.anchor_yaw_deg = None;
    config.person.path = PathConfig::Recorded {
        file: std::path::absolute(&track)
            .unwrap_or(track.clone())
            .display()
            .to_string(),
    };
    config.duration_s = path.duration_s();
    if let Some(offset) = offset_m {
        let mut pair_error = config.channel.resolve().pair_error;
        pair_error.common_bias_m = offset;
        config.channel.pair_error = Some(pair_error);
    }
    Scenario::from_config(config, Path::new(WORLD))
        .map_err(|e| DataError::Simulation(e.to_string()))
}

/// The offset fitted on the case in `other`: the preset's, moved by that case's real median range
/// error less its simulated one (`seeds` runs of its walk).
fn offset_from(other: &Path, seeds: u64) -> Result<HeldOutOffset, DataError> {
    let log = read_hanyang(other).map_err(|e| DataError::Simulation(e.to_string()))?;
    let mut real: Vec<f64> = crate::replay::ranges_against_truth(&log)
        .iter()
        .map(|s| s.range - (s.tag - log.anchors[s.anchor]).norm())
        .collect();
    let scenario = scenario_of(other, &log.anchors, None)?;
    let mut simulated = RangeErrors::default();
    for seed in 1..=seeds {
        let mut sim = Simulation::with_estimators(&scenario, seed, &[EstimatorSpec::named("ls")])
            .map_err(|e| DataError::Simulation(e.to_string()))?;
        sim.run(scenario.config.duration_s, &mut simulated);
    }
    let median = |v: &mut Vec<f64>, what: &str| {
        uwb_localize::math::median(v).ok_or_else(|| {
            DataError::Simulation(format!(
                "{}: no {what} ranges to fit the offset on",
                other.display()
            ))
        })
    };
    let real_median_m = median(&mut real, "real")?;
    let simulated_median_m = median(&mut simulated.0, "simulated")?;
    let preset_m = scenario.config.channel.resolve().pair_error.common_bias_m;
    Ok(HeldOutOffset {
        case: other.to_path_buf(),
        real_median_m,
        simulated_median_m,
        preset_m,
        offset_m: preset_m + real_median_m - simulated_median_m,
    })
}

/// Compares the case in `case_dir` (a Hanyang `Dynamic_measurements/<condition>/<trajectory>/<case>`
/// folder) with `seeds` simulated runs of its walk in [`WORLD`] (with the case's anchors and track);
/// with `offset_case`, the antenna-delay offset is fitted on that other case of the same devices.
pub fn compare_dynamic(
    case_dir: &Path,
    seeds: u64,
    offset_case: Option<&Path>,
) -> Result<DynamicComparison, DataError> {
    let log = read_hanyang(case_dir).map_err(|e| DataError::Simulation(e.to_string()))?;
    let anchors: Vec<Point3<f64>> = log.anchors.clone();
    let centre = anchors.iter().fold(Point2::origin(), |c, a| {
        c + a.xy().coords / anchors.len() as f64
    });

    // The real ranges.
    let specs = specs();
    let estimates = crate::replay::estimate_log(&log, &specs, &Calibration::none(), None)
        .map_err(|e| DataError::Simulation(e.to_string()))?;
    let mut real = Banded {
        centre,
        ..Default::default()
    };
    for (frame, estimates) in log.frames.iter().zip(&estimates) {
        if let Some(truth) = frame.truth_in_robot {
            real.add(&truth, estimates.iter().map(|e| e.map(|e| e.position)));
        }
    }

    // The walk simulated.
    let same = |o: &Path| match (o.canonicalize(), case_dir.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => o == case_dir,
    };
    if let Some(o) = offset_case.filter(|o| same(o)) {
        return Err(DataError::Simulation(format!(
            "{}: the offset is fitted on another case than the one compared (a fit judged on its own data says nothing)",
            o.display()
        )));
    }
    let offset = offset_case.map(|o| offset_from(o, seeds)).transpose()?;
    let scenario = scenario_of(case_dir, &anchors, offset.as_ref().map(|o| o.offset_m))?;
    let mut simulated = Banded {
        centre,
        ..Default::default()
    };
    for seed in 1..=seeds {
        let mut sim = Simulation::with_estimators(&scenario, seed, &specs)
            .map_err(|e| DataError::Simulation(e.to_string()))?;
        sim.run(scenario.config.duration_s, &mut simulated);
    }

    let n = real.errors.len().max(simulated.errors.len());
    let summary = |b: &mut Banded, band: usize, m: usize| {
        b.errors
            .get_mut(band)
            .and_then(|e| ErrorSummary::of(&mut e[m]))
    };
    let bands = (0..n)
        .map(|band| Band {
            lo_m: band as f64 * BAND_M,
            real: (0..METHODS.len())
                .map(|m| summary(&mut real, band, m))
                .collect(),
            simulated: (0..METHODS.len())
                .map(|m| summary(&mut simulated, band, m))
                .collect(),
        })
        .filter(|b| b.real.iter().chain(&b.simulated).any(Option::is_some))
        .collect();
    Ok(DynamicComparison {
        case: case_dir.to_path_buf(),
        seeds,
        duration_s: scenario.config.duration_s,
        methods: METHODS.iter().map(|m| m.to_string()).collect(),
        bands,
        offset,
        average_of: scenario.config.ranging.average_of,
    })
}

impl DynamicComparison {
    /// The comparison as a Markdown table: per band and method, real and simulated median and p95,
    /// and simulated over real.
    pub fn markdown(&self) -> String {
        let mut out = String::from(
            "| band | method | real n | real median m | sim median m | sim/real | real p95 m | sim p95 m | sim/real |\n|---|---|---|---|---|---|---|---|---|\n",
        );
        let cell = |s: Option<ErrorSummary>, f: fn(&ErrorSummary) -> f64| {
            s.map_or("–".to_string(), |s| format!("{:.3}", f(&s)))
        };
        let ratio = |a: Option<ErrorSummary>,
                     b: Option<ErrorSummary>,
                     f: fn(&ErrorSummary) -> f64| match (a, b) {
            (Some(sim), Some(real)) => format!("{:.2}", f(&sim) / f(&real)),
            _ => "–".to_string(),
        };
        for b in &self.bands {
            for (m, method) in self.methods.iter().enumerate() {
                let (r, s) = (b.real[m], b.simulated[m]);
                let median: fn(&ErrorSummary) -> f64 = |s| s.p50_m;
                let p95: fn(&ErrorSummary) -> f64 = |s| s.p95_m;
                out += &format!(
                    "| {:.0}–{:.0} m | {method} | {} | {} | {} | {} | {} | {} | {} |\n",
                    b.lo_m,
                    b.lo_m + BAND_M,
                    r.map_or(0, |s| s.n),
                    cell(r, median),
                    cell(s, median),
                    ratio(s, r, median),
                    cell(r, p95),
                    cell(s, p95),
                    ratio(s, r, p95),
                );
            }
        }
        out
    }
}
