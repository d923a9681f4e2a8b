//! The per-anchor range calibration against what it was given: a known bias pattern (a function of
//! bearing and distance, as an antenna's group delay and a level-dependent leading edge give) is
//! recovered from noisy samples, gross outliers do not bend it, ranges corrected with it localize
//! the tag as unbiased ranges do, and files are checked on the way in.

#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use uwb_localize::range_calibration::FitOptions;
use uwb_localize::registry::{self, EstimatorSpec, Setup};
use uwb_localize::{
    AnchorLayout, Calibration, Estimator, NllsParams, NonlinearLs, RangeCalibration, RangeFrame,
    RangeSample, SignalLevels,
};

/// The bias of anchor `i` at bearing θ (from the anchor) and distance d: a cardioid-like pattern of
/// ±6 cm, turned per anchor, and 1 cm per metre, with an offset per anchor (paper Table 1's spread).
fn true_bias(i: usize, theta: f64, d: f64) -> f64 {
    const OFFSET: [f64; 4] = [-0.010, -0.180, 0.056, -0.029];
    OFFSET[i] + 0.06 * (theta - i as f64).cos() + 0.02 * (2.0 * theta).sin() + 0.01 * d
}

fn bias_at(layout: &AnchorLayout, i: usize, tag: &Point3<f64>) -> f64 {
    let a = layout.anchors()[i];
    true_bias(i, (tag.y - a.y).atan2(tag.x - a.x), (tag - a).norm())
}

/// A calibration walk: 16 bearings × 1–5 m, `cycles` noisy ranges per point and anchor.
fn walk(layout: &AnchorLayout, cycles: usize, sd: f64, rng: &mut ChaCha8Rng) -> Vec<RangeSample> {
    let noise = Normal::new(0.0, sd).unwrap();
    let mut out = Vec::new();
    for k in 0..16 {
        let a = std::f64::consts::TAU * k as f64 / 16.0;
        for d in [1.0, 2.0, 3.0, 4.0, 5.0] {
            let tag = Point3::new(d * a.cos(), d * a.sin(), PAPER_HEIGHT);
            for _ in 0..cycles {
                for i in 0..layout.len() {
                    let range = (tag - layout.anchors()[i]).norm()
                        + bias_at(layout, i, &tag)
                        + noise.sample(rng);
                    out.push(RangeSample {
                        anchor: i,
                        tag,
                        range,
                        levels: None,
                    });
                }
            }
        }
    }
    out
}

/// The calibration of `samples` with the documented defaults.
fn fit(layout: &AnchorLayout, samples: &[RangeSample]) -> RangeCalibration {
    RangeCalibration::fit(layout, samples, &FitOptions::default(), "walk").unwrap()
}

#[test]
fn a_known_bias_pattern_is_recovered_between_the_walks_points() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let samples = walk(&layout, 10, 0.03, &mut rng);
    let cal = fit(&layout, &samples);
    let correction = cal.for_layout(&layout).unwrap();
    // Checked at places the walk never stood: random bearings, 1.2–4.8 m.
    let (mut worst, mut sum_sq, mut n): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for _ in 0..2000 {
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let d: f64 = rng.random_range(1.2..4.8);
        let tag = Point3::new(d * a.cos(), d * a.sin(), PAPER_HEIGHT);
        for i in 0..4 {
            let e = correction.bias(i, &tag) - bias_at(&layout, i, &tag);
            worst = worst.max(e.abs());
            sum_sq += e * e;
            n += 1.0;
        }
    }
    // Each of the walk's points averages 10 ranges of 3 cm noise (0.95 cm SD); the interpolation of
    // the ±8 cm pattern over 22.5° nodes adds under 2 mm. So: under 1 cm RMS, 2.5 cm at worst.
    let rms = (sum_sq / n).sqrt();
    println!("bias error RMS {rms} m, worst {worst} m");
    assert!(rms < 0.01 && worst < 0.025, "RMS {rms} m, worst {worst} m");
    for a in &cal.anchors {
        assert!(
            (a.residual_rms_m - 0.03).abs() < 0.005,
            "residual {} m against 3 cm of noise",
            a.residual_rms_m
        );
        // A 3σ cut drops 0.27 % of Gaussian samples per pass.
        assert!(
            a.rejected * 100 <= a.samples,
            "{} of {} rejected",
            a.rejected,
            a.samples
        );
    }
}

