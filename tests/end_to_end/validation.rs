//! The dw1000 preset against the Hanyang static LOS measurements (issue: mean within 3 cm and SD within
//! 25 % per distance band). Needs `../shared/data`, which every checkout and CI run has beside it.

use uwb_sim::validate::{default_data_dir, hanyang};

#[test]
fn dw1000_preset_reproduces_hanyang_static_los() {
    let c = hanyang::compare(&default_data_dir(), 20).unwrap();
    assert_eq!(c.files, 90);
    for ((lo, hi), measured, simulated) in &c.bands {
        let dm = simulated.mean_m - measured.mean_m;
        let ds = (simulated.sd_m - measured.sd_m) / measured.sd_m;
        assert!(
            dm.abs() <= 0.03,
            "{lo}–{hi} m: mean {} vs {}",
            simulated.mean_m,
            measured.mean_m
        );
        assert!(
            ds.abs() <= 0.25,
            "{lo}–{hi} m: SD {} vs {}",
            simulated.sd_m,
            measured.sd_m
        );
    }
}

/// Held out: the preset fitted on the 0.5 m and 2.0 m anchor heights predicts the 1.0 m height's
/// per-band SDs within 25 % and its means within 3 cm up to 50 m; the 52–60 m band's mean is 5.4 cm
/// short (the README says so), so it is held to 6 cm here. The data's own figures, not the fit's, are
/// the reference.
#[test]
fn a_preset_fitted_on_two_heights_predicts_the_third() {
    let h = hanyang::held_out(&default_data_dir(), 1.0, 20).unwrap();
    assert_eq!(h.fitted_on_m, vec![0.5, 2.0]);
    for ((lo, hi), measured, simulated) in &h.bands {
        let dm = simulated.mean_m - measured.mean_m;
        let ds = (simulated.sd_m - measured.sd_m) / measured.sd_m;
        let allowed = if *hi <= 50 { 0.03 } else { 0.06 };
        assert!(
            dm.abs() <= allowed,
            "{lo}–{hi} m: mean {simulated:?} vs {measured:?}"
        );
        assert!(
            ds.abs() <= 0.25,
            "{lo}–{hi} m: SD {simulated:?} vs {measured:?}"
        );
    }
}

/// The RX − FP level gap the chip's formulas read from the simulated channel impulse response over
/// the Hanyang site's open ground is within 1.5 dB of the measured LOS gap's median in every 10 m band
/// (the data's own `RSSI(dBm)` − `RSSI_fp(dBm)`; 5 seeded device sets).
#[test]
fn the_cirs_level_gap_matches_hanyang_los() {
    let gaps = hanyang::level_gaps(&default_data_dir(), 5).unwrap();
    assert_eq!(gaps.bands.len(), 6);
    for b in &gaps.bands {
        assert!(
            (b.from_cir - b.measured_los).abs() <= 1.5,
            "{:?}: from the CIR {} dB vs measured {} dB",
            b.band_m,
            b.from_cir,
            b.measured_los
        );
    }
}

/// The NLOS excess over LOS in Kolakowski's flat is of the size measured (medians within 30 %),
/// simulated on the same placements in the flat transcribed from the floor plan, and the placements
/// without a direct path read longer than the NLOS ones, as measured. (Their size is not reached: the
/// README says by how much and why.)
#[test]
fn nlos_excess_matches_kolakowski() {
    let rows = uwb_sim::validate::kolakowski::compare(&default_data_dir(), 10).unwrap();
    assert_eq!(
        rows.iter().map(|r| r.label.as_str()).collect::<Vec<_>>(),
        ["NDP NLOS", "NLOS"]
    );
    let (ndp, nlos) = (&rows[0], &rows[1]);
    let deviation = (nlos.simulated_excess_m - nlos.measured_excess_m) / nlos.measured_excess_m;
    assert!(
        deviation.abs() <= 0.30,
        "NLOS: simulated {} vs measured {}",
        nlos.simulated_excess_m,
        nlos.measured_excess_m
    );
    assert!(ndp.measured_excess_m > nlos.measured_excess_m);
    assert!(
        ndp.simulated_excess_m > nlos.simulated_excess_m,
        "NDP {} vs NLOS {}",
        ndp.simulated_excess_m,
        nlos.simulated_excess_m
    );
}

