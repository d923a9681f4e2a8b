//! Drawing helpers shared by the figures: the frame and title, fitted and wrapped text, the legend, the chart and its mesh.

use super::*;

/// White background, the title on top; returns the chart area and the legend column.
pub(super) fn frame<DB: DrawingBackend>(
    root: &Area<DB>,
    title: &str,
) -> DrawResult<(Area<DB>, Area<DB>), DB> {
    root.fill(&WHITE)?;
    let title = fit_text(
        root,
        title,
        &text_style(TITLE_PX, INK),
        root.dim_in_pixel().0 - 20,
    );
    let body = root.titled(&title, text_style(TITLE_PX, INK))?;
    let (w, _) = body.dim_in_pixel();
    Ok(body.split_horizontally(w.saturating_sub(LEGEND_W) as i32))
}

/// `text`, cut with "…" so that it is at most `max_px` wide in `style`.
pub(super) fn fit_text<DB: DrawingBackend>(
    area: &Area<DB>,
    text: &str,
    style: &TextStyle,
    max_px: u32,
) -> String {
    let fits = |t: &str| {
        area.estimate_text_size(t, style)
            .map_or(true, |(w, _)| w <= max_px)
    };
    if fits(text) {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    let (mut lo, mut hi) = (0, chars.len());
    // The longest prefix that fits with the ellipsis.
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let t: String = chars[..mid].iter().collect::<String>() + "…";
        if fits(&t) {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    chars[..lo].iter().collect::<String>() + "…"
}

/// `text` broken at spaces into lines at most `max_px` wide (a word wider than that is cut).
pub(super) fn wrap_text<DB: DrawingBackend>(
    area: &Area<DB>,
    text: &str,
    style: &TextStyle,
    max_px: u32,
) -> Vec<String> {
    let fits = |t: &str| {
        area.estimate_text_size(t, style)
            .map_or(true, |(w, _)| w <= max_px)
    };
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        let candidate = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if fits(&candidate) || line.is_empty() {
            line = candidate;
        } else {
            lines.push(std::mem::take(&mut line));
            line = word.to_string();
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
        .into_iter()
        .map(|l| fit_text(area, &l, style, max_px))
        .collect()
}

/// How a legend entry is marked.
#[derive(Clone, Copy)]
pub(super) enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    LineBand(RGBColor),
    Bar(RGBColor),
    Dot(RGBColor),
    Anchor,
    Truth,
}

pub(super) struct LegendEntry {
    pub(super) swatch: Swatch,
    pub(super) label: String,
    /// Lines under the label, smaller and grey (each wrapped if too wide).
    pub(super) detail: Vec<String>,
}

impl LegendEntry {
    pub(super) fn new(swatch: Swatch, label: impl Into<String>, detail: Vec<String>) -> Self {
        Self {
            swatch,
            label: label.into(),
            detail,
        }
    }
}

/// The legend column: entries from the top, then notes (wrapped, grey) below them.
pub(super) fn draw_legend<DB: DrawingBackend>(
    area: &Area<DB>,
    entries: &[LegendEntry],
    notes: &[String],
) -> DrawResult<(), DB> {
    let (w, h) = area.dim_in_pixel();
    let (h, text_x) = (h as i32, 34);
    let max_text = w.saturating_sub(text_x as u32 + 8);
    let label_style = text_style(LEGEND_PX, INK).pos(Pos::new(HPos::Left, VPos::Center));
    let detail_style = text_style(DETAIL_PX, GREY).pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = CHART_MARGIN as i32 + 8;
    for entry in entries {
        if y > h - 20 {
            area.draw(&Text::new("…", (text_x, y), label_style.clone()))?;
            return Ok(());
        }
        draw_swatch(area, entry.swatch, (4, 28), y)?;
        let label = fit_text(area, &entry.label, &label_style, max_text);
        area.draw(&Text::new(label, (text_x, y), label_style.clone()))?;
        y += 17;
        for detail in &entry.detail {
            for line in wrap_text(area, detail, &detail_style, max_text) {
                area.draw(&Text::new(line, (text_x, y), detail_style.clone()))?;
                y += 15;
            }
        }
        y += 7;
    }
    y += 6;
    for note in notes {
        for line in wrap_text(area, note, &detail_style, w.saturating_sub(12)) {
            if y > h - 8 {
                return Ok(());
            }
            area.draw(&Text::new(line, (4, y), detail_style.clone()))?;
            y += 15;
        }
        y += 5;
    }
    Ok(())
}

pub(super) fn draw_swatch<DB: DrawingBackend>(
    area: &Area<DB>,
    swatch: Swatch,
    (x0, x1): (i32, i32),
    y: i32,
) -> DrawResult<(), DB> {
    let xm = (x0 + x1) / 2;
    match swatch {
        Swatch::Line(c) => area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2))),
        Swatch::Dashed(c) => {
            for k in 0..3 {
                let a = x0 + k * 9;
                area.draw(&PathElement::new(
                    vec![(a, y), (a + 5, y)],
                    c.stroke_width(2),
                ))?;
            }
            Ok(())
        }
        Swatch::LineBand(c) => {
            area.draw(&Rectangle::new(
                [(x0, y - 6), (x1, y + 6)],
                c.mix(0.2).filled(),
            ))?;
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2)))
        }
        Swatch::Bar(c) => {
            area.draw(&Rectangle::new(
                [(xm - 5, y - 7), (xm + 5, y + 7)],
                c.mix(0.3).filled(),
            ))?;
            area.draw(&Circle::new((xm, y), 3, c.filled()))
        }
        Swatch::Dot(c) => area.draw(&Circle::new((xm, y), 3, c.mix(0.7).filled())),
        Swatch::Anchor => area.draw(&TriangleMarker::new((xm, y), 6, INK.filled())),
        Swatch::Truth => {
            area.draw(&PathElement::new(
                vec![(x0, y), (x1, y)],
                INK.stroke_width(2),
            ))?;
            area.draw(&Circle::new((x0, y), 4, INK.stroke_width(2)))
        }
    }
}

