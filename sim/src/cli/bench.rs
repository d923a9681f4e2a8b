//! `uwbsim bench`: how fast a world simulates on this machine, as link evaluations per second and
//! simulated seconds per wall second.
//!
//! Each repetition builds the simulation afresh (not timed) and times its whole run, with every
//! estimator, as `uwbsim run --no-record` does it. The repetitions are reported as a distribution,
//! not a mean: on a shared or virtual machine, other tenants slow whole stretches of repetitions, so
//! the best and the 10th percentile give the machine's own speed and the median what it gave today.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use crate::channel::{LinkOutcome, LinkPoses};
use crate::run::{Observer, Simulation, UpdateResult};
use crate::world::World;

/// Options of `uwbsim bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scenario file (TOML). Without it, the bundled `worlds/hall_follow.toml` runs.
    pub world: Option<PathBuf>,
    /// Seed of the runs (default: the scenario's `seed`); every repetition uses it.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated seconds per run (default: the scenario's `duration_s`).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Timed repetitions.
    #[arg(long, default_value_t = 200)]
    pub runs: usize,
}

/// Counts what a run produces, so that nothing of it is optimised away, and keeps nothing.
#[derive(Default)]
struct Count {
    links: u64,
    updates: u64,
}

impl Observer for Count {
    fn link(&mut self, _: &LinkOutcome, _: &LinkPoses) {
        self.links += 1;
    }
    fn update(&mut self, _: &UpdateResult, _: &World) {
        self.updates += 1;
    }
}

pub(super) fn run(args: &BenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let scenario = super::run::load_world(args.world.as_deref())?;
    let (seed, duration) = super::run::seed_and_duration(&scenario, args.seed, args.duration)?;
    if args.runs == 0 {
        anyhow::bail!("--runs must be at least 1");
    }
    let mut seconds = Vec::with_capacity(args.runs);
    let mut per_run = None;
    for _ in 0..args.runs {
        let mut sim = Simulation::new(&scenario, seed)
            .with_context(|| format!("{}: building the simulation", scenario.file.display()))?;
        let mut count = Count::default();
        let start = Instant::now();
        sim.run(duration, &mut count);
        seconds.push(start.elapsed().as_secs_f64());
        // The world is freed after the timing: that is not part of the run.
        drop(sim);
        per_run.get_or_insert((count.links, count.updates));
    }
    let (links, updates) = per_run.unwrap_or_default();
    seconds.sort_by(f64::total_cmp);
    let at = |q: f64| seconds[((seconds.len() - 1) as f64 * q).round() as usize];
    writeln!(
        out,
        "uwbsim bench: {} ({}), seed {seed}, {duration} s simulated, {} runs",
        scenario.name,
        scenario.file.display(),
        args.runs
    )?;
    writeln!(
        out,
        "each run: {links} link evaluations, {updates} updates with every estimator"
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "{:<8} {:>12} {:>18} {:>16}",
        "", "ms per run", "links per second", "× real time"
    )?;
    for (label, q) in [("best", 0.0), ("p10", 0.1), ("median", 0.5), ("p90", 0.9)] {
        let s = at(q);
        writeln!(
            out,
            "{label:<8} {:>12.4} {:>18.0} {:>16.0}",
            s * 1e3,
            links as f64 / s,
            duration / s
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "one thread; best and p10 show this machine's own speed, the median and p90 include time the host gave to other work"
    )?;
    Ok(())
}
