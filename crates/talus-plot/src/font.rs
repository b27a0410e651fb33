//! Registers the embedded DejaVu Sans font with the plotters text renderer once.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::PlotError;

/// Family name under which the embedded font is registered (plotters' sans-serif).
pub(crate) const FAMILY: &str = "sans-serif";

static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Makes sure the embedded font is available to plotters; cheap after the first call.
pub(crate) fn ensure_fonts() -> Result<(), PlotError> {
    let ok = *REGISTERED.get_or_init(|| {
        let regular =
            plotters::style::register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular());
        let bold = plotters::style::register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold());
        regular.is_ok() && bold.is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}
