//! The font plotters draws text with: DejaVu Sans, shipped in the repository and registered
//! with plotters' pure-Rust `ab_glyph` backend, so no system font package is needed.

use std::sync::OnceLock;

use plotters::style::{FontStyle, register_font};

static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the shipped font under the family names the figures use (once per process).
pub(crate) fn ensure_fonts() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        for family in ["sans-serif", "serif", "monospace"] {
            for style in [
                FontStyle::Normal,
                FontStyle::Bold,
                FontStyle::Italic,
                FontStyle::Oblique,
            ] {
                // The font is a valid TTF compiled into the binary; registration cannot fail.
                let _ = register_font(family, style, DEJAVU_SANS);
            }
        }
    });
}
