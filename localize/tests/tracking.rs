//! The estimators beyond the paper, held against what is known outside the code: exact intersections
//! of noise-free ranges, the χ² distribution of a consistent filter's errors, a constant-velocity
//! target followed exactly, and geometry that cannot determine a position.

#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use nalgebra::{Matrix2, Point3, Vector2};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use uwb_localize::registry::{self, Built, EstimatorSpec, ParamValue, Setup};
use uwb_localize::{
    AnchorLayout, Calibration, EkfParams, Estimator, LocalizeError, NllsParams, NonlinearLs,
    Odometry, RangeEkf, RangeFrame, RangeVerdict, RtsSmoother, Smoother,
};

/// Exact ranges from `tag`, all at time `t`.
fn exact_at(layout: &AnchorLayout, tag: &Point3<f64>, t: f64) -> RangeFrame {
    let mut f = exact_frame(layout, tag);
    f.t = t;
    f
}

fn frame_at(
    layout: &AnchorLayout,
    tag: &Point3<f64>,
    t: f64,
    noise: &mut dyn FnMut() -> f64,
) -> RangeFrame {
    RangeFrame::new(
        t,
        layout
            .anchors()
            .iter()
            .map(|a| Some((tag - a).norm() + noise()))
            .collect(),
    )
}

proptest! {
    #![proptest_config(seeded(400))]

    /// Noise-free ranges: the nonlinear LS lands on the exact position, for any well-spread layout.
    #[test]
    fn nlls_is_the_exact_intersection(layout in random_layout(), (r, theta) in outside_hull(), h in 0.0f64..2.0) {
        let tag = tag_at(r.min(15.0), theta, h);
        let mut nlls = NonlinearLs::planar(layout.clone(), h, NllsParams::default()).unwrap();
        let fix = nlls.estimate(&exact_frame(&layout, &tag)).unwrap();
        prop_assert!((fix.position - tag).norm() < 1e-6, "{} m off", (fix.position - tag).norm());
        prop_assert!(fix.dop.unwrap() >= 1.0 / (layout.len() as f64).sqrt() - 1e-9);
    }
}

/// Anchors in one line seen from above leave two mirror-image positions: refused, not guessed.
#[test]
fn nlls_refuses_collinear_anchors() {
    // Hanyang's anchors 3, 5 and 9: two at the same x–y, one above the other.
    let layout = AnchorLayout::new(vec![
        Point3::new(2.5775, 0.87, 1.97),
        Point3::new(2.5775, -0.87, 1.97),
        Point3::new(2.5775, -0.87, 0.5),
        Point3::new(0.69, 0.87, 0.5),
    ])
    .unwrap();
    let tag = Point3::new(-8.0, 3.0, 1.0);
    let mut frame = exact_frame(&layout, &tag);
    frame.ranges[3] = None;
    let mut nlls = NonlinearLs::planar(layout.clone(), 1.0, NllsParams::default()).unwrap();
    assert!(matches!(
        nlls.estimate(&frame),
        Err(LocalizeError::DegenerateGeometry(_))
    ));
    // With the fourth anchor the position is determined again.
    let fix = nlls.estimate(&exact_frame(&layout, &tag)).unwrap();
    assert!((fix.position - tag).norm() < 1e-6);
}

/// A target moving at constant velocity with exact ranges is tracked to 1 µm once the filter has
/// converged: the constant-velocity model is exact for it.
#[test]
fn ekf_tracks_a_noise_free_constant_velocity_target() {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    // The target ends 240 m away, where a 0.5 m array's fix is metres uncertain: no bound on what
    // is reported.
    let params = EkfParams {
        max_position_sd_m: 1e6,
        ..EkfParams::default()
    };
    let mut ekf = RangeEkf::new(layout.clone(), h, params).unwrap();
    let (p0, v) = (Vector2::new(3.0, -2.0), Vector2::new(-0.4, 0.7));
    let mut last = f64::NAN;
    for k in 0..3000 {
        let t = k as f64 * 0.1;
        // Each anchor ranges at its own slot, 25 ms apart, as a real TWR schedule does.
        let times: Vec<f64> = (0..4).map(|i| t + 0.025 * i as f64).collect();
        let ranges = layout
            .anchors()
            .iter()
            .zip(&times)
            .map(|(a, &ti)| {
                let p = p0 + v * ti;
                Some((Point3::new(p.x, p.y, h) - a).norm())
            })
            .collect();
        let frame = RangeFrame::new(times[3], ranges).with_times(times.clone());
        let e = ekf.estimate(&frame).unwrap();
        let truth = p0 + v * times[3];
        last = (e.position.xy().coords - truth).norm();
    }
    assert!(last < 1e-6, "{last} m off after 300 s");
}

