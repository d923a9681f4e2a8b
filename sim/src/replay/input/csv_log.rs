//! A user's own range log as plain CSV: `ranges.csv`, an anchors file and an optional `truth.csv`.
//!
//! The format is specified in `docs/replay-csv.md`; in short:
//!
//! - ranges: header `t_s,anchor,range_m` (any order, no other columns), one row per measured range,
//!   times non-decreasing, ranges finite and ≥ 0; an anchor that did not answer has no row;
//! - anchors: header `anchor,x_m,y_m,z_m`, robot frame, at least 3, unique names;
//! - truth (optional): header `t_s,x_m,y_m[,z_m]`, times strictly increasing, z defaulting to the tag
//!   height; a frame's truth is the linear interpolation at its time, `None` outside the truth's span;
//! - rows are grouped into frames by [`CsvLogOptions::frame_window_s`] and repeated anchors (see
//!   [`read_csv_log`]).
//!
//! Every error is one line `FILE:LINE:COLUMN: reason` (see [`InputError`]); nothing is skipped.

use std::path::Path;

use nalgebra::Point3;

use uwb_localize::SignalLevels;

use super::RangeLog;
use super::common::{InputError, Sample, Table, Track, at, group_frames, read_text};

/// Default frame window, s: half the period of 10 Hz ranging (the DWM1001 default and the Hanyang
/// logs' rate). The rows of one cycle then always fall into one frame (the Hanyang logs spread one
/// cycle over at most ~35 ms), and two cycles never share one even when an anchor drops out, which a
/// 0.1 s window would not guarantee (consecutive cycles there are 96–100 ms apart).
pub const DEFAULT_FRAME_WINDOW_S: f64 = 0.05;
/// Default tag height, m (the CLI's `--tag-height`).
pub const DEFAULT_TAG_HEIGHT_M: f64 = 1.0;

/// How a CSV log is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsvLogOptions {
    /// Tag height in the robot frame, m: what the 2-D estimators assume, and the truth's z when
    /// `truth.csv` has no `z_m` column. Must be finite.
    pub tag_height_m: f64,
    /// A frame holds the rows up to this long after its first row, s (finite, ≥ 0).
    pub frame_window_s: f64,
}

impl Default for CsvLogOptions {
    fn default() -> Self {
        Self {
            tag_height_m: DEFAULT_TAG_HEIGHT_M,
            frame_window_s: DEFAULT_FRAME_WINDOW_S,
        }
    }
}

impl CsvLogOptions {
    fn check(&self) -> Result<(), InputError> {
        if !self.tag_height_m.is_finite() {
            return Err(InputError::Option {
                name: "tag height",
                reason: format!("{} is not finite", self.tag_height_m),
            });
        }
        if !(self.frame_window_s.is_finite() && self.frame_window_s >= 0.0) {
            return Err(InputError::Option {
                name: "frame window",
                reason: format!("{} s: a finite time ≥ 0 is required", self.frame_window_s),
            });
        }
        Ok(())
    }
}

/// Reads a CSV range log: `ranges` (`t_s,anchor,range_m`), `anchors` (`anchor,x_m,y_m,z_m`) and, if
/// given, `truth` (`t_s,x_m,y_m[,z_m]`).
///
/// Rows are grouped into frames in file order: a frame takes rows until a row names an anchor the frame
/// already has, or a row comes more than `options.frame_window_s` after the frame's first row; either
/// starts the next frame. A frame's time is that of its last row; anchors without a row in it are
/// `None`. Anchors are in the anchors file's order.
pub fn read_csv_log(
    ranges: &Path,
    anchors: &Path,
    truth: Option<&Path>,
    options: &CsvLogOptions,
) -> Result<RangeLog, InputError> {
    options.check()?;
    let anchors_text = read_text(anchors)?;
    let ranges_text = read_text(ranges)?;
    let truth_text = truth.map(read_text).transpose()?;
    parse_csv_log(
        (ranges, &ranges_text),
        (anchors, &anchors_text),
        truth.zip(truth_text.as_deref()),
        options,
    )
}

/// [`read_csv_log`] on texts already read: (file name for messages, content).
pub(crate) fn parse_csv_log(
    ranges: (&Path, &str),
    anchors: (&Path, &str),
    truth: Option<(&Path, &str)>,
    options: &CsvLogOptions,
) -> Result<RangeLog, InputError> {
    options.check()?;
    let (anchor_names, anchor_positions) = parse_anchors(anchors.0, anchors.1)?;
    let samples = parse_ranges(ranges.0, ranges.1, anchors.0, &anchor_names)?;
    let mut frames = group_frames(samples, anchor_names.len(), options.frame_window_s);
    if let Some((file, text)) = truth {
        parse_truth(file, text, options.tag_height_m)?.annotate(&mut frames);
    }
    Ok(RangeLog {
        source: ranges.0.display().to_string(),
        anchors: anchor_positions,
        anchor_names,
        tag_height_m: options.tag_height_m,
        frames,
        reference: Vec::new(),
    })
}