#[test]
fn gross_outliers_are_rejected_not_fitted() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut samples = walk(&layout, 10, 0.03, &mut rng);
    // One range in twenty is a blocked first path (+1…+4 m) or a false early detection (−1…−3 m).
    let mut spoiled = 0;
    for (k, s) in samples.iter_mut().enumerate() {
        if k % 20 == 7 {
            s.range += if k % 40 == 7 { 2.5 } else { -2.0 };
            spoiled += 1;
        }
    }
    let cal = fit(&layout, &samples);
    let rejected: usize = cal.anchors.iter().map(|a| a.rejected).sum();
    assert!(
        rejected >= spoiled && rejected < spoiled + samples.len() / 100,
        "{rejected} rejected, {spoiled} spoiled"
    );
    let correction = cal.for_layout(&layout).unwrap();
    let tag = Point3::new(2.5, 1.0, PAPER_HEIGHT);
    for i in 0..4 {
        let e = (correction.bias(i, &tag) - bias_at(&layout, i, &tag)).abs();
        assert!(e < 0.015, "anchor {i}: {e} m");
    }
}

#[test]
fn corrected_ranges_localize_like_unbiased_ones() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cal = fit(&layout, &walk(&layout, 10, 0.03, &mut rng));
    let raw = NonlinearLs::planar(layout.clone(), PAPER_HEIGHT, NllsParams::default()).unwrap();
    let mut corrected = raw
        .clone()
        .with_correction(cal.for_layout(&layout).unwrap());
    let mut raw = raw;
    let (mut e_raw, mut e_cor) = (0.0, 0.0);
    for k in 0..200 {
        let a = k as f64 * 0.7;
        let d = 1.5 + (k % 7) as f64 * 0.5;
        let tag = Point3::new(d * a.cos(), d * a.sin(), PAPER_HEIGHT);
        let ranges = (0..4)
            .map(|i| Some((tag - layout.anchors()[i]).norm() + bias_at(&layout, i, &tag)))
            .collect();
        let frame = RangeFrame::new(k as f64, ranges);
        e_raw += (raw.estimate(&frame).unwrap().position - tag).xy().norm() / 200.0;
        e_cor += (corrected.estimate(&frame).unwrap().position - tag)
            .xy()
            .norm()
            / 200.0;
    }
    // Table 1's offsets alone put the raw fix decimetres off; corrected, what is left is the table's
    // error (under 1 cm RMS per range, above), which a 0.5 m array turns into a few centimetres.
    println!("mean error raw {e_raw} m, corrected {e_cor} m");
    assert!(e_raw > 0.2, "raw mean error {e_raw} m");
    assert!(
        e_cor < 0.04 && e_cor < e_raw / 10.0,
        "corrected mean error {e_cor} m"
    );
}

