//! `uwbsim study` and `uwbsim merge`: the outputs do not depend on --jobs, sharding or resuming; bad
//! study files are refused at load with file and line.

#![allow(clippy::panic)]

use std::path::{Path, PathBuf};

use crate::common::*;
use crate::uwbsim;

const OUTPUTS: [&str; 11] = [
    "runs.csv",
    "summary.csv",
    "summary.md",
    "error_cdf.svg",
    "error_cdf.png",
    "error_vs_scheme.svg",
    "error_vs_scheme.png",
    "error_vs_distance.svg",
    "error_vs_distance.png",
    "trajectory.svg",
    "trajectory.png",
];

/// A 6-run study on hall_follow (5 s runs): scheme × 3 replicas.
fn small_study(dir: &Path) -> PathBuf {
    let world = repo().join("worlds/hall_follow.toml");
    let text = format!(
        "description = \"test\"\nworld = {:?}\nseed = 5\nreplicas = 3\nduration_s = 5.0\nestimators = [\"ls\", \"proposed\"]\n\n[[sweep]]\nname = \"scheme\"\npath = \"ranging.scheme\"\nvalues = [\"ss-twr\", \"ds-twr\"]\n",
        world.to_str().unwrap()
    );
    let file = dir.join("small.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn study(file: &Path, out: &Path, extra: &[&str]) -> Result<String, String> {
    let mut args = vec![
        "study",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    uwbsim(&args)
}

fn read(dir: &Path) -> Vec<Vec<u8>> {
    OUTPUTS
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect()
}

#[test]
fn outputs_do_not_depend_on_jobs_shards_or_resuming() {
    let dir = temp_dir("study");
    let file = small_study(&dir);
    study(&file, &dir.join("one"), &["--jobs", "1"]).unwrap();
    let reference = read(&dir.join("one"));
    let runs = String::from_utf8(reference[0].clone()).unwrap();
    assert_eq!(runs.lines().count(), 1 + 6, "{runs}");

    study(&file, &dir.join("two"), &["--jobs", "2"]).unwrap();
    assert!(read(&dir.join("two")) == reference, "--jobs 2 differs");

    // Two shards on "different machines", merged.
    let s1 = study(&file, &dir.join("s1"), &["--shard", "1/2"]).unwrap();
    assert!(s1.contains("shard 1/2"), "{s1}");
    study(&file, &dir.join("s2"), &["--shard", "2/2", "--jobs", "1"]).unwrap();
    let e = uwbsim(&[
        "merge",
        dir.join("s1").to_str().unwrap(),
        "--out",
        dir.join("bad").to_str().unwrap(),
    ])
    .unwrap_err();
    assert!(e.contains("missing"), "{e}");
    uwbsim(&[
        "merge",
        dir.join("s2").to_str().unwrap(),
        dir.join("s1").to_str().unwrap(),
        "--out",
        dir.join("merged").to_str().unwrap(),
    ])
    .unwrap();
    assert!(
        read(&dir.join("merged")) == reference,
        "merged shards differ"
    );

    // Killed after two runs and a half-written third line, then resumed.
    let killed = dir.join("killed");
    study(&file, &killed, &[]).unwrap();
    let lines = std::fs::read_to_string(killed.join("runs.jsonl")).unwrap();
    let keep: Vec<&str> = lines.lines().take(3).collect();
    let cut = format!(
        "{}\n{}\n{}",
        keep[0],
        keep[1],
        &keep[2][..keep[2].len() / 2]
    );
    std::fs::write(killed.join("runs.jsonl"), cut).unwrap();
    for f in OUTPUTS.iter().chain(&["trajectory.json"]) {
        std::fs::remove_file(killed.join(f)).unwrap();
    }
    let e = study(&file, &killed, &[]).unwrap_err();
    assert!(e.contains("--resume"), "{e}");
    let out = study(&file, &killed, &["--resume"]).unwrap();
    assert!(out.contains(": 4 runs"), "{out}");
    assert!(read(&killed) == reference, "resumed study differs");
}

#[test]
fn bad_study_files_are_refused_with_file_and_line() {
    let dir = temp_dir("study-bad");
    let file = small_study(&dir);
    let good = std::fs::read_to_string(&file).unwrap();
    let cases = [
        ("ranging.scheme", "ranging.schemee", "unknown field"),
        ("\"ds-twr\"", "\"xx-twr\"", "unknown variant"),
        ("replicas = 3", "replicas = 0", "replicas"),
        (
            "estimators = [\"ls\", \"proposed\"]",
            "estimators = [\"kalman\"]",
            "kalman",
        ),
        ("seed = 5", "seed = 5\nextra = 1", "unknown field"),
        (
            "seed = 5",
            "seed = 5\nmetrics = [\"mode\"]",
            "unknown metric",
        ),
    ];
    for (old, new, reason) in cases {
        let path = dir.join("bad.toml");
        std::fs::write(&path, good.replace(old, new)).unwrap();
        let e = study(&path, &dir.join("out"), &[]).unwrap_err();
        assert!(e.contains("bad.toml:") && e.contains(reason), "{new}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let e = study(&file, &dir.join("o"), &["--shard", "3/2"]).unwrap_err();
    assert!(e.contains("--shard"), "{e}");
}

#[test]
fn every_shipped_study_loads_and_its_base_worlds_are_valid() {
    let dir = repo().join("worlds/studies");
    let mut studies = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        if text.lines().any(|l| {
            let l = l.trim_start();
            l.starts_with("world =") || l.starts_with("worlds =")
        }) {
            let s = uwb_sim::study::Study::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(s.runs() >= 20, "{}: {} runs", path.display(), s.runs());
            assert_eq!(s.scenarios.len(), s.points.len());
            studies += 1;
        } else {
            uwb_sim::scenario::Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    assert!(studies >= 5, "{studies} studies");
}

#[test]
fn metrics_choose_the_statistics_reported() {
    let dir = temp_dir("study-metrics");
    let file = small_study(&dir);
    let text = std::fs::read_to_string(&file).unwrap().replace(
        "replicas = 3",
        "replicas = 2\nmetrics = [\"p95\", \"mean\"]",
    );
    std::fs::write(&file, text).unwrap();
    study(&file, &dir.join("out"), &[]).unwrap();
    let summary = std::fs::read_to_string(dir.join("out/summary.csv")).unwrap();
    let header = summary.lines().next().unwrap();
    assert!(
        header.contains(",mean_m,mean_ci95_m,p95_m,p95_ci95_m,"),
        "{header}"
    );
    assert!(
        !header.contains("sd_m") && !header.contains("max_m"),
        "{header}"
    );
    let runs = std::fs::read_to_string(dir.join("out/runs.csv")).unwrap();
    assert!(
        runs.lines().next().unwrap().contains("ls_mean_m,ls_p95_m,"),
        "{runs}"
    );
    let md = std::fs::read_to_string(dir.join("out/summary.md")).unwrap();
    assert!(md.contains("| method | mean | p95 | NLOS | lost |"), "{md}");
}

/// A study stops at once on its own cancelled token, keeping what it wrote, and a fresh token in the
/// same process runs it to the end: no flag left over from an earlier stop.
#[test]
fn a_cancelled_study_stops_and_a_fresh_token_runs_it() {
    use uwb_sim::interrupt::CancelToken;
    use uwb_sim::study::execute::{Shard, execute};
    let dir = temp_dir("study-cancel");
    let study = uwb_sim::study::Study::load(&small_study(&dir)).unwrap();
    let out = dir.join("out");
    let cancelled = CancelToken::new();
    cancelled.cancel();
    let stopped = execute(&study, &out, 1, Shard::ALL, false, &cancelled, &mut |_| {}).unwrap();
    assert_eq!((stopped.done, stopped.total), (0, 6));
    let fresh = CancelToken::new();
    let done = execute(&study, &out, 1, Shard::ALL, true, &fresh, &mut |_| {}).unwrap();
    assert_eq!((done.done, done.ran), (6, 6));
}

/// A following study over two worlds: driver (paired) × world × walking speed, 2 replicas of 6 s.
fn follow_study(dir: &Path) -> PathBuf {
    let world = |name: &str| repo().join("worlds").join(name);
    let text = format!(
        "worlds = [{:?}, {:?}]\nseed = 3\nreplicas = 2\nduration_s = 6.0\nestimators = [\"ekf\", \"ls\"]\n\n[[sweep]]\nname = \"driver\"\npath = \"robot.follow.estimator\"\nvalues = [\"truth\", \"ekf\"]\npaired = true\n\n[[sweep]]\nname = \"speed\"\npath = \"person.path.speed_mps\"\nvalues = [0.8, 1.2]\n",
        world("follow_hall.toml").to_str().unwrap(),
        world("follow_corridor.toml").to_str().unwrap(),
    );
    let file = dir.join("follow.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    (lines.next().unwrap(), lines.collect())
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// A study sweeping worlds and what drives a following robot: every run carries the following
/// metrics `uwbsim run` gives for the same world and seed; the paired driver sweep gives truth and
/// ekf the same seeds; `following.csv` sets each point beside its truth-driven twin; the plots exist;
/// and sharded and merged it gives the same bytes.
#[test]
fn a_following_study_sweeps_worlds_and_drivers() {
    let dir = temp_dir("study-follow");
    let file = follow_study(&dir);
    let out = dir.join("one");
    study(&file, &out, &["--jobs", "2"]).unwrap();
    let (header, rows) = csv(&out.join("runs.csv"));
    assert_eq!(rows.len(), 2 * 2 * 2 * 2);
    let at = |name: &str| column(&header, name);
    let (world, driver, speed, seed) = (at("world"), at("driver"), at("speed"), at("seed"));
    let p95 = at("distance_error_p95_m");
    // Paired: the truth-driven and ekf-driven runs at a world, speed and replica share a seed.
    for r in &rows {
        let twin = rows
            .iter()
            .find(|q| {
                q[world] == r[world]
                    && q[speed] == r[speed]
                    && q[at("replica")] == r[at("replica")]
                    && q[driver] != r[driver]
            })
            .unwrap();
        assert_eq!(r[seed], twin[seed]);
    }
    // One run against `uwbsim run` of the same world, speed and seed.
    let r = rows
        .iter()
        .find(|r| r[world] == "follow_corridor" && r[driver] == "ekf" && r[speed] == "1.2")
        .unwrap();
    let text = std::fs::read_to_string(repo().join("worlds/follow_corridor.toml")).unwrap();
    let edited = text.replacen("speed_mps = 1.0", "speed_mps = 1.2", 1);
    assert_ne!(edited, text);
    let world_file = dir.join("corridor_1_2.toml");
    std::fs::write(&world_file, edited).unwrap();
    let json = dir.join("run.json");
    uwbsim(&[
        "run",
        world_file.to_str().unwrap(),
        "--seed",
        &r[seed],
        "--duration",
        "6",
        "--estimators",
        "ekf,ls",
        "--no-record",
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .unwrap();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let f = &doc["following"];
    assert_eq!(f["estimator"], "ekf");
    for key in [
        "distance_error_mean_m",
        "distance_error_p95_m",
        "bearing_error_p95_deg",
        "lost_fraction",
        "path_length_m",
    ] {
        let study_value: f64 = r[at(key)].parse().unwrap();
        assert_eq!(study_value, f[key].as_f64().unwrap(), "{key}");
    }
    // following.csv: the ratio to the truth-driven twin, recomputed from runs.csv.
    let (fh, points) = csv(&out.join("following.csv"));
    assert_eq!(points.len(), 8);
    let mean_p95 = |w: &str, d: &str, v: &str| {
        let runs: Vec<f64> = rows
            .iter()
            .filter(|r| r[world] == w && r[driver] == d && r[speed] == v)
            .map(|r| r[p95].parse::<f64>().unwrap())
            .collect();
        runs.iter().sum::<f64>() / runs.len() as f64
    };
    for p in &points {
        let (w, d, v) = (
            &p[column(&fh, "world")],
            &p[column(&fh, "driver")],
            &p[column(&fh, "speed")],
        );
        let ratio: f64 = p[column(&fh, "distance_error_p95_m_vs_truth")]
            .parse()
            .unwrap();
        let expected = mean_p95(w, d, v) / mean_p95(w, "truth", v);
        assert!(
            (ratio - expected).abs() < 1e-12,
            "{p:?}: {ratio} vs {expected}"
        );
    }
    for plot in [
        "following_distance_vs_world.svg",
        "following_bearing_vs_speed.png",
    ] {
        assert!(out.join(plot).exists(), "{plot}");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        md.contains("## Following") && md.contains("follow_corridor"),
        "{md}"
    );

    let names = [
        "runs.csv",
        "summary.csv",
        "following.csv",
        "summary.md",
        "following_distance_vs_speed.svg",
    ];
    let bytes = |d: &Path| -> Vec<Vec<u8>> {
        names
            .iter()
            .map(|n| std::fs::read(d.join(n)).unwrap())
            .collect()
    };
    study(&file, &dir.join("s1"), &["--shard", "1/2"]).unwrap();
    study(&file, &dir.join("s2"), &["--shard", "2/2"]).unwrap();
    uwbsim(&[
        "merge",
        dir.join("s1").to_str().unwrap(),
        dir.join("s2").to_str().unwrap(),
        "--out",
        dir.join("merged").to_str().unwrap(),
    ])
    .unwrap();
    assert!(
        bytes(&dir.join("merged")) == bytes(&out),
        "merged shards differ"
    );
}

/// A following study is refused at load, naming its line, when the robot would follow an estimator
/// the study does not run, or when its worlds are not a list of two or more.
#[test]
fn bad_following_studies_are_refused() {
    let dir = temp_dir("study-follow-bad");
    let good = std::fs::read_to_string(follow_study(&dir)).unwrap();
    let hall = repo().join("worlds/follow_hall.toml");
    let cases = [
        (
            "values = [\"truth\", \"ekf\"]",
            "values = [\"truth\", \"nlls\"]",
            "\"nlls\", which the study does not run",
        ),
        (
            "worlds = [",
            &format!("world = {:?}\nworlds = [", hall.to_str().unwrap()) as &str,
            "not both",
        ),
        ("seed = 3", "seed = 3\nworlds2 = 1", "unknown field"),
    ];
    for (old, new, reason) in cases {
        let path = dir.join("bad.toml");
        std::fs::write(&path, good.replacen(old, new, 1)).unwrap();
        let e = study(&path, &dir.join("out"), &[]).unwrap_err();
        assert!(e.contains("bad.toml:") && e.contains(reason), "{new}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let one = format!("worlds = [{:?}]\nreplicas = 1\n", hall.to_str().unwrap());
    let path = dir.join("bad.toml");
    std::fs::write(&path, one).unwrap();
    let e = study(&path, &dir.join("out"), &[]).unwrap_err();
    assert!(
        e.contains("bad.toml:1:") && e.contains("at least two"),
        "{e}"
    );
}

/// `merge` refuses what is not one split's complete set of slices, naming the folders: slices of
/// different splits, a slice given twice, a missing slice, a slice still running (its runs short), and
/// slices of different study files.
#[test]
fn merge_refuses_mismatched_shards() {
    let dir = temp_dir("merge-bad");
    let file = small_study(&dir);
    let shard = |name: &str, k: &str| {
        study(&file, &dir.join(name), &["--shard", k, "--jobs", "1"]).unwrap();
        dir.join(name).to_str().unwrap().to_string()
    };
    let (a, b) = (shard("a", "1/2"), shard("b", "2/2"));
    let c = shard("c", "1/3");
    let merge = |dirs: &[&str]| {
        let mut args = vec!["merge"];
        args.extend_from_slice(dirs);
        let out = dir.join("out");
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        uwbsim(&args).unwrap_err()
    };
    let e = merge(&[&a, &c]);
    assert!(
        e.contains("1/2") && e.contains("1/3") && e.contains("different splits"),
        "{e}"
    );
    let e = merge(&[&a, &a, &b]);
    assert!(e.contains("both hold shard 1/2"), "{e}");
    let e = merge(&[&b]);
    assert!(e.contains("shard 1/2 is missing"), "{e}");
    // A slice still running: its runs file short of its runs.
    let runs = std::path::Path::new(&b).join("runs.jsonl");
    let text = std::fs::read_to_string(&runs).unwrap();
    let first = text.lines().next().unwrap();
    std::fs::write(&runs, format!("{first}\n")).unwrap();
    let e = merge(&[&a, &b]);
    assert!(
        e.contains("holds 1 of its 3 runs") && e.contains("--resume"),
        "{e}"
    );
    // Another study file (another seed): refused as a different study.
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        std::fs::read_to_string(&file)
            .unwrap()
            .replace("seed = 5", "seed = 6"),
    )
    .unwrap();
    study(&other, &dir.join("d"), &["--shard", "2/2", "--jobs", "1"]).unwrap();
    let e = merge(&[&a, dir.join("d").to_str().unwrap()]);
    assert!(e.contains("different studies"), "{e}");
    assert!(!dir.join("out").join("runs.csv").exists());
}
