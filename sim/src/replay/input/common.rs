//! What the readers share: the error type, a small comma-separated reader, frame grouping and truth
//! interpolation.

use std::path::{Path, PathBuf};

use nalgebra::Point3;

use uwb_localize::SignalLevels;

use super::LoggedFrame;

/// Why a range log could not be read. Every variant displays as one line that starts with the file
/// (or option) at fault:
///
/// - `FILE:LINE:COLUMN: reason` for anything in a file's content; LINE is 1-based, COLUMN is the
///   1-based field number (1 = first field; 1 also for errors about a whole line or file);
/// - `FILE: reason` for a file or folder that cannot be read at all (missing, not a file, unreadable);
/// - `option NAME: reason` for a reader option out of range.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file or folder is missing something as a whole (no line to point at).
    #[error("{}: {reason}", path.display())]
    Layout {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A file's content is wrong at a given place.
    #[error("{}:{line}:{column}: {reason}", file.display())]
    At {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based field number.
        column: usize,
        /// Why.
        reason: String,
    },
    /// A reader option is out of range.
    #[error("option {name}: {reason}")]
    Option {
        /// The option.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// The error at `line`, field `column` of `file`.
pub(crate) fn at(file: &Path, line: usize, column: usize, reason: impl Into<String>) -> InputError {
    InputError::At {
        file: file.to_path_buf(),
        line,
        column,
        reason: reason.into(),
    }
}

/// A file's text. Not UTF-8 is an error at the line and field of the first bad byte.
pub(crate) fn read_text(file: &Path) -> Result<String, InputError> {
    let bytes = std::fs::read(file).map_err(|source| InputError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line_start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + good[line_start..].iter().filter(|&&b| b == b',').count();
        at(file, line, column, "not UTF-8 text")
    })
}

/// One data line of a comma-separated file: its 1-based line number and its trimmed fields.
#[derive(Debug)]
pub(crate) struct Record<'t> {
    /// 1-based line number.
    pub line: usize,
    /// Fields, trimmed of spaces and tabs, as many as the header has.
    pub fields: Vec<&'t str>,
}

/// A comma-separated file: header names and data records. Blank lines are ignored; a line that ends in
/// `\r\n` is read as ending in `\n`; quotes are not supported (a `"` anywhere is an error).
#[derive(Debug)]
pub(crate) struct Table<'t> {
    /// The file, for messages.
    pub file: &'t Path,
    /// 1-based line of the header.
    pub header_line: usize,
    /// Column names.
    pub header: Vec<&'t str>,
    /// Data records, in file order.
    pub records: Vec<Record<'t>>,
}

fn split_fields<'t>(file: &Path, line: usize, text: &'t str) -> Result<Vec<&'t str>, InputError> {
    text.split(',')
        .enumerate()
        .map(|(i, f)| {
            if f.contains('"') {
                Err(at(
                    file,
                    line,
                    i + 1,
                    "quoted fields are not supported (no field may contain '\"')",
                ))
            } else {
                Ok(f.trim_matches([' ', '\t']))
            }
        })
        .collect()
}

impl<'t> Table<'t> {
    /// Splits `text` (the content of `file`) into header and records; every record must have as many
    /// fields as the header.
    pub fn parse(file: &'t Path, text: &'t str) -> Result<Self, InputError> {
        let mut lines = text
            .split('\n')
            .enumerate()
            .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((header_line, header_text)) = lines.next() else {
            return Err(at(file, 1, 1, "empty file: a header line is required"));
        };
        let header = split_fields(file, header_line, header_text)?;
        for (i, name) in header.iter().enumerate() {
            if name.is_empty() {
                return Err(at(
                    file,
                    header_line,
                    i + 1,
                    "empty column name in the header",
                ));
            }
            if let Some(first) = header[..i].iter().position(|n| n == name) {
                return Err(at(
                    file,
                    header_line,
                    i + 1,
                    format!("column {name:?} repeats column {}", first + 1),
                ));
            }
        }
        let mut records = Vec::new();
        for (line, l) in lines {
            let fields = split_fields(file, line, l)?;
            if fields.len() != header.len() {
                return Err(at(
                    file,
                    line,
                    fields.len().min(header.len()) + 1,
                    format!("{} fields, the header has {}", fields.len(), header.len()),
                ));
            }
            records.push(Record { line, fields });
        }
        Ok(Self {
            file,
            header_line,
            header,
            records,
        })
    }

