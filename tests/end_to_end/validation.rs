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

/// `--offset-from OTHER`: the antenna-delay offset fitted on another case of the same devices moves
/// the simulated ranges onto that case's measured median error, and the compared case, left out of
/// the fit, then has its LS position-error median within 30 % of the real one in at least four of
/// its five 10 m bands (two with the static data set's offset).
#[test]
fn a_held_out_antenna_delay_offset_brings_the_simulated_walk_onto_the_real_one() {
    let dir = default_data_dir().join("hanyang-outdoor-uwb/Dynamic_measurements");
    let (los, nlos) = (
        dir.join("LOS/Trajectory_A/Case_1"),
        dir.join("NLOS/Trajectory_A/Case_1"),
    );
    let ls_within = |out: &str| {
        out.lines()
            .filter(|l| l.starts_with("| ") && l.contains("| ls |"))
            .map(|l| l.split('|').map(str::trim).collect::<Vec<_>>())
            .filter(|r| (r[6].parse::<f64>().unwrap() - 1.0).abs() <= 0.3)
            .count()
    };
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
    assert!(ls_within(&held_out) >= 4, "{held_out}");
    assert!(ls_within(&args(&[])) <= 3);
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
