//! Frames per second of the whole paper pipeline: four noisy ranges in, all six outputs (LS, T̃^C, T̃^R,
//! T̃^F, RWLS, M-HB) out, on one core. Goal (issue 2): at least 2 million frames per second.

#![allow(missing_docs, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use uwb_sim::paper::{PaperSetup, Pipeline, ReferencePath, reproduce};
use uwb_sim::rng::stream_rng;

fn pipeline(c: &mut Criterion) {
    let setup = PaperSetup::paper().expect("paper setup");
    let (calibration, ranges) = setup
        .calibrate(&mut stream_rng(1, 0, 0))
        .expect("calibration");
    let samples: Vec<_> = ReferencePath::Square.samples(2000, setup.speed).collect();
    let mut group = c.benchmark_group("paper_pipeline");
    group.throughput(Throughput::Elements(samples.len() as u64));
    group.bench_function("square_lap_2000_frames", |b| {
        let mut rng = stream_rng(1, 0, 1);
        b.iter(|| {
            let mut p = Pipeline::new(&setup, calibration.clone(), &ranges).expect("pipeline");
            let mut acc = 0.0;
            for &(t, truth) in &samples {
                acc += p.step(t, truth, &mut rng).expect("step")[3];
            }
            black_box(acc)
        })
    });
    group.finish();

    // The whole `uwbsim paper --seeds 20` computation (calibration included), for reference.
    let mut group = c.benchmark_group("paper_command");
    group.sample_size(10);
    group.bench_function("reproduce_20_seeds", |b| {
        b.iter(|| black_box(reproduce(&setup, 1, 20).expect("reproduce")))
    });
    group.finish();
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