    /// The index of each of `required` and `optional` columns (`None` for an absent optional one).
    /// With `allow_other` false, a column that is neither is an error.
    pub fn columns(
        &self,
        required: &[&str],
        optional: &[&str],
        allow_other: bool,
    ) -> Result<Vec<Option<usize>>, InputError> {
        let expected = || {
            let mut names = required.join(",");
            for o in optional {
                names.push_str(&format!("[,{o}]"));
            }
            names
        };
        if !allow_other
            && let Some((i, name)) = self
                .header
                .iter()
                .enumerate()
                .find(|(_, n)| !required.contains(n) && !optional.contains(n))
        {
            return Err(at(
                self.file,
                self.header_line,
                i + 1,
                format!("unknown column {name:?}; the columns are {}", expected()),
            ));
        }
        let mut indices = Vec::with_capacity(required.len() + optional.len());
        for name in required {
            let Some(i) = self.header.iter().position(|n| n == name) else {
                return Err(at(
                    self.file,
                    self.header_line,
                    1,
                    format!(
                        "missing column {name:?}; the header must name {}",
                        expected()
                    ),
                ));
            };
            indices.push(Some(i));
        }
        for name in optional {
            indices.push(self.header.iter().position(|n| n == name));
        }
        Ok(indices)
    }

    /// Field `column` (0-based) of `record` as a finite number.
    pub fn number(&self, record: &Record<'_>, column: usize) -> Result<f64, InputError> {
        let name = self.header[column];
        let text = record.fields[column];
        let err = |reason: String| at(self.file, record.line, column + 1, reason);
        if text.is_empty() {
            return Err(err(format!("empty {name}: a number is required")));
        }
        let value: f64 = text
            .parse()
            .map_err(|_| err(format!("{name} {text:?} is not a number")))?;
        if value.is_nan() {
            return Err(err(format!("{name} is NaN: a finite number is required")));
        }
        if value.is_infinite() {
            return Err(err(format!(
                "{name} {text:?} is infinite: a finite number is required"
            )));
        }
        Ok(value)
    }

    /// Field `column` (0-based) of `record` as a finite number ≥ 0.
    pub fn non_negative(&self, record: &Record<'_>, column: usize) -> Result<f64, InputError> {
        let value = self.number(record, column)?;
        if value < 0.0 {
            return Err(at(
                self.file,
                record.line,
                column + 1,
                format!("{} {value} is negative", self.header[column]),
            ));
        }
        Ok(value)
    }

    /// The 1-based line of the last record, or of the header when there is none: where whole-file
    /// conditions (too few rows) are reported.
    pub fn last_line(&self) -> usize {
        self.records.last().map_or(self.header_line, |r| r.line)
    }
}

/// One range: when, to which anchor (index into the log's anchors), how far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sample {
    /// Time, s.
    pub t_s: f64,
    /// Anchor index.
    pub anchor: usize,
    /// Range, m.
    pub range_m: f64,
    /// Received and first-path levels, when the log has them.
    pub levels: Option<SignalLevels>,
}