/// `uwbsim validate --dynamic CASE` compares the real walk's position errors with the simulated walk's,
/// per 10 m band; the real side is the replay of the same case: its LS errors per band add up to the
/// fixes with truth that `uwbsim replay` counts for LS.
#[test]
fn dynamic_validation_bands_the_real_and_the_simulated_walk() {
    let case =
        default_data_dir().join("hanyang-outdoor-uwb/Dynamic_measurements/LOS/Trajectory_A/Case_1");
    let case = case.to_str().unwrap();
    let out = crate::uwbsim(&["validate", "--dynamic", case, "--seeds", "2"]).unwrap();
    let rows: Vec<Vec<&str>> = out
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| band"))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    assert!(rows.len() >= 8, "{out}");
    let ls_real_n: usize = rows
        .iter()
        .filter(|r| r[2] == "ls")
        .map(|r| r[3].parse::<usize>().unwrap())
        .sum();
    let replay = crate::uwbsim(&["replay", case]).unwrap();
    let ls = replay
        .lines()
        .find(|l| l.starts_with("ls "))
        .unwrap_or_else(|| panic!("{replay}"));
    let n: usize = ls.split_whitespace().last().unwrap().parse().unwrap();
    assert_eq!(ls_real_n, n, "{out}\n{replay}");
    // Every band has simulated figures too: the walk was simulated over the whole track.
    assert!(rows.iter().all(|r| r[5] != "–"), "{out}");
}

/// Lag-1..4 autocorrelations of a series' increments between consecutive reports (`None`: a gap).
fn increment_correlations(series: &[Vec<Option<f64>>]) -> [f64; 4] {
    let increments: Vec<Vec<Option<f64>>> = series
        .iter()
        .map(|s| {
            s.windows(2)
                .map(|w| match (w[0], w[1]) {
                    // A jump of a decimetre between reports is an outlier entering, not noise.
                    (Some(a), Some(b)) if (b - a).abs() < 0.1 => Some(b - a),
                    _ => None,
                })
                .collect()
        })
        .collect();
    std::array::from_fn(|i| {
        let lag = i + 1;
        let pairs: Vec<(f64, f64)> = increments
            .iter()
            .flat_map(|d| {
                d.iter()
                    .zip(&d[lag..])
                    .filter_map(|(a, b)| Some(((*a)?, (*b)?)))
            })
            .collect();
        let n = pairs.len() as f64;
        let (ma, mb) = pairs
            .iter()
            .fold((0.0, 0.0), |(x, y), (a, b)| (x + a / n, y + b / n));
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (a, b) in &pairs {
            sab += (a - ma) * (b - mb);
            saa += (a - ma) * (a - ma);
            sbb += (b - mb) * (b - mb);
        }
        sab / (saa * sbb).sqrt()
    })
}

/// The Hanyang dynamic devices report the mean of their last three ranges: in the LOS walk's logs the
/// range errors' increments from one report to the next are anticorrelated three reports apart (the
/// draw that leaves the window) and not one apart (white noise's increments would be, at −0.5). The
/// walk simulated with the world's `[ranging] average_of = 3` shows the same signature.
#[test]
fn the_dynamic_walk_reports_three_range_means_as_the_logs_do() {
    use uwb_sim::channel::{LinkOutcome, LinkPoses};
    use uwb_sim::run::{Observer, Simulation, UpdateResult};
    let case =
        default_data_dir().join("hanyang-outdoor-uwb/Dynamic_measurements/LOS/Trajectory_A/Case_1");
    let log = uwb_sim::replay::input::hanyang::read_hanyang(&case).unwrap();
    let real: Vec<Vec<Option<f64>>> = (0..log.anchors.len())
        .map(|a| {
            log.frames
                .iter()
                .map(|f| {
                    let (range, truth) = (f.ranges[a]?, f.truth_in_robot?);
                    Some(range - (truth - log.anchors[a]).norm())
                })
                .collect()
        })
        .collect();

    struct Errors(Vec<Vec<Option<f64>>>);
    impl Observer for Errors {
        fn link(&mut self, l: &LinkOutcome, _: &LinkPoses) {
            if self.0.len() <= l.anchor {
                self.0.resize(l.anchor + 1, Vec::new());
            }
            self.0[l.anchor].push(l.range_m.map(|r| r - l.true_range_m));
        }
        fn update(&mut self, _: &UpdateResult, _: &uwb_sim::world::World) {}
    }
    let world = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../worlds/validation/hanyang_dynamic.toml"
    );
    let scenario = uwb_sim::scenario::Scenario::load(world.as_ref()).unwrap();
    assert_eq!(scenario.config.ranging.average_of, 3);
    let mut simulated = Errors(Vec::new());
    let mut sim = Simulation::new(&scenario, 1).unwrap();
    sim.run(60.0, &mut simulated);

    for (what, series) in [("real", &real), ("simulated", &simulated.0)] {
        let c = increment_correlations(series);
        assert!(c[2] < -0.15 && c[0] > -0.2, "{what}: lags 1–4 {c:?}");
        assert!(
            c[1].abs() < 0.1 && c[3].abs() < 0.1,
            "{what}: lags 1–4 {c:?}"
        );
    }
}

