//! `uwbsim replay`: run the estimators on ranges that were not simulated now.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use uwb_localize::{Calibration, RangeBiasTable, RangeCalibration};

use crate::channel::link_budget::{Prf, UwbChannel, dw1000_range_bias};

use crate::replay::input::{CsvLogOptions, RangeLog, read_csv_log, read_hanyang};
use crate::replay::{
    ReplayRecorder, fit_range_calibration, read_recorded, replay_log, replay_recorded,
    select_estimators,
};

/// Options of `uwbsim replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// What to replay: an uwbsim recording (`.mcap`), a range log (`.csv`, with `--anchors`), or a
    /// Hanyang dynamic case folder (with `A<id>.csv` files and `trajectory.csv`).
    pub input: PathBuf,
    /// Estimators to run, comma-separated: built-in names (ls, rwls, mhb, proposed, nlls, ekf, rts) or a
    /// recording's own (default: a recording's own estimators; every built-in for a log).
    #[arg(long, value_delimiter = ',')]
    pub estimators: Vec<String>,
    /// One more estimator beside those, written as a world's `estimators` entry: an inline table
    /// such as `{ name = "ekf_slow", kind = "ekf", slow_accel_psd = 0.01 }` (repeatable).
    #[arg(long = "estimator", value_name = "TABLE", value_parser = super::parse_estimator)]
    pub extra_estimators: Vec<uwb_localize::registry::EstimatorSpec>,
    /// Record the replay's estimates and errors to this MCAP file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// CSV logs: the anchors file (`anchor,x_m,y_m,z_m`, robot frame).
    #[arg(long)]
    pub anchors: Option<PathBuf>,
    /// CSV logs: the truth file (`t_s,x_m,y_m[,z_m]`, robot frame).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// CSV logs: tag height the 2-D estimators assume, m (default 1.0).
    #[arg(long, allow_hyphen_values = true)]
    pub tag_height: Option<f64>,
    /// CSV logs: a frame takes the ranges up to this long after its first one, s (default 0.05).
    #[arg(long, allow_hyphen_values = true)]
    pub frame_window: Option<f64>,
    /// Logs: the component-wise method's calibration (JSON, as saved by uwb-localize); default none.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Logs: a per-anchor range calibration (JSON, as `--fit-range-calibration` writes it) for the
    /// estimators beyond the paper and the extra row `proposed_rcal`; default none.
    #[arg(long)]
    pub range_calibration: Option<PathBuf>,
    /// Logs with truth: fit a per-anchor range calibration from this log (a calibration walk, or any
    /// log with a truth track) and write it to this JSON file, for `--range-calibration` on other logs.
    #[arg(long)]
    pub fit_range_calibration: Option<PathBuf>,
    /// With `--fit-range-calibration`: the log's ranges are a DW1000's, uncorrected, on this channel
    /// and PRF (`CHANNEL/PRF`, e.g. `5/16`). The calibration then removes the chip's range bias
    /// against the first-path level (APS011 Table 2) by each range's own level (the log must carry
    /// them), before the fit and from every range it corrects later.
    #[arg(long, value_name = "CHANNEL/PRF", value_parser = parse_level_correction)]
    pub level_correction: Option<RangeBiasTable>,
    /// With `--fit-range-calibration`: fit, with the tables, the ranges' excess against their RX − FP
    /// level gap above 6 dB (the log must carry both levels), and remove it from every range the
    /// calibration corrects later by its own gap.
    #[arg(long)]
    pub gap_correction: bool,
    /// `--live` and `--speed`: the replay paced by the log's own times.
    #[cfg(feature = "live")]
    #[command(flatten)]
    pub live: super::live::LiveArgs,
}

enum Input {
    Recording,
    Log(RangeLog),
}

/// A selection error under the flag that made it.
fn flag_named(e: crate::replay::ReplayError) -> anyhow::Error {
    match e {
        crate::replay::ReplayError::UnknownEstimator(m) => anyhow::anyhow!("--estimators: {m}"),
        e => e.into(),
    }
}

/// Refuses the CSV-only options for an input that brings its own anchors, truth and frames.
fn refuse_csv_options(args: &ReplayArgs, kind: &str) -> anyhow::Result<()> {
    let given: Vec<&str> = [
        ("--anchors", args.anchors.is_some()),
        ("--truth", args.truth.is_some()),
        ("--tag-height", args.tag_height.is_some()),
        ("--frame-window", args.frame_window.is_some()),
    ]
    .into_iter()
    .filter_map(|(flag, given)| given.then_some(flag))
    .collect();
    if given.is_empty() {
        return Ok(());
    }
    anyhow::bail!(
        "{}: {} apply to CSV logs only; {kind} brings its own anchors, truth, tag height and frames",
        args.input.display(),
        given.join(", ")
    )
}

