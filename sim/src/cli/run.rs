//! `uwbsim run`: simulate a world, record it to MCAP, print each estimator's error table.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;

use crate::channel::materials::MaterialTable;
use crate::channel::{LinkOutcome, LinkPoses};
use crate::follow::metrics::FollowingSummary;
use crate::record::{Recorder, RecordingInfo};
use crate::run::{
    CirCsv, MeasurementCsv, Observer, RunProgress, RunReport, Simulation, UpdateResult,
};
use crate::scenario::Scenario;
use crate::world::World;

/// The bundled default world, so `uwbsim run` works from any directory.
const DEFAULT_WORLD: &str = include_str!("../../../worlds/hall_follow.toml");
const DEFAULT_WORLD_NAME: &str = "worlds/hall_follow.toml";

/// Options of `uwbsim run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML). Without it, the bundled `worlds/hall_follow.toml` runs.
    pub world: Option<PathBuf>,
    /// Seed of the run's random streams (default: the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated seconds (default: the scenario's `duration_s`).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Write one row per exchange to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Turn the channel impulse response on (the world's `[channel.cir]`, or its defaults) and write
    /// one row per received exchange with the DW1000's diagnostics and the accumulator to this CSV
    /// file (docs/cir-csv.md).
    #[arg(long)]
    pub cir: Option<PathBuf>,
    /// Write the summary as JSON to this file.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Where to record the run (MCAP, for Foxglove). Default: `recordings/<world>.mcap`.
    #[arg(long, conflicts_with = "no_record")]
    pub out: Option<PathBuf>,
    /// Do not record.
    #[arg(long)]
    pub no_record: bool,
    /// Estimators to feed, comma-separated: the world's own (its `estimators`) or built-in names
    /// (default: the world's list, else every causal built-in).
    #[arg(long, value_delimiter = ',')]
    pub estimators: Vec<String>,
    /// One more estimator beside those, written as a world's `estimators` entry: an inline table
    /// such as `{ name = "ekf_slow", kind = "ekf", slow_accel_psd = 0.01 }` (repeatable).
    #[arg(long = "estimator", value_name = "TABLE", value_parser = super::parse_estimator)]
    pub extra_estimators: Vec<uwb_localize::registry::EstimatorSpec>,
    /// `--live` and `--speed`.
    #[cfg(feature = "live")]
    #[command(flatten)]
    pub live: super::live::LiveArgs,
}

/// The scenario at `path`, or the bundled default world.
pub(super) fn load_world(path: Option<&Path>) -> anyhow::Result<Scenario> {
    Ok(match path {
        Some(path) => Scenario::load(path)?,
        None => Scenario::from_text(DEFAULT_WORLD.to_string(), Path::new(DEFAULT_WORLD_NAME))?,
    })
}

/// `--seed` and `--duration`, or the scenario's own.
pub(super) fn seed_and_duration(
    scenario: &Scenario,
    seed: Option<u64>,
    duration: Option<f64>,
) -> anyhow::Result<(u64, f64)> {
    let duration = duration.unwrap_or(scenario.config.duration_s);
    if !(duration.is_finite() && duration > 0.0) {
        anyhow::bail!("--duration must be > 0 seconds (got {duration})");
    }
    Ok((seed.unwrap_or(scenario.config.seed), duration))
}