/// `--offset-from OTHER`: the antenna-delay offset fitted on another case of the same devices moves
/// the simulated ranges onto that case's measured median error, and the compared case, left out of
/// the fit, then has its LS position-error median within 30 % of the real one in all five 10 m bands
/// and its p95 in at least four; with the static data set's offset the nearest band's median is 1.7
/// times the real one.
#[test]
fn a_held_out_antenna_delay_offset_brings_the_simulated_walk_onto_the_real_one() {
    let dir = default_data_dir().join("hanyang-outdoor-uwb/Dynamic_measurements");
    let (los, nlos) = (
        dir.join("LOS/Trajectory_A/Case_1"),
        dir.join("NLOS/Trajectory_A/Case_1"),
    );
    // Per LS row: the median's and the p95's sim/real ratios.
    let ls_ratios = |out: &str| -> Vec<(f64, f64)> {
        out.lines()
            .filter(|l| l.starts_with("| ") && l.contains("| ls |"))
            .map(|l| l.split('|').map(str::trim).collect::<Vec<_>>())
            .map(|r| {
                let ratio = |i: usize| -> f64 {
                    r[i].parse()
                        .unwrap_or_else(|_| panic!("column {i} of {r:?} is no ratio:\n{out}"))
                };
                (ratio(6), ratio(9))
            })
            .collect()
    };
    let within = |x: f64| (x - 1.0).abs() <= 0.3;
    let args = |extra: &[&str]| {
        let mut a = vec![
            "validate",
            "--dynamic",
            los.to_str().unwrap(),
            "--seeds",
            "4",
        ];
        a.extend_from_slice(extra);
        crate::uwbsim(&a).unwrap()
    };
    let held_out = args(&["--offset-from", nlos.to_str().unwrap()]);
    let ratios = ls_ratios(&held_out);
    assert_eq!(ratios.len(), 5, "{held_out}");
    assert!(ratios.iter().all(|r| within(r.0)), "{held_out}");
    assert!(
        ratios.iter().filter(|r| within(r.1)).count() >= 4,
        "{held_out}"
    );
    let preset = args(&[]);
    let nearest = ls_ratios(&preset).first().copied();
    assert!(nearest.is_some_and(|r| r.0 > 1.3), "{preset}");
    // The fit is on the NLOS case: its measured median range error (+0.126 m against its track)
    // replaces the static devices' offset.
    let line = held_out
        .lines()
        .find(|l| l.starts_with("antenna-delay offset fitted on"))
        .unwrap_or_else(|| panic!("{held_out}"));
    assert!(
        line.contains("NLOS") && line.contains("+0.126 m real"),
        "{line}"
    );
    let e = crate::uwbsim(&["validate", "--offset-from", nlos.to_str().unwrap()]).unwrap_err();
    assert!(e.contains("--dynamic"), "{e}");
    let mut same = vec!["validate", "--dynamic", los.to_str().unwrap()];
    same.extend(["--offset-from", los.to_str().unwrap()]);
    let e = crate::uwbsim(&same).unwrap_err();
    assert!(e.contains("another case") && e.lines().count() == 1, "{e}");
}

/// The Hanyang static logs' RX level dips where the floor bounce cancels the direct path (the
/// two-ray nulls) are in the simulated channel impulse response too: every measured dip has a
/// simulated one at most two files (4 m) further out. (The logs' dips lie 7–12 % nearer than the
/// two-ray formula puts them, the simulated ones on it; the simulation also dips at nulls of higher
/// order the logs barely show.) 20 device sets, as `uwbsim validate` simulates.
#[test]
fn the_hanyang_ground_bounce_dips_are_simulated() {
    let heights = uwb_sim::validate::ground_bounce::compare(&default_data_dir(), 20).unwrap();
    assert_eq!(heights.len(), 3);
    for h in &heights {
        assert!(!h.measured.is_empty(), "{} m: no measured dip", h.height_m);
        for m in &h.measured {
            assert!(
                h.simulated
                    .iter()
                    .any(|s| (m.distance_m..=m.distance_m + 4).contains(&s.distance_m)),
                "{} m: measured dip at {} m, simulated {:?}",
                h.height_m,
                m.distance_m,
                h.simulated
            );
        }
    }
}

