//! The world figure: bounds, obstacles (gray), start and goal, drawn to PNG or SVG with the
//! same data aspect ratio on both axes. Later stages overlay plans, tubes and runs on it.

use std::path::Path;

use nalgebra::Point2;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::FigureFormat;
use super::font::ensure_fonts;
use crate::error::{Error, Result};
use crate::plan::GoalRegion;
use crate::world::{Shape, World};

const OBSTACLE: RGBColor = RGBColor(150, 150, 150);
const GOAL: RGBColor = RGBColor(30, 150, 60);
const START: RGBColor = RGBColor(30, 80, 200);

/// A picture of a world.
#[derive(Debug)]
pub struct WorldFigure<'a> {
    world: &'a World,
    start: Point2<f64>,
    goal: GoalRegion,
    title: String,
    axis_labels: [String; 2],
    width: u32,
}

fn circle_points(c: Point2<f64>, r: f64) -> Vec<(f64, f64)> {
    (0..=72)
        .map(|k| {
            let a = k as f64 / 72.0 * std::f64::consts::TAU;
            (c.x + r * a.cos(), c.y + r * a.sin())
        })
        .collect()
}

/// The filled polygons that draw one obstacle (a wall is a rectangle per segment plus a
/// disc per joint, i.e. the capsule chain the world queries use).
fn obstacle_polygons(shape: &Shape) -> Vec<Vec<(f64, f64)>> {
    match shape {
        Shape::Wall { points, thickness } => {
            let r = 0.5 * thickness;
            let mut polys = Vec::new();
            for w in points.windows(2) {
                let (a, b) = (Point2::new(w[0][0], w[0][1]), Point2::new(w[1][0], w[1][1]));
                let d = (b - a).normalize();
                let nrm = nalgebra::Vector2::new(-d.y, d.x) * r;
                polys.push(
                    [a + nrm, b + nrm, b - nrm, a - nrm]
                        .iter()
                        .map(|p| (p.x, p.y))
                        .collect(),
                );
            }
            for p in points {
                polys.push(circle_points(Point2::new(p[0], p[1]), r));
            }
            polys
        }
        other => vec![other.outline().iter().map(|p| (p.x, p.y)).collect()],
    }
}

impl<'a> WorldFigure<'a> {
    /// A figure of `world` with its start and goal.
    pub fn new(
        world: &'a World,
        start: Point2<f64>,
        goal: GoalRegion,
        title: impl Into<String>,
    ) -> Self {
        Self {
            world,
            start,
            goal,
            title: title.into(),
            axis_labels: ["x [m]".into(), "y [m]".into()],
            width: 1000,
        }
    }

    /// Names the axes (default `x [m]`, `y [m]`).
    pub fn axis_labels(mut self, x: impl Into<String>, y: impl Into<String>) -> Self {
        self.axis_labels = [x.into(), y.into()];
        self
    }

    /// Pixel size with equal scales on both axes (plus room for labels).
    fn size(&self) -> (u32, u32) {
        let [dx, dy] = self.world.bounds().size();
        let plot_w = self.width as f64 - 90.0;
        let h = (plot_w * dy / dx + 110.0).clamp(300.0, 1400.0);
        (self.width, h as u32)
    }

    /// Writes the figure to `path` (format by extension) atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let format = FigureFormat::from_path(path)?;
        ensure_fonts();
        let size = self.size();
        super::atomic::write_atomically(path, |tmp| {
            let fail = |e: String| Error::Figure {
                path: path.to_path_buf(),
                message: e,
            };
            match format {
                FigureFormat::Png => {
                    let root = BitMapBackend::new(tmp, size).into_drawing_area();
                    self.draw(&root).map_err(|e| fail(e.to_string()))
                }
                FigureFormat::Svg => {
                    let root = SVGBackend::new(tmp, size).into_drawing_area();
                    self.draw(&root).map_err(|e| fail(e.to_string()))
                }
            }
        })
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let b = self.world.bounds();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(b.min[0]..b.max[0], b.min[1]..b.max[1])?;
        chart
            .configure_mesh()
            .x_desc(self.axis_labels[0].as_str())
            .y_desc(self.axis_labels[1].as_str())
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(b.min[0], b.min[1]), (b.max[0], b.max[1])],
            BLACK.stroke_width(2),
        )))?;
        let polys: Vec<Vec<(f64, f64)>> = self
            .world
            .obstacles()
            .iter()
            .flat_map(obstacle_polygons)
            .collect();
        chart
            .draw_series(
                polys
                    .into_iter()
                    .map(|p| Polygon::new(p, OBSTACLE.filled())),
            )?
            .label("obstacles")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], OBSTACLE.filled()));
        chart
            .draw_series(std::iter::once(PathElement::new(
                circle_points(self.goal.position, self.goal.radius),
                GOAL.stroke_width(2),
            )))?
            .label("goal region")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], GOAL.stroke_width(2)));
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (self.start.x, self.start.y),
                9,
                START.filled(),
            )))?
            .label("start")
            .legend(|(x, y)| TriangleMarker::new((x + 7, y), 6, START.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
        root.present()
    }
}
