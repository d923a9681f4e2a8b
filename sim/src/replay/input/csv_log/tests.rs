//! The CSV log reader against fixture logs and mutated input.

use std::path::PathBuf;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

use super::*;
use crate::replay::input::LoggedFrame;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/replay/csv")
        .join(name)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// The fixture: anchors A1 (0,0,1), A2 (4,0,1), A3 (0,3,1), A4 (4,3,2); noise-free ranges from the
/// tag at T1 = (3,4,1), T2 = (6,8,1), T3 = (0,5,1).
#[test]
fn fixture_gives_the_hand_computed_frames() {
    let log = read_csv_log(
        &fixture("ranges.csv"),
        &fixture("anchors.csv"),
        Some(&fixture("truth.csv")),
        &CsvLogOptions::default(),
    )
    .unwrap();
    assert_eq!(log.anchor_names, ["A1", "A2", "A3", "A4"]);
    assert_eq!(
        log.anchors,
        [
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(4.0, 0.0, 1.0),
            Point3::new(0.0, 3.0, 1.0),
            Point3::new(4.0, 3.0, 2.0),
        ]
    );
    assert_eq!(log.tag_height_m, 1.0);
    assert!(log.reference.is_empty());
    let s = f64::sqrt;
    // (frame time, ranges A1..A4) worked out by hand from the positions above.
    let expected: [(f64, [Option<f64>; 4]); 6] = [
        // T1, all four within 3 ms: 5, √(1+16), √(9+1), √(1+1+1).
        (
            0.003,
            [Some(5.0), Some(s(17.0)), Some(s(10.0)), Some(s(3.0))],
        ),
        // T2, A1 missing: √(4+64), √(36+25), √(4+25+1).
        (0.102, [None, Some(s(68.0)), Some(s(61.0)), Some(s(30.0))]),
        // T3: A1 again at 0.202 closes the frame {A1, A2}.
        (0.201, [Some(5.0), Some(s(41.0)), None, None]),
        (0.203, [Some(5.0), None, Some(2.0), None]),
        // T3: the A1 row 60 ms after A4 is outside the 50 ms window.
        (0.300, [None, None, None, Some(s(21.0))]),
        // Two rows at the same time are one frame.
        (0.361, [Some(5.0), Some(s(41.0)), Some(2.0), None]),
    ];
    assert_eq!(log.frames.len(), expected.len());
    for (frame, (t, ranges)) in log.frames.iter().zip(expected) {
        assert!(close(frame.t_s, t), "{frame:?}");
        assert_eq!(frame.ranges.len(), 4);
        for (got, want) in frame.ranges.iter().zip(ranges) {
            match (got, want) {
                (Some(g), Some(w)) => assert!(close(*g, w), "{frame:?}: {g} vs {w}"),
                (None, None) => {}
                _ => panic!("{frame:?}: expected {ranges:?}"),
            }
        }
    }
    // truth.csv: (0.05: 4,5) (0.15: 6,8) (0.30: 0,5), no z_m so z = 1.0.
    let truth: Vec<_> = log.frames.iter().map(|f| f.truth_in_robot).collect();
    let expect_truth = [
        None,                                                           // 0.003: before the truth starts
        Some((4.0 + 2.0 * 0.52, 5.0 + 3.0 * 0.52)),                     // 0.102
        Some((6.0 - 6.0 * 0.34, 8.0 - 3.0 * 0.34)),                     // 0.201
        Some((6.0 - 6.0 * (0.053 / 0.15), 8.0 - 3.0 * (0.053 / 0.15))), // 0.203
        Some((0.0, 5.0)), // 0.300: the last truth row exactly
        None,             // 0.361: after the truth ends
    ];
    for (got, want) in truth.iter().zip(expect_truth) {
        match (got, want) {
            (Some(g), Some((x, y))) => {
                assert!(
                    close(g.x, x) && close(g.y, y) && g.z == 1.0,
                    "{g} vs {x},{y}"
                )
            }
            (None, None) => {}
            _ => panic!("truth {got:?} vs {want:?}"),
        }
    }
}

#[test]
fn truth_z_column_and_tag_height_option() {
    let dir = TempDir::new("truth-z");
    let truth = dir.write("truth.csv", "x_m,y_m,t_s,z_m\n1,2,0,0.5\n3,4,1,0.7\n");
    let ranges = dir.write("ranges.csv", "anchor,range_m,t_s\nA1,1.5,0.5\n");
    let log = read_csv_log(
        &ranges,
        &fixture("anchors.csv"),
        Some(&truth),
        &CsvLogOptions {
            tag_height_m: 0.3,
            frame_window_s: 0.0,
        },
    )
    .unwrap();
    assert_eq!(log.tag_height_m, 0.3);
    let t = log.frames[0].truth_in_robot.unwrap();
    assert!(close(t.x, 2.0) && close(t.y, 3.0) && close(t.z, 0.6), "{t}");
}

