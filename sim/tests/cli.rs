//! The real `uwbsim` binary: help for every subcommand, exit codes, one JSON object on stdout.
#![allow(clippy::expect_used)]

use std::process::Command;

fn uwbsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_uwbsim"))
        .args(args)
        .output()
        .expect("uwbsim runs")
}

#[test]
fn every_subcommand_has_help() {
    let top = uwbsim(&["--help"]);
    assert!(top.status.success());
    let text = String::from_utf8_lossy(&top.stdout).to_string();
    use clap::CommandFactory as _;
    let subcommands: Vec<String> = uwb_sim::cli::Cli::command()
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect();
    assert!(!subcommands.is_empty());
    for sub in subcommands.iter().map(String::as_str) {
        assert!(text.contains(sub), "{sub} missing from --help");
        let help = uwbsim(&[sub, "--help"]);
        assert!(help.status.success(), "{sub} --help failed");
        assert!(String::from_utf8_lossy(&help.stdout).contains("Usage: uwbsim"));
    }
}

#[test]
fn paper_json_is_one_object_on_stdout() {
    let out = uwbsim(&["paper", "--seeds", "2", "--json"]);
    assert!(out.status.success());
    let value: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON document");
    assert!(value.is_object());
    assert!(out.stderr.is_empty());
}

#[test]
fn bad_arguments_exit_non_zero_with_a_message_on_stderr() {
    let out = uwbsim(&["paper", "--seeds", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seeds"));
    assert!(out.stdout.is_empty());
}

/// `bench` times the world's own schedule: the bundled hall_follow ranges 4 anchors at 10 Hz, so 2 s
/// are 80 link evaluations and 20 updates per run; no runs is refused.
#[test]
fn bench_times_the_scheduled_exchanges() {
    let out = uwbsim(&["bench", "--runs", "3", "--duration", "2"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        text.contains("each run: 80 link evaluations, 20 updates"),
        "{text}"
    );
    for row in ["best", "p10", "median", "p90"] {
        let line = text
            .lines()
            .find(|l| l.starts_with(row))
            .unwrap_or_else(|| panic!("no {row} row: {text}"));
        let figures: Vec<f64> = line
            .split_whitespace()
            .skip(1)
            .map(|f| f.parse().expect("a number"))
            .collect();
        // ms per run, links per second, × real time: the same timing three ways.
        let [ms, links_per_s, real_time] = figures[..] else {
            panic!("{line}")
        };
        assert!(
            ms > 0.0 && (links_per_s * ms / 1e3 / 80.0 - 1.0).abs() < 0.01,
            "{line}"
        );
        // The real-time factor is printed to the unit: at a slow run's tens that is a few percent.
        assert!(
            (real_time - 2.0 / (ms / 1e3)).abs() <= 0.5 + 0.01 * real_time,
            "{line}"
        );
    }
    let none = uwbsim(&["bench", "--runs", "0"]);
    assert!(!none.status.success());
    assert!(String::from_utf8_lossy(&none.stderr).contains("--runs must be at least 1"));
}

/// An error names the file and its reason once.
#[test]
fn a_missing_world_is_reported_once() {
    let out = uwbsim(&["run", "no/such/world.toml", "--no-record"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(err.matches("no/such/world.toml").count(), 1, "{err}");
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

/// Starts a long recording run, waits until its `.partial` file holds `bytes`, then sends `signal`.
fn interrupted_run(signal: &str, label: &str) -> (std::process::Output, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("uwbsim-cli-{}-{label}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("long.mcap");
    let child = Command::new(env!("CARGO_BIN_EXE_uwbsim"))
        .args(["run", "--duration", "100000", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("uwbsim starts");
    let partial = dir.join("long.mcap.partial");
    let start = std::time::Instant::now();
    while std::fs::metadata(&partial).map_or(0, |m| m.len()) < 200_000 {
        assert!(start.elapsed().as_secs() < 120, "no recording grew");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let output = child.wait_with_output().expect("uwbsim ends");
    assert!(
        !output.status.success(),
        "an interrupted run must not exit 0"
    );
    assert!(
        !out.exists(),
        "an interrupted run left a complete-looking {}",
        out.display()
    );
    (output, partial)
}

#[test]
fn sigint_leaves_a_readable_partial_recording_marked_incomplete() {
    let (output, partial) = interrupted_run("-INT", "int");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("interrupted after"), "{stderr}");
    assert!(stderr.contains("long.mcap.partial"), "{stderr}");
    let r = uwb_sim::record::read::Recording::open(&partial).expect("readable");
    assert_eq!(r.truncated, None, "SIGINT closes the file properly");
    assert_eq!(r.meta("uwbsim.end", "complete"), Some("false"));
    assert_eq!(r.summary_message_count, Some(r.messages.len() as u64));
    let updates: u64 = r
        .meta("uwbsim.end", "updates")
        .and_then(|u| u.parse().ok())
        .expect("updates");
    assert_eq!(r.on_topic("/uwb/ranges").count() as u64, updates);
}

#[test]
fn sigkill_leaves_the_chunks_written_so_far_readable() {
    let (_, partial) = interrupted_run("-KILL", "kill");
    let r = uwb_sim::record::read::Recording::open(&partial).expect("readable");
    assert!(r.truncated.is_some(), "a killed run has no summary");
    assert!(
        r.on_topic("/uwb/ranges").count() > 100,
        "{} messages",
        r.messages.len()
    );
    assert!(r.meta("uwbsim", "world_text").is_some());
}
