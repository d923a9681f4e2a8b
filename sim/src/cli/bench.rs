//! `uwbsim bench`: how fast a world simulates on this machine, as link evaluations per second and
//! simulated seconds per wall second, and what one link evaluation costs in parry ray casts through
//! the same world (a ratio that holds from machine to machine).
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

/// Counts what a run produces, so that nothing of it is optimised away, and keeps the exchanges'
/// times and poses when asked to.
#[derive(Default)]
struct Count {
    links: u64,
    updates: u64,
    exchanges: Option<Vec<(f64, usize, LinkPoses)>>,
}

impl Observer for Count {
    fn link(&mut self, l: &LinkOutcome, poses: &LinkPoses) {
        self.links += 1;
        if let Some(e) = &mut self.exchanges {
            e.push((l.t, l.anchor, *poses));
        }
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
    let mut exchanges = Vec::new();
    for run in 0..args.runs {
        let mut sim = Simulation::new(&scenario, seed)
            .with_context(|| format!("{}: building the simulation", scenario.file.display()))?;
        let mut count = Count {
            exchanges: (run == 0).then(Vec::new),
            ..Count::default()
        };
        let start = Instant::now();
        sim.run(duration, &mut count);
        seconds.push(start.elapsed().as_secs_f64());
        // The world is freed after the timing: that is not part of the run.
        drop(sim);
        per_run.get_or_insert((count.links, count.updates));
        exchanges.extend(count.exchanges.take().into_iter().flatten());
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
    let (link_s, cast_s) = link_and_cast_cost(&scenario, seed, &exchanges)?;
    writeln!(out)?;
    writeln!(
        out,
        "one link evaluation {:.3} µs, one all-hits ray cast along the same link {:.3} µs: a link costs {:.2} ray casts",
        link_s * 1e6,
        cast_s * 1e6,
        link_s / cast_s
    )?;
    writeln!(
        out,
        "(the run's {} exchanges again on a fresh world and channel, each timed alone, best of {CAST_PASSES} passes; the cast is parry's on every collider the link's bounding volumes reach, as rapier's intersect_ray)",
        exchanges.len()
    )?;
    // The same exchanges with the channel impulse response on (the world's [channel.cir], or its
    // defaults).
    let mut with_cir = scenario.clone();
    with_cir.config.channel.enable_cir();
    let (cir_link_s, cir_cast_s) = link_and_cast_cost(&with_cir, seed, &exchanges)?;
    writeln!(
        out,
        "with the CIR on: one link evaluation {:.3} µs, one ray cast {:.3} µs: a link costs {:.2} ray casts",
        cir_link_s * 1e6,
        cir_cast_s * 1e6,
        cir_link_s / cir_cast_s
    )?;
    Ok(())
}

/// Passes over the exchanges when comparing a link with a ray cast.
const CAST_PASSES: usize = 5;
/// Casts per link timed together: one cast is short beside the clock's own cost.
const CASTS_PER_TIMING: usize = 8;

/// The mean time of one link evaluation and of one all-hits ray cast along the same segment, s: the
/// run's `exchanges` evaluated again in order on a fresh world and channel, each exchange and the casts
/// timed on their own, the world advanced between them untimed; the best of [`CAST_PASSES`] passes.
fn link_and_cast_cost(
    scenario: &crate::scenario::Scenario,
    seed: u64,
    exchanges: &[(f64, usize, LinkPoses)],
) -> anyhow::Result<(f64, f64)> {
    use std::hint::black_box;
    if exchanges.is_empty() {
        anyhow::bail!("{}: the run made no exchanges", scenario.file.display());
    }
    let (mut best_link, mut best_cast) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..CAST_PASSES {
        let mut world = World::build(scenario)
            .with_context(|| format!("{}: building the world", scenario.file.display()))?;
        let mut channel = crate::channel::Channel::for_scenario(&scenario.config);
        let mut rng = crate::rng::stream_rng(seed, 0, 0);
        let anchors = scenario.config.robot.anchors.len();
        let mut devices = crate::channel::Devices::draw(channel.params(), anchors, &mut rng);
        let (mut link_s, mut cast_s) = (0.0, 0.0);
        for (t, anchor, poses) in exchanges {
            world.advance_to(*t);
            let start = Instant::now();
            black_box(channel.exchange(&world, *anchor, poses, *t, &mut devices, &mut rng));
            link_s += start.elapsed().as_secs_f64();
            let a = nalgebra::Point3::from(poses.anchor.translation.vector);
            let tag = nalgebra::Point3::from(poses.tag.translation.vector);
            let start = Instant::now();
            for _ in 0..CASTS_PER_TIMING {
                black_box(world.count_ray_hits(black_box(&a), black_box(&tag)));
            }
            cast_s += start.elapsed().as_secs_f64() / CASTS_PER_TIMING as f64;
        }
        best_link = best_link.min(link_s / exchanges.len() as f64);
        best_cast = best_cast.min(cast_s / exchanges.len() as f64);
    }
    Ok((best_link, best_cast))
}