/// A folder under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("uwbsim-replay-csv-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const ANCHORS: &str = "anchor,x_m,y_m,z_m\nA1,0,0,1\nA2,4,0,1\nA3,0,3,1\n";
const RANGES: &str = "t_s,anchor,range_m\n0.0,A1,5\n0.001,A2,4.1\n";

/// Reads (ranges, anchors, truth) texts from files of those names; the error's text.
fn error_of(ranges: &str, anchors: &str, truth: Option<&str>) -> String {
    let dir = TempDir::new(&format!("err-{:x}", {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (ranges, anchors, truth).hash(&mut h);
        h.finish()
    }));
    let r = dir.write("ranges.csv", ranges);
    let a = dir.write("anchors.csv", anchors);
    let t = truth.map(|t| dir.write("truth.csv", t));
    let e = read_csv_log(&r, &a, t.as_deref(), &CsvLogOptions::default()).unwrap_err();
    let text = e.to_string();
    assert!(!text.contains('\n'), "not one line: {text}");
    text
}

/// Asserts `error` names `file:line:column:` and contains `reason`.
fn assert_error(error: &str, file: &str, line: usize, column: usize, reason: &str) {
    let place = format!("{file}:{line}:{column}: ");
    assert!(
        error.contains(&place) && error.contains(reason),
        "expected {place}…{reason}…, got: {error}"
    );
}

#[test]
fn malformed_ranges_are_reported_at_their_place() {
    let cases: &[(&str, usize, usize, &str)] = &[
        (
            "t_s,anchor,range_m\n0.0,A1,5\n0.1,A2,4,1\n",
            3,
            4,
            "4 fields, the header has 3",
        ),
        (
            "t_s,anchor,range_m\n0.0,A1,5\n0.1,A2\n",
            3,
            3,
            "2 fields, the header has 3",
        ),
        (
            "t_s,anchor,range_m\n0.0,A1,5\n0.1,A2,4.x\n",
            3,
            3,
            "range_m \"4.x\" is not a number",
        ),
        (
            "t_s,anchor,range_m\n0.0,A1,5\n0.1,A2,NaN\n",
            3,
            3,
            "range_m is NaN",
        ),
        ("t_s,anchor,range_m\n0.0,A1,nan\n", 2, 3, "range_m is NaN"),
        (
            "t_s,anchor,range_m\n0.0,A1,inf\n",
            2,
            3,
            "range_m \"inf\" is infinite",
        ),
        ("t_s,anchor,range_m\n0.0,A1,1e999\n", 2, 3, "is infinite"),
        (
            "t_s,anchor,range_m\n0.0,A1,-0.25\n",
            2,
            3,
            "range_m -0.25 is negative",
        ),
        ("t_s,anchor,range_m\n0.0,A1,\n", 2, 3, "empty range_m"),
        ("t_s,anchor,range_m\n,A1,2\n", 2, 1, "empty t_s"),
        (
            "t_s,anchor,range_m\n0.0,A7,5\n",
            2,
            2,
            "unknown anchor \"A7\"",
        ),
        ("t_s,anchor,range_m\n0.0,,5\n", 2, 2, "empty anchor name"),
        (
            "t_s,anchor,range_m\n0.5,A1,5\n\n0.4,A2,5\n",
            4,
            1,
            "t_s 0.4 is earlier than 0.5 on line 2",
        ),
        ("t_s,anchor\n0.0,A1\n", 1, 1, "missing column \"range_m\""),
        (
            "t_s,anchor,range_m,rssi\n0.0,A1,5,-80\n",
            1,
            4,
            "unknown column \"rssi\"",
        ),
        (
            "t_s,anchor,anchor\n",
            1,
            3,
            "column \"anchor\" repeats column 2",
        ),
        ("0.0,A1,5\n", 1, 1, "unknown column \"0.0\""),
        ("t_s,anchor,range_m\n", 1, 1, "no ranges"),
        ("", 1, 1, "empty file"),
        (
            "t_s,anchor,range_m\n0.0,\"A1\",5\n",
            2,
            2,
            "quoted fields are not supported",
        ),
    ];
    for &(ranges, line, column, reason) in cases {
        let e = error_of(ranges, ANCHORS, None);
        assert_error(&e, "ranges.csv", line, column, reason);
    }
}

