//! `uwbsim replay`: a recording replays to its run's own table; logs replay through the same
//! estimators (exact on exact ranges); the Hanyang dynamic cases print beside the authors' figures.

use crate::common::*;
use crate::uwbsim;

/// The error table of a `run` or `replay` report: from its header line to the end, without the
/// recording line `run` adds.
fn table(report: &str) -> String {
    let start = report.find("method ").unwrap();
    report[start..]
        .lines()
        .take_while(|l| !l.starts_with("recording:") && !l.starts_with("replay recording:"))
        .collect::<Vec<_>>()
        .join("\n")
        .trim_end()
        .to_string()
}

#[test]
fn replaying_a_recording_reproduces_its_runs_table_exactly() {
    for world in ["hall_follow.toml", "crowd.toml"] {
        let dir = temp_dir("replay-rec");
        let mcap = dir.join("run.mcap");
        let world_path = repo().join("worlds").join(world);
        let run = uwbsim(&[
            "run",
            world_path.to_str().unwrap(),
            "--duration",
            "20",
            "--seed",
            "3",
            "--out",
            mcap.to_str().unwrap(),
        ])
        .unwrap();
        let replay = uwbsim(&["replay", mcap.to_str().unwrap()]).unwrap();
        assert_eq!(table(&run), table(&replay), "{world}");
        assert!(table(&run).lines().count() > 12, "{run}");

        // A subset of estimators gives those rows, with the same figures.
        let subset = uwbsim(&[
            "replay",
            mcap.to_str().unwrap(),
            "--estimators",
            "proposed,ls",
        ])
        .unwrap();
        // Rows compared by their fields: the label column's width follows the longest name shown.
        let rows = |t: &str, m: &str| -> Vec<String> {
            table(t)
                .lines()
                .filter(|l| l.starts_with(m))
                .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
                .collect()
        };
        for m in ["ls ", "proposed "] {
            assert_eq!(rows(&subset, m), rows(&run, m), "{world} {m}");
        }
        assert!(rows(&subset, "rwls").is_empty() && rows(&subset, "mhb").is_empty());
    }
}

