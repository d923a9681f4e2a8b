//! Closed-loop following: the robot drives on estimates, within the limits of a base, and follows
//! as well as the goals ask when the truth drives it.

use uwb_sim::run::{RunReport, Simulation};
use uwb_sim::scenario::Scenario;

use crate::common::{repo, temp_dir};
use crate::uwbsim;

fn world(name: &str, driver: &str) -> Scenario {
    let mut s = Scenario::load(&repo().join("worlds").join(format!("{name}.toml"))).unwrap();
    s.config.robot.follow.as_mut().unwrap().estimator = driver.to_string();
    Scenario::from_config(s.config, &s.file).unwrap()
}

/// Driven by the true tag position through follow_hall's turns and stops, the law and the base
/// follow within the goals: distance error p95 ≤ 0.30 m, bearing error p95 ≤ 10°, no
/// contacts, never lost; and the robot really drives the walk (over 40 m).
#[test]
fn the_truth_driven_robot_follows_within_the_goals() {
    let s = world("follow_hall", "truth");
    let mut sim = Simulation::new(&s, 1).unwrap();
    let mut report = RunReport::for_simulation(&sim);
    sim.run(s.config.duration_s, &mut report);
    let (driver, f) = report.following().unwrap();
    assert_eq!(driver, "truth");
    assert!(f.distance_error_p95_m <= 0.30, "{f:?}");
    assert!(f.bearing_error_p95_deg <= 10.0, "{f:?}");
    assert_eq!((f.contacts, f.lost_fraction), (0, 0.0), "{f:?}");
    assert!(f.path_length_m > 40.0, "{f:?}");
}

/// Driven by the EKF on the simulated ranges, follow_hall meets the distance goals on every
/// seed tried: distance error p95 ≤ 0.30 m, no contacts, never lost. (Its bearing goal of 10° is
/// not met: the `following_floor` example shows what it would take of the ranges.)
#[test]
fn the_ekf_driven_robot_follows_the_hall_within_the_distance_goals() {
    let s = world("follow_hall", "ekf");
    for seed in 1..=3 {
        let mut sim = Simulation::new(&s, seed).unwrap();
        let mut report = RunReport::for_simulation(&sim);
        sim.run(s.config.duration_s, &mut report);
        let (driver, f) = report.following().unwrap();
        assert_eq!(driver, "ekf");
        assert!(f.distance_error_p95_m <= 0.30, "seed {seed}: {f:?}");
        assert_eq!(
            (f.contacts, f.lost_fraction),
            (0, 0.0),
            "seed {seed}: {f:?}"
        );
    }
}

/// The loop is closed: the robot driven by an estimator drives a different path than the one driven
/// by the truth, and the same world and seed give the same following, figure for figure.
#[test]
fn following_on_estimates_is_closed_loop_and_deterministic() {
    let run = |driver: &str| {
        let s = world("follow_crowd", driver);
        let mut sim = Simulation::new(&s, 4).unwrap();
        let mut report = RunReport::for_simulation(&sim);
        sim.run(15.0, &mut report);
        report.summary_json()
    };
    let (ekf, again, truth) = (run("ekf"), run("ekf"), run("truth"));
    assert_eq!(ekf, again);
    assert_ne!(
        ekf["following"]["path_length_m"],
        truth["following"]["path_length_m"]
    );
    assert_eq!(ekf["following"]["estimator"], "ekf");
}

/// `uwbsim run` on a following world prints the following beside the truth-driven reference and
/// writes both to `--summary-json`; an `--estimators` list without the driver is refused.
#[test]
fn the_cli_reports_the_following_against_the_truth() {
    let dir = temp_dir("following");
    let json = dir.join("summary.json");
    let world = repo().join("worlds/follow_corridor.toml");
    let out = uwbsim(&[
        "run",
        world.to_str().unwrap(),
        "--duration",
        "12",
        "--no-record",
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .unwrap();
    assert!(
        out.contains("following, driven by ekf:")
            && out.contains("the same run driven by the true tag position"),
        "{out}"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let f = &doc["following"];
    for key in [
        "estimator",
        "distance_error_mean_m",
        "distance_error_p95_m",
        "bearing_error_p95_deg",
        "lost_fraction",
        "contacts",
    ] {
        assert!(!f[key].is_null(), "{key} missing: {f}");
    }
    assert!(
        f["truth_reference"]["distance_error_p95_m"].is_number()
            && f["vs_truth"]["distance_error_p95"].is_number(),
        "{f}"
    );
    let e = uwbsim(&[
        "run",
        world.to_str().unwrap(),
        "--no-record",
        "--estimators",
        "ls",
    ])
    .unwrap_err();
    assert!(e.contains("--estimators") && e.contains("\"ekf\""), "{e}");
}
