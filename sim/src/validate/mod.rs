//! `uwbsim validate`: the channel model against real measured data (`../shared/data`).
//!
//! - [`hanyang`]: static LOS range error per distance band, DWM1001 outdoors 2–60 m (Hanyang University
//!   ADIP-lab, Scientific Data 2025, doi:10.1038/s41597-025-05887-9, Apache-2.0).
//! - [`ground_bounce`]: the RX level's two-ray dips there, measured and in the simulated CIR.
//! - [`kolakowski`]: NLOS range excess in a furnished flat (Kolakowski's UWB CIR data set).
//! - [`kolakowski_cir`]: the simulated CIR's features against the chip's accumulator dumps there.
//! - [`dynamic`]: position errors of LS and the EKF on a simulated Hanyang walk against the real one.

pub mod dynamic;
pub mod ground_bounce;
pub mod hanyang;
pub mod kolakowski;
pub mod kolakowski_cir;

use std::path::{Path, PathBuf};

/// Why validation data could not be used.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// A file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file does not have the expected layout.
    #[error("{}:{line}: {reason}", file.display())]
    Format {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// Why.
        reason: String,
    },
    /// The simulation could not be set up.
    #[error("simulation: {0}")]
    Simulation(String),
}

pub use crate::data::default_data_dir;

/// Reads one column of numbers from a CSV with a header; rows whose field is empty or not a number are
/// counted, not used.
pub(crate) fn read_column(file: &Path, column: &str) -> Result<(Vec<f64>, usize), DataError> {
    let (rows, unusable) = read_columns(file, &[column])?;
    Ok((rows.into_iter().map(|r| r[0]).collect(), unusable))
}

/// Reads several columns of numbers from a CSV with a header, a row at a time; rows where any of them
/// is empty or not a number are counted, not used.
pub(crate) fn read_columns(
    file: &Path,
    columns: &[&str],
) -> Result<(Vec<Vec<f64>>, usize), DataError> {
    let text = std::fs::read_to_string(file).map_err(|source| DataError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    let mut lines = text.lines();
    let header = lines.next().ok_or_else(|| DataError::Format {
        file: file.to_path_buf(),
        line: 1,
        reason: "empty file".into(),
    })?;
    let indices = columns
        .iter()
        .map(|column| {
            header
                .split(',')
                .position(|h| h.trim() == *column)
                .ok_or_else(|| DataError::Format {
                    file: file.to_path_buf(),
                    line: 1,
                    reason: format!("no column {column:?}"),
                })
        })
        .collect::<Result<Vec<usize>, DataError>>()?;
    let mut rows = Vec::new();
    let mut unusable = 0;
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        let row: Option<Vec<f64>> = indices
            .iter()
            .map(|&i| {
                fields
                    .get(i)
                    .and_then(|f| f.trim().parse::<f64>().ok())
                    .filter(|v| v.is_finite())
            })
            .collect();
        match row {
            Some(row) => rows.push(row),
            None => unusable += 1,
        }
    }
    Ok((rows, unusable))
}
