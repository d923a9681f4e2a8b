//! `--csv`: one row per exchange, written to a temporary file and renamed when complete, so an
//! interrupted run never leaves a file that looks whole.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::partial_file::PartialFile;
use crate::channel::LinkOutcome;
use crate::channel::materials::MaterialTable;

/// The measurement CSV being written.
#[derive(Debug)]
pub struct MeasurementCsv {
    file: PartialFile,
}

impl MeasurementCsv {
    /// Starts writing `target` (as `target.partial` until [`MeasurementCsv::finish`]).
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let mut file = PartialFile::create(target)?;
        let out = file.out();
        write!(out, "t_s,anchor,range_m,true_range_m,link_class,error_m")?;
        for (name, _) in crate::channel::ErrorComponents::default().fields() {
            write!(out, ",{name}")?;
        }
        // rx_dbm and fp_dbm as the replay reader names them (docs/replay-csv.md).
        writeln!(
            out,
            ",first_path_power_dbm,rx_dbm,fp_dbm,path_length_m,crossed"
        )?;
        Ok(Self { file })
    }

    /// Appends one exchange. `crossed` lists material:thickness pairs separated by ';'.
    pub fn write(&mut self, l: &LinkOutcome, materials: &MaterialTable) -> std::io::Result<()> {
        let range = l.range_m.map_or(String::new(), |r| r.to_string());
        let error = l
            .range_m
            .map_or(String::new(), |r| (r - l.true_range_m).to_string());
        let out = self.file.out();
        write!(
            out,
            "{},{},{},{},{},{}",
            l.t,
            l.anchor,
            range,
            l.true_range_m,
            l.class.name(),
            error
        )?;
        for (_, v) in l.components.fields() {
            write!(out, ",{v}")?;
        }
        let crossed: Vec<String> = l
            .crossed
            .iter()
            .map(|(m, t)| format!("{}:{:.4}", materials.get(*m).name, t))
            .collect();
        let power = if l.first_path_power_dbm.is_finite() {
            l.first_path_power_dbm.to_string()
        } else {
            String::new()
        };
        let (rx, fp) = l.levels.map_or((String::new(), String::new()), |v| {
            (v.rx_dbm.to_string(), v.fp_dbm.to_string())
        });
        writeln!(
            out,
            ",{},{},{},{},{}",
            power,
            rx,
            fp,
            l.path_length_m,
            crossed.join(";")
        )
    }

    /// For an interrupted run: flushes what was written and leaves it under its `.partial` name.
    pub fn abandon(self) -> std::io::Result<PathBuf> {
        self.file.abandon()
    }

    /// Flushes and moves the file to its final name.
    pub fn finish(self) -> std::io::Result<PathBuf> {
        self.file.finish()
    }
}
