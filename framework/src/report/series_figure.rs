//! Line charts in panels (PNG or SVG): the tracking error against time with `ρ` and the
//! decaying bound per mode, the GP bound against the data size.

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::figure::{Drawing, panel_areas, save_drawing};
use crate::error::{Error, Result};

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Mark the points with dots.
    pub markers: bool,
}

/// One chart.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// Axis names.
    pub x_label: String,
    /// Axis names.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
}

fn range(panel: &Panel) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let pts = panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(x, y) in pts.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let y1 = if y1 > 0.0 { 1.08 * y1 } else { 1.0 };
    (x0..x1, 0.0..y1)
}

fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&WHITE)?;
    let (xr, yr) = range(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let mut any_label = false;
    for s in &panel.series {
        let color = RGBColor(s.color.0, s.color.1, s.color.2);
        let style = color.stroke_width(if s.dashed { 2 } else { 1 });
        let anno = if s.dashed {
            chart.draw_series(std::iter::once(DashedPathElement::new(
                s.points.clone(),
                6,
                4,
                style,
            )))?
        } else {
            chart.draw_series(std::iter::once(PathElement::new(s.points.clone(), style)))?
        };
        if !s.label.is_empty() {
            any_label = true;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 15, y)], color.stroke_width(2))
            });
        }
        if s.markers {
            chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
    }
    Ok(())
}

/// Line charts stacked as panels of one picture.
struct Stacked<'a>(&'a [Panel]);

impl Drawing for Stacked<'_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let areas = panel_areas(root, self.0.len(), true);
        for (p, a) in self.0.iter().zip(areas.iter()) {
            draw(a, p)?;
        }
        root.present()
    }
}

/// Writes `panels` stacked vertically into one figure (format by extension), atomically.
pub fn save_series_panels(path: &Path, panels: &[Panel]) -> Result<()> {
    if panels.is_empty() {
        return Err(Error::Figure {
            path: path.to_path_buf(),
            message: "no panels to draw".into(),
        });
    }
    save_drawing(path, (900, 320 * panels.len() as u32), &Stacked(panels))
}