/// The anchors file: names and positions, file order.
fn parse_anchors(file: &Path, text: &str) -> Result<(Vec<String>, Vec<Point3<f64>>), InputError> {
    let table = Table::parse(file, text)?;
    let c = table.columns(&["anchor", "x_m", "y_m", "z_m"], &[], false)?;
    let [Some(name_c), Some(x_c), Some(y_c), Some(z_c)] = c[..] else {
        return Err(at(file, table.header_line, 1, "internal: column lookup"));
    };
    let mut names: Vec<String> = Vec::new();
    let mut lines = Vec::new();
    let mut positions = Vec::new();
    for r in &table.records {
        let name = r.fields[name_c];
        if name.is_empty() {
            return Err(at(file, r.line, name_c + 1, "empty anchor name"));
        }
        if let Some(i) = names.iter().position(|n| n == name) {
            return Err(at(
                file,
                r.line,
                name_c + 1,
                format!(
                    "anchor {name:?} is already defined on line {}: names must be unique",
                    lines[i]
                ),
            ));
        }
        let p = Point3::new(
            table.number(r, x_c)?,
            table.number(r, y_c)?,
            table.number(r, z_c)?,
        );
        names.push(name.to_string());
        lines.push(r.line);
        positions.push(p);
    }
    if names.len() < 3 {
        return Err(at(
            file,
            table.last_line(),
            1,
            format!("{} anchors: at least 3 are needed", names.len()),
        ));
    }
    if names.len() > uwb_localize::MAX_ANCHORS {
        return Err(at(
            file,
            table.last_line(),
            1,
            format!(
                "{} anchors: at most {} are supported",
                names.len(),
                uwb_localize::MAX_ANCHORS
            ),
        ));
    }
    Ok((names, positions))
}

/// The ranges file, as samples in file order (checked non-decreasing in time).
fn parse_ranges(
    file: &Path,
    text: &str,
    anchors_file: &Path,
    names: &[String],
) -> Result<Vec<Sample>, InputError> {
    let table = Table::parse(file, text)?;
    let c = table.columns(&["t_s", "anchor", "range_m"], &["rx_dbm", "fp_dbm"], false)?;
    let [Some(t_c), Some(name_c), Some(range_c), rx_c, fp_c] = c[..] else {
        return Err(at(file, table.header_line, 1, "internal: column lookup"));
    };
    if table.records.is_empty() {
        return Err(at(
            file,
            table.header_line,
            1,
            "no ranges: at least one data row is required",
        ));
    }
    let mut samples = Vec::with_capacity(table.records.len());
    let mut previous: Option<(f64, usize)> = None;
    for r in &table.records {
        let t_s = table.number(r, t_c)?;
        if let Some((t_prev, line_prev)) = previous
            && t_s < t_prev
        {
            return Err(at(
                file,
                r.line,
                t_c + 1,
                format!(
                    "t_s {t_s} is earlier than {t_prev} on line {line_prev}: times must not decrease"
                ),
            ));
        }
        previous = Some((t_s, r.line));
        let name = r.fields[name_c];
        let Some(anchor) = names.iter().position(|n| n == name) else {
            return Err(at(
                file,
                r.line,
                name_c + 1,
                if name.is_empty() {
                    "empty anchor name".to_string()
                } else {
                    format!(
                        "unknown anchor {name:?}: {} defines {}",
                        anchors_file.display(),
                        names.join(", ")
                    )
                },
            ));
        };
        if r.fields[range_c].is_empty() {
            return Err(at(
                file,
                r.line,
                range_c + 1,
                "empty range_m: a range is required (leave out the row of an anchor that did not answer)",
            ));
        }
        let range_m = table.non_negative(r, range_c)?;
        let levels = match (rx_c, fp_c) {
            (Some(rx), Some(fp)) => Some(SignalLevels {
                rx_dbm: table.number(r, rx)?,
                fp_dbm: table.number(r, fp)?,
            }),
            (None, None) => None,
            (Some(_), None) | (None, Some(_)) => {
                return Err(at(
                    file,
                    table.header_line,
                    1,
                    "rx_dbm and fp_dbm come together: the RX-FP gap needs both",
                ));
            }
        };
        samples.push(Sample {
            t_s,
            anchor,
            range_m,
            levels,
        });
    }
    Ok(samples)
}

/// The truth file, as a track; z is `tag_height_m` when the file has no `z_m` column.
fn parse_truth(file: &Path, text: &str, tag_height_m: f64) -> Result<Track, InputError> {
    let table = Table::parse(file, text)?;
    let c = table.columns(&["t_s", "x_m", "y_m"], &["z_m"], false)?;
    let [Some(t_c), Some(x_c), Some(y_c), z_c] = c[..] else {
        return Err(at(file, table.header_line, 1, "internal: column lookup"));
    };
    if table.records.is_empty() {
        return Err(at(
            file,
            table.header_line,
            1,
            "no truth: at least one data row is required",
        ));
    }
    let mut track = Track::default();
    let mut previous_line = 0;
    for r in &table.records {
        let t_s = table.number(r, t_c)?;
        if let Some(&t_prev) = track.t_s.last()
            && !(t_s > t_prev)
        {
            return Err(at(
                file,
                r.line,
                t_c + 1,
                format!(
                    "t_s {t_s} is not later than {t_prev} on line {previous_line}: truth times must increase"
                ),
            ));
        }
        let z = match z_c {
            Some(z_c) => table.number(r, z_c)?,
            None => tag_height_m,
        };
        track.t_s.push(t_s);
        track
            .positions
            .push(Point3::new(table.number(r, x_c)?, table.number(r, y_c)?, z));
        previous_line = r.line;
    }
    Ok(track)
}

#[cfg(test)]
mod tests {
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
            let dir = std::env::temp_dir()
                .join(format!("uwbsim-replay-csv-{}-{name}", std::process::id()));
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
}