#[test]
fn malformed_anchors_are_reported_at_their_place() {
    let cases: &[(&str, usize, usize, &str)] = &[
        (
            "anchor,x_m,y_m,z_m\nA1,0,0,1\nA2,4,0,1\nA1,0,3,1\n",
            4,
            1,
            "anchor \"A1\" is already defined on line 2",
        ),
        (
            "anchor,x_m,y_m,z_m\nA1,0,0,1\nA2,4,0,1\n",
            3,
            1,
            "2 anchors: at least 3 are needed",
        ),
        (
            "anchor,x_m,y_m,z_m\n",
            1,
            1,
            "0 anchors: at least 3 are needed",
        ),
        (
            "anchor,x_m,y_m,z_m\nA1,0,0,1\nA2,4,zero,1\nA3,0,3,1\n",
            3,
            3,
            "y_m \"zero\" is not a number",
        ),
        (
            "anchor,x_m,y_m,z_m\nA1,0,0,1\nA2,4,0,NaN\nA3,0,3,1\n",
            3,
            4,
            "z_m is NaN",
        ),
        ("anchor,x_m,y_m\nA1,0,0\n", 1, 1, "missing column \"z_m\""),
        (
            "name,x_m,y_m,z_m\nA1,0,0,1\n",
            1,
            1,
            "unknown column \"name\"",
        ),
    ];
    for &(anchors, line, column, reason) in cases {
        let e = error_of(RANGES, anchors, None);
        assert_error(&e, "anchors.csv", line, column, reason);
    }
}

#[test]
fn malformed_truth_is_reported_at_its_place() {
    let cases: &[(&str, usize, usize, &str)] = &[
        (
            "t_s,x_m,y_m\n0,0,0\n0,1,1\n",
            3,
            1,
            "t_s 0 is not later than 0 on line 2",
        ),
        (
            "t_s,x_m,y_m\n0,0,0\n1,1,inf\n",
            3,
            3,
            "y_m \"inf\" is infinite",
        ),
        ("t_s,x_m,y_m,z\n0,0,0,1\n", 1, 4, "unknown column \"z\""),
        ("t_s,x_m\n0,0\n", 1, 1, "missing column \"y_m\""),
        ("t_s,x_m,y_m\n", 1, 1, "no truth"),
    ];
    for &(truth, line, column, reason) in cases {
        let e = error_of(RANGES, ANCHORS, Some(truth));
        assert_error(&e, "truth.csv", line, column, reason);
    }
}

#[test]
fn missing_files_and_bad_options_are_reported() {
    let missing = fixture("no-such-ranges.csv");
    for e in [
        read_csv_log(
            &missing,
            &fixture("anchors.csv"),
            None,
            &CsvLogOptions::default(),
        ),
        read_csv_log(
            &fixture("ranges.csv"),
            &missing,
            None,
            &CsvLogOptions::default(),
        ),
        read_csv_log(
            &fixture("ranges.csv"),
            &fixture("anchors.csv"),
            Some(&missing),
            &CsvLogOptions::default(),
        ),
    ] {
        let e = e.unwrap_err().to_string();
        assert!(
            e.contains("no-such-ranges.csv: cannot read: ") && !e.contains('\n'),
            "{e}"
        );
    }
    let bad_window = CsvLogOptions {
        frame_window_s: -1.0,
        ..CsvLogOptions::default()
    };
    let e = read_csv_log(
        &fixture("ranges.csv"),
        &fixture("anchors.csv"),
        None,
        &bad_window,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("option frame window: -1 s"), "{e}");
    let bad_height = CsvLogOptions {
        tag_height_m: f64::NAN,
        ..CsvLogOptions::default()
    };
    let e = read_csv_log(
        &fixture("ranges.csv"),
        &fixture("anchors.csv"),
        None,
        &bad_height,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("option tag height: NaN"), "{e}");
}

#[test]
fn not_utf8_is_reported_at_the_bad_byte() {
    let dir = TempDir::new("utf8");
    let r = dir.0.join("ranges.csv");
    std::fs::write(&r, b"t_s,anchor,range_m\n0.0,A\xff1,5\n").unwrap();
    let a = dir.write("anchors.csv", ANCHORS);
    let e = read_csv_log(&r, &a, None, &CsvLogOptions::default())
        .unwrap_err()
        .to_string();
    assert_error(&e, "ranges.csv", 2, 2, "not UTF-8");
}

