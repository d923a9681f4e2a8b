//! The error CDF figure.

use super::*;

pub(super) struct CdfCurve {
    pub(super) name: String,
    pub(super) colour: RGBColor,
    pub(super) steps: Vec<(f64, f64)>,
    pub(super) n: usize,
    pub(super) p50: Option<f64>,
    pub(super) p95: Option<f64>,
}

pub(super) struct CdfFigure {
    pub(super) title: String,
    pub(super) curves: Vec<CdfCurve>,
    pub(super) x: (f64, f64),
    pub(super) any_data: bool,
    pub(super) notes: Vec<String>,
}

impl CdfFigure {
    pub(super) fn new(title: &str, series: &[MethodSeries<f64>]) -> Self {
        let colours = method_colours(series.iter().map(|s| s.method.as_str()));
        let sorted: Vec<Vec<f64>> = series
            .iter()
            .map(|s| finite_sorted(s.values.iter().copied()))
            .collect();
        let lo = sorted
            .iter()
            .filter_map(|v| v.first())
            .fold(0.0f64, |a, &b| a.min(b));
        let max = sorted
            .iter()
            .filter_map(|v| v.last())
            .copied()
            .reduce(f64::max);
        let p99 = sorted
            .iter()
            .filter_map(|v| quantile(v, 0.99))
            .reduce(f64::max);
        let mut notes = Vec::new();
        let hi = match (max, p99) {
            (Some(max), Some(p99)) if max - lo > 1.25 * (p99 - lo) && p99 > lo => {
                notes.push(format!(
                    "x axis cut at the largest p99, {} m; largest error {} m.",
                    fmt_m(p99),
                    fmt_m(max)
                ));
                p99
            }
            (Some(max), _) => max,
            _ => 1.0,
        };
        let any_data = max.is_some();
        let x = if any_data {
            let (a, b) = axis_range(lo, hi, 0.0);
            (a, b + 0.02 * (b - a))
        } else {
            (0.0, 1.0)
        };
        let curves = series
            .iter()
            .zip(&sorted)
            .zip(colours)
            .map(|((s, v), colour)| CdfCurve {
                name: s.method.clone(),
                colour,
                steps: steps(&thin(&ecdf(v), MAX_CDF_POINTS), x),
                n: v.len(),
                p50: quantile(v, 0.5),
                p95: quantile(v, 0.95),
            })
            .collect();
        notes.push("Dashed: 50 % and 95 %.".to_string());
        Self {
            title: title.to_string(),
            curves,
            x,
            any_data,
            notes,
        }
    }
}

/// The ECDF as a staircase from 0 at the left edge to its last value at the right edge, cut at the
/// right edge.
pub(super) fn steps(ecdf: &[(f64, f64)], (left, right): (f64, f64)) -> Vec<(f64, f64)> {
    if ecdf.is_empty() {
        return Vec::new();
    }
    let mut out = vec![(left, 0.0)];
    let mut prev = 0.0;
    for &(x, y) in ecdf {
        if x > right {
            break;
        }
        out.push((x, prev));
        out.push((x, y));
        prev = y;
    }
    out.push((right, prev));
    out
}

impl Figure for CdfFigure {
    fn size(&self) -> (u32, u32) {
        PLOT_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> DrawResult<(), DB> {
        let (plot, legend) = frame(root, &self.title)?;
        let y = (0.0, 1.02);
        let mut chart = chart(&plot, self.x, y)?;
        mesh(
            &mut chart,
            "horizontal error (m)",
            "fraction of errors ≤ x",
            None,
            (10, 11),
        )?;
        if !self.any_data {
            no_data(&mut chart, self.x, y)?;
        }
        reference_line(&mut chart, self.x, 0.5)?;
        reference_line(&mut chart, self.x, 0.95)?;
        for c in &self.curves {
            chart.draw_series(LineSeries::new(
                c.steps.iter().map(|&p| clamp_point(p, self.x, y)),
                c.colour.stroke_width(2),
            ))?;
        }
        let entries: Vec<LegendEntry> = self
            .curves
            .iter()
            .map(|c| {
                let detail = match (c.p50, c.p95) {
                    (Some(p50), Some(p95)) => vec![
                        format!("p50 {} m · p95 {} m", fmt_m(p50), fmt_m(p95)),
                        format!("n {}", c.n),
                    ],
                    _ => vec!["no finite values".to_string()],
                };
                LegendEntry::new(Swatch::Line(c.colour), &c.name, detail)
            })
            .collect();
        draw_legend(&legend, &entries, &self.notes)
    }
}
