//! Recording and replay benchmarks (issue 4):
//! - the cost of recording `hall_follow.toml` (its own 40 s, and 600 s), against the same run unrecorded;
//! - bytes per simulated minute (printed once);
//! - replay throughput: updates re-estimated per second from a recording read into memory.

#![allow(missing_docs, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use uwb_sim::channel::{LinkOutcome, LinkPoses};
use uwb_sim::record::{Recorder, RecordingInfo};
use uwb_sim::replay::{read_recorded, replay_recorded};
use uwb_sim::run::{Observer, RunReport, Simulation, UpdateResult};
use uwb_sim::scenario::Scenario;
use uwb_sim::world::World;

fn hall_follow() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/hall_follow.toml"))
        .expect("hall_follow")
}

fn info(s: &Scenario, seconds: f64) -> RecordingInfo {
    RecordingInfo {
        command_line: "bench".into(),
        seed: 1,
        world_file: s.file.display().to_string(),
        world_text: s.text.clone(),
        duration_s: seconds,
    }
}

/// The report and the recorder, as `uwbsim run` feeds them.
struct Both(RunReport, Recorder);
impl Observer for Both {
    fn link(&mut self, l: &LinkOutcome, p: &LinkPoses) {
        self.0.add_link(l);
        self.1.link(l, p);
    }
    fn update(&mut self, u: &UpdateResult, w: &World) {
        self.0.add_update(u);
        self.1.update(u, w);
    }
}

fn record(s: &Scenario, seconds: f64, path: &Path) -> u64 {
    let mut sim = Simulation::new(s, 1).expect("sim");
    let recorder = Recorder::create(path, &sim, &info(s, seconds)).expect("recorder");
    let mut both = Both(RunReport::for_methods(sim.method_names()), recorder);
    let progress = sim.run(seconds, &mut both);
    both.1.finish(progress).expect("finish").bytes
}

fn recording_overhead(c: &mut Criterion) {
    let s = hall_follow();
    let dir = std::env::temp_dir().join(format!("uwbsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("bench.mcap");
    let bytes = record(&s, 60.0, &path);
    eprintln!(
        "hall_follow recording: {bytes} bytes per simulated minute ({:.1} KiB)",
        bytes as f64 / 1024.0
    );

    let mut group = c.benchmark_group("recording_hall_follow");
    group.sample_size(10);
    for seconds in [40.0, 600.0] {
        // Elements = simulated seconds: elem/s is the real-time factor. Set-up (world, calibration)
        // is included in both, as it is in `uwbsim run`.
        group.throughput(Throughput::Elements(seconds as u64));
        group.bench_function(format!("unrecorded_{seconds}s"), |b| {
            b.iter(|| {
                let mut sim = Simulation::new(&s, 1).expect("sim");
                let mut report = RunReport::for_methods(sim.method_names());
                sim.run(seconds, &mut report);
                black_box(report.summary_json())
            })
        });
        group.bench_function(format!("recorded_{seconds}s"), |b| {
            b.iter(|| black_box(record(&s, seconds, &path)))
        });
    }
    group.finish();

    // Replay: re-estimate a 600 s recording (6000 updates) already read into memory.
    record(&s, 600.0, &path);
    let run = read_recorded(&path).expect("read");
    let selected = run.estimators.clone();
    let mut group = c.benchmark_group("replay");
    group.throughput(Throughput::Elements(run.updates.len() as u64));
    group.sample_size(10);
    group.bench_function("hall_follow_600s_updates", |b| {
        b.iter(|| black_box(replay_recorded(&run, &selected, None).expect("replay")))
    });
    group.bench_function("read_600s_recording", |b| {
        b.iter(|| black_box(read_recorded(&path).expect("read").updates.len()))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, recording_overhead);
criterion_main!(benches);