/// The simulated CIR's features against the Kolakowski accumulator dumps (first path over peak,
/// rise time, RMS delay spread; medians per exchange). The flat's tail time scale is fitted on the
/// LOS log alone, and it is the scale the shipped flat carries; the NLOS and NDP logs are held out.
/// What is asserted within 30 %: every LOS feature, the NLOS first path over peak and rise time, the
/// NDP first path over peak and delay spread; the NLOS spread within 35 %; the NDP rise time (3.3 ns
/// measured: a later arrival 4 ns after the first path is the strongest in that log) is not reached.
/// The fit runs on 5 seeds (the command on 20); its grid steps by 0.05. The RX − FP gap each NLOS
/// log adds over the LOS log's is held within 2 dB of the chip's. The LOS gap itself reads 2.2 dB
/// under the chip's: the log holds arrivals 3–6 taps after the edge within 1–6 dB of its peak, where
/// this placement's floor and ceiling bounces fall (0.97 and 1.26 m longer), 4–15 dB over the
/// simulated ones.
#[test]
fn the_cir_features_follow_the_kolakowski_logs() {
    use uwb_sim::validate::{kolakowski, kolakowski_cir};
    let fits =
        kolakowski_cir::fit_tail_time_scale(&default_data_dir(), kolakowski::FLAT, 5).unwrap();
    let best = kolakowski_cir::ScaleFit::best(&fits).unwrap();
    let flat = uwb_sim::scenario::Scenario::from_text(
        kolakowski::FLAT.to_string(),
        std::path::Path::new("worlds/validation/kolakowski_flat.toml"),
    )
    .unwrap();
    let shipped = flat.config.channel.cir.unwrap().tail_time_scale;
    assert!(
        (best.scale - shipped).abs() <= 0.05 + 1e-9,
        "the LOS log fits best at {} ({:?})",
        best.scale,
        fits
    );
    let rows = kolakowski_cir::compare(&default_data_dir(), kolakowski::FLAT, 20).unwrap();
    let within = |label: &str, what: &str, sim: f64, meas: f64, tol: f64| {
        let d = (sim - meas) / meas;
        assert!(
            d.abs() <= tol,
            "{label} {what}: simulated {sim:.3}, measured {meas:.3} ({:+.0} %)",
            100.0 * d
        );
    };
    // Tolerances of first path / peak, rise time and delay spread per label (None: not reached).
    let tolerances = [
        ("LOS", [Some(0.30), Some(0.30), Some(0.30)]),
        ("NLOS", [Some(0.30), Some(0.30), Some(0.35)]),
        ("NDP NLOS", [Some(0.30), None, Some(0.30)]),
    ];
    assert_eq!(rows.len(), tolerances.len());
    for (r, (label, tol)) in rows.iter().zip(tolerances) {
        assert_eq!(r.label, label);
        let (m, s) = (&r.measured, &r.simulated);
        let pairs = [
            ("first path / peak", s.fp_to_peak, m.fp_to_peak),
            ("rise", s.rise_time_ns, m.rise_time_ns),
            ("spread", s.rms_delay_spread_ns, m.rms_delay_spread_ns),
        ];
        for ((what, sim, meas), tol) in pairs.into_iter().zip(tol) {
            if let Some(tol) = tol {
                within(label, what, sim, meas, tol);
            }
        }
    }
    // What each obstruction adds to the RX − FP gap over the LOS log's, within 2 dB of what the
    // chip reported (held out: nothing was fitted on the NLOS and NDP logs, nor on any level).
    let los = &rows[0];
    for r in &rows[1..] {
        let measured = r.measured_gap_db - los.measured_gap_db;
        let simulated = r.simulated_gap_db - los.simulated_gap_db;
        assert!(
            (simulated - measured).abs() <= 2.0,
            "{}: the gap over the LOS log's is {simulated:+.2} dB simulated, {measured:+.2} dB measured",
            r.label
        );
    }
}
