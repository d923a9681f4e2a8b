//! Bad scenario files: one clear line naming the file, the line and column, the field and the reason.

use crate::common::*;

const GOOD: &str = "[person]\npath = { kind = \"circle\", radius_m = 2.0, speed_mps = 1.0 }\n";

fn error(text: &str) -> String {
    let dir = temp_dir("bad");
    let e = scenario_in(&dir, "bad.toml", text).unwrap_err();
    assert!(!e.contains('\n'), "not one line: {e}");
    assert!(e.contains("bad.toml"), "no file name: {e}");
    e
}

#[test]
fn the_good_base_loads() {
    scenario(GOOD);
}

#[test]
fn unknown_and_missing_fields() {
    let e = error(&format!("{GOOD}speeed = 3\n"));
    assert!(
        e.contains("bad.toml:3:") && e.contains("unknown field `speeed`"),
        "{e}"
    );
    let e = error("[person]\npath = { kind = \"circle\", radius_m = 2.0 }\n");
    assert!(e.contains("bad.toml:2:") && e.contains("speed_mps"), "{e}");
    let e = error("duration_s = 10.0\n");
    assert!(e.contains("person"), "{e}");
    let e = error(&format!(
        "{GOOD}[[obstacles]]\nshape = \"pyramid\"\ncenter = [0, 0, 0]\nmaterial = \"wood\"\n"
    ));
    assert!(e.contains("bad.toml:4:") && e.contains("pyramid"), "{e}");
}

#[test]
fn wrong_types_and_ranges() {
    let e = error(&format!("duration_s = \"long\"\n{GOOD}"));
    assert!(e.contains("bad.toml:1:"), "{e}");
    let e = error(
        "[person]\npath = { kind = \"waypoints\", points = [[0, 0], [5, 0]], speed_mps = -1.0 }\n",
    );
    assert!(
        e.contains("bad.toml:2:")
            && e.contains("person.path")
            && e.contains("speed_mps must be > 0"),
        "{e}"
    );
    let e = error(&format!("[robot]\nanchors = []\n{GOOD}"));
    assert!(
        e.contains("bad.toml:2:") && e.contains("robot.anchors") && e.contains("at least 3"),
        "{e}"
    );
    let e = error(&format!("duration_s = -5.0\n{GOOD}"));
    assert!(e.contains("bad.toml:1:") && e.contains("duration_s"), "{e}");
    let e = error(&format!(
        "{GOOD}[[obstacles]]\nshape = \"box\"\ncenter = [0, 0, 0]\nsize_m = [1, 0, 1]\nmaterial = \"wood\"\n"
    ));
    assert!(
        e.contains("bad.toml:6:") && e.contains("obstacles[0].size_m"),
        "{e}"
    );
    let e = error(&format!("{GOOD}[ranging]\nupdate_rate_hz = 0\n"));
    assert!(e.contains("ranging.update_rate_hz"), "{e}");
    for n in ["0", "17"] {
        let e = error(&format!("{GOOD}[ranging]\naverage_of = {n}\n"));
        assert!(
            e.contains("bad.toml:4:") && e.contains("ranging.average_of") && e.contains("1–16"),
            "{e}"
        );
    }
    let e = error(&format!("{GOOD}[ranging]\naverage_of = -3\n"));
    assert!(e.contains("bad.toml:4:14") && e.contains("-3"), "{e}");
    let e = error(&format!("{GOOD}[channel.cir]\nrxpacc = 0\n"));
    assert!(e.contains("channel.cir") && e.contains("rxpacc"), "{e}");
    for scale in ["0.0", "-1.0", "nan", "11.0"] {
        let e = error(&format!("{GOOD}[channel.cir]\ntail_time_scale = {scale}\n"));
        assert!(
            e.contains("channel.cir") && e.contains("tail_time_scale") && e.contains("0.05..10"),
            "{e}"
        );
    }
    let e = error(&format!("{GOOD}[channel.cir]\nenvironment = \"moon\"\n"));
    assert!(e.contains("bad.toml:4:") && e.contains("moon"), "{e}");
    let e = error(&format!("{GOOD}[channel.cir]\nntmm = 13\n"));
    assert!(
        e.contains("bad.toml:4:") && e.contains("unknown field `ntmm`"),
        "{e}"
    );
}