#[test]
fn crlf_blank_lines_and_spaces_are_accepted() {
    let ranges = "t_s , anchor , range_m\r\n\r\n 0.0 ,\tA1 , 5 \r\n0.001,A2,4\r\n\r\n";
    let log = parse_csv_log(
        (Path::new("ranges.csv"), ranges),
        (Path::new("anchors.csv"), ANCHORS),
        None,
        &CsvLogOptions::default(),
    )
    .unwrap();
    assert_eq!(
        log.frames,
        [LoggedFrame {
            t_s: 0.001,
            ranges: vec![Some(5.0), Some(4.0), None],
            truth_in_robot: None,
            times: vec![0.0, 0.001, 0.001],
            levels: Vec::new(),
        }]
    );
}

/// One generated frame's rows: (time, anchor, range).
type Frame = Vec<(f64, usize, f64)>;

/// A random valid log: anchors, then frames as (start time, rows of (offset, anchor, range)) with
/// every anchor at most once per frame, offsets within the window, and frames starting more than a
/// window after the previous one.
fn valid_log() -> impl Strategy<Value = (Vec<Point3<f64>>, Vec<Frame>)> {
    (3usize..8).prop_flat_map(|n| {
        let anchors = prop::collection::vec(
            (-50.0..50.0f64, -50.0..50.0f64, -5.0..5.0f64)
                .prop_map(|(x, y, z)| Point3::new(x, y, z)),
            n,
        );
        let frame = (
            0.001..3.0f64,
            Just((0..n).collect::<Vec<_>>()).prop_shuffle(),
            1..=n,
            prop::collection::vec((0.0..0.045f64, 0.0..100.0f64), n),
        )
            .prop_map(|(gap, order, k, draws)| {
                let mut offsets: Vec<f64> = draws.iter().map(|d| d.0).take(k).collect();
                offsets.sort_by(f64::total_cmp);
                // Offsets from the frame's first row, so the next frame's first row is more than a
                // window after it.
                let first = offsets[0];
                offsets.iter_mut().for_each(|o| *o -= first);
                let rows: Vec<(f64, usize, f64)> = offsets
                    .iter()
                    .zip(&order)
                    .zip(&draws)
                    .map(|((&off, &a), &(_, r))| (off, a, r))
                    .collect();
                (gap, rows)
            });
        (anchors, prop::collection::vec(frame, 1..40)).prop_map(|(anchors, frames)| {
            let mut start = -5.0;
            let frames = frames
                .into_iter()
                .map(|(gap, rows)| {
                    start += DEFAULT_FRAME_WINDOW_S + gap;
                    rows.into_iter()
                        .map(|(off, a, r)| (start + off, a, r))
                        .collect()
                })
                .collect();
            (anchors, frames)
        })
    })
}

proptest! {
    #![proptest_config(Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x05EE_DC5F),
        failure_persistence: None,
        ..Config::default()
    })]

    /// CSV text written from random frames reads back as exactly those frames.
    #[test]
    fn random_valid_logs_round_trip((anchors, frames) in valid_log()) {
        let names: Vec<String> = (0..anchors.len()).map(|i| format!("tag anchor {i}")).collect();
        let mut anchors_csv = String::from("anchor,x_m,y_m,z_m\n");
        for (n, p) in names.iter().zip(&anchors) {
            anchors_csv.push_str(&format!("{n},{},{},{}\n", p.x, p.y, p.z));
        }
        let mut ranges_csv = String::from("t_s,anchor,range_m\n");
        for (t, a, r) in frames.iter().flatten() {
            ranges_csv.push_str(&format!("{t},{},{r}\n", names[*a]));
        }
        let log = parse_csv_log(
            (Path::new("ranges.csv"), &ranges_csv),
            (Path::new("anchors.csv"), &anchors_csv),
            None,
            &CsvLogOptions::default(),
        ).unwrap();
        prop_assert_eq!(&log.anchors, &anchors);
        prop_assert_eq!(&log.anchor_names, &names);
        let expected: Vec<LoggedFrame> = frames.iter().map(|rows| {
            let t_s = rows[rows.len() - 1].0;
            let mut ranges = vec![None; anchors.len()];
            let mut times = vec![t_s; anchors.len()];
            for &(t, a, r) in rows {
                ranges[a] = Some(r);
                times[a] = t;
            }
            LoggedFrame { t_s, ranges, truth_in_robot: None, times, levels: Vec::new() }
        }).collect();
        prop_assert_eq!(log.frames, expected);
    }
}
