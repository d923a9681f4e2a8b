//! The top-down trajectory of one run.

use super::*;

pub(super) struct TrajectorySeries {
    pub(super) name: String,
    pub(super) colour: RGBColor,
    pub(super) points: Vec<(f64, f64)>,
    pub(super) every: usize,
    pub(super) outside: usize,
}

pub(super) struct TrajectoryFigure {
    pub(super) title: String,
    pub(super) anchors: Vec<(f64, f64)>,
    /// Runs of finite truth points.
    pub(super) truth: Vec<Vec<(f64, f64)>>,
    pub(super) estimates: Vec<TrajectorySeries>,
    /// The area to show, before it is widened to equal scale.
    pub(super) view: ((f64, f64), (f64, f64)),
    pub(super) any_data: bool,
}

pub(super) fn finite_point(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

impl TrajectoryFigure {
    pub(super) fn new(
        title: &str,
        anchors: &[(f64, f64)],
        truth: &[(f64, f64)],
        estimates: &[MethodSeries<(f64, f64)>],
    ) -> Self {
        let colours = method_colours(estimates.iter().map(|s| s.method.as_str()));
        let anchors: Vec<(f64, f64)> = anchors.iter().copied().filter(finite_point).collect();
        let truth: Vec<Vec<(f64, f64)>> = truth
            .split(|p| !finite_point(p))
            .filter(|run| !run.is_empty())
            .map(<[(f64, f64)]>::to_vec)
            .collect();
        let core = anchors.iter().chain(truth.iter().flatten());
        let bounds = |points: &mut dyn Iterator<Item = &(f64, f64)>| {
            let pts: Vec<(f64, f64)> = points.copied().collect();
            Some((
                min_max(pts.iter().map(|p| p.0))?,
                min_max(pts.iter().map(|p| p.1))?,
            ))
        };
        let all_estimates = || {
            estimates
                .iter()
                .flat_map(|s| &s.values)
                .filter(|p| finite_point(p))
        };
        let core_bounds = bounds(&mut core.clone()).or_else(|| bounds(&mut all_estimates()));
        // Estimates count if they lie within half the core's size (at least 1 m) of it.
        let reach = core_bounds.map(|((x0, x1), (y0, y1))| {
            let r = (0.5 * (x1 - x0).hypot(y1 - y0)).max(1.0);
            ((x0 - r, x1 + r), (y0 - r, y1 + r))
        });
        let inside = |p: &(f64, f64)| {
            finite_point(p)
                && reach.is_some_and(|((x0, x1), (y0, y1))| {
                    (x0..=x1).contains(&p.0) && (y0..=y1).contains(&p.1)
                })
        };
        let estimates: Vec<TrajectorySeries> = estimates
            .iter()
            .zip(colours)
            .map(|(s, colour)| {
                let shown: Vec<(f64, f64)> =
                    s.values.iter().copied().filter(|p| inside(p)).collect();
                let every = shown.len().div_ceil(MAX_TRAJECTORY_POINTS).max(1);
                TrajectorySeries {
                    name: s.method.clone(),
                    colour,
                    points: shown.iter().copied().step_by(every).collect(),
                    every,
                    outside: s.values.iter().filter(|p| finite_point(p)).count() - shown.len(),
                }
            })
            .collect();
        let view = bounds(&mut core.chain(estimates.iter().flat_map(|s| &s.points)));
        let any_data = view.is_some();
        Self {
            title: title.to_string(),
            anchors,
            truth,
            estimates,
            view: view.unwrap_or(((0.0, 1.0), (0.0, 1.0))),
            any_data,
        }
    }
}

/// `view` padded and widened along one axis so that a metre is as long on both axes of a plotting
/// area of `w × h` pixels.
pub(super) fn equal_scale(
    view: ((f64, f64), (f64, f64)),
    (w, h): (u32, u32),
) -> ((f64, f64), (f64, f64)) {
    let ((x0, x1), (y0, y1)) = view;
    let (x0, x1, y0, y1) = (limited(x0), limited(x1), limited(y0), limited(y1));
    let pad = (0.06 * (x1 - x0).max(y1 - y0)).max(0.5);
    let (x0, x1) = axis_range(x0 - pad, x1 + pad, 0.0);
    let (y0, y1) = axis_range(y0 - pad, y1 + pad, 0.0);
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let scale = ((x1 - x0) / w).max((y1 - y0) / h);
    let (xc, yc) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (xc - scale * w / 2.0, xc + scale * w / 2.0),
        (yc - scale * h / 2.0, yc + scale * h / 2.0),
    )
}

impl Figure for TrajectoryFigure {
    fn size(&self) -> (u32, u32) {
        TRAJECTORY_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> DrawResult<(), DB> {
        let (plot, legend) = frame(root, &self.title)?;
        // Measure the plotting area once, then build the chart at equal scale.
        let ((x0, x1), (y0, y1)) = self.view;
        let pixels = chart(&plot, (x0, x1.max(x0 + 1.0)), (y0, y1.max(y0 + 1.0)))?
            .plotting_area()
            .dim_in_pixel();
        let (x, y) = equal_scale(self.view, pixels);
        let mut chart = chart(&plot, x, y)?;
        // As many labels per pixel on both axes, so that both tend to get the same step.
        let per_px = |px: u32| (px / 60).max(2) as usize;
        mesh(
            &mut chart,
            "x (m)",
            "y (m)",
            None,
            (per_px(pixels.0), per_px(pixels.1)),
        )?;
        if !self.any_data {
            no_data(&mut chart, x, y)?;
        }
        for s in &self.estimates {
            chart.draw_series(
                s.points
                    .iter()
                    .map(|&p| Circle::new(clamp_point(p, x, y), 2, s.colour.mix(0.55).filled())),
            )?;
        }
        for run in &self.truth {
            chart.draw_series(LineSeries::new(
                run.iter().map(|&p| clamp_point(p, x, y)),
                INK.stroke_width(2),
            ))?;
        }
        if let Some(&start) = self.truth.first().and_then(|r| r.first()) {
            let start = clamp_point(start, x, y);
            chart.draw_series(std::iter::once(Circle::new(start, 5, INK.stroke_width(2))))?;
        }
        let label = text_style(TICK_PX, INK).pos(Pos::new(HPos::Left, VPos::Bottom));
        for (i, &a) in self.anchors.iter().enumerate() {
            chart.draw_series(std::iter::once(
                EmptyElement::at(clamp_point(a, x, y))
                    + TriangleMarker::new((0, 0), 7, INK.filled())
                    + Text::new(format!("A{i}"), (7, -5), label.clone()),
            ))?;
        }
        let mut entries = Vec::new();
        if !self.anchors.is_empty() {
            entries.push(LegendEntry::new(Swatch::Anchor, "anchors", Vec::new()));
        }
        if !self.truth.is_empty() {
            entries.push(LegendEntry::new(
                Swatch::Truth,
                "truth",
                vec!["circle: start".to_string()],
            ));
        }
        let mut notes = Vec::new();
        for s in &self.estimates {
            let detail: Vec<String> = (s.every > 1)
                .then(|| format!("every {}th estimate", s.every))
                .into_iter()
                .collect();
            entries.push(LegendEntry::new(Swatch::Dot(s.colour), &s.name, detail));
            if s.outside > 0 {
                let noun = if s.outside == 1 {
                    "estimate"
                } else {
                    "estimates"
                };
                notes.push(format!(
                    "{}: {} {noun} outside the view.",
                    s.name, s.outside
                ));
            }
        }
        draw_legend(&legend, &entries, &notes)
    }
}
