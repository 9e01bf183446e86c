//! The world figure: bounds, obstacles (gray), start and goal, drawn to PNG or SVG with the
//! same data aspect ratio on both axes. Overlays: obstacles inflated by the tube and the
//! vehicle (dashed outlines), planned paths (dashed), and a planner's search graph.

use std::path::Path;

use nalgebra::Point2;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::figure::{Drawing, panel_areas, save_drawing};
use crate::error::{Error, Result};
use crate::plan::{GoalRegion, SearchGraph};
use crate::world::{Shape, World};

const OBSTACLE: RGBColor = RGBColor(150, 150, 150);
const GOAL: RGBColor = RGBColor(30, 150, 60);
const START: RGBColor = RGBColor(30, 80, 200);
const INFLATED: RGBColor = RGBColor(200, 90, 60);
const GRAPH: RGBColor = RGBColor(120, 160, 220);
const PATH: RGBColor = RGBColor(200, 30, 30);
const TUBE: RGBColor = RGBColor(253, 205, 150);
const RUN: RGBColor = RGBColor(40, 90, 220);
const COLLISION: RGBColor = RGBColor(220, 20, 20);

/// A polyline drawn over the world.
#[derive(Debug, Clone)]
struct Overlay {
    points: Vec<(f64, f64)>,
    label: String,
}

/// A shaded tube: disc centres, radii and the legend label.
#[derive(Debug, Clone)]
struct Tube {
    centres: Vec<(f64, f64)>,
    radii: Vec<f64>,
    label: String,
}

/// World figures drawn as panels of one picture.
struct Panels<'a, 'w> {
    panels: &'a [WorldFigure<'w>],
    vertical: bool,
}

impl Drawing for Panels<'_, '_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let areas = panel_areas(root, self.panels.len(), self.vertical);
        for (p, a) in self.panels.iter().zip(areas.iter()) {
            p.draw(a)?;
        }
        root.present()
    }
}

/// A picture of a world.
#[derive(Debug)]
pub struct WorldFigure<'a> {
    world: &'a World,
    start: Point2<f64>,
    goal: GoalRegion,
    title: String,
    axis_labels: [String; 2],
    width: u32,
    inflation: Option<f64>,
    paths: Vec<Overlay>,
    graph: Option<SearchGraph>,
    tube: Option<Tube>,
    runs: Vec<Vec<(f64, f64)>>,
    collisions: Vec<(f64, f64)>,
    path_color: RGBColor,
}

/// An arc of radius `r` around `c` from angle `a0` to `a1` (counter-clockwise).
fn arc(c: Point2<f64>, r: f64, a0: f64, a1: f64, out: &mut Vec<(f64, f64)>) {
    let steps = (((a1 - a0) / 0.15).ceil() as usize).max(1);
    for k in 0..=steps {
        let a = a0 + (a1 - a0) * k as f64 / steps as f64;
        out.push((c.x + r * a.cos(), c.y + r * a.sin()));
    }
}

/// The outline of a convex polygon (counter-clockwise) grown by `m`: its edges pushed out
/// along their normals, joined by arcs (the Minkowski sum with a disc).
fn grown_convex(pts: &[Point2<f64>], m: f64) -> Vec<(f64, f64)> {
    let k = pts.len();
    let normal = |i: usize| {
        let d = (pts[(i + 1) % k] - pts[i]).normalize();
        d.y.atan2(d.x) - std::f64::consts::FRAC_PI_2
    };
    let mut out = Vec::new();
    for (i, p) in pts.iter().enumerate() {
        let a0 = normal((i + k - 1) % k);
        let mut a1 = normal(i);
        while a1 < a0 {
            a1 += std::f64::consts::TAU;
        }
        arc(*p, m, a0, a1, &mut out);
    }
    out.push(out[0]);
    out
}