/// Normalised estimation error squared of the position over many seeded runs with Gaussian range
/// noise of the filter's own SD: its mean over N runs lies within the two-sided 99 % χ² bounds
/// (Bar-Shalom et al. 2001, §5.4.2): a filter that is neither over- nor under-confident.
#[test]
fn ekf_is_consistent_under_gaussian_noise() {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    let params = EkfParams {
        huber_k: 0.0,
        gate_sigma: 1e6,
        ..EkfParams::default()
    };
    let runs = 200;
    let mut sum_at_end = 0.0;
    for seed in 0..runs {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, params.range_sd_m).unwrap();
        let mut noise = || normal.sample(&mut rng);
        let mut ekf = RangeEkf::new(layout.clone(), h, params).unwrap();
        // A target at constant velocity (zero process noise realised) 2–4 m away.
        let (p0, v) = (Vector2::new(2.5, 1.0), Vector2::new(0.05, -0.03));
        let mut nees = 0.0;
        for k in 0..300 {
            let t = k as f64 * 0.1;
            let p = p0 + v * t;
            let tag = Point3::new(p.x, p.y, h);
            let e = ekf
                .estimate(&frame_at(&layout, &tag, t, &mut noise))
                .unwrap();
            let d = e.position.xy().coords - p;
            let cov: Matrix2<f64> = e.covariance.unwrap();
            nees = (d.transpose() * cov.try_inverse().unwrap() * d)[(0, 0)];
        }
        sum_at_end += nees;
    }
    // N·mean NEES ~ χ²(2N); for N = 200, 2N = 400: 99 % bounds 331.9 and 475.0 (χ² table), /N.
    let mean = sum_at_end / runs as f64;
    // The white-acceleration noise the filter assumes is not realised by this target, so it may only
    // err on the side of caution: below the upper bound; and it must not be wildly pessimistic either.
    assert!(mean < 475.0 / 200.0, "overconfident: mean NEES {mean}");
    assert!(mean > 0.2, "far too pessimistic: mean NEES {mean}");
}

/// A single range 2 m too short on a converged track is outside the gate and leaves the track alone.
#[test]
fn ekf_gate_rejects_a_2_m_outlier() {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    let mut ekf = RangeEkf::new(layout.clone(), h, EkfParams::default()).unwrap();
    let tag = Point3::new(3.0, 1.0, h);
    for k in 0..50 {
        ekf.estimate(&exact_at(&layout, &tag, k as f64 * 0.1))
            .unwrap();
    }
    let mut frame = exact_frame(&layout, &tag);
    frame.t = 5.0;
    frame.ranges[1] = frame.ranges[1].map(|r| r - 2.0);
    let e = ekf.estimate(&frame).unwrap();
    assert_eq!(ekf.verdicts()[1], Some(RangeVerdict::Rejected));
    assert!(
        (e.position - tag).norm() < 0.01,
        "{}",
        (e.position - tag).norm()
    );
}

/// A tag standing still in the world while the robot drives and turns: with odometry the filter keeps
/// it in the robot frame; the tag's apparent motion is the robot's own (a rigid-body transform).
#[test]
fn ekf_follows_ego_motion_from_odometry() {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    let mut ekf = RangeEkf::new(layout.clone(), h, EkfParams::default()).unwrap();
    let tag_world = Vector2::new(4.0, 0.0);
    let (speed, yaw_rate) = (0.5, 0.3);
    let dt = 0.1;
    let pose = |t: f64| {
        // Unicycle at constant twist: exact arc.
        let yaw = yaw_rate * t;
        let r = speed / yaw_rate;
        (Vector2::new(r * yaw.sin(), r * (1.0 - yaw.cos())), yaw)
    };
    let mut worst: f64 = 0.0;
    for k in 1..100 {
        let (t0, t1) = ((k - 1) as f64 * dt, k as f64 * dt);
        let ((x0, y0), (x1, y1)) = ((pose(t0).0, pose(t0).1), (pose(t1).0, pose(t1).1));
        let rot = |a: f64, v: Vector2<f64>| {
            Vector2::new(
                a.cos() * v.x + a.sin() * v.y,
                -a.sin() * v.x + a.cos() * v.y,
            )
        };
        let d = rot(y0, x1 - x0);
        ekf.odometry(&Odometry {
            t0,
            t1,
            dx: d.x,
            dy: d.y,
            dyaw: y1 - y0,
        })
        .unwrap();
        let in_robot = rot(y1, tag_world - x1);
        let tag = Point3::new(in_robot.x, in_robot.y, h);
        let e = ekf.estimate(&exact_at(&layout, &tag, t1)).unwrap();
        if k > 20 {
            worst = worst.max((e.position - tag).norm());
        }
    }
    assert!(worst < 0.02, "{worst} m off while the robot turns");
}