/// A following robot's section: an unknown estimator, a negative distance or a rate of zero name the
/// file, the line and the field; a robot on a walking path cannot also follow.
#[test]
fn bad_follow_sections() {
    let follow = |extra: &str| {
        format!(
            "{GOOD}[robot]\npath = {{ kind = \"static\", position = [0, 0] }}\n[robot.follow]\nestimator = \"ekf\"\n{extra}"
        )
    };
    scenario(&follow(""));
    let e = error(&follow("").replace("\"ekf\"", "\"ekff\""));
    assert!(
        e.contains("bad.toml:6:") && e.contains("robot.follow.estimator") && e.contains("ekff"),
        "{e}"
    );
    let e = error(&follow("distance_m = -1.0\n"));
    assert!(
        e.contains("bad.toml:7:") && e.contains("robot.follow.distance_m"),
        "{e}"
    );
    let e = error(&follow("rate_hz = 0\n"));
    assert!(
        e.contains("bad.toml:7:") && e.contains("robot.follow.rate_hz"),
        "{e}"
    );
    let e = error(&follow("gain = 2\n"));
    assert!(
        e.contains("bad.toml:7:") && e.contains("unknown field `gain`"),
        "{e}"
    );
    let walking = follow("").replace(
        "{ kind = \"static\", position = [0, 0] }",
        "{ kind = \"circle\", radius_m = 1.0, speed_mps = 1.0 }",
    );
    let e = error(&walking);
    assert!(e.contains("bad.toml:4:") && e.contains("robot.path"), "{e}");
}

#[test]
fn unknown_material() {
    let e = error(&format!(
        "{GOOD}\n[[obstacles]]\nshape = \"box\"\ncenter = [0, 0, 1]\nsize_m = [1, 1, 1]\nmaterial = \"unobtainium\"\n"
    ));
    assert!(
        e.contains("bad.toml:8:")
            && e.contains("obstacles[0].material")
            && e.contains("unknown material \"unobtainium\""),
        "{e}"
    );
    let e = error(&format!("{GOOD}[materials.foam]\npermittivity = 0.5\n"));
    assert!(e.contains("materials") && e.contains("foam"), "{e}");
}

#[test]
fn missing_and_corrupt_gltf() {
    let e = error(&format!(
        "{GOOD}[[obstacles]]\nshape = \"gltf\"\nfile = \"nowhere.gltf\"\nmaterial = \"metal\"\n"
    ));
    assert!(
        e.contains("bad.toml:5:") && e.contains("obstacles[0].file") && e.contains("no such file"),
        "{e}"
    );
    for (fixture, reason) in [
        ("broken_json.gltf", "broken_json.gltf"),
        ("missing_buffer.gltf", "missing_cube.bin"),
        ("bad_index.gltf", "index"),
    ] {
        let dir = temp_dir("gltf-bad");
        std::fs::copy(
            repo().join("tests/fixtures/gltf").join(fixture),
            dir.join(fixture),
        )
        .unwrap();
        let s = scenario_in(&dir, "w.toml", &format!("{GOOD}[[obstacles]]\nshape = \"gltf\"\nfile = \"{fixture}\"\nmaterial = \"metal\"\n")).unwrap();
        let e = uwb_sim::run::Simulation::new(&s, 1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("obstacles[0].file") && e.contains(reason) && !e.contains('\n'),
            "{fixture}: {e}"
        );
    }
}

#[test]
fn cli_reports_bad_worlds_without_panicking() {
    let dir = temp_dir("cli-bad");
    let path = dir.join("w.toml");
    std::fs::write(&path, "[person\n").unwrap();
    let e = crate::uwbsim(&["run", path.to_str().unwrap()]).unwrap_err();
    assert!(e.contains("w.toml:1:"), "{e}");
    let e = crate::uwbsim(&["run", dir.join("absent.toml").to_str().unwrap()]).unwrap_err();
    assert!(
        e.contains("absent.toml") && e.contains("cannot read"),
        "{e}"
    );
    let e = crate::uwbsim(&["run", "--duration", "-1"]).unwrap_err();
    assert!(e.contains("--duration must be > 0"), "{e}");
    let e = crate::uwbsim(&["run", "--duration", "NaN"]).unwrap_err();

    assert!(e.contains("--duration"), "{e}");
}

