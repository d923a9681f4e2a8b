//! Rendering a figure twice by the same code: into an SVG string and into an RGB buffer encoded as PNG, with its text rasterised from the bundled font.

use super::*;

pub(super) type DrawResult<T, DB> =
    Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;
pub(super) type Area<DB> = DrawingArea<DB, Shift>;
pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A figure drawn the same way on any backend.
pub(super) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>) -> DrawResult<(), DB>;
}

/// The bundled font, parsed once, and registered with plotters (which measures text with it);
/// `None` if it does not parse.
pub(super) fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| {
        let registered =
            plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok();
        FontRef::try_from_slice(FONT_BYTES)
            .ok()
            .filter(|_| registered)
    })
    .as_ref()
}

pub(super) fn render(stem: &Path, figure: &impl Figure) -> Result<[PathBuf; 2], PlotError> {
    let svg_path = with_suffix(stem, "svg");
    let png_path = with_suffix(stem, "png");
    let Some(font) = font() else {
        return Err(PlotError::Font { path: png_path });
    };
    let size = figure.size();
    let draw_error = |path: &Path| {
        let path = path.to_path_buf();
        move |e: &dyn std::fmt::Display| PlotError::Draw {
            path,
            message: e.to_string(),
        }
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        figure
            .draw(&root)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(&svg_path)(&e))?;
    }
    write_atomically(&svg_path, svg.as_bytes()).map_err(|source| PlotError::Io {
        path: svg_path.clone(),
        source,
    })?;

    let (w, h) = size;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = PngCanvas {
            inner: BitMapBackend::with_buffer(&mut rgb, size),
            font,
        }
        .into_drawing_area();
        figure
            .draw(&root)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(&png_path)(&e))?;
    }
    let png = encode_png(&rgb, size).map_err(|source| PlotError::Png {
        path: png_path.clone(),
        source,
    })?;
    write_atomically(&png_path, &png).map_err(|source| PlotError::Io {
        path: png_path.clone(),
        source,
    })?;
    Ok([svg_path, png_path])
}

pub(super) fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// The bitmap backend with its text drawn by [`draw_glyphs`] from the bundled font.
///
/// plotters 0.3.7 rasterises `ab_glyph` text without each glyph's left side bearing, so narrow
/// glyphs sit too far left ("0.18" reads "0.1 8"); everything else is the bitmap backend's own.
pub(super) struct PngCanvas<'a> {
    pub(super) inner: BitMapBackend<'a>,
    pub(super) font: &'static FontRef<'static>,
}

pub(super) type PngError<'a> = DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

impl<'a> DrawingBackend for PngCanvas<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), PngError<'a>> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), PngError<'a>> {
        self.inner.present()
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result<(), PngError<'a>> {
        self.inner.draw_pixel(point, color)
    }
    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), PngError<'a>> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: plotters_backend::BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), PngError<'a>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), PngError<'a>> {
        // plotters joins the segments of a wide path with mitres that spike far out at sharp turns;
        // drawn one by one with round joins, a wide path keeps its width.
        let width = style.stroke_width();
        if width <= 1 {
            return self.inner.draw_path(path, style);
        }
        let mut points: Vec<BackendCoord> = path.into_iter().collect();
        points.dedup();
        for pair in points.windows(2) {
            self.inner.draw_path(pair.iter().copied(), style)?;
        }
        if points.len() > 2 {
            for &p in &points[1..points.len() - 1] {
                self.inner.draw_circle(p, width / 2, style, true)?;
            }
        }
        Ok(())
    }
    fn draw_circle<S: plotters_backend::BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), PngError<'a>> {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), PngError<'a>> {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), PngError<'a>> {
        self.inner.blit_bitmap(pos, size, src)
    }
    fn draw_text<S: plotters_backend::BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), PngError<'a>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let mut result = Ok(());
        draw_glyphs(self.font, text, style, pos, |p, coverage| {
            if result.is_ok() {
                result = self.inner.draw_pixel(
                    p,
                    BackendColor {
                        alpha: color.alpha * f64::from(coverage),
                        rgb: color.rgb,
                    },
                );
            }
        });
        result
    }
}

/// DejaVu Sans's x-height, in em (1120 of 2048 units).
pub(super) const X_HEIGHT_EM: f32 = 0.547;

/// Rasterises `text` as the SVG backend places it: an em of `size / 1.24` pixels, `text-anchor` from
/// the horizontal anchor, the baseline `0.76em` below `pos` for a top anchor and `0.5ex` below
/// (centre) or above (bottom) it, then rotated about `pos`. Calls `pixel` with each covered pixel and
/// its coverage (0..1).
pub(super) fn draw_glyphs<S: plotters_backend::BackendTextStyle>(
    font: &FontRef<'static>,
    text: &str,
    style: &S,
    pos: BackendCoord,
    mut pixel: impl FnMut(BackendCoord, f32),
) {
    let em = (style.size() / 1.24) as f32;
    let units = font.units_per_em().unwrap_or(2048.0);
    let scale = PxScale::from(em * font.height_unscaled() / units);
    let scaled = font.as_scaled(scale);
    let mut caret = 0.0f32;
    let mut previous = None;
    let mut glyphs = Vec::new();
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        glyphs.push((id, caret));
        caret += scaled.h_advance(id);
        previous = Some(id);
    }
    let anchor = style.anchor();
    let dx = match anchor.h_pos {
        HPos::Left => 0.0,
        HPos::Center => -caret / 2.0,
        HPos::Right => -caret,
    };
    let baseline = match anchor.v_pos {
        VPos::Top => 0.76 * em,
        VPos::Center => 0.5 * X_HEIGHT_EM * em,
        VPos::Bottom => -0.5 * X_HEIGHT_EM * em,
    };
    let transform = style.transform();
    for (id, x) in glyphs {
        let glyph = id.with_scale_and_position(scale, point(dx + x, baseline));
        if let Some(outline) = font.outline_glyph(glyph) {
            let bounds = outline.px_bounds();
            let (x0, y0) = (bounds.min.x as i32, bounds.min.y as i32);
            outline.draw(|x, y, coverage| {
                if coverage > 0.0 {
                    let (u, v) = transform.transform(x0 + x as i32, y0 + y as i32);
                    pixel((pos.0 + u, pos.1 + v), coverage.min(1.0));
                }
            });
        }
    }
}

pub(super) fn text_style(px: u32, colour: RGBColor) -> TextStyle<'static> {
    (FONT_FAMILY, px).into_font().color(&colour)
}

pub(super) const INK: RGBColor = RGBColor(20, 20, 20);
pub(super) const GREY: RGBColor = RGBColor(110, 110, 110);
