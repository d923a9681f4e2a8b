//! Range logs from outside the simulator, in one shape the estimators take.
//!
//! - [`read_csv_log`]: a user's own log in the CSV format of `docs/replay-csv.md`;
//! - [`read_hanyang`]: one dynamic case of the Hanyang outdoor dataset; [`hanyang_cases`] lists them.
//!
//! Both group ranges into frames the same way (a frame ends when an anchor repeats or a window after
//! its first range has passed) and report every problem as one [`InputError`] line
//! `FILE:LINE:COLUMN: reason`.

mod common;
pub mod csv_log;
pub mod hanyang;

use nalgebra::Point3;
use uwb_localize::{RangeFrame, SignalLevels};

pub use common::InputError;
pub use csv_log::{CsvLogOptions, read_csv_log};
pub use hanyang::{hanyang_cases, read_hanyang};

/// Ranges taken elsewhere, ready for the estimators.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeLog {
    /// Where the log came from (a path or a dataset name), for messages and report headers.
    pub source: String,
    /// Anchor positions in the robot (base_link) frame, m, in the order of every frame's `ranges`.
    pub anchors: Vec<Point3<f64>>,
    /// Anchor names as the input gives them (e.g. "A3"), same order.
    pub anchor_names: Vec<String>,
    /// Tag height the 2-D estimators assume, m.
    pub tag_height_m: f64,
    /// Frames in time order.
    pub frames: Vec<LoggedFrame>,
    /// Published figures to print beside the replay's own (label, metres): e.g. the Hanyang authors'
    /// "LS RMSE_2d" from `RMSD_results.txt`.
    pub reference: Vec<(String, f64)>,
}

/// One frame of a log: one range per anchor (or none), and the truth when the log has it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedFrame {
    /// Frame time, s (from the log's own clock; only differences matter).
    pub t_s: f64,
    /// Range to each anchor, m; `None` when that anchor did not answer in this frame.
    pub ranges: Vec<Option<f64>>,
    /// True tag position in the robot frame at `t_s`, m, when known.
    pub truth_in_robot: Option<Point3<f64>>,
    /// Each range's own time, s (the frame time for anchors without a range).
    pub times: Vec<f64>,
    /// Each range's received and first-path levels, where the log has them (empty: none).
    pub levels: Vec<Option<SignalLevels>>,
}

impl LoggedFrame {
    /// The frame as the estimators take it.
    pub fn range_frame(&self) -> RangeFrame {
        RangeFrame::new(self.t_s, self.ranges.clone())
            .with_times(self.times.clone())
            .with_levels(self.levels.clone())
    }
}