fn classify(args: &ReplayArgs) -> anyhow::Result<Input> {
    let path = &args.input;
    if path.is_dir() {
        refuse_csv_options(args, "a Hanyang case folder")?;
        return Ok(Input::Log(read_hanyang(path)?));
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => {
            refuse_csv_options(args, "an uwbsim recording")?;
            Ok(Input::Recording)
        }
        Some("csv") => {
            let anchors = args.anchors.as_deref().with_context(|| {
                format!(
                    "{}: a CSV log needs --anchors FILE (anchor,x_m,y_m,z_m)",
                    path.display()
                )
            })?;
            let options = CsvLogOptions {
                tag_height_m: args
                    .tag_height
                    .unwrap_or(crate::replay::input::csv_log::DEFAULT_TAG_HEIGHT_M),
                frame_window_s: args
                    .frame_window
                    .unwrap_or(crate::replay::input::csv_log::DEFAULT_FRAME_WINDOW_S),
            };
            Ok(Input::Log(read_csv_log(
                path,
                anchors,
                args.truth.as_deref(),
                &options,
            )?))
        }
        _ if !path.exists() => anyhow::bail!("{}: no such file or folder", path.display()),
        _ => anyhow::bail!(
            "{}: not a replay input (want an uwbsim .mcap recording, a .csv range log, or a Hanyang case folder)",
            path.display()
        ),
    }
}

/// Reads the JSON file `path` as a `what`, when one is given.
fn load_json<T: serde::de::DeserializeOwned>(
    path: Option<&Path>,
    what: &str,
) -> anyhow::Result<Option<T>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    serde_json::from_str(&text)
        .map(Some)
        .with_context(|| format!("{}: not a {what}", path.display()))
}

/// `CHANNEL/PRF` of `--level-correction`: the DW1000's APS011 table for them.
fn parse_level_correction(text: &str) -> Result<RangeBiasTable, String> {
    let (channel, prf) = text
        .split_once('/')
        .ok_or_else(|| format!("{text:?} is not CHANNEL/PRF (e.g. 5/16)"))?;
    let number = |s: &str, what: &str| {
        s.trim()
            .parse::<u8>()
            .map_err(|_| format!("{what} {s:?} is not a number"))
    };
    let channel = UwbChannel::try_from(number(channel, "channel")?).map_err(|e| e.to_string())?;
    let prf = Prf::try_from(number(prf, "PRF")?).map_err(|e| e.to_string())?;
    Ok(dw1000_range_bias(channel, prf))
}

