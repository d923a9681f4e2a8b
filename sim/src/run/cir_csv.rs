//! `--cir FILE`: one row per received exchange with the DW1000's diagnostics and the accumulator's
//! magnitudes, for training NLOS classifiers. The register columns are named as in the open eWINE
//! UWB LOS/NLOS data set (K. Bregar and M. Mohorčič, "Improving indoor localization using
//! convolutional neural networks on computationally restricted devices", IEEE Access 6, 2018), so
//! code written for it reads these files; the truth columns come first. The layout is in
//! `docs/cir-csv.md`.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::partial_file::PartialFile;
use crate::channel::LinkOutcome;
use crate::channel::cir::{WINDOW_START, WINDOW_TAPS};

/// The CIR CSV being written.
#[derive(Debug)]
pub struct CirCsv {
    file: PartialFile,
}

impl CirCsv {
    /// Starts writing `target` (as `target.partial` until [`CirCsv::finish`]).
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let mut file = PartialFile::create(target)?;
        let out = file.out();
        write!(
            out,
            "t_s,anchor,link_class,NLOS,RANGE,true_range_m,error_m,FP_IDX,FP_AMP1,FP_AMP2,FP_AMP3,\
             STDEV_NOISE,CIR_PWR,RXPACC,PEAK_IDX,rx_dbm,fp_dbm,CIR_START"
        )?;
        for i in 0..WINDOW_TAPS {
            write!(out, ",CIR{i}")?;
        }
        writeln!(out)?;
        Ok(Self { file })
    }

    /// Appends `l` if it carries a CIR (lost exchanges have none).
    pub fn write(&mut self, l: &LinkOutcome) -> std::io::Result<()> {
        let (Some(cir), Some(range)) = (l.cir.as_deref(), l.range_m) else {
            return Ok(());
        };
        let d = &cir.diagnostics;
        let out = self.file.out();
        write!(
            out,
            "{},{},{},{},{},{},{},{:.4},{:.1},{:.1},{:.1},{:.2},{:.1},{},{:.4},{:.3},{:.3},{}",
            l.t,
            l.anchor,
            l.class.name(),
            u8::from(l.class.is_nlos()),
            range,
            l.true_range_m,
            range - l.true_range_m,
            d.fp_index,
            d.fp_ampl[0],
            d.fp_ampl[1],
            d.fp_ampl[2],
            d.std_noise,
            d.cir_power,
            d.rxpacc,
            d.peak_index,
            d.levels.rx_dbm,
            d.levels.fp_dbm,
            WINDOW_START
        )?;
        for [re, im] in &cir.taps {
            write!(out, ",{:.1}", re.hypot(*im))?;
        }
        writeln!(out)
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