#[test]
fn the_registry_applies_it_to_the_estimators_beyond_the_paper_and_proposed_rcal() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let cal = fit(&layout, &walk(&layout, 5, 0.02, &mut rng));
    let none = Calibration::none();
    let setup = Setup {
        layout: &layout,
        tag_height: PAPER_HEIGHT,
        calibration: &none,
        range_calibration: Some(&cal),
    };
    let tag = Point3::new(3.0, -1.0, PAPER_HEIGHT);
    let frame = RangeFrame::new(
        0.0,
        (0..4)
            .map(|i| Some((tag - layout.anchors()[i]).norm() + bias_at(&layout, i, &tag)))
            .collect(),
    );
    let error = |spec: &EstimatorSpec| match registry::build(spec, &setup).unwrap() {
        registry::Built::Causal(mut e) => (e.estimate(&frame).unwrap().position - tag).xy().norm(),
        registry::Built::Offline(_) => unreachable!(),
    };
    assert!(error(&EstimatorSpec::named("nlls")) < 0.02);
    assert!(
        error(&registry::proposed_range_calibrated()) < error(&EstimatorSpec::named("proposed"))
    );
    let mut off = EstimatorSpec::named("nlls");
    off.params.insert(
        registry::RANGE_CALIBRATION.into(),
        registry::ParamValue::Bool(false),
    );
    let raw = error(&off);
    assert!(
        raw > 5.0 * error(&EstimatorSpec::named("nlls")),
        "switched off, the biases stay: {raw}"
    );
    assert_eq!(
        registry::default_specs(true)
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>(),
        [
            "ls",
            "rwls",
            "mhb",
            "proposed",
            "proposed_rcal",
            "nlls",
            "ekf"
        ]
    );
}

#[test]
fn it_follows_anchor_positions_and_refuses_a_layout_it_was_not_fitted_for() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let cal = fit(&layout, &walk(&layout, 3, 0.02, &mut rng));
    // The same anchors numbered in another order get their own biases.
    let mut swapped: Vec<_> = layout.anchors().to_vec();
    swapped.swap(0, 1);
    let swapped = AnchorLayout::new(swapped).unwrap();
    let tag = Point3::new(2.0, 2.0, PAPER_HEIGHT);
    let (a, b) = (
        cal.for_layout(&layout).unwrap(),
        cal.for_layout(&swapped).unwrap(),
    );
    assert_eq!(a.bias(0, &tag), b.bias(1, &tag));
    assert_eq!(a.bias(1, &tag), b.bias(0, &tag));
    let mut moved: Vec<_> = layout.anchors().to_vec();
    moved[2].x += 0.1;
    let err = cal
        .for_layout(&AnchorLayout::new(moved).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("anchor 2") && err.contains("not in the calibration"),
        "{err}"
    );
}

#[test]
fn files_round_trip_and_bad_ones_are_refused() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let cal = fit(&layout, &walk(&layout, 3, 0.02, &mut rng));
    let json = serde_json::to_string(&cal).unwrap();
    let back: RangeCalibration = serde_json::from_str(&json).unwrap();
    assert_eq!(back, cal);
    let bad = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
        edit(&mut v);
        serde_json::from_str::<RangeCalibration>(&v.to_string())
            .unwrap_err()
            .to_string()
    };
    assert!(bad(&|v| v["anchors"][1]["nodes_m"][0][3] = 99.0.into()).contains("beyond"));
    assert!(bad(&|v| v["anchors"][0]["distances_m"][1] = 0.0.into()).contains("increasing"));
    assert!(bad(&|v| v["anchors"] = serde_json::json!([])).contains("no anchors"));
    assert!(bad(&|v| v["extra"] = 1.into()).contains("unknown field"));
    let row_short = bad(&|v| {
        v["anchors"][0]["nodes_m"][0].as_array_mut().unwrap().pop();
    });
    assert!(row_short.contains("same number"), "{row_short}");
    let unordered = bad(&|v| v["level_bias"] = serde_json::json!([[-80.0, 0.1], [-90.0, 0.0]]));
    assert!(unordered.contains("range bias table"), "{unordered}");
    let mut nan_level = walk(&layout, 3, 0.02, &mut rng);
    nan_level[5].levels = Some(SignalLevels {
        rx_dbm: -80.0,
        fp_dbm: f64::NAN,
    });
    let err = RangeCalibration::fit(&layout, &nan_level, &FitOptions::default(), "x").unwrap_err();
    assert!(err.to_string().contains("sample 5"), "{err}");
    // Too few samples for an anchor, and samples of an anchor the layout lacks.
    let few: Vec<RangeSample> = walk(&layout, 1, 0.02, &mut rng)
        .into_iter()
        .filter(|s| s.anchor != 3 || s.tag.x > 4.0)
        .collect();
    let err = RangeCalibration::fit(&layout, &few, &FitOptions::default(), "few").unwrap_err();
    assert!(err.to_string().contains("anchor 3"), "{err}");
    let mut stray = few.clone();
    stray[0].anchor = 7;
    assert!(RangeCalibration::fit(&layout, &stray, &FitOptions::default(), "x").is_err());
}

