//! The `uwbsim` command line: argument parsing and the subcommands. The binary is a thin wrapper.

mod bench;
#[cfg(feature = "live")]
mod live;
mod paper;
mod replay;
mod run;
mod study;
mod validate;

use std::io::Write;

use clap::{Parser, Subcommand};

/// uwbsim: physics-based UWB ranging simulator and localization workbench for person-following robots.
#[derive(Debug, Parser)]
#[command(name = "uwbsim", version, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Reproduce the simulation of Bae et al. (Sensors 2022, Sec. 3.1): Tables 2–5, beside the paper's
    /// own figures.
    Paper(paper::PaperArgs),
    /// Simulate a world (default: the bundled hall_follow) and print every estimator's error table:
    /// overall, for frames whose links are all LOS, and for frames with any NLOS link.
    Run(run::RunArgs),
    /// Run the estimators on ranges not simulated now: an uwbsim recording (.mcap), a CSV range log,
    /// or a Hanyang dynamic case folder; prints the per-method error table where truth is known.
    Replay(replay::ReplayArgs),
    /// Run an NLOS robustness study: many seeded runs of a world with parameters swept, in
    /// parallel, with tables and plots (`--shard K/N` for one slice, `--resume` after an interruption).
    Study(study::StudyArgs),
    /// Combine the output folders of a sharded study into the outputs of one run.
    Merge(study::MergeArgs),
    /// Compare the channel model with real measured UWB data (../shared/data).
    Validate(validate::ValidateArgs),
    /// Time repeated runs of a world (default: the bundled hall_follow) with every estimator: link
    /// evaluations per second and simulated seconds per wall second, best, p10, median and p90.
    Bench(bench::BenchArgs),
}

/// Runs a parsed command, writing its report to `out`.
pub fn run(cli: Cli, out: &mut dyn Write) -> anyhow::Result<()> {
    match cli.command {
        Command::Paper(args) => paper::run(&args, out),
        Command::Run(args) => run::run(&args, out),
        Command::Replay(args) => replay::run(&args, out),
        Command::Study(args) => study::run(&args, out),
        Command::Merge(args) => study::merge(&args, out),
        Command::Validate(args) => validate::run(&args, out),
        Command::Bench(args) => bench::run(&args, out),
    }
}

/// `--estimator`'s value: one estimator as a world's `estimators` entry writes it.
fn parse_estimator(text: &str) -> Result<uwb_localize::registry::EstimatorSpec, String> {
    crate::scenario::estimators::spec_from_text(text)
}

/// `specs` and the `--estimator` ones after them, refused if a name comes twice.
fn with_extra(
    mut specs: Vec<uwb_localize::registry::EstimatorSpec>,
    extra: &[uwb_localize::registry::EstimatorSpec],
) -> anyhow::Result<Vec<uwb_localize::registry::EstimatorSpec>> {
    for e in extra {
        if specs.iter().any(|s| s.name == e.name) {
            anyhow::bail!(
                "--estimator: {:?} is already a name of the run's estimators; give the variant a name of its own",
                e.name
            );
        }
        specs.push(e.clone());
    }
    Ok(specs)
}
