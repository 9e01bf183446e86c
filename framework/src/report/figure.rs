//! Figure file formats, chosen by the output file's extension.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::ensure_fonts;
use crate::error::{Error, Result};

/// Something that draws itself on a plotters area of any backend, presenting it when done.
pub(crate) trait Drawing {
    /// Draws on `root` (and presents it).
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Writes `drawing` at `size` pixels to `path` (PNG or SVG by extension), atomically. The
/// figure is drawn in memory and then written, so a drawing failure is a figure error and a
/// failed write an I/O error naming the file (`Too many open files`, `No space left`).
pub(crate) fn save_drawing(path: &Path, size: (u32, u32), drawing: &impl Drawing) -> Result<()> {
    let format = FigureFormat::from_path(path)?;
    ensure_fonts();
    let figure_error = |message: String| Error::Figure {
        path: path.to_path_buf(),
        message,
    };
    let bytes = match format {
        FigureFormat::Png => {
            let (w, h) = size;
            let mut pixels = vec![0u8; 3 * w as usize * h as usize];
            drawing
                .draw_on(&BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area())
                .map_err(|e| figure_error(e.to_string()))?;
            let mut png = Vec::new();
            image::ImageEncoder::write_image(
                image::codecs::png::PngEncoder::new(&mut png),
                &pixels,
                w,
                h,
                image::ColorType::Rgb8,
            )
            .map_err(|e| figure_error(format!("PNG encoding failed: {e}")))?;
            png
        }
        FigureFormat::Svg => {
            let mut svg = String::new();
            drawing
                .draw_on(&SVGBackend::with_string(&mut svg, size).into_drawing_area())
                .map_err(|e| figure_error(e.to_string()))?;
            svg.into_bytes()
        }
    };
    super::atomic::write_file_atomically(path, &bytes)
}

/// The areas of `panels` equal panels of `root`, stacked (`vertical`) or side by side.
pub(crate) fn panel_areas<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: usize,
    vertical: bool,
) -> Vec<DrawingArea<DB, Shift>> {
    if vertical {
        root.split_evenly((panels, 1))
    } else {
        root.split_evenly((1, panels))
    }
}

/// The two formats every figure is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    /// Raster (plotters' bitmap backend).
    Png,
    /// Vector (plotters' SVG backend).
    Svg,
}

impl FigureFormat {
    /// The format named by `path`'s extension (`.png` or `.svg`, any case).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("png") => Ok(FigureFormat::Png),
            Some("svg") => Ok(FigureFormat::Svg),
            _ => Err(Error::setting(
                "--out",
                format!(
                    "expected a file ending in .png or .svg, got {}",
                    path.display()
                ),
            )),
        }
    }

    /// The extension, without the dot.
    pub fn extension(&self) -> &'static str {
        match self {
            FigureFormat::Png => "png",
            FigureFormat::Svg => "svg",
        }
    }
}