/// Turned tables: a walk facing away with the known pattern and one turned by +90° with the pattern
/// plus 0.2 m. Facing is interpolated linearly in the relative heading, which is the walking direction
/// against the bearing of the person's centre (the tag less its offset on the person), and held at the
/// outermost table beyond it; without a facing the table facing away applies.
#[test]
fn turned_tables_interpolate_in_the_relative_heading_of_the_persons_centre() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let away = walk(&layout, 6, 0.0, &mut rng);
    let turned: Vec<RangeSample> = away
        .iter()
        .map(|s| RangeSample {
            range: s.range + 0.2,
            ..*s
        })
        .collect();
    let offset = [0.3, -0.22];
    let cal = RangeCalibration::fit_turned(
        &layout,
        &away,
        &[(90.0, turned)],
        offset,
        &FitOptions::default(),
        "walk",
    )
    .unwrap();
    let c = cal.for_layout(&layout).unwrap();
    // The person's centre 3 m out at 30°, the tag in their right hand as they walk towards `phi`.
    let centre = nalgebra::Vector2::new(
        3.0 * 30f64.to_radians().cos(),
        3.0 * 30f64.to_radians().sin(),
    );
    let tag_of = |phi: f64| {
        let (c, s) = (phi.cos(), phi.sin());
        Point3::new(
            centre.x + c * offset[0] - s * offset[1],
            centre.y + s * offset[0] + c * offset[1],
            PAPER_HEIGHT,
        )
    };
    for i in 0..4 {
        for (relative_deg, extra) in [
            (0.0, 0.0),
            (45.0, 0.1),
            (90.0, 0.2),
            (150.0, 0.2),
            (-30.0, 0.0),
        ] {
            let phi = (30.0f64 + relative_deg).to_radians();
            let tag = tag_of(phi);
            let got = c.bias_facing(i, &tag, Some(phi)) - c.bias(i, &tag);
            assert!(
                (got - extra).abs() < 2e-3,
                "anchor {i} at {relative_deg}°: {got} vs {extra}"
            );
        }
        let tag = tag_of(2.0);
        assert_eq!(c.bias_facing(i, &tag, None), c.bias(i, &tag));
    }
    // Round trip, and tables the calibration cannot hold are refused.
    let json = serde_json::to_string(&cal).unwrap();
    let back: RangeCalibration = serde_json::from_str(&json).unwrap();
    assert_eq!(back, cal);
    for (from, to, reason) in [
        (
            "\"relative_heading_deg\":90.0",
            "\"relative_heading_deg\":0.0",
            "not 0",
        ),
        (
            "\"relative_heading_deg\":90.0",
            "\"relative_heading_deg\":270.0",
            "(−180, 180]",
        ),
        (
            "\"tag_offset_m\":[0.3,-0.22]",
            "\"tag_offset_m\":[3.0,-0.22]",
            "tag_offset_m",
        ),
    ] {
        assert!(json.contains(from), "{json}");
        let e = serde_json::from_str::<RangeCalibration>(&json.replace(from, to)).unwrap_err();
        assert!(e.to_string().contains(reason), "{to}: {e}");
    }
}

