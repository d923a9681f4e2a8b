//! The paper's own figures, Tables 2–5 (mm), to print beside the reproduction.

use super::ReferencePath;
use crate::stats::ErrorStats;

const fn mm(mean: f64, sd: f64, max: f64, min: f64) -> ErrorStats {
    ErrorStats { mean, sd, max, min }
}

/// The paper's figures for one path, in mm: Tables 2 and 4 (square) or 3 and 5 (circle).
#[derive(Debug, Clone, Copy)]
pub struct PaperFigures {
    /// T̃ (LS).
    pub ls: ErrorStats,
    /// T̃^C.
    pub calibrated: ErrorStats,
    /// T̃^R.
    pub radial: ErrorStats,
    /// T̃^F (the proposed method).
    pub proposed: ErrorStats,
    /// RWLS.
    pub rwls: ErrorStats,
    /// M-HB.
    pub mhb: ErrorStats,
}

/// The paper's figures for `path`.
pub fn paper_figures(path: ReferencePath) -> PaperFigures {
    match path {
        ReferencePath::Square => PaperFigures {
            ls: mm(703.3, 283.0, 1856.3, 32.1),
            calibrated: mm(360.2, 197.5, 1286.6, 3.7),
            radial: mm(239.5, 171.6, 1135.9, 4.8),
            proposed: mm(162.2, 107.8, 694.8, 4.5),
            rwls: mm(623.9, 365.8, 2212.7, 7.0),
            mhb: mm(801.8, 588.1, 3334.1, 9.4),
        },
        ReferencePath::Circle => PaperFigures {
            ls: mm(610.2, 235.9, 1453.1, 4.0),
            calibrated: mm(314.8, 162.0, 979.0, 15.1),
            radial: mm(212.8, 146.5, 849.3, 3.9),
            proposed: mm(143.3, 91.2, 552.9, 11.0),
            rwls: mm(547.6, 312.7, 2031.7, 11.8),
            mhb: mm(686.1, 495.5, 2945.7, 3.8),
        },
    }
}
