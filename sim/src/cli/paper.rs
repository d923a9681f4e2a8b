//! `uwbsim paper`: the paper's Tables 2–5, reproduced.

use std::io::Write;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use crate::paper::reference::{PaperFigures, paper_figures};
use crate::paper::{MethodStats, PaperSetup, ReferencePath, reproduce};
use crate::stats::ErrorStats;
use uwb_localize::EkfParams;
use uwb_localize::registry::{self, EstimatorSpec, ParamValue};

/// Options of `uwbsim paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Number of seeded runs to average every figure over.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub seeds: u64,
    /// Seed of the first run's random streams; runs are derived from (seed, run index).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Parameters of the EKF beyond the paper, `KEY=VALUE,…` as a world's `ekf` entry takes them
    /// (e.g. `slow_accel_psd=0.01`); default: the documented defaults.
    #[arg(long, value_name = "KEY=VALUE,…", value_parser = parse_ekf_params)]
    pub ekf: Option<EkfParams>,
}

/// `--ekf`'s list, read as the registry reads an `ekf` table.
fn parse_ekf_params(text: &str) -> Result<EkfParams, String> {
    let mut spec = EstimatorSpec::named("ekf");
    for item in text.split(',').filter(|s| !s.trim().is_empty()) {
        let (key, value) = item
            .split_once('=')
            .ok_or_else(|| format!("{item:?} is not KEY=VALUE"))?;
        let value = match value.trim() {
            "true" => ParamValue::Bool(true),
            "false" => ParamValue::Bool(false),
            v => ParamValue::Number(
                v.parse()
                    .map_err(|_| format!("{key}: {v:?} is not a number or true/false"))?,
            ),
        };
        spec.params.insert(key.trim().to_string(), value);
    }
    if spec.params.contains_key(registry::RANGE_CALIBRATION) {
        return Err(format!(
            "{}: not a paper --ekf parameter (the EKF row always removes the biases the paper's four calibration points show)",
            registry::RANGE_CALIBRATION
        ));
    }
    let (params, _) = registry::ekf_params(&spec).map_err(|e| e.to_string())?;
    Ok(params)
}

/// One method's figures in millimetres, as the JSON output names them.
#[derive(Debug, Serialize)]
struct StatsMm {
    mean_mm: f64,
    sd_mm: f64,
    max_mm: f64,
    min_mm: f64,
}

impl From<ErrorStats> for StatsMm {
    fn from(s: ErrorStats) -> Self {
        let s = s.scaled(1000.0);
        Self {
            mean_mm: s.mean,
            sd_mm: s.sd,
            max_mm: s.max,
            min_mm: s.min,
        }
    }
}

#[derive(Debug, Serialize)]
struct PathMm {
    ls: StatsMm,
    calibrated: StatsMm,
    radial: StatsMm,
    proposed: StatsMm,
    rwls: StatsMm,
    mhb: StatsMm,
    nlls: StatsMm,
    ekf: StatsMm,
}

impl From<MethodStats> for PathMm {
    fn from(m: MethodStats) -> Self {
        Self {
            ls: m.ls.into(),
            calibrated: m.calibrated.into(),
            radial: m.radial.into(),
            proposed: m.proposed.into(),
            rwls: m.rwls.into(),
            mhb: m.mhb.into(),
            nlls: m.nlls.into(),
            ekf: m.ekf.into(),
        }
    }
}

#[derive(Debug, Serialize)]
struct ReportMm {
    square: PathMm,
    circle: PathMm,
}

pub(super) fn run(args: &PaperArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut setup = PaperSetup::paper().context("building the paper's setup")?;
    if let Some(ekf) = args.ekf {
        setup.ekf = ekf;
    }
    let result =
        reproduce(&setup, args.seed, args.seeds).context("running the paper's simulation")?;
    if args.json {
        let report = ReportMm {
            square: result.square.into(),
            circle: result.circle.into(),
        };
        serde_json::to_writer_pretty(&mut *out, &report)?;
        writeln!(out)?;
        return Ok(());
    }
    writeln!(
        out,
        "uwbsim paper: the simulation of Bae et al., Sensors 2022, 22, 1180, Sec. 3.1"
    )?;
    writeln!(
        out,
        "{} seeded runs (seed {}), {} estimates per path; each figure is the average over runs, in mm.",
        args.seeds, args.seed, setup.estimates_per_path
    )?;
    let tables = [
        (ReferencePath::Square, result.square, 2, 4),
        (ReferencePath::Circle, result.circle, 3, 5),
    ];
    for (path, ours, stage_table, method_table) in tables {
        let paper = paper_figures(path);
        let name = match path {
            ReferencePath::Square => "square",
            ReferencePath::Circle => "circular",
        };
        writeln!(out)?;
        writeln!(
            out,
            "Table {stage_table}. Estimation error of each stage, {name} path"
        )?;
        write_table(out, &stage_rows(&ours, &paper))?;
        writeln!(out)?;
        writeln!(
            out,
            "Table {method_table}. Proposed method against previous methods, {name} path"
        )?;
        write_table(out, &method_rows(&ours, &paper))?;
        writeln!(out)?;
        writeln!(
            out,
            "Beyond the paper, {name} path (the paper has no figures for these; Δ against its proposed method)"
        )?;
        write_table(
            out,
            &[
                ("NLLS", ours.nlls, paper.proposed),
                ("EKF", ours.ekf, paper.proposed),
            ],
        )?;
    }
    Ok(())
}

type Row = (&'static str, ErrorStats, ErrorStats);

fn stage_rows(ours: &MethodStats, paper: &PaperFigures) -> Vec<Row> {
    vec![
        ("T   (LS)", ours.ls, paper.ls),
        ("T^C (calibrated)", ours.calibrated, paper.calibrated),
        ("T^R (radial)", ours.radial, paper.radial),
        ("T^F (ICF)", ours.proposed, paper.proposed),
    ]
}

fn method_rows(ours: &MethodStats, paper: &PaperFigures) -> Vec<Row> {
    vec![
        ("M-HB", ours.mhb, paper.mhb),
        ("LS", ours.ls, paper.ls),
        ("RWLS", ours.rwls, paper.rwls),
        ("Proposed method", ours.proposed, paper.proposed),
    ]
}

fn write_table(out: &mut dyn Write, rows: &[Row]) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<18} {:>36}   {:>36}",
        "", "-------------- uwbsim --------------", "-------------- paper ---------------"
    )?;
    writeln!(
        out,
        "{:<18} {:>8} {:>8} {:>9} {:>8}   {:>8} {:>8} {:>9} {:>8}   {:>7} {:>7}",
        "", "mean", "SD", "max", "min", "mean", "SD", "max", "min", "Δmean", "ΔSD"
    )?;
    for (label, ours, paper) in rows {
        let ours = ours.scaled(1000.0);
        let pct = |a: f64, b: f64| format!("{:+.1}%", 100.0 * (a - b) / b);
        writeln!(
            out,
            "{:<18} {:>8.1} {:>8.1} {:>9.1} {:>8.1}   {:>8.1} {:>8.1} {:>9.1} {:>8.1}   {:>7} {:>7}",
            label,
            ours.mean,
            ours.sd,
            ours.max,
            ours.min,
            paper.mean,
            paper.sd,
            paper.max,
            paper.min,
            pct(ours.mean, paper.mean),
            pct(ours.sd, paper.sd)
        )?;
    }
    Ok(())
}
