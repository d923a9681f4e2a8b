//! Physics-world benchmarks (issue 3):
//! - link evaluations per second in `warehouse.toml` (an all-LOS instant and a hard-NLOS instant);
//! - simulated seconds per wall second of `hall_follow.toml` with every estimator;
//! - cost per link against the number of obstacles (10 … 10,000 boxes: the BVHs keep it flat).

#![allow(missing_docs, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use uwb_sim::channel::{Channel, Devices, LinkOutcome, LinkPoses};
use uwb_sim::rng::stream_rng;
use uwb_sim::run::{Observer, Simulation, UpdateResult};
use uwb_sim::scenario::Scenario;
use uwb_sim::world::World;

fn worlds_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds")
}

fn channel_of(s: &Scenario) -> Channel {
    Channel::for_scenario(&s.config)
}

/// The run's anchor mounts on the robot and the tag's on the person.
struct Mounts {
    anchors: Vec<Isometry3<f64>>,
    tag: Isometry3<f64>,
}

impl Mounts {
    fn of(s: &Scenario) -> Self {
        let (offset, yaw, _) = s.config.person.tag_placement();
        let z_turn = |yaw| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        let robot = &s.config.robot;
        Self {
            anchors: (robot.anchors.iter().enumerate())
                .map(|(i, a)| {
                    let at = Translation3::new(a[0], a[1], a[2]);
                    Isometry3::from_parts(at, z_turn(robot.anchor_yaw(i)))
                })
                .collect(),
            tag: Isometry3::from_parts(
                Translation3::new(offset[0], offset[1], offset[2]),
                z_turn(yaw),
            ),
        }
    }

    /// Anchor `k`'s and the tag's poses in the world as it is now.
    fn link(&self, world: &World, k: usize) -> LinkPoses {
        LinkPoses {
            anchor: world.world_from_robot() * self.anchors[k],
            tag: world.world_from_person() * self.tag,
        }
    }
}

/// Every anchor's link poses at `t`, from a world advanced to `t`.
fn poses_at(world: &mut World, s: &Scenario, t: f64) -> Vec<LinkPoses> {
    world.advance_to(t);
    let mounts = Mounts::of(s);
    (0..mounts.anchors.len())
        .map(|k| mounts.link(world, k))
        .collect()
}

fn warehouse_links(c: &mut Criterion) {
    let s = Scenario::load(&worlds_dir().join("warehouse.toml")).expect("warehouse");
    let mut group = c.benchmark_group("links_warehouse");
    // The whole 35 s run: 1400 exchanges with the run's own mix of LOS, hard NLOS and lost links, plus
    // the world steps and the estimators (set-up excluded).
    group.sample_size(10);
    group.throughput(Throughput::Elements(1400));
    group.bench_function("whole_run_35s", |b| {
        b.iter_batched(
            || Simulation::new(&s, 1).expect("sim"),
            |mut sim| {
                let mut sink = Discard(0);
                sim.run(35.0, &mut sink);
                // Returned so that it is dropped after the timing: freeing the world is not part of
                // a link's evaluation.
                (black_box(sink.0), sim)
            },
            criterion::BatchSize::LargeInput,
        )
    });

    for (label, t) in [("los_t5s", 5.0), ("hard_nlos_t27s", 27.0)] {
        let mut world = World::build(&s).expect("world");
        let poses = poses_at(&mut world, &s, t);
        let mut channel = channel_of(&s);
        let mut rng = stream_rng(1, 0, 1);
        let mut devices = Devices::draw(channel.params(), poses.len(), &mut rng);
        group.throughput(Throughput::Elements(poses.len() as u64));
        let mut clock = t;
        group.bench_function(label, |b| {
            b.iter(|| {
                for (i, p) in poses.iter().enumerate() {
                    clock += 0.025;
                    black_box(channel.exchange(&world, i, p, clock, &mut devices, &mut rng));
                }
            })
        });
    }
    group.finish();
}

struct Discard(usize);
impl Observer for Discard {
    fn link(&mut self, l: &LinkOutcome, _: &LinkPoses) {
        self.0 += l.anchor;
    }
    fn update(&mut self, u: &UpdateResult, _: &World) {
        self.0 += u.estimates.len();
    }
}

fn hall_follow_realtime(c: &mut Criterion) {
    let s = Scenario::load(&worlds_dir().join("hall_follow.toml")).expect("hall_follow");
    let mut group = c.benchmark_group("realtime");
    group.sample_size(10);
    // Throughput in "elements" = simulated seconds: criterion's elem/s is the real-time factor.
    group.throughput(Throughput::Elements(40));
    // World building and the initial calibration (2400 exchanges) are set-up, not simulated time.
    group.bench_function("hall_follow_40s_all_estimators", |b| {
        b.iter_batched(
            || Simulation::new(&s, 1).expect("sim"),
            |mut sim| {
                let mut sink = Discard(0);
                sim.run(40.0, &mut sink);
                // Returned so that it is dropped after the timing: freeing the world is not part of
                // the simulation.
                (black_box(sink.0), sim)
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// A square field of `n` metal or concrete 0.5 m boxes scattered at a constant density (one per 36 m²),
/// and random 5 m links: what changes with `n` is only how much world the BVHs hold.
fn obstacle_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("links_vs_obstacles");
    for n in [10usize, 100, 1000, 10_000] {
        let side = 6.0 * (n as f64).sqrt(); // one box per 36 m², whatever n

        let mut rng = stream_rng(9, n as u64, 0);
        let mut text = String::from(
            "[person]\nhas_body = false\npath = { kind = \"static\", position = [-1e4, -1e4] }\n[robot]\npath = { kind = \"static\", position = [-1e4, 1e4] }\n",
        );
        for i in 0..n {
            let (x, y): (f64, f64) = (rng.random_range(0.0..side), rng.random_range(0.0..side));
            let material = if i % 2 == 0 { "metal" } else { "concrete" };
            text += &format!(
                "[[obstacles]]\nshape = \"box\"\ncenter = [{x}, {y}, 1.0]\nsize_m = [0.5, 0.5, 2.0]\nmaterial = \"{material}\"\n"
            );
        }
        let s = Scenario::from_text(text, Path::new("field.toml")).expect("field");
        let world = World::build(&s).expect("world");
        let links: Vec<LinkPoses> = (0..256)
            .map(|_| {
                let (x, y, th): (f64, f64, f64) = (
                    rng.random_range(5.0..side - 5.0),
                    rng.random_range(5.0..side - 5.0),
                    rng.random_range(0.0..std::f64::consts::TAU),
                );
                let a = Isometry3::from_parts(
                    Translation3::new(x, y, 0.6),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), th),
                );
                let t = Isometry3::from_parts(
                    Translation3::new(x + 5.0 * th.cos(), y + 5.0 * th.sin(), 1.0),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), th + std::f64::consts::PI),
                );
                LinkPoses { anchor: a, tag: t }
            })
            .collect();
        let mut channel = channel_of(&s);
        let mut devices = Devices::draw(channel.params(), 4, &mut rng);
        group.throughput(Throughput::Elements(links.len() as u64));
        let mut clock = 0.0;
        group.bench_with_input(BenchmarkId::from_parameter(n), &links, |b, links| {
            b.iter(|| {
                for (i, p) in links.iter().enumerate() {
                    clock += 0.025;
                    black_box(channel.exchange(&world, i % 4, p, clock, &mut devices, &mut rng));
                }
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    warehouse_links,
    hall_follow_realtime,
    obstacle_scaling
);
criterion_main!(benches);