/// Groups time-ordered samples into frames: a new frame starts when the sample's anchor is already in
/// the current frame, or when the sample is more than `window_s` after the current frame's first sample.
/// A frame's time is that of its last sample; anchors without a sample are `None` at the frame's time.
/// Levels are kept when any sample of the log has them. Truth is left `None`.
pub(crate) fn group_frames(
    samples: impl IntoIterator<Item = Sample>,
    anchors: usize,
    window_s: f64,
) -> Vec<LoggedFrame> {
    let mut frames: Vec<LoggedFrame> = Vec::new();
    let mut current: Option<(f64, LoggedFrame)> = None;
    let mut any_levels = false;
    for s in samples {
        any_levels |= s.levels.is_some();
        let starts_new = match &current {
            None => true,
            Some((first_t, frame)) => {
                frame.ranges.get(s.anchor).is_some_and(Option::is_some)
                    || s.t_s - first_t > window_s
            }
        };
        if starts_new {
            if let Some((_, frame)) = current.take() {
                frames.push(frame);
            }
            current = Some((
                s.t_s,
                LoggedFrame {
                    t_s: s.t_s,
                    ranges: vec![None; anchors],
                    truth_in_robot: None,
                    times: vec![f64::NAN; anchors],
                    levels: vec![None; anchors],
                },
            ));
        }
        if let Some((_, frame)) = current.as_mut() {
            frame.t_s = s.t_s;
            if let Some(slot) = frame.ranges.get_mut(s.anchor) {
                *slot = Some(s.range_m);
                frame.times[s.anchor] = s.t_s;
                frame.levels[s.anchor] = s.levels;
            }
        }
    }
    frames.extend(current.map(|(_, frame)| frame));
    for f in &mut frames {
        let t = f.t_s;
        f.times
            .iter_mut()
            .filter(|x| x.is_nan())
            .for_each(|x| *x = t);
        if !any_levels {
            f.levels.clear();
        }
    }
    frames
}

/// A tag track: positions at strictly increasing times, linearly interpolated in between.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Track {
    /// Times, s, strictly increasing.
    pub t_s: Vec<f64>,
    /// Positions, m.
    pub positions: Vec<Point3<f64>>,
}

impl Track {
    /// The position at `t_s` by linear interpolation between the samples around it; `None` outside the
    /// track's time span.
    pub fn at(&self, t_s: f64) -> Option<Point3<f64>> {
        let (&first, &last) = (self.t_s.first()?, self.t_s.last()?);
        if !(t_s >= first && t_s <= last) {
            return None;
        }
        // First sample later than t_s; t_s == last gives the end.
        let next = self.t_s.partition_point(|&t| t <= t_s);
        if next == 0 || next >= self.t_s.len() {
            return self.positions.get(next.saturating_sub(1)).copied();
        }
        let (t0, t1) = (self.t_s[next - 1], self.t_s[next]);
        let (p0, p1) = (self.positions[next - 1], self.positions[next]);
        let f = (t_s - t0) / (t1 - t0);
        Some(p0 + (p1 - p0) * f)
    }

    /// Sets every frame's truth to the track's position at the frame time.
    pub fn annotate(&self, frames: &mut [LoggedFrame]) {
        for frame in frames {
            frame.truth_in_robot = self.at(frame.t_s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t_s: f64, anchor: usize) -> Sample {
        Sample {
            t_s,
            anchor,
            range_m: t_s + anchor as f64,
            levels: None,
        }
    }

    #[test]
    fn grouping_splits_on_repeat_and_window() {
        let frames = group_frames(
            [s(0.0, 0), s(0.01, 1), s(0.02, 0), s(0.03, 2), s(0.2, 1)],
            3,
            0.05,
        );
        let got: Vec<_> = frames.iter().map(|f| (f.t_s, f.ranges.clone())).collect();
        assert_eq!(
            got,
            [
                (0.01, vec![Some(0.0), Some(1.01), None]),
                (0.03, vec![Some(0.02), None, Some(2.03)]),
                (0.2, vec![None, Some(1.2), None]),
            ]
        );
    }

    #[test]
    fn track_interpolates_and_stops_at_its_ends() {
        let track = Track {
            t_s: vec![1.0, 3.0],
            positions: vec![Point3::new(0.0, 0.0, 1.0), Point3::new(2.0, -4.0, 1.0)],
        };
        assert_eq!(track.at(2.0), Some(Point3::new(1.0, -2.0, 1.0)));
        assert_eq!(track.at(1.0), Some(Point3::new(0.0, 0.0, 1.0)));
        assert_eq!(track.at(3.0), Some(Point3::new(2.0, -4.0, 1.0)));
        assert_eq!(track.at(0.999), None);
        assert_eq!(track.at(3.001), None);
        assert_eq!(track.at(f64::NAN), None);
        assert_eq!(Track::default().at(0.0), None);
    }
}