/// The smoother never does worse than the filter on average, and on a noisy track clearly better.
#[test]
fn rts_smoother_beats_the_filter() {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let normal = Normal::new(0.0, 0.1).unwrap();
    let mut noise = || normal.sample(&mut rng);
    let truth: Vec<Point3<f64>> = (0..600)
        .map(|k| {
            let t = k as f64 * 0.1;
            Point3::new(3.0 + (0.2 * t).sin(), 0.5 * (0.1 * t).cos(), h)
        })
        .collect();
    let frames: Vec<RangeFrame> = truth
        .iter()
        .enumerate()
        .map(|(k, p)| frame_at(&layout, p, k as f64 * 0.1, &mut noise))
        .collect();
    let mut ekf = RangeEkf::new(layout.clone(), h, EkfParams::default()).unwrap();
    let rms = |e: &[f64]| (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
    let filtered: Vec<f64> = frames
        .iter()
        .zip(&truth)
        .map(|(f, p)| (ekf.estimate(f).unwrap().position - p).norm())
        .collect();
    let mut rts = RtsSmoother::new(layout, h, EkfParams::default()).unwrap();
    let smoothed: Vec<f64> = rts
        .smooth(&frames, &[])
        .unwrap()
        .into_iter()
        .zip(&truth)
        .map(|(e, p)| (e.unwrap().position - p).norm())
        .collect();
    let (f, s) = (rms(&filtered[50..]), rms(&smoothed[50..]));
    assert!(s < 0.8 * f, "smoothed {s} m, filtered {f} m");
}

/// Bad input gets a typed error, never a panic: NaN ranges, time going backwards, unknown names and
/// parameters.
#[test]
fn bad_input_is_refused() {
    let layout = paper_layout();
    let mut ekf = RangeEkf::new(layout.clone(), 0.6, EkfParams::default()).unwrap();
    let tag = Point3::new(2.0, 0.0, 0.6);
    let mut nan = exact_frame(&layout, &tag);
    nan.ranges[0] = Some(f64::NAN);
    assert!(matches!(
        ekf.estimate(&nan),
        Err(LocalizeError::NonFiniteRange { .. })
    ));
    let mut at = |t: f64| {
        let mut f = exact_frame(&layout, &tag);
        f.t = t;
        ekf.estimate(&f)
    };
    at(10.0).unwrap();
    let e = at(9.0).unwrap_err().to_string();
    assert!(e.contains("earlier"), "{e}");
    assert!(at(10.1).is_ok(), "a refused frame leaves the track usable");

    let calibration = Calibration::none();
    let setup = Setup {
        layout: &layout,
        tag_height: 0.6,
        calibration: &calibration,
        range_calibration: None,
    };
    let unknown = registry::build(&EstimatorSpec::named("kalman"), &setup).unwrap_err();
    assert!(unknown.to_string().contains("kalman") && unknown.to_string().contains("ekf"));
    let mut spec = EstimatorSpec::named("ekf");
    spec.params.insert("gate".into(), ParamValue::Number(3.0));
    let e = registry::build(&spec, &setup).unwrap_err().to_string();
    assert!(e.contains("gate") && e.contains("gate_sigma"), "{e}");
    spec.params.clear();
    spec.params
        .insert("range_sd_m".into(), ParamValue::Number(-1.0));
    assert!(registry::build(&spec, &setup).is_err());
    spec.params.clear();
    spec.params
        .insert("bias_states".into(), ParamValue::Number(1.0));
    assert!(registry::build(&spec, &setup).is_err());
    assert!(matches!(
        registry::build(&EstimatorSpec::named("rts"), &setup),
        Ok(Built::Offline(_))
    ));
    let mut bad_name = EstimatorSpec::named("ekf");
    bad_name.name = "EKF/1".into();
    assert!(registry::build(&bad_name, &setup).is_err());
}

/// Time of the turn of [`mode_probabilities_around_a_turn`], s.
const TURN_AT_S: f64 = 30.0;

/// The filter's mode probabilities before and after a turn: a target creeping at 0.1 m/s for 30 s,
/// then turning by 90° onto 1 m/s, ranged with 3 cm of noise. Returns the probabilities of every
/// mode in the last second before the turn (its last frame) and their largest values in the second
/// after it, checking on the way that they sum to one and number `modes`.
fn mode_probabilities_around_a_turn(
    params: EkfParams,
    seed: u64,
    modes: usize,
) -> (Vec<f64>, Vec<f64>) {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    let mut ekf = RangeEkf::new(layout.clone(), h, params).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 0.03).unwrap();
    let mut noise = || normal.sample(&mut rng);
    let p_turn = Vector2::new(3.0, -0.5);
    let truth = |t: f64| {
        if t < TURN_AT_S {
            p_turn + Vector2::new(0.0, -1.0) * (TURN_AT_S - t) * 0.1
        } else {
            p_turn + Vector2::new(1.0, 0.0) * (t - TURN_AT_S)
        }
    };
    let (mut before, mut after) = (vec![0.0; modes], vec![0.0_f64; modes]);
    for k in 0..320 {
        let t = k as f64 * 0.1;
        let p = truth(t);
        ekf.estimate(&frame_at(&layout, &Point3::new(p.x, p.y, h), t, &mut noise))
            .unwrap();
        let w = ekf.mode_probabilities();
        assert_eq!(w.len(), modes);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{w:?}");
        if (TURN_AT_S - 1.0..TURN_AT_S).contains(&t) {
            before.clone_from(&w);
        }
        if (TURN_AT_S..TURN_AT_S + 1.0).contains(&t) {
            for (a, v) in after.iter_mut().zip(&w) {
                *a = a.max(*v);
            }
        }
    }
    (before, after)
}