/// A chart on `area` over the given ranges, with grid, tick labels and axis descriptions.
pub(super) fn chart<'a, DB: DrawingBackend>(
    area: &'a Area<DB>,
    x: (f64, f64),
    y: (f64, f64),
) -> DrawResult<Chart<'a, DB>, DB> {
    ChartBuilder::on(area)
        .margin(CHART_MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
}

/// A tick label: plotters' own printing, in scientific notation from 10⁵ on (absurd data must not
/// give labels wider than the figure).
pub(super) fn tick_label(v: &f64) -> String {
    plotters::data::float::FloatPrettyPrinter {
        allow_scientific: v.abs() >= 1e5,
        min_decimal: 1,
        max_decimal: 5,
    }
    .print(*v)
}

/// A tick label formatter, as plotters takes it.
pub(super) type TickFormat<'a> = &'a dyn Fn(&f64) -> String;

/// Grid, ticks and axis descriptions. `categories` replaces the x tick labels (formatter and
/// count); `labels` is the most tick labels per axis otherwise.
pub(super) fn mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x_desc: &str,
    y_desc: &str,
    categories: Option<(TickFormat<'_>, usize)>,
    labels: (usize, usize),
) -> DrawResult<(), DB> {
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(labels.0)
        .y_labels(labels.1)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .label_style(text_style(TICK_PX, INK))
        .axis_desc_style(text_style(AXIS_DESC_PX, INK))
        .bold_line_style(RGBColor(222, 222, 222))
        .light_line_style(RGBColor(243, 243, 243))
        .max_light_lines(1)
        .axis_style(RGBColor(90, 90, 90));
    if let Some((format, n)) = categories {
        mesh.x_label_formatter(format)
            .x_labels(n)
            .x_max_light_lines(0);
    }
    mesh.draw()
}

/// "no data" in the middle of the chart.
pub(super) fn no_data<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: (f64, f64),
    y: (f64, f64),
) -> DrawResult<(), DB> {
    let style = text_style(18, GREY).pos(Pos::new(HPos::Center, VPos::Center));
    chart.draw_series(std::iter::once(Text::new(
        "no data",
        ((x.0 + x.1) / 2.0, y.0 + 0.62 * (y.1 - y.0)),
        style,
    )))?;
    Ok(())
}

/// A horizontal dashed reference line across the chart.
pub(super) fn reference_line<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: (f64, f64),
    y: f64,
) -> DrawResult<(), DB> {
    chart.draw_series(DashedLineSeries::new(
        [(x.0, y), (x.1, y)],
        4,
        4,
        RGBColor(160, 160, 160).stroke_width(1),
    ))?;
    Ok(())
}
