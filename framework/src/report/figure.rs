//! Figure file formats, chosen by the output file's extension.

use std::path::Path;

use crate::error::{Error, Result};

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