/// Fits a range calibration from `log` and writes it to `path` (atomically); prints its table.
fn fit_and_save(
    log: &RangeLog,
    level_bias: Option<RangeBiasTable>,
    gap_bias: bool,
    path: &Path,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let has_levels = log
        .frames
        .iter()
        .any(|f| f.levels.iter().any(Option::is_some));
    if level_bias.is_some() && !has_levels {
        anyhow::bail!(
            "--level-correction: {} has no first-path levels to correct by",
            log.source
        );
    }
    if gap_bias && !has_levels {
        anyhow::bail!(
            "--gap-correction: {} has no RX and first-path levels to fit the gap's excess from",
            log.source
        );
    }
    let calibration = fit_range_calibration(log, level_bias, gap_bias)?;
    crate::output::write_json_atomically(path, &calibration)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    writeln!(
        out,
        "range calibration fitted on {} → {}",
        log.source,
        path.display()
    )?;
    writeln!(
        out,
        "{:<8} {:>8} {:>8} {:>12} {:>14}  distance nodes m",
        "anchor", "samples", "outliers", "raw RMS m", "residual RMS m"
    )?;
    for (name, a) in log.anchor_names.iter().zip(&calibration.anchors) {
        writeln!(
            out,
            "{:<8} {:>8} {:>8} {:>12.3} {:>14.3}  {}",
            name,
            a.samples,
            a.rejected,
            a.raw_rms_m,
            a.residual_rms_m,
            a.distances_m
                .iter()
                .map(|d| format!("{d:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        )?;
    }
    match &calibration.gap_bias {
        Some(g) => writeln!(
            out,
            "excess against the RX − FP gap, m: {}",
            g.nodes_db
                .iter()
                .zip(&g.bias_m)
                .map(|(n, b)| format!("{n:.0} dB {b:+.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        )?,
        None if gap_bias => writeln!(
            out,
            "excess against the RX − FP gap: none fitted (fewer than {} ranges above the 6 dB mark)",
            uwb_localize::gap_bias::MIN_SAMPLES
        )?,
        None => {}
    }
    writeln!(out)?;
    Ok(())
}

/// The replay's own recording, when `--out` asks for one, and its live stream, when `--live` does.
fn open_recorder(
    args: &ReplayArgs,
    input: &str,
    methods: &[String],
    anchors: &[nalgebra::Point3<f64>],
    tag_height_m: f64,
    out: &mut dyn Write,
) -> anyhow::Result<Option<ReplayRecorder>> {
    let sink = match args.out.as_deref() {
        Some(p) => Some(crate::record::McapSink::create(p)?),
        None => None,
    };
    #[cfg(feature = "live")]
    let sink = super::live::attach(sink, &args.live, &crate::interrupt::watch(), out)?;
    #[cfg(not(feature = "live"))]
    let _ = out;
    Ok(match sink {
        Some(sink) => Some(ReplayRecorder::with_sink(
            sink,
            input,
            methods.to_vec(),
            anchors,
            tag_height_m,
        )?),
        None => None,
    })
}

/// Finishes the replay's recording; `None` when it wrote no file.
fn finish_recorder(
    recorder: Option<ReplayRecorder>,
) -> anyhow::Result<Option<crate::record::RecordingSummary>> {
    Ok(match recorder {
        Some(r) => {
            let to_file = r.writes_file();
            Some(r.finish()?).filter(|_| to_file)
        }
        None => None,
    })
}

fn print_written(
    out: &mut dyn Write,
    written: Option<crate::record::RecordingSummary>,
) -> std::io::Result<()> {
    if let Some(w) = written {
        writeln!(
            out,
            "\nreplay recording: {} ({} messages)",
            w.path.display(),
            w.messages
        )?;
    }
    Ok(())
}

pub(super) fn run(args: &ReplayArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let input = args.input.display().to_string();
    match classify(args)? {
        Input::Recording => {
            let run = read_recorded(&args.input)?;
            let selected =
                select_estimators(&run.estimators, &args.estimators).map_err(flag_named)?;
            let selected = super::with_extra(selected, &args.extra_estimators)?;
            let methods: Vec<String> = selected.iter().map(|s| s.name.clone()).collect();
            if args.calibration.is_some()
                || args.range_calibration.is_some()
                || args.fit_range_calibration.is_some()
            {
                anyhow::bail!(
                    "--calibration, --range-calibration, --fit-range-calibration: a recording replays with its own run's calibrations"
                );
            }
            let mut recorder = open_recorder(
                args,
                &input,
                &methods,
                run.layout.anchors(),
                run.tag_height_m,
                out,
            )?;
            let report = replay_recorded(&run, &selected, recorder.as_mut())?;
            let written = finish_recorder(recorder)?;
            writeln!(
                out,
                "uwbsim replay: {input} (a recording of {}), {} updates",
                run.world_file,
                run.updates.len()
            )?;
            if let Some(why) = &run.truncated {
                writeln!(
                    out,
                    "note: the recording is incomplete ({why}); replayed what it holds"
                )?;
            }
            writeln!(
                out,
                "horizontal position error in the robot frame, tag height assumed {:.2} m",
                run.tag_height_m
            )?;
            writeln!(out)?;
            report.write_table(out)?;
            print_written(out, written)?;
        }
        Input::Log(log) => {
            if let Some(path) = &args.fit_range_calibration {
                if args.range_calibration.is_some() {
                    anyhow::bail!(
                        "--fit-range-calibration with --range-calibration: fit on one log, apply it to another (a calibration judged on its own log says nothing)"
                    );
                }
                fit_and_save(
                    &log,
                    args.level_correction.clone(),
                    args.gap_correction,
                    path,
                    out,
                )?;
            } else if args.level_correction.is_some() || args.gap_correction {
                anyhow::bail!(
                    "--level-correction and --gap-correction go with --fit-range-calibration: a saved calibration carries its own"
                );
            }
            let range_calibration: Option<RangeCalibration> =
                load_json(args.range_calibration.as_deref(), "range calibration")?;
            let selected = select_estimators(
                &uwb_localize::registry::all_specs(range_calibration.is_some()),
                &args.estimators,
            )
            .map_err(flag_named)?;
            let selected = super::with_extra(selected, &args.extra_estimators)?;
            let methods: Vec<String> = selected.iter().map(|s| s.name.clone()).collect();
            let calibration: Calibration = load_json(args.calibration.as_deref(), "calibration")?
                .unwrap_or_else(Calibration::none);
            let calibrated = !calibration.points.is_empty();
            let mut recorder =
                open_recorder(args, &input, &methods, &log.anchors, log.tag_height_m, out)?;
            let source = range_calibration.as_ref().map(|c| c.source.clone());
            let report = replay_log(
                &log,
                &selected,
                calibration,
                range_calibration,
                recorder.as_mut(),
            )?;
            let written = finish_recorder(recorder)?;
            writeln!(
                out,
                "uwbsim replay: {} ({} anchors: {}), tag height {:.2} m",
                log.source,
                log.anchors.len(),
                log.anchor_names.join(" "),
                log.tag_height_m
            )?;
            match &source {
                Some(s) => writeln!(out, "range calibration: {s}")?,
                None => writeln!(
                    out,
                    "no --range-calibration given: every estimator uses the raw ranges"
                )?,
            }
            if methods.iter().any(|m| m == "proposed") && !calibrated {
                writeln!(
                    out,
                    "proposed: no --calibration given, so its initial bias calibration is off"
                )?;
            }
            writeln!(out)?;
            report.write_table(out)?;
            if !log.reference.is_empty() {
                writeln!(out, "\npublished figures for this data:")?;
                for (label, value) in &log.reference {
                    writeln!(out, "  {label}: {value:.3} m")?;
                }
            }
            print_written(out, written)?;
        }
    }
    Ok(())
}