/// APS011 Table 2, 500 MHz, 16 MHz PRF, as printed (cm from −93 dBm in 2 dB steps): an independent
/// copy of what the chip adds, against which the correction is checked.
/// The RMS error of `correction`'s bias (place and levels) against the truth over 2000 random places
/// 1.2–4.8 m out, each with levels drawn by `draw`, which also gives the levels' true part of the bias.
fn correction_error_rms(
    layout: &AnchorLayout,
    correction: &uwb_localize::RangeCorrection,
    rng: &mut ChaCha8Rng,
    draw: impl Fn(&mut ChaCha8Rng) -> (SignalLevels, f64),
) -> f64 {
    let (mut sum_sq, mut n) = (0.0, 0.0);
    for _ in 0..2000 {
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let d: f64 = rng.random_range(1.2..4.8);
        let tag = Point3::new(d * a.cos(), d * a.sin(), PAPER_HEIGHT);
        let (levels, level_part) = draw(rng);
        for i in 0..layout.len() {
            let got = correction.bias(i, &tag) + correction.level_bias(Some(&levels));
            let e = got - bias_at(layout, i, &tag) - level_part;
            sum_sq += e * e;
            n += 1.0;
        }
    }
    (sum_sq / n).sqrt()
}

fn aps011_500_16_m(fp_dbm: f64) -> f64 {
    const CM: [f64; 17] = [
        11.0, 10.6, 9.7, 8.4, 6.5, 3.6, 0.0, -3.1, -5.9, -8.4, -10.9, -12.7, -14.3, -16.3, -17.9,
        -18.7, -19.8,
    ];
    let x = ((fp_dbm + 93.0) / 2.0).clamp(0.0, 16.0);
    let i = (x.floor() as usize).min(15);
    (CM[i] + (x - i as f64) * (CM[i + 1] - CM[i])) / 100.0
}

/// Ranges that carry the chip's level bias at a first-path level that changes independently of
/// where the tag is (a body or a wall weakening the first path): with the chip's table the
/// calibration recovers the place-dependent bias and removes the level's by each range's own level,
/// whatever the level; without it the level's part is left in the residual.
#[test]
fn the_level_correction_removes_the_chips_bias_by_each_ranges_own_level() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let samples: Vec<RangeSample> = walk(&layout, 10, 0.03, &mut rng)
        .into_iter()
        .map(|s| {
            let fp: f64 = rng.random_range(-96.0..-58.0);
            RangeSample {
                range: s.range + aps011_500_16_m(fp),
                levels: Some(SignalLevels {
                    rx_dbm: fp,
                    fp_dbm: fp,
                }),
                ..s
            }
        })
        .collect();
    let options = FitOptions {
        level_bias: Some(uwb_localize::RangeBiasTable::aps011(false, false)),
        ..FitOptions::default()
    };
    let corrected = RangeCalibration::fit(&layout, &samples, &options, "walk").unwrap();
    let plain = fit(&layout, &samples);
    for a in &corrected.anchors {
        assert!(
            (a.residual_rms_m - 0.03).abs() < 0.005,
            "{}",
            a.residual_rms_m
        );
    }
    // The level's part (±0.15 m, about 9 cm RMS over these levels) stays in the plain fit's residual.
    for a in &plain.anchors {
        assert!(a.residual_rms_m > 0.07, "{}", a.residual_rms_m);
    }
    // Saved and loaded, the calibration keeps the table it removed.
    let text = serde_json::to_string(&corrected).unwrap();
    let loaded: RangeCalibration = serde_json::from_str(&text).unwrap();
    assert_eq!(loaded, corrected);
    let correction = loaded.for_layout(&layout).unwrap();
    let rms = correction_error_rms(&layout, &correction, &mut rng, |rng| {
        let fp: f64 = rng.random_range(-100.0..-55.0);
        let levels = SignalLevels {
            rx_dbm: fp + 3.0,
            fp_dbm: fp,
        };
        (levels, aps011_500_16_m(fp))
    });
    assert!(rms < 0.01, "bias error RMS {rms} m");
    // A range without levels gets the place's bias only.
    assert_eq!(correction.level_bias(None), 0.0);
}