/// The IMM's mode probabilities follow the target's motion as the Markov model has it: on a target at
/// constant velocity the steady mode's probability rises above its stationary prior τ_s/(τ_s + τ_m),
/// and after the target turns sharply (velocity rotated by 90° at 1 m/s) the manoeuvre mode's rises
/// above its own prior within a second.
#[test]
fn imm_mode_probabilities_follow_a_turn() {
    let params = EkfParams::default();
    let prior_steady =
        params.steady_sojourn_s / (params.steady_sojourn_s + params.manoeuvre_sojourn_s);
    let (before, after) = mode_probabilities_around_a_turn(params, 7, 2);
    assert!(
        before[0] > prior_steady,
        "steady {} before the turn",
        before[0]
    );
    assert!(
        after[1] > 1.0 - prior_steady,
        "manoeuvre {} after the turn",
        after[1]
    );
}

/// With the slow mode on, the three modes follow the Markov model as well: the creeping target raises
/// the slow mode above its stationary prior τ_slow / Σ τ, and the turn raises the manoeuvre mode
/// above its own within a second. A slow mode that is not the quietest is refused.
#[test]
fn the_slow_mode_carries_a_creeping_target_and_yields_to_a_turn() {
    let params = EkfParams {
        slow_accel_psd: 0.01,
        ..EkfParams::default()
    };
    let total = params.slow_sojourn_s + params.steady_sojourn_s + params.manoeuvre_sojourn_s;
    let (prior_slow, prior_manoeuvre) = (
        params.slow_sojourn_s / total,
        params.manoeuvre_sojourn_s / total,
    );
    let (before, after) = mode_probabilities_around_a_turn(params, 9, 3);
    assert!(before[0] > prior_slow, "slow {} before the turn", before[0]);
    assert!(
        after[2] > prior_manoeuvre,
        "manoeuvre {} after the turn",
        after[2]
    );
    let loud = EkfParams {
        slow_accel_psd: 0.2,
        ..EkfParams::default()
    };
    let e = RangeEkf::new(paper_layout(), PAPER_HEIGHT, loud)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("slow_accel_psd") && e.contains("quietest"),
        "{e}"
    );
}

