//! Nanoseconds per frame of each estimator on the paper's layout, with noisy frames (Table 1 channel)
//! along a 5 m circle.

#![allow(missing_docs, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;
use uwb_localize::{
    AnchorLayout, Calibration, ComponentWise, EkfParams, Estimator, LeastSquares,
    ModifiedHyperbolic, NllsParams, NonlinearLs, RangeEkf, RangeFrame, ResidualWeighted,
};

fn frames(layout: &AnchorLayout, n: usize) -> Vec<RangeFrame> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let bias = [-0.010, -0.180, 0.056, -0.029];
    let noise = Normal::new(0.0, 0.05).expect("normal");
    (0..n)
        .map(|k| {
            let th = k as f64 / n as f64 * std::f64::consts::TAU;
            let tag = Point3::new(2.5 * th.cos(), 2.5 * th.sin(), 0.594);
            let ranges = layout
                .anchors()
                .iter()
                .zip(bias)
                .map(|(a, b)| Some((tag - a).norm() + b + noise.sample(&mut rng)))
                .collect();
            RangeFrame::new(k as f64 * 0.1, ranges)
        })
        .collect()
}

fn bench_estimator(c: &mut Criterion, name: &str, frames: &[RangeFrame], mut est: impl Estimator) {
    let mut group = c.benchmark_group("estimate");
    group.throughput(Throughput::Elements(frames.len() as u64));
    group.bench_function(name, |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for f in frames {
                acc += est.estimate(black_box(f)).map_or(0.0, |e| e.position.x);
            }
            black_box(acc)
        })
    });
    group.finish();
}

fn estimators(c: &mut Criterion) {
    let layout = AnchorLayout::rectangle(0.502, 0.510, 0.594).expect("layout");
    let frames = frames(&layout, 1000);
    let h = 0.594;
    bench_estimator(
        c,
        "ls",
        &frames,
        LeastSquares::planar(layout.clone(), h).expect("ls"),
    );
    bench_estimator(
        c,
        "rwls",
        &frames,
        ResidualWeighted::new(layout.clone(), h).expect("rwls"),
    );
    bench_estimator(
        c,
        "mhb",
        &frames,
        ModifiedHyperbolic::paper(layout.clone(), h).expect("mhb"),
    );
    let calibration = Calibration::none();
    bench_estimator(
        c,
        "component_wise",
        &frames,
        ComponentWise::new(layout.clone(), h, calibration).expect("cw"),
    );
}

/// The EKF per range update: each frame's four ranges at their own slot times (prediction and update
/// per range), the track started again at each pass over the frames.
fn ekf(c: &mut Criterion) {
    let layout = AnchorLayout::rectangle(0.502, 0.510, 0.594).expect("layout");
    let frames: Vec<RangeFrame> = frames(&layout, 1000)
        .into_iter()
        .map(|f| {
            let t = f.t;
            f.with_times((0..4).map(|i| t + 0.025 * i as f64).collect())
        })
        .map(|mut f| {
            f.t += 0.075;
            f
        })
        .collect();
    let mut group = c.benchmark_group("estimate");
    group.throughput(Throughput::Elements(4 * frames.len() as u64));
    for (name, params) in [
        ("ekf_per_range", EkfParams::default()),
        (
            "ekf_three_modes_per_range",
            EkfParams {
                slow_accel_psd: 0.01,
                ..EkfParams::default()
            },
        ),
        (
            "ekf_bias_states_per_range",
            EkfParams {
                bias_states: true,
                ..EkfParams::default()
            },
        ),
    ] {
        let mut est = RangeEkf::new(layout.clone(), 0.594, params).expect("ekf");
        group.bench_function(name, |b| {
            b.iter(|| {
                est.reset();
                let mut acc = 0.0;
                for f in &frames {
                    acc += est.estimate(black_box(f)).map_or(0.0, |e| e.position.x);
                }
                black_box(acc)
            })
        });
    }
    group.finish();
    let nlls = NonlinearLs::planar(layout.clone(), 0.594, NllsParams::default()).expect("nlls");
    bench_estimator(c, "nlls", &frames, nlls);
}

criterion_group!(benches, estimators, ekf);
criterion_main!(benches);
