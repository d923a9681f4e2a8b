//! Error statistics of a replayed log: per estimator, horizontal errors against the log's truth.

use std::io::Write;

use nalgebra::Point3;

use crate::run::ErrorSummary;

/// Accumulates a log replay.
#[derive(Debug, Clone)]
pub struct LogReport {
    methods: Vec<String>,
    /// Per method: horizontal errors of the estimates that had truth.
    errors: Vec<Vec<f64>>,
    /// Per method: estimates given.
    fixes: Vec<usize>,
    frames: usize,
    frames_with_truth: usize,
}

/// One method's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogMethodSummary {
    /// Mean, SD, p95, max, n.
    pub summary: ErrorSummary,
    /// Root mean square, m.
    pub rmse_m: f64,
    /// Median (nearest rank), m.
    pub median_m: f64,
}

impl LogReport {
    /// An empty report on `methods`.
    pub fn new(methods: Vec<String>) -> Self {
        let n = methods.len();
        Self {
            methods,
            errors: vec![Vec::new(); n],
            fixes: vec![0; n],
            frames: 0,
            frames_with_truth: 0,
        }
    }

    /// Adds one frame's estimates (in method order) and its truth.
    pub fn add(&mut self, estimates: &[Option<Point3<f64>>], truth: Option<Point3<f64>>) {
        self.frames += 1;
        self.frames_with_truth += usize::from(truth.is_some());
        for (i, e) in estimates.iter().enumerate() {
            let Some(p) = e else { continue };
            self.fixes[i] += 1;
            if let Some(t) = truth {
                self.errors[i].push((p.xy() - t.xy()).norm());
            }
        }
    }

    /// Figures of method `i` (None without any estimate against truth).
    pub fn method(&self, i: usize) -> Option<LogMethodSummary> {
        let mut e = self.errors.get(i)?.clone();
        let summary = ErrorSummary::of(&mut e)?;
        let rmse_m = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        let median_m = e[(e.len().div_ceil(2)).saturating_sub(1)];
        Some(LogMethodSummary {
            summary,
            rmse_m,
            median_m,
        })
    }

    /// Method names, in report order.
    pub fn methods(&self) -> &[String] {
        &self.methods
    }

    /// The table: per method, fixes, mean, RMSE, median, p95 and max of the 2-D error.
    pub fn write_table(&self, out: &mut dyn Write) -> std::io::Result<()> {
        writeln!(
            out,
            "{} frames, {} with truth; horizontal (2-D) error against the truth",
            self.frames, self.frames_with_truth
        )?;
        let labels: Vec<String> = self
            .methods
            .iter()
            .map(|m| crate::run::report::table_label(m))
            .collect();
        let w = labels.iter().map(|l| l.len()).max().unwrap_or(0).max(10);
        writeln!(
            out,
            "{:<w$} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
            "method", "fixes", "mean m", "RMSE m", "median m", "p95 m", "max m", "n"
        )?;
        for (i, name) in labels.iter().enumerate() {
            match self.method(i) {
                Some(m) => writeln!(
                    out,
                    "{:<w$} {:>7} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>7}",
                    name,
                    self.fixes[i],
                    m.summary.mean_m,
                    m.rmse_m,
                    m.median_m,
                    m.summary.p95_m,
                    m.summary.max_m,
                    m.summary.n
                )?,
                None => writeln!(
                    out,
                    "{:<w$} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}",
                    name, self.fixes[i], "-", "-", "-", "-", "-", 0
                )?,
            }
        }
        if labels.iter().any(|l| l.ends_with('+')) {
            writeln!(out, "(+ beyond the paper's four methods)")?;
        }
        Ok(())
    }
}
