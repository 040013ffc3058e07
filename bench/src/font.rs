//! The one font every plot uses, compiled in so plots render on a machine without fonts.

use plotters::style::{FontStyle, register_font};
use std::sync::OnceLock;

/// Family name to pass to plotters.
pub(crate) const FONT: &str = "DejaVuSans";
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers [`FONT`] with plotters (once).
pub(crate) fn ensure_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The font is compiled in; failing to parse it would be a build defect, and text would
        // then be missing rather than the plot failing.
        register_font(FONT, FontStyle::Normal, FONT_BYTES).ok();
    });
}

/// Draws the series legend the way every plot here does: the shared font, a translucent white
/// box with a black border, at `position`.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut plotters::chart::ChartContext<'a, DB, CT>,
    position: plotters::chart::SeriesLabelPosition,
) -> Result<(), plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: plotters::prelude::DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    use plotters::style::{BLACK, Color, WHITE};
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
}

/// A plot's drawing area: an in-memory RGB bitmap.
pub(crate) type Area<'a> =
    plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws a `size` plot with `draw` into memory and writes it to `path` as a PNG, atomically
/// (a temporary file in the same folder, then a rename). The PNG is encoded by `image`, so
/// plotters needs no image codec of its own.
pub(crate) fn render_png(
    path: &std::path::Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use anyhow::Context;
    use plotters::drawing::IntoDrawingArea;
    ensure_font();
    let (w, h) = size;
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root =
            plotters::backend::BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(&root).with_context(|| format!("drawing {}", path.display()))?;
        root.present().with_context(|| format!("drawing {}", path.display()))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).context("plot buffer of the wrong size")?;
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png)
        .with_context(|| format!("encoding {}", path.display()))?;
    scanbench_detectors::nn::write_atomic(path, png.get_ref())
        .with_context(|| format!("writing {}", path.display()))
}