#[test]
fn a_killed_runs_recording_replays_what_it_holds() {
    let dir = temp_dir("replay-trunc");
    let mcap = dir.join("run.mcap");
    uwbsim(&["run", "--duration", "60", "--out", mcap.to_str().unwrap()]).unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = uwbsim(&["replay", cut.to_str().unwrap()]).unwrap();
    assert!(out.contains("incomplete"), "{out}");
    let updates: usize = out
        .split(", ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((100..600).contains(&updates), "{out}");
}

#[test]
fn exact_ranges_in_a_csv_log_give_exact_least_squares_fixes() {
    let dir = temp_dir("replay-csv");
    let anchors = [
        ("A0", [0.3, 0.2, 0.9]),
        ("A1", [0.3, -0.2, 0.9]),
        ("A2", [-0.3, -0.2, 0.5]),
        ("A3", [-0.3, 0.2, 0.5]),
    ];
    let tag_z = 1.0;
    let mut a = String::from("anchor,x_m,y_m,z_m\n");
    for (name, p) in &anchors {
        a += &format!("{name},{},{},{}\n", p[0], p[1], p[2]);
    }
    let (mut r, mut t) = (
        String::from("t_s,anchor,range_m\n"),
        String::from("t_s,x_m,y_m\n"),
    );
    for k in 0..50 {
        let time = k as f64 * 0.1;
        let (x, y) = (2.0 + (time * 0.7).cos() * 1.5, (time * 0.5).sin() * 2.0);
        for (i, (name, p)) in anchors.iter().enumerate() {
            let d = ((x - p[0]).powi(2) + (y - p[1]).powi(2) + (tag_z - p[2]).powi(2)).sqrt();
            r += &format!("{},{name},{d}\n", time + i as f64 * 0.002);
        }
        t += &format!("{},{x},{y}\n", time + 0.006);
    }
    for (name, text) in [("anchors.csv", &a), ("ranges.csv", &r), ("truth.csv", &t)] {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let out = uwbsim(&[
        "replay",
        dir.join("ranges.csv").to_str().unwrap(),
        "--anchors",
        dir.join("anchors.csv").to_str().unwrap(),
        "--truth",
        dir.join("truth.csv").to_str().unwrap(),
        "--estimators",
        "ls,rwls",
    ])
    .unwrap();
    assert!(out.contains("50 frames, 50 with truth"), "{out}");
    for m in ["ls ", "rwls "] {
        let row = out.lines().find(|l| l.starts_with(m)).unwrap();
        let max: f64 = row.split_whitespace().nth(6).unwrap().parse().unwrap();
        assert!(max < 1e-3, "{row}");
    }
    // A malformed row is named by file, line and column.
    std::fs::write(
        dir.join("bad.csv"),
        "t_s,anchor,range_m\n0.0,A0,1.0\n0.1,A1,-2\n",
    )
    .unwrap();
    let e = uwbsim(&[
        "replay",
        dir.join("bad.csv").to_str().unwrap(),
        "--anchors",
        dir.join("anchors.csv").to_str().unwrap(),
    ])
    .unwrap_err();
    assert!(e.contains("bad.csv:3:3"), "{e}");
    let e = uwbsim(&["replay", dir.join("ranges.csv").to_str().unwrap()]).unwrap_err();
    assert!(e.contains("--anchors"), "{e}");
}

#[test]
fn hanyang_dynamic_cases_print_beside_the_authors_figures() {
    let data =
        uwb_sim::validate::default_data_dir().join("hanyang-outdoor-uwb/Dynamic_measurements");
    for case in ["LOS", "NLOS"] {
        let dir = data.join(case).join("Trajectory_A/Case_1");
        let out = uwbsim(&["replay", dir.to_str().unwrap()]).unwrap();
        assert!(out.contains("authors' LS RMSE_2d"), "{out}");
        assert!(out.contains("authors' ESKF RMSE_2d"), "{out}");
        for m in ["ls ", "rwls ", "mhb ", "proposed "] {
            assert!(
                out.lines().any(|l| l.starts_with(m)),
                "{case}: no {m} row\n{out}"
            );
        }
        // The median LS fix is within a factor of two of the authors' own LS RMSE_2d (their solver
        // differs; the median is robust to the few far-off fixes of three-range frames).
        let row = out.lines().find(|l| l.starts_with("ls ")).unwrap();
        let median: f64 = row.split_whitespace().nth(4).unwrap().parse().unwrap();
        assert!((0.4..2.0).contains(&median), "{case}: {row}");
    }
}

#[test]
fn bad_replay_inputs_get_one_clear_line() {
    let dir = temp_dir("replay-bad");
    let fake = dir.join("fake.mcap");
    std::fs::write(&fake, "not an mcap file").unwrap();
    let e = uwbsim(&["replay", fake.to_str().unwrap()]).unwrap_err();
    assert!(e.contains("fake.mcap") && e.contains("MCAP"), "{e}");
    let e = uwbsim(&["replay", dir.join("absent.mcap").to_str().unwrap()]).unwrap_err();
    assert!(e.contains("absent.mcap"), "{e}");
    let case = uwb_sim::validate::default_data_dir()
        .join("hanyang-outdoor-uwb/Dynamic_measurements/LOS/Trajectory_A/Case_1");
    let e = uwbsim(&["replay", case.to_str().unwrap(), "--estimators", "kalman"]).unwrap_err();
    assert!(
        e.contains("kalman") && e.contains("proposed") && e.contains("ekf"),
        "{e}"
    );
    let e = uwbsim(&["run", "--no-record", "--estimators", "rts"]).unwrap_err();
    assert!(e.contains("rts") && e.contains("offline"), "{e}");
    let other = dir.join("notes.txt");
    std::fs::write(&other, "x").unwrap();
    let e = uwbsim(&["replay", other.to_str().unwrap()]).unwrap_err();
    assert!(
        e.contains("notes.txt") && e.contains("not a replay input"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
    // A chip configuration the DW1000 lacks, and a level correction without a fit to put it in.
    let e = uwbsim(&[
        "replay",
        case.to_str().unwrap(),
        "--fit-range-calibration",
        dir.join("c.json").to_str().unwrap(),
        "--level-correction",
        "6/16",
    ])
    .unwrap_err();
    assert!(
        e.contains("--level-correction") && e.contains("channel 6"),
        "{e}"
    );
    let e = uwbsim(&[
        "replay",
        case.to_str().unwrap(),
        "--level-correction",
        "5/16",
    ])
    .unwrap_err();
    assert!(e.contains("--fit-range-calibration"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    // The CSV-only options are refused where they would be ignored.
    let e = uwbsim(&["replay", case.to_str().unwrap(), "--tag-height", "1.2"]).unwrap_err();
    assert!(
        e.contains("--tag-height") && e.contains("CSV logs only") && e.contains("Hanyang"),
        "{e}"
    );
    let e = uwbsim(&[
        "replay",
        fake.to_str().unwrap(),
        "--frame-window",
        "0.1",
        "--truth",
        "t.csv",
    ])
    .unwrap_err();
    assert!(
        e.contains("--truth, --frame-window") && e.contains("recording"),
        "{e}"
    );
}

/// The Hanyang goals, held out: each case's range calibration is fitted on the *other* case (LOS on
/// NLOS, NLOS on LOS), then the case replays through the tracking filter and the smoother in
/// `uwbsim replay`'s own table: causal RMSE ≤ 0.55 m with no fix off by more than 5 m, smoothed RMSE
/// ≤ 0.40 m.
#[test]
fn hanyang_cases_meet_the_goals_with_a_calibration_fitted_on_the_other_case() {
    let data =
        uwb_sim::validate::default_data_dir().join("hanyang-outdoor-uwb/Dynamic_measurements");
    let dir = temp_dir("hanyang-cal");
    let case = |c: &str| data.join(c).join("Trajectory_A/Case_1");
    for (fit, apply) in [("LOS", "NLOS"), ("NLOS", "LOS")] {
        let cal = dir.join(format!("{fit}.json"));
        let out = uwbsim(&[
            "replay",
            case(fit).to_str().unwrap(),
            "--estimators",
            "ekf",
            "--fit-range-calibration",
            cal.to_str().unwrap(),
        ])
        .unwrap();
        assert!(out.contains("residual RMS"), "{out}");
        let out = uwbsim(&[
            "replay",
            case(apply).to_str().unwrap(),
            "--range-calibration",
            cal.to_str().unwrap(),
        ])
        .unwrap();
        let field = |m: &str, k: usize| -> f64 {
            let row = out.lines().find(|l| l.starts_with(m)).unwrap();
            row.split_whitespace()
                .rev()
                .nth(k)
                .unwrap()
                .parse()
                .unwrap()
        };
        // Columns from the right: n, max, p95, median, RMSE.
        let (ekf_rmse, ekf_max, rts_rmse) = (field("ekf+", 4), field("ekf+", 1), field("rts ", 4));
        println!(
            "{apply} with {fit}'s calibration: ekf RMSE {ekf_rmse} max {ekf_max}, rts RMSE {rts_rmse}"
        );
        assert!(ekf_rmse <= 0.55 && ekf_max <= 5.0, "{apply}\n{out}");
        assert!(rts_rmse <= 0.40, "{apply}\n{out}");
        assert!(
            out.lines().any(|l| l.starts_with("proposed_rcal+")),
            "{out}"
        );
    }
    // Fitting and judging on one log in one command is refused.
    let e = uwbsim(&[
        "replay",
        case("LOS").to_str().unwrap(),
        "--fit-range-calibration",
        dir.join("x.json").to_str().unwrap(),
        "--range-calibration",
        dir.join("LOS.json").to_str().unwrap(),
    ])
    .unwrap_err();
    assert!(e.contains("fit on one log"), "{e}");
}

/// `--estimator` adds a variant written as a world's `estimators` entry, in `run` and in `replay`:
/// its row follows the selected ones; a name already taken or a parameter the kind does not have is
/// refused, naming it.
#[test]
fn an_estimator_variant_is_given_on_the_command_line() {
    let variant = r#"{ name = "ekf_slow", kind = "ekf", slow_accel_psd = 0.01 }"#;
    let out = uwbsim(&[
        "run",
        "--no-record",
        "--duration",
        "2",
        "--estimators",
        "ls",
        "--estimator",
        variant,
    ])
    .unwrap();
    let first_words: Vec<&str> = out
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert!(
        first_words.contains(&"ls") && first_words.iter().any(|w| w.starts_with("ekf_slow")),
        "{out}"
    );
    let case = uwb_sim::validate::default_data_dir()
        .join("hanyang-outdoor-uwb/Dynamic_measurements/LOS/Trajectory_A/Case_1");
    let out = uwbsim(&[
        "replay",
        case.to_str().unwrap(),
        "--estimators",
        "ekf",
        "--estimator",
        variant,
    ])
    .unwrap();
    assert!(out.lines().any(|l| l.starts_with("ekf_slow")), "{out}");
    let taken = r#"{ name = "ekf", kind = "ekf", slow_accel_psd = 0.01 }"#;
    let e = uwbsim(&[
        "run",
        "--no-record",
        "--duration",
        "1",
        "--estimator",
        taken,
    ])
    .unwrap_err();
    assert!(e.contains("--estimator") && e.contains("\"ekf\""), "{e}");
    let unknown = r#"{ name = "e2", kind = "ekf", slow_psd = 0.01 }"#;
    let e = uwbsim(&["replay", case.to_str().unwrap(), "--estimator", unknown]).unwrap_err();
    assert!(
        e.contains("slow_psd") && e.contains("slow_accel_psd"),
        "{e}"
    );
}
