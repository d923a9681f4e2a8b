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
mod tests;