/// Mutated world files through the scenario reader, 100,000 of them from a seed: each is refused with
/// an error that names the file, or loads as a scenario whose values are inside the documented bounds;
/// nothing panics.
#[test]
fn mutated_world_files_never_panic_the_reader() {
    use rand::Rng;
    use rand::seq::IndexedRandom;
    const VALUES: &[&str] = &[
        "0",
        "-1",
        "1e308",
        "-1e308",
        "1e999",
        "nan",
        "inf",
        "-inf",
        "70",
        "100001",
        "9223372036854775807",
        "0.0",
        "1e-308",
        "\"metal\"",
        "\"\"",
        "[]",
        "[1e308, 1e308]",
        "true",
        "{}",
    ];
    let worlds = repo().join("worlds");
    let texts: Vec<(std::path::PathBuf, String)> = [
        "hall_follow",
        "crowd",
        "office",
        "warehouse",
        "paper_square",
    ]
    .iter()
    .map(|w| {
        let file = worlds.join(format!("{w}.toml"));
        let text = std::fs::read_to_string(&file).unwrap();
        (file, text)
    })
    .collect();
    let number = regex_free_numbers;
    let mut rng = uwb_sim::rng::stream_rng(0x70_3e, 0, 0);
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..100_000 {
        let (file, text) = texts.choose(&mut rng).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..lines.len());
            match rng.random_range(0..10) {
                0 => {
                    lines.remove(i);
                }
                1 => {
                    let copy = lines[i].clone();
                    lines.insert(i, copy);
                }
                _ => {
                    // Replace one number of the line, or its value after `=`.
                    let spans = number(&lines[i]);
                    let value = *VALUES.choose(&mut rng).unwrap();
                    if let Some(&(a, b)) = spans.choose(&mut rng) {
                        lines[i].replace_range(a..b, value);
                    } else if let Some(eq) = lines[i].find('=') {
                        lines[i].replace_range(eq + 1.., &format!(" {value}"));
                    }
                }
            }
        }
        match uwb_sim::scenario::Scenario::from_text(lines.join("\n"), file) {
            Ok(s) => {
                loaded += 1;
                let c = &s.config;
                assert!(c.duration_s > 0.0 && c.duration_s <= uwb_sim::scenario::MAX_DURATION_S);
                let _ = s.estimator_specs();
            }
            Err(e) => {
                refused += 1;
                let message = e.to_string();
                assert!(
                    message.contains(&*file.to_string_lossy()),
                    "the error names no file: {message}"
                );
            }
        }
    }
    assert!(
        loaded > 1000 && refused > 1000,
        "{loaded} loaded, {refused} refused"
    );
}

/// Byte spans of the decimal numbers in `line` (outside comments).
fn regex_free_numbers(line: &str) -> Vec<(usize, usize)> {
    let code = line.split('#').next().unwrap_or("");
    let bytes = code.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && i + 1 < bytes.len() && bytes[i + 1].is_ascii_digit());
        let inside_word = i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if starts && !inside_word {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE-+".contains(&bytes[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// Physically absurd values are refused with their bound, naming the field.
#[test]
fn absurd_values_are_refused_with_their_bound() {
    let dir = temp_dir("absurd");
    let base = "[robot]\npath = { kind = \"static\", position = [0.0, 0.0] }\n[person]\npath = { kind = \"static\", position = [2.0, 0.0] }\n";
    for (extra, field) in [
        ("duration_s = 1e308\n", "duration_s"),
        (
            "[[obstacles]]\nshape = \"cylinder\"\ncenter = [5.0, 0.0]\nradius_m = 1e308\nheight_m = 2.0\nmaterial = \"concrete\"\n",
            "radius_m",
        ),
        (
            "[[obstacles]]\nshape = \"box\"\ncenter = [1e9, 0.0, 1.0]\nsize_m = [1.0, 1.0, 1.0]\nmaterial = \"concrete\"\n",
            "center",
        ),
    ] {
        // `duration_s` is a top-level key: it must come before the tables.
        let text = if extra.starts_with("duration_s") {
            format!("{extra}{base}")
        } else {
            format!("{base}{extra}")
        };
        let e = scenario_in(&dir, "absurd.toml", &text).unwrap_err();
        assert!(e.contains(field) && e.contains("absurd.toml"), "{e}");
    }
    let e = scenario_in(
        &dir,
        "fast.toml",
        "[robot]\npath = { kind = \"static\", position = [0.0, 0.0] }\n[person]\npath = { kind = \"waypoints\", points = [[0.0, 0.0], [5.0, 0.0]], speed_mps = 1e6 }\n",
    )
    .unwrap_err();
    assert!(e.contains("speed_mps") && e.contains("50"), "{e}");
}

/// A recorded path whose file is missing or malformed: the world's file, line and field, then the
/// trajectory file's own line and reason. A good file next to the world replays.
#[test]
fn bad_recorded_paths() {
    let dir = temp_dir("bad-recorded");
    let world = "[person]\npath = { kind = \"recorded\", file = \"walk.csv\" }\n";
    let e = scenario_in(&dir, "bad.toml", world).unwrap_err();
    assert!(
        e.contains("bad.toml:2:") && e.contains("person.path") && e.contains("walk.csv"),
        "{e}"
    );
    std::fs::write(dir.join("walk.csv"), "t_s,x,y\n0,0,0\n1,2,x\n").unwrap();
    let e = scenario_in(&dir, "bad.toml", world).unwrap_err();
    assert!(
        !e.contains('\n') && e.contains("walk.csv:3:") && e.contains("y \"x\" is not a number"),
        "{e}"
    );
    std::fs::write(dir.join("walk.csv"), "t_s,x,y\n0,0,0\n1,2,0\n").unwrap();
    scenario_in(&dir, "bad.toml", world).unwrap();
}
