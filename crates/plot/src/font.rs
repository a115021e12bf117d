//! The bundled font. plotters' ab_glyph backend knows only fonts that are
//! registered by name before the first text is drawn; every figure asks
//! for `sans-serif`, which is DejaVu Sans here whatever the machine has.

use std::sync::OnceLock;

use plotters::style::FontStyle;

/// DejaVu Sans 2.37 (Debian's fonts-dejavu-core), licence in
/// `fonts/LICENSE-DejaVu.txt`.
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family name every figure uses.
pub const FAMILY: &str = "sans-serif";

/// Registers the bundled font once per process.
pub fn ensure_registered() -> crate::Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok()
    });
    if ok { Ok(()) } else { Err(crate::Error::Font) }
}
