//! The same world and seed give byte-identical outputs.

use crate::common::*;
use crate::uwbsim;

#[test]
fn same_seed_gives_an_identical_csv() {
    let dir = temp_dir("csv");
    let csv = |name: &str, seed: &str| {
        let path = dir.join(name);
        let p = path.to_str().unwrap().to_string();
        let out = uwbsim(&[
            "run",
            "--duration",
            "5",
            "--seed",
            seed,
            "--csv",
            &p,
            "--no-record",
        ])
        .unwrap();
        (std::fs::read(&path).unwrap(), out)
    };
    let (a, out_a) = csv("a.csv", "7");
    let (b, out_b) = csv("b.csv", "7");
    let (c, _) = csv("c.csv", "8");
    assert_eq!(a, b);
    assert_eq!(out_a, out_b);
    assert_ne!(a, c);
    // 5 s at 10 Hz × 4 anchors = 200 exchanges + header; nothing partial left behind
    assert_eq!(String::from_utf8(a).unwrap().lines().count(), 201);
    assert!(!dir.join("a.csv.partial").exists());
}

#[test]
fn csv_rows_add_up() {
    let dir = temp_dir("csv-sum");
    let path = dir.join("m.csv");
    uwbsim(&[
        "run",
        "--duration",
        "3",
        "--csv",
        path.to_str().unwrap(),
        "--no-record",
    ])
    .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let components: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| {
            h.ends_with("_m")
                && !["range_m", "true_range_m", "error_m", "path_length_m"].contains(h)
        })
        .map(|(i, _)| i)
        .collect();
    assert_eq!(components.len(), 12);
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f[col("range_m")].is_empty() {
            assert_eq!(f[col("link_class")], "lost");
            continue;
        }
        let error: f64 = f[col("error_m")].parse().unwrap();
        let sum: f64 = components
            .iter()
            .map(|&i| f[i].parse::<f64>().unwrap())
            .sum();
        assert!((error - sum).abs() < 1e-6, "{line}");
    }
}

/// `--cir` writes the documented CIR CSV, the same bytes for the same seed, one row per received
/// exchange.
#[test]
fn the_cir_csv_is_deterministic() {
    let dir = temp_dir("cir-csv");
    let world = repo().join("worlds/office.toml");
    let run = |name: &str| {
        let path = dir.join(name);
        uwbsim(&[
            "run",
            world.to_str().unwrap(),
            "--duration",
            "3",
            "--cir",
            path.to_str().unwrap(),
            "--csv",
            dir.join(format!("{name}.ranges.csv")).to_str().unwrap(),
            "--no-record",
        ])
        .unwrap();
        std::fs::read_to_string(&path).unwrap()
    };
    let (a, b) = (run("a.csv"), run("b.csv"));
    assert_eq!(a, b);
    let header: Vec<&str> = a.lines().next().unwrap().split(',').collect();
    for c in [
        "FP_IDX",
        "FP_AMP1",
        "FP_AMP2",
        "FP_AMP3",
        "STDEV_NOISE",
        "CIR_PWR",
        "RXPACC",
    ] {
        assert!(header.contains(&c), "{c}");
    }
    assert_eq!(
        header
            .iter()
            .filter(|h| h.starts_with("CIR") && h[3..].parse::<u32>().is_ok())
            .count(),
        288
    );
    let ranges = std::fs::read_to_string(dir.join("a.csv.ranges.csv")).unwrap();
    let received = ranges
        .lines()
        .skip(1)
        .filter(|l| !l.contains(",lost,"))
        .count();
    assert_eq!(a.lines().count() - 1, received);
    assert!(!dir.join("a.csv.partial").exists());
}
