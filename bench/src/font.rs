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
