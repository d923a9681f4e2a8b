//! `uwbsim paper` reproduces the paper's Tables 2–5 (Bae et al., Sensors 2022).

use serde_json::Value;

use crate::uwbsim;

/// (output, mean mm, SD mm) rows of one path.
type PathRows = [(&'static str, f64, f64); 6];

/// The paper's (mean, SD) in mm for each output, Tables 2–5.
const PAPER: [(&str, PathRows); 2] = [
    (
        "square",
        [
            ("ls", 703.3, 283.0),
            ("calibrated", 360.2, 197.5),
            ("radial", 239.5, 171.6),
            ("proposed", 162.2, 107.8),
            ("rwls", 623.9, 365.8),
            ("mhb", 801.8, 588.1),
        ],
    ),
    (
        "circle",
        [
            ("ls", 610.2, 235.9),
            ("calibrated", 314.8, 162.0),
            ("radial", 212.8, 146.5),
            ("proposed", 143.3, 91.2),
            ("rwls", 547.6, 312.7),
            ("mhb", 686.1, 495.5),
        ],
    ),
];

/// The acceptance: over 20 seeds, mean and SD within ±10 % of the paper for every output, M-HB
/// within ±25 % (its description in the paper is thin).
#[test]
fn paper_tables_are_reproduced_over_20_seeds() {
    let json: Value =
        serde_json::from_str(&uwbsim(&["paper", "--seeds", "20", "--json"]).unwrap()).unwrap();
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for (path, rows) in PAPER {
        for (method, mean, sd) in rows {
            let tolerance = if method == "mhb" { 0.25 } else { 0.10 };
            let ours = &json[path][method];
            for (key, paper) in [("mean_mm", mean), ("sd_mm", sd)] {
                let value = ours[key].as_f64().unwrap_or(f64::NAN);
                let deviation = (value - paper) / paper;
                report.push(format!(
                    "{path}/{method}/{key}: {value:.1} vs {paper} ({:+.1} %)",
                    100.0 * deviation
                ));
                if !(deviation.abs() <= tolerance) {
                    failures.push(report.last().cloned().unwrap_or_default());
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "outside tolerance:\n{}\nall:\n{}",
        failures.join("\n"),
        report.join("\n")
    );
}

/// The JSON has exactly the documented shape: two paths, the paper's six outputs and the two
/// estimators beyond it, four figures each, all finite and
/// ordered min ≤ mean ≤ max.
#[test]
fn paper_json_has_the_documented_shape() {
    let json: Value =
        serde_json::from_str(&uwbsim(&["paper", "--seeds", "1", "--json"]).unwrap()).unwrap();
    let top = json.as_object().unwrap();
    // serde_json's map sorts keys: compare them sorted.
    assert_eq!(top.keys().collect::<Vec<_>>(), ["circle", "square"]);
    for path in top.values() {
        let methods = path.as_object().unwrap();
        assert_eq!(
            methods.keys().collect::<Vec<_>>(),
            [
                "calibrated",
                "ekf",
                "ls",
                "mhb",
                "nlls",
                "proposed",
                "radial",
                "rwls"
            ]
        );
        for stats in methods.values() {
            let s = stats.as_object().unwrap();
            assert_eq!(
                s.keys().collect::<Vec<_>>(),
                ["max_mm", "mean_mm", "min_mm", "sd_mm"]
            );
            let f = |k: &str| s[k].as_f64().unwrap();
            assert!(f("min_mm") <= f("mean_mm") && f("mean_mm") <= f("max_mm") && f("sd_mm") > 0.0);
        }
    }
}

/// Same seed, same bytes; another seed, other figures.
#[test]
fn paper_output_is_deterministic() {
    let a = uwbsim(&["paper", "--seeds", "3", "--seed", "42", "--json"]).unwrap();
    let b = uwbsim(&["paper", "--seeds", "3", "--seed", "42", "--json"]).unwrap();
    let c = uwbsim(&["paper", "--seeds", "3", "--seed", "43", "--json"]).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    let text = uwbsim(&["paper", "--seeds", "3", "--seed", "42"]).unwrap();
    assert_eq!(
        text,
        uwbsim(&["paper", "--seeds", "3", "--seed", "42"]).unwrap()
    );
    for table in ["Table 2.", "Table 3.", "Table 4.", "Table 5."] {
        assert!(text.contains(table), "{table} missing from:\n{text}");
    }
}

#[test]
fn bad_arguments_are_refused_with_a_message() {
    let err = uwbsim(&["paper", "--seeds", "0"]).unwrap_err();
    assert!(err.contains("--seeds"), "{err}");
    let err = uwbsim(&["paper", "--seed", "-3"]).unwrap_err();
    assert!(err.contains("'-3'"), "{err}");
    let err = uwbsim(&["paper", "--ekf", "gate=3"]).unwrap_err();
    assert!(
        err.contains("gate") && err.contains("unknown parameter"),
        "{err}"
    );
    let err = uwbsim(&["paper", "--ekf", "range_calibration=false"]).unwrap_err();
    assert!(
        err.contains("range_calibration") && err.contains("not a paper"),
        "{err}"
    );
    let err = uwbsim(&["paper", "--ekf", "slow_accel_psd=0.5"]).unwrap_err();
    assert!(
        err.contains("slow_accel_psd") && err.contains("quietest"),
        "{err}"
    );
    let err = uwbsim(&["paper", "--bogus"]).unwrap_err();
    assert!(err.contains("--bogus"), "{err}");
}