/// The excess a weakened first path adds, against the RX − FP gap: none up to APS006's 6 dB mark,
/// then 5 cm per dB (a body or a wall), as a test pattern.
fn gap_excess(gap_db: f64) -> f64 {
    0.05 * (gap_db - 6.0).max(0.0)
}

/// Ranges whose excess follows the gap, the gap drawn independently of where the tag is: fitted with
/// the gap curve, the calibration recovers both the place's bias and the curve (corrected ranges
/// within 1 cm RMS of the truth at any place and gap) and its residual is the noise; without it the
/// excess stays in the residual. A walk whose gaps never pass the mark gets no curve.
#[test]
fn the_gap_curve_removes_the_excess_a_weakened_first_path_adds() {
    let layout = paper_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let samples: Vec<RangeSample> = walk(&layout, 10, 0.03, &mut rng)
        .into_iter()
        .map(|s| {
            let gap: f64 = rng.random_range(0.0..16.0);
            RangeSample {
                range: s.range + gap_excess(gap),
                levels: Some(SignalLevels {
                    rx_dbm: -80.0,
                    fp_dbm: -80.0 - gap,
                }),
                ..s
            }
        })
        .collect();
    let options = FitOptions {
        gap_bias: true,
        ..FitOptions::default()
    };
    let with = RangeCalibration::fit(&layout, &samples, &options, "walk").unwrap();
    let plain = fit(&layout, &samples);
    let curve = with.gap_bias.as_ref().expect("a curve");
    assert_eq!(curve.nodes_db.first(), Some(&6.0));
    for a in &with.anchors {
        assert!(
            (a.residual_rms_m - 0.03).abs() < 0.005,
            "{}",
            a.residual_rms_m
        );
    }
    // The excess, about 16 cm RMS over these gaps, less what the tables can take of its mean.
    for a in &plain.anchors {
        assert!(a.residual_rms_m > 0.09, "{}", a.residual_rms_m);
    }
    let text = serde_json::to_string(&with).unwrap();
    let loaded: RangeCalibration = serde_json::from_str(&text).unwrap();
    assert_eq!(loaded, with);
    let correction = loaded.for_layout(&layout).unwrap();
    let rms = correction_error_rms(&layout, &correction, &mut rng, |rng| {
        let gap: f64 = rng.random_range(0.0..15.5);
        let levels = SignalLevels {
            rx_dbm: -75.0,
            fp_dbm: -75.0 - gap,
        };
        (levels, gap_excess(gap))
    });
    assert!(rms < 0.01, "bias error RMS {rms} m");
    assert!(correction.corrects_gap());

    // Gaps under the mark only: nothing to fit, no curve.
    let los: Vec<RangeSample> = samples
        .iter()
        .map(|s| RangeSample {
            levels: Some(SignalLevels {
                rx_dbm: -80.0,
                fp_dbm: -83.0,
            }),
            ..*s
        })
        .collect();
    let none = RangeCalibration::fit(&layout, &los, &options, "walk").unwrap();
    assert!(none.gap_bias.is_none());

    // A file whose curve is not increasing in gap is refused with the field named.
    let bad = text.replace("\"nodes_db\":[6.0,8.0", "\"nodes_db\":[8.0,6.0");
    assert_ne!(bad, text);
    let err = serde_json::from_str::<RangeCalibration>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("gap_bias"), "{err}");
    // So is one that does not start at 0: it would move every line-of-sight range.
    let shifted = text.replace("\"bias_m\":[0.0,", "\"bias_m\":[0.1,");
    assert_ne!(shifted, text);
    let err = serde_json::from_str::<RangeCalibration>(&shifted)
        .unwrap_err()
        .to_string();
    assert!(err.contains("first node"), "{err}");
}
