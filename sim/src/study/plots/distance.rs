//! The error against the true distance, binned.

use super::*;

pub(super) struct DistanceBin {
    pub(super) centre: f64,
    pub(super) mean: f64,
    pub(super) p95: f64,
}

pub(super) struct DistanceSeries {
    pub(super) name: String,
    pub(super) colour: RGBColor,
    pub(super) bins: Vec<DistanceBin>,
    pub(super) n: usize,
}

pub(super) struct DistanceFigure {
    pub(super) title: String,
    /// What the dashed line is ("p95 per bin", "RMS per bin").
    pub(super) upper: &'static str,
    pub(super) series: Vec<DistanceSeries>,
    pub(super) width: f64,
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
    pub(super) any_data: bool,
}

/// Mean and p95 of the errors per bin of `width` (bins `[k w, (k + 1) w)`), in increasing distance.
pub(super) fn distance_bins(samples: &[(f64, f64)], width: f64) -> Vec<DistanceBin> {
    let mut bins: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
    for &(d, e) in samples
        .iter()
        .filter(|(d, e)| d.is_finite() && e.is_finite())
    {
        bins.entry((d / width).floor() as i64).or_default().push(e);
    }
    bins.into_iter()
        .map(|(k, mut errors)| {
            errors.sort_by(f64::total_cmp);
            DistanceBin {
                centre: (k as f64 + 0.5) * width,
                mean: mean(&errors),
                p95: quantile(&errors, 0.95).unwrap_or(f64::NAN),
            }
        })
        .collect()
}

impl DistanceFigure {
    pub(super) fn new(title: &str, series: &[MethodSeries<(f64, f64)>]) -> Self {
        let colours = method_colours(series.iter().map(|s| s.method.as_str()));
        let finite = |s: &MethodSeries<(f64, f64)>| {
            s.values
                .iter()
                .filter(|(d, e)| d.is_finite() && e.is_finite())
                .count()
        };
        let range = min_max(series.iter().flat_map(|s| {
            s.values
                .iter()
                .filter(|(_, e)| e.is_finite())
                .map(|(d, _)| *d)
        }));
        let width = range.map_or(0.5, |(lo, hi)| bin_width(lo, hi));
        let series: Vec<DistanceSeries> = series
            .iter()
            .zip(colours)
            .map(|(s, colour)| DistanceSeries {
                name: s.method.clone(),
                colour,
                bins: distance_bins(&s.values, width),
                n: finite(s),
            })
            .collect();
        Self::from_bins(title, width, series, "p95 per bin")
    }

    pub(super) fn from_bins(
        title: &str,
        width: f64,
        series: Vec<DistanceSeries>,
        upper: &'static str,
    ) -> Self {
        let bins = || series.iter().flat_map(|s| &s.bins);
        let any_data = bins().next().is_some();
        let x = match min_max(bins().map(|b| b.centre)) {
            Some((lo, hi)) => axis_range(lo - width / 2.0, hi + width / 2.0, 0.0),
            None => (0.0, 1.0),
        };
        let y = match min_max(bins().flat_map(|b| [b.mean, b.p95])) {
            Some((lo, hi)) => {
                let (lo, hi) = axis_range(lo.min(0.0), hi, 0.0);
                (lo, hi + 0.08 * (hi - lo))
            }
            None => (0.0, 1.0),
        };
        let mut series = series;
        for b in series.iter_mut().flat_map(|s| &mut s.bins) {
            (b.centre, b.mean) = clamp_point((b.centre, b.mean), x, y);
            b.p95 = b.p95.clamp(y.0, y.1);
        }
        Self {
            title: title.to_string(),
            upper,
            series,
            width,
            x,
            y,
            any_data,
        }
    }
}

impl Figure for DistanceFigure {
    fn size(&self) -> (u32, u32) {
        PLOT_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> DrawResult<(), DB> {
        let (plot, legend) = frame(root, &self.title)?;
        let mut chart = chart(&plot, self.x, self.y)?;
        mesh(
            &mut chart,
            "true distance (m)",
            "horizontal error (m)",
            None,
            (10, 10),
        )?;
        if !self.any_data {
            no_data(&mut chart, self.x, self.y)?;
        }
        for s in &self.series {
            chart.draw_series(DashedLineSeries::new(
                s.bins.iter().map(|b| (b.centre, b.p95)),
                6,
                4,
                s.colour.stroke_width(1),
            ))?;
            chart.draw_series(LineSeries::new(
                s.bins.iter().map(|b| (b.centre, b.mean)),
                s.colour.stroke_width(2),
            ))?;
            chart.draw_series(
                s.bins
                    .iter()
                    .map(|b| Circle::new((b.centre, b.mean), 3, s.colour.filled())),
            )?;
        }
        let mut entries: Vec<LegendEntry> = self
            .series
            .iter()
            .map(|s| LegendEntry::new(Swatch::Line(s.colour), &s.name, vec![format!("n {}", s.n)]))
            .collect();
        entries.push(LegendEntry::new(
            Swatch::Line(GREY),
            "mean per bin",
            Vec::new(),
        ));
        entries.push(LegendEntry::new(
            Swatch::Dashed(GREY),
            self.upper,
            Vec::new(),
        ));
        let note = format!("Bins of {} m.", self.width);
        draw_legend(&legend, &entries, &[note])
    }
}