pub(super) fn run(args: &RunArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut scenario = load_world(args.world.as_deref())?;
    if args.cir.is_some() {
        scenario.config.channel.enable_cir();
    }
    let (seed, duration) = seed_and_duration(&scenario, args.seed, args.duration)?;
    let specs = crate::run::select_specs(&scenario.estimator_specs(), &args.estimators)
        .map_err(|e| anyhow::anyhow!("--estimators: {e}"))?;
    let specs = super::with_extra(specs, &args.extra_estimators)?;
    if let Some(f) = &scenario.config.robot.follow
        && f.estimator != crate::scenario::follow::TRUTH
        && !specs.iter().any(|s| s.name == f.estimator)
    {
        anyhow::bail!(
            "--estimators: the robot follows on {:?} (robot.follow.estimator of {}); keep it in the list",
            f.estimator,
            scenario.file.display()
        );
    }
    let mut sim = Simulation::with_estimators(&scenario, seed, &specs)
        .with_context(|| format!("{}: building the simulation", scenario.file.display()))?;
    let csv = match &args.csv {
        Some(path) => Some(
            MeasurementCsv::create(path)
                .with_context(|| format!("{}: cannot create", path.display()))?,
        ),
        None => None,
    };
    let cir = match &args.cir {
        Some(path) => Some(
            CirCsv::create(path).with_context(|| format!("{}: cannot create", path.display()))?,
        ),
        None => None,
    };
    let record_to =
        if args.no_record {
            None
        } else {
            Some(args.out.clone().unwrap_or_else(|| {
                PathBuf::from("recordings").join(format!("{}.mcap", scenario.name))
            }))
        };
    let info = RecordingInfo {
        command_line: format!(
            "uwbsim run {} --seed {seed} --duration {duration}{}{}",
            scenario.file.display(),
            args.cir
                .as_ref()
                .map_or(String::new(), |p| format!(" --cir {}", p.display())),
            if args.estimators.is_empty() {
                String::new()
            } else {
                format!(" --estimators {}", args.estimators.join(","))
            }
        ),
        seed,
        world_file: scenario.file.display().to_string(),
        world_text: scenario.text.clone(),
        duration_s: duration,
    };
    let sink = match &record_to {
        Some(path) => Some(crate::record::McapSink::create(path)?),
        None => None,
    };
    let cancel = crate::interrupt::watch();
    #[cfg(feature = "live")]
    let sink = super::live::attach(sink, &args.live, &cancel, out)?;
    let recorder = match sink {
        Some(sink) => Some(Recorder::with_sink(sink, &sim, &info)?),
        None => None,
    };
    let mut observer = CliObserver {
        cancel,
        report: RunReport::for_simulation(&sim),
        csv,
        cir,
        csv_error: None,
        materials: scenario.materials.clone(),
        recorder,
    };
    let progress = sim.run(duration, &mut observer);
    let CliObserver {
        report,
        csv,
        cir,
        csv_error,
        recorder,
        ..
    } = observer;
    if let Some(e) = csv_error {
        return Err(e).context("writing the CSV files");
    }
    if let Some(r) = recorder.as_ref().and_then(Recorder::error) {
        anyhow::bail!("recording failed: {r}");
    }
    if !progress.completed() {
        return Err(interrupted(progress, &sim, csv, cir, recorder));
    }
    if let Some(w) = csv {
        w.finish().context("finishing the CSV")?;
    }
    if let Some(w) = cir {
        w.finish().context("finishing the CIR CSV")?;
    }
    let recording = match recorder {
        Some(r) => {
            let to_file = r.writes_file();
            Some(r.finish(progress)?).filter(|_| to_file)
        }
        None => None,
    };
    let reference = truth_reference(&scenario, seed, duration, &specs, &report)?;
    if let Some(path) = &args.summary_json {
        let mut summary = report.summary_json();
        if let (Some((reference, _)), Some(f)) = (
            &reference,
            summary.get_mut("following").and_then(|f| f.as_object_mut()),
        ) {
            f.insert("truth_reference".into(), serde_json::json!(reference));
            f.insert(
                "vs_truth".into(),
                serde_json::json!(vs_truth(&report, reference)),
            );
        }
        crate::output::write_json_atomically(path, &summary)
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    writeln!(
        out,
        "uwbsim run: {} ({}), seed {seed}, {duration} s",
        scenario.name,
        scenario.file.display()
    )?;
    if !scenario.config.description.is_empty() {
        writeln!(out, "{}", scenario.config.description.trim())?;
    }
    writeln!(
        out,
        "horizontal position error in the robot frame, tag height assumed {:.2} m",
        sim.assumed_tag_height()
    )?;
    if let Some(why) = sim.calibration_failure() {
        writeln!(
            out,
            "note: the initial calibration failed ({why}); proposed runs without its bias correction"
        )?;
    }
    if let Some(why) = sim.range_calibration_failure() {
        writeln!(
            out,
            "note: the range calibration failed ({why}); every estimator uses the raw ranges"
        )?;
    }
    writeln!(out)?;
    report.write_table(out)?;
    if let Some((reference, _)) = &reference {
        writeln!(
            out,
            "the same run driven by the true tag position (the reference):"
        )?;
        crate::run::report::write_following(out, reference)?;
        let r = vs_truth(&report, reference);
        writeln!(
            out,
            "  against it: distance error p95 {:.2}×, bearing error p95 {:.2}×, lost {:+.1} points",
            r.distance_error_p95, r.bearing_error_p95, r.lost_points
        )?;
    }
    if let Some(r) = recording {
        writeln!(
            out,
            "\nrecording: {} ({} messages, {:.1} KiB); open it in Foxglove with foxglove/uwbsim-layout.json",
            r.path.display(),
            r.messages,
            r.bytes as f64 / 1024.0
        )?;
    }
    Ok(())
}

/// The error of an interrupted run, after closing what it wrote under `.partial` names.
fn interrupted(
    progress: RunProgress,
    sim: &Simulation,
    csv: Option<MeasurementCsv>,
    cir: Option<CirCsv>,
    recorder: Option<Recorder>,
) -> anyhow::Error {
    let period = 1.0 / sim.scenario().config.ranging.update_rate_hz;
    let mut kept = Vec::new();
    if let Some(w) = csv {
        match w.abandon() {
            Ok(p) => kept.push(format!("{} (rows up to the interruption)", p.display())),
            Err(e) => kept.push(format!("CSV not closed: {e}")),
        }
    }
    if let Some(w) = cir {
        match w.abandon() {
            Ok(p) => kept.push(format!("{} (rows up to the interruption)", p.display())),
            Err(e) => kept.push(format!("CIR CSV not closed: {e}")),
        }
    }
    if let Some(r) = recorder.filter(Recorder::writes_file) {
        match r.finish_partial(progress) {
            Ok(s) => kept.push(format!(
                "{} ({} messages, a readable MCAP marked incomplete)",
                s.path.display(),
                s.messages
            )),
            Err(e) => kept.push(format!("recording not closed: {e}")),
        }
    }
    let kept = if kept.is_empty() {
        String::new()
    } else {
        format!("; kept {}", kept.join(" and "))
    };
    anyhow::anyhow!(
        "interrupted after {} of {} updates ({:.1} s simulated){kept}; no output was given its final name",
        progress.updates,
        progress.planned,
        progress.updates as f64 * period,
    )
}

/// Feeds the report, the CSV and the recording; keeps the first CSV error (reported once, after the run).
struct CliObserver {
    cancel: crate::interrupt::CancelToken,
    report: RunReport,
    csv: Option<MeasurementCsv>,
    cir: Option<CirCsv>,
    csv_error: Option<std::io::Error>,
    materials: MaterialTable,
    recorder: Option<Recorder>,
}

impl Observer for CliObserver {
    fn link(&mut self, link: &LinkOutcome, poses: &LinkPoses) {
        self.report.add_link(link);
        if let (Some(w), None) = (self.csv.as_mut(), self.csv_error.as_ref())
            && let Err(e) = w.write(link, &self.materials)
        {
            self.csv_error = Some(e);
        }
        if let (Some(w), None) = (self.cir.as_mut(), self.csv_error.as_ref())
            && let Err(e) = w.write(link)
        {
            self.csv_error = Some(e);
        }
        if let Some(r) = self.recorder.as_mut() {
            r.link(link, poses);
        }
    }

    fn update(&mut self, update: &UpdateResult, world: &World) {
        self.report.add_update(update);
        if let Some(r) = self.recorder.as_mut() {
            r.update(update, world);
        }
    }

    fn keep_going(&self) -> bool {
        !self.cancel.is_cancelled()
            && self.csv_error.is_none()
            && self.recorder.as_ref().is_none_or(Recorder::keep_going)
    }
}

/// For a robot that follows on an estimator: the same world, seed and duration driven by the true
/// tag position, unrecorded, and what drove this run.
fn truth_reference(
    scenario: &Scenario,
    seed: u64,
    duration: f64,
    specs: &[uwb_localize::EstimatorSpec],
    report: &RunReport,
) -> anyhow::Result<Option<(FollowingSummary, String)>> {
    let Some((driver, _)) = report.following() else {
        return Ok(None);
    };
    if driver == crate::scenario::follow::TRUTH {
        return Ok(None);
    }
    let mut config = scenario.config.clone();
    if let Some(f) = &mut config.robot.follow {
        f.estimator = crate::scenario::follow::TRUTH.to_string();
    }
    let truth = Scenario::from_config(config, &scenario.file)?;
    let mut sim = Simulation::with_estimators(&truth, seed, specs)
        .with_context(|| format!("{}: building the reference run", scenario.file.display()))?;
    let mut reference = RunReport::for_simulation(&sim);
    sim.run(duration, &mut reference);
    Ok(reference.following().map(|(_, f)| (f, driver.to_string())))
}

/// How much worse a run followed than its truth-driven reference.
#[derive(Debug, Clone, Copy, serde::Serialize)]
struct VsTruth {
    /// Ratio of the distance errors' p95.
    distance_error_p95: f64,
    /// Ratio of the bearing errors' p95.
    bearing_error_p95: f64,
    /// Lost time, percentage points more.
    lost_points: f64,
}

fn vs_truth(report: &RunReport, reference: &FollowingSummary) -> VsTruth {
    let Some((_, f)) = report.following() else {
        return VsTruth {
            distance_error_p95: f64::NAN,
            bearing_error_p95: f64::NAN,
            lost_points: f64::NAN,
        };
    };
    VsTruth {
        distance_error_p95: f.distance_error_p95_m / reference.distance_error_p95_m,
        bearing_error_p95: f.bearing_error_p95_deg / reference.bearing_error_p95_deg,
        lost_points: 100.0 * (f.lost_fraction - reference.lost_fraction),
    }
}