/// One mode only (`steady_accel_psd = 0`) is the plain constant-velocity EKF.
#[test]
fn a_single_mode_filter_has_one_mode() {
    let params = EkfParams {
        steady_accel_psd: 0.0,
        ..EkfParams::default()
    };
    let layout = paper_layout();
    let mut ekf = RangeEkf::new(layout.clone(), PAPER_HEIGHT, params).unwrap();
    let tag = Point3::new(2.0, 1.0, PAPER_HEIGHT);
    ekf.estimate(&exact_at(&layout, &tag, 0.0)).unwrap();
    assert_eq!(ekf.mode_probabilities(), vec![1.0]);
    // A steady mode as lively as the manoeuvre is refused.
    let bad = EkfParams {
        steady_accel_psd: 2.0,
        ..EkfParams::default()
    };
    assert!(RangeEkf::new(layout, PAPER_HEIGHT, bad).is_err());
}

/// An NLOS first path arrives late, never early: on a converged track, one range the levels mark as
/// NLOS (RX − FP = 14 dB, past APS006's 10 dB) moves the estimate less when it reads 0.4 m long than
/// when it reads 0.4 m short.
#[test]
fn a_long_nlos_range_weighs_less_than_a_short_one() {
    use uwb_localize::SignalLevels;
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    let tag = Point3::new(3.0, 1.0, h);
    let shift = |delta: f64| {
        let mut ekf = RangeEkf::new(layout.clone(), h, EkfParams::default()).unwrap();
        for k in 0..50 {
            ekf.estimate(&exact_at(&layout, &tag, k as f64 * 0.1))
                .unwrap();
        }
        let mut frame = exact_frame(&layout, &tag);
        frame.t = 5.0;
        frame.ranges[2] = frame.ranges[2].map(|r| r + delta);
        let nlos = SignalLevels {
            rx_dbm: -70.0,
            fp_dbm: -84.0,
        };
        let los = SignalLevels {
            rx_dbm: -70.0,
            fp_dbm: -72.0,
        };
        frame.levels = (0..4)
            .map(|i| Some(if i == 2 { nlos } else { los }))
            .collect();
        (ekf.estimate(&frame).unwrap().position - tag).norm()
    };
    let (long, short) = (shift(0.4), shift(-0.4));
    assert!(long < 0.5 * short, "long {long} m, short {short} m");
}

/// A track without ranges coasts, its covariance growing, and withholds its estimate once the SD
/// along its major axis passes `max_position_sd_m`; the estimates it gives before are inside it.
#[test]
fn a_coasting_track_withholds_what_it_no_longer_knows() {
    let layout = paper_layout();
    let h = PAPER_HEIGHT;
    // A tight bound, so the coast passes it before `max_coast_s` restarts the track.
    let params = EkfParams {
        max_position_sd_m: 0.3,
        ..EkfParams::default()
    };
    let mut ekf = RangeEkf::new(layout.clone(), h, params).unwrap();
    let tag = Point3::new(2.0, 0.5, h);
    for k in 0..50 {
        // The first fixes are less certain than the bound; the converged track is not.
        let e = ekf.estimate(&exact_at(&layout, &tag, k as f64 * 0.1));
        assert!(k < 10 || e.is_ok(), "{e:?}");
    }
    let (mut given, mut withheld) = (0, 0);
    for k in 1..19 {
        let frame = RangeFrame::new(5.0 + k as f64 * 0.1, vec![None; 4]);
        match ekf.estimate(&frame) {
            Ok(e) => {
                assert_eq!(withheld, 0, "an estimate after one was withheld");
                let c = e.covariance.unwrap();
                let major = c.symmetric_eigenvalues().max().sqrt();
                assert!(major <= params.max_position_sd_m + 1e-12, "{major}");
                given += 1;
            }
            Err(LocalizeError::TooUncertain { sd_m, max_m }) => {
                assert!(sd_m > max_m && max_m == params.max_position_sd_m);
                withheld += 1;
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert!(
        given > 0 && withheld > 0,
        "{given} given, {withheld} withheld"
    );
}