/// The outlines of one obstacle grown by `m` (a wall: one capsule outline per segment).
fn inflated_outlines(shape: &Shape, m: f64) -> Vec<Vec<(f64, f64)>> {
    match shape {
        Shape::Circle { center, radius } => {
            vec![circle_points(Point2::new(center[0], center[1]), radius + m)]
        }
        Shape::Wall { points, thickness } => points
            .windows(2)
            .map(|w| {
                let (a, b) = (Point2::new(w[0][0], w[0][1]), Point2::new(w[1][0], w[1][1]));
                grown_convex(&[a, b], 0.5 * thickness + m)
            })
            .collect(),
        other => vec![grown_convex(&other.outline(), m)],
    }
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
            inflation: None,
            paths: Vec::new(),
            graph: None,
            tube: None,
            runs: Vec::new(),
            collisions: Vec::new(),
            path_color: PATH,
        }
    }

    /// Shades the tube: a disc of radius `radii[k]` around every `centres[k]` (the union is
    /// the tube's planar shadow), light orange, under everything else but the obstacles.
    pub fn tube(
        mut self,
        centres: &[Point2<f64>],
        radii: &[f64],
        label: impl Into<String>,
    ) -> Self {
        self.tube = Some(Tube {
            centres: centres.iter().map(|p| (p.x, p.y)).collect(),
            radii: radii.to_vec(),
            label: label.into(),
        });
        self
    }

    /// Draws tracked runs (thin blue lines).
    pub fn runs(mut self, runs: Vec<Vec<Point2<f64>>>) -> Self {
        self.runs = runs
            .into_iter()
            .map(|r| r.iter().map(|p| (p.x, p.y)).collect())
            .collect();
        self
    }

    /// Marks collisions (red diamonds).
    pub fn collisions(mut self, points: &[Point2<f64>]) -> Self {
        self.collisions = points.iter().map(|p| (p.x, p.y)).collect();
        self
    }

    /// Draws planned paths in black (the paper's style) instead of red.
    pub fn black_paths(mut self) -> Self {
        self.path_color = BLACK;
        self
    }

    /// Writes several figures side by side (or stacked, `vertical`) into one file.
    pub fn save_panels(panels: &[WorldFigure<'_>], vertical: bool, path: &Path) -> Result<()> {
        let Some(first) = panels.first() else {
            return Err(Error::Figure {
                path: path.to_path_buf(),
                message: "no panels to draw".into(),
            });
        };
        let (w, h) = first.size();
        let k = panels.len() as u32;
        let size = if vertical { (w, h * k) } else { (w * k, h) };
        save_drawing(path, size, &Panels { panels, vertical })
    }

    /// Also outlines every obstacle grown by `margin` (`ρ + r_vehicle`), dashed.
    pub fn inflated_obstacles(mut self, margin: f64) -> Self {
        self.inflation = Some(margin);
        self
    }

    /// Draws a planned path (dashed) with a legend label.
    pub fn planned_path(mut self, points: &[Point2<f64>], label: impl Into<String>) -> Self {
        self.paths.push(Overlay {
            points: points.iter().map(|p| (p.x, p.y)).collect(),
            label: label.into(),
        });
        self
    }

    /// Draws a planner's search graph (edges thin, vertices as dots).
    pub fn search_graph(mut self, graph: &SearchGraph) -> Self {
        self.graph = Some(graph.clone());
        self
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
        Self::save_panels(std::slice::from_ref(self), false, path)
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
        if let Some(Tube {
            centres,
            radii,
            label,
        }) = &self.tube
        {
            chart
                .draw_series(centres.iter().zip(radii).map(|(c, &r)| {
                    Polygon::new(circle_points(Point2::new(c.0, c.1), r), TUBE.filled())
                }))?
                .label(label.as_str())
                .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], TUBE.filled()));
        }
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
        if let Some(m) = self.inflation {
            let outlines: Vec<_> = self
                .world
                .obstacles()
                .iter()
                .flat_map(|s| inflated_outlines(s, m))
                .collect();
            chart
                .draw_series(
                    outlines
                        .into_iter()
                        .map(|p| DashedPathElement::new(p, 4, 3, INFLATED.stroke_width(1))),
                )?
                .label(format!("inflated by ρ + r_vehicle = {m:.3} m"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], INFLATED));
        }
        if let Some(g) = &self.graph {
            chart
                .draw_series(g.edges.iter().map(|e| {
                    PathElement::new(
                        e.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                        GRAPH.stroke_width(1),
                    )
                }))?
                .label("search tree")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], GRAPH));
            chart.draw_series(
                g.vertices
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), 2, GRAPH.filled())),
            )?;
            chart.draw_series(
                g.samples
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), 1, BLACK.mix(0.4).filled())),
            )?;
        }
        for (i, run) in self.runs.iter().enumerate().rev() {
            let series = chart.draw_series(std::iter::once(PathElement::new(
                run.clone(),
                RUN.stroke_width(1),
            )))?;
            if i == 0 {
                series
                    .label("runs")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], RUN));
            }
        }
        if !self.collisions.is_empty() {
            chart
                .draw_series(self.collisions.iter().map(|&(x, y)| {
                    Polygon::new(
                        vec![(x - 0.12, y), (x, y + 0.12), (x + 0.12, y), (x, y - 0.12)],
                        COLLISION.filled(),
                    )
                }))?
                .label("collision")
                .legend(|(x, y)| {
                    Polygon::new(
                        vec![(x, y), (x + 6, y - 6), (x + 12, y), (x + 6, y + 6)],
                        COLLISION.filled(),
                    )
                });
        }
        let path_color = self.path_color;
        for path in &self.paths {
            chart
                .draw_series(std::iter::once(DashedPathElement::new(
                    path.points.clone(),
                    8,
                    4,
                    path_color.stroke_width(2),
                )))?
                .label(path.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 15, y)], path_color.stroke_width(2))
                });
        }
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
