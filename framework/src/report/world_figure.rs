//! The world figure: bounds, obstacles (gray), start and goal, drawn to PNG or SVG with the
//! same data aspect ratio on both axes. Overlays: obstacles inflated by the tube and the
//! vehicle (dashed outlines), planned paths (dashed), a planner's search graph, a tube (over
//! a lighter uniform one it narrows from), runs and collisions. A tube is the set a disc
//! sweeps along the centres with its radius varying linearly between them: per interval, the
//! convex hull of its two end discs ([`band_polygons`]), so a narrow tube is drawn as a band,
//! not as beads. Several figures make one picture as panels, each with its own legend, or
//! side by side with one legend row beneath them all ([`WorldFigure::save_row`]).

use std::path::Path;

use nalgebra::Point2;
use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::coordinates::PositionLabels;
use super::figure::{Drawing, panel_areas, save_drawing};
use super::legend::{
    COLLISION, GOAL, GRAPH, INFLATED, Key, LEGEND_TEXT, LegendRow, OBSTACLE, RUN, START, TUBE,
    UNIFORM_TUBE, scaled,
};
use crate::error::{Error, Result};
use crate::plan::{GoalRegion, SearchGraph};
use crate::world::{Shape, World};

const PATH: RGBColor = RGBColor(200, 30, 30);
const SUBTITLE: RGBColor = RGBColor(60, 60, 60);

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

impl Tube {
    fn new(centres: &[Point2<f64>], radii: &[f64], label: impl Into<String>) -> Self {
        Self {
            centres: centres.iter().map(|p| (p.x, p.y)).collect(),
            radii: radii.to_vec(),
            label: label.into(),
        }
    }
}

/// Points on a circle per full turn when a tube's discs are outlined.
const TUBE_CIRCLE_POINTS: usize = 40;

/// The polygons that shade a tube of discs of radius `radii[k]` (negative or non-finite
/// radii as 0) around `centres[k]`, the radius linear between consecutive centres. The disc
/// around `c₀ + s(c₁ − c₀)` of radius `r₀ + s(r₁ − r₀)` is `(1 − s)D₀ + sD₁`, and the union of
/// those over `s ∈ [0, 1]` is the convex hull of `D₀ ∪ D₁` (true of any two convex sets), so
/// one hull per interval draws the swept set, up to the outlines' chords (a single centre:
/// its disc).
pub(crate) fn band_polygons(centres: &[(f64, f64)], radii: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let radius = |k: usize| {
        radii
            .get(k)
            .copied()
            .filter(|r| r.is_finite())
            .unwrap_or(0.0)
            .max(0.0)
    };
    let outline = |k: usize| {
        let (c, r) = (centres[k], radius(k));
        (0..TUBE_CIRCLE_POINTS).map(move |j| {
            let a = j as f64 / TUBE_CIRCLE_POINTS as f64 * std::f64::consts::TAU;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
    };
    if centres.len() == 1 {
        return vec![outline(0).collect()];
    }
    (1..centres.len())
        .map(|k| convex_hull(outline(k - 1).chain(outline(k)).collect()))
        .collect()
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain).
fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
    for &p in &points {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower = hull.len() + 1;
    for &p in points.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

/// World figures drawn as panels of one picture, stacked (`vertical`) or side by side, each
/// with its own legend, or with one shared legend row beneath them.
struct Panels<'a, 'w> {
    panels: &'a [WorldFigure<'w>],
    vertical: bool,
    legend: Option<LegendRow>,
}

impl Drawing for Panels<'_, '_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let (panels, legend) = match &self.legend {
            Some(row) => {
                let (_, h) = root.dim_in_pixel();
                let (top, bottom) = root.split_vertically(h - row.height());
                (top, Some((row, bottom)))
            }
            None => (root.clone(), None),
        };
        let areas = panel_areas(&panels, self.panels.len(), self.vertical);
        for (p, a) in self.panels.iter().zip(areas.iter()) {
            p.draw(a, legend.is_none())?;
        }
        if let Some((row, area)) = legend {
            row.draw(&area)?;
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
    coordinates: PositionLabels,
    width: u32,
    inflation: Option<f64>,
    paths: Vec<Overlay>,
    graph: Option<SearchGraph>,
    tube: Option<Tube>,
    uniform_tube: Option<Tube>,
    runs: Vec<Vec<(f64, f64)>>,
    collisions: Vec<(f64, f64)>,
    path_color: RGBColor,
    subtitle: Option<String>,
    text_scale: f64,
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
            coordinates: PositionLabels::unnamed(),
            width: 1000,
            inflation: None,
            paths: Vec::new(),
            graph: None,
            tube: None,
            uniform_tube: None,
            runs: Vec::new(),
            collisions: Vec::new(),
            path_color: PATH,
            subtitle: None,
            text_scale: 1.0,
        }
    }

    /// Shades the tube: a disc of radius `radii[k]` around every `centres[k]`, the radius
    /// linear in between (the swept set is the tube's planar shadow), light orange, over the
    /// search graph and under everything else.
    pub fn tube(
        mut self,
        centres: &[Point2<f64>],
        radii: &[f64],
        label: impl Into<String>,
    ) -> Self {
        self.tube = Some(Tube::new(centres, radii, label));
        self
    }

    /// Shades a second, wider tube lighter beneath [`WorldFigure::tube`] (the uniform tube a
    /// decaying one narrows from), drawn the same way.
    pub fn uniform_tube(
        mut self,
        centres: &[Point2<f64>],
        radii: &[f64],
        label: impl Into<String>,
    ) -> Self {
        self.uniform_tube = Some(Tube::new(centres, radii, label));
        self
    }

    /// Draws tracked runs (thin blue lines). A run sampled at the control rate has far more
    /// points than pixels: points closer than 1/4000 of the world's width to the last kept
    /// one are dropped (the first and the last are kept), which keeps the SVG small.
    pub fn runs(mut self, runs: Vec<Vec<Point2<f64>>>) -> Self {
        let spacing = self.world.bounds().size()[0] / 4000.0;
        self.runs = runs
            .into_iter()
            .map(|r| {
                let mut kept: Vec<(f64, f64)> = Vec::new();
                for (k, p) in r.iter().enumerate() {
                    let far = kept
                        .last()
                        .is_none_or(|&(x, y)| (p.x - x).hypot(p.y - y) >= spacing);
                    if far || k + 1 == r.len() {
                        kept.push((p.x, p.y));
                    }
                }
                kept
            })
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

    /// A second, smaller line under the title.
    pub fn subtitle(mut self, text: impl Into<String>) -> Self {
        self.subtitle = Some(text.into());
        self
    }

    /// The figure's width in pixels (default 1000; the height follows from the world's
    /// aspect ratio).
    pub fn width(mut self, pixels: u32) -> Self {
        self.width = pixels;
        self
    }

    /// Scales the texts, label areas, markers, run and plan line widths and legend glyphs by
    /// `scale` (default 1), for pictures that are viewed reduced, such as several panels side
    /// by side.
    pub fn text_scale(mut self, scale: f64) -> Self {
        self.text_scale = scale;
        self
    }

    /// Writes several figures side by side (or stacked, `vertical`) into one file, each with
    /// its own legend.
    pub fn save_panels(panels: &[WorldFigure<'_>], vertical: bool, path: &Path) -> Result<()> {
        let (w, h) = Self::panel_size(panels, path)?;
        let k = panels.len() as u32;
        let size = if vertical { (w, h * k) } else { (w * k, h) };
        let drawing = Panels {
            panels,
            vertical,
            legend: None,
        };
        save_drawing(path, size, &drawing)
    }

    /// Writes several figures side by side into one file with one legend row beneath them:
    /// every entry that any panel draws, once (laid out at the first panel's text scale).
    pub fn save_row(panels: &[WorldFigure<'_>], path: &Path) -> Result<()> {
        let (w, h) = Self::panel_size(panels, path)?;
        let width = w * panels.len() as u32;
        let mut keys: Vec<Key> = Vec::new();
        for key in panels.iter().flat_map(WorldFigure::legend_keys) {
            if !keys.contains(&key) {
                keys.push(key);
            }
        }
        let row = LegendRow::new(keys, panels[0].text_scale, width, path)?;
        let size = (width, h + row.height());
        let drawing = Panels {
            panels,
            vertical: false,
            legend: Some(row),
        };
        save_drawing(path, size, &drawing)
    }

    /// The size of every panel of `panels` (the largest), or an error if there is none.
    fn panel_size(panels: &[WorldFigure<'_>], path: &Path) -> Result<(u32, u32)> {
        panels
            .iter()
            .map(WorldFigure::size)
            .reduce(|a, b| (a.0.max(b.0), a.1.max(b.1)))
            .ok_or_else(|| Error::Figure {
                path: path.to_path_buf(),
                message: "no panels to draw".into(),
            })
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

    /// Names the axes and the plane's length unit after a system's position coordinates
    /// (default: `x`, `y`, no unit; [`PositionLabels::of`] gives a system's).
    pub fn coordinates(mut self, labels: PositionLabels) -> Self {
        self.coordinates = labels;
        self
    }

    /// Pixels of `v` at this figure's text scale.
    fn px(&self, v: f64) -> i32 {
        scaled(v, self.text_scale)
    }

    /// Height of the title and subtitle lines above the chart.
    fn header_height(&self) -> i32 {
        let title = self.px(22.0) + 10;
        let subtitle = self.subtitle.as_ref().map_or(0, |_| self.px(15.0) + 10);
        10 + title + subtitle
    }

    /// The chart's margin on its left, bottom and top (the right one leaves room for the
    /// last tick label).
    const MARGIN: i32 = 15;

    fn right_margin(&self) -> i32 {
        self.px(25.0)
    }

    /// Pixel size with equal scales on both axes (plus room for labels).
    fn size(&self) -> (u32, u32) {
        let [dx, dy] = self.world.bounds().size();
        let plot_w = self.width as i32 - Self::MARGIN - self.right_margin() - self.px(50.0);
        let chrome = self.header_height() + 2 * Self::MARGIN + self.px(40.0);
        let h = (f64::from(plot_w) * dy / dx + f64::from(chrome)).clamp(300.0, 1400.0);
        (self.width, h as u32)
    }

    /// Writes the figure to `path` (format by extension) atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        Self::save_panels(std::slice::from_ref(self), false, path)
    }

    /// The legend entries of what this figure draws, in drawing order.
    fn legend_keys(&self) -> Vec<Key> {
        let mut keys = Vec::new();
        if self.graph.is_some() {
            keys.push(Key::Graph);
        }
        if let Some(t) = &self.uniform_tube {
            keys.push(Key::UniformTube(t.label.clone()));
        }
        if let Some(t) = &self.tube {
            keys.push(Key::Tube(t.label.clone()));
        }
        keys.push(Key::Obstacles);
        if let Some(m) = self.inflation {
            keys.push(Key::Inflated(self.coordinates.length(m)));
        }
        if !self.runs.is_empty() {
            keys.push(Key::Runs(self.run_width()));
        }
        if !self.collisions.is_empty() {
            keys.push(Key::Collision);
        }
        for path in &self.paths {
            keys.push(Key::Path(path.label.clone(), self.path_color));
        }
        keys.push(Key::Goal);
        keys.push(Key::Start);
        keys
    }

    /// Runs are drawn this many pixels wide (2 at text scale 1).
    fn run_width(&self) -> u32 {
        self.px(1.5) as u32
    }

    /// `v` pixels of the sans-serif font at this figure's text scale.
    fn font(&self, v: f64) -> (&'static str, i32) {
        ("sans-serif", self.px(v))
    }

    /// Draws the figure on `root`, with its legend box in the upper right if `legend`: the
    /// layers in drawing order (the search graph first, so that the tube, the runs and the plan
    /// stay visible on it). The caller presents the picture once all panels are drawn (the SVG
    /// backend writes its file at the first `present` and drops whatever is drawn after it).
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        legend: bool,
    ) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let body = self.titled(root)?;
        let mut chart = self.axes(&body)?;
        let legend = legend.then_some(self.text_scale);
        self.draw_graph_and_tube(&mut chart, legend)?;
        self.draw_obstacles(&mut chart, legend)?;
        self.draw_runs(&mut chart, legend)?;
        self.draw_plan_goal_and_start(&mut chart, legend)?;
        if legend.is_some() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .legend_area_size(self.px(30.0))
                .label_font(self.font(LEGEND_TEXT))
                .draw()?;
        }
        Ok(())
    }

    /// The area under the title and the subtitle.
    fn titled<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
        let mut body = root
            .margin(10, 0, 0, 0)
            .titled(&self.title, self.font(22.0))?;
        if let Some(sub) = &self.subtitle {
            body = body.titled(sub, self.font(15.0).into_font().color(&SUBTITLE))?;
        }
        Ok(body)
    }

    /// The chart over the world's bounds on `body`: axes, their labels and the bounds' frame.
    fn axes<'b, DB: DrawingBackend>(
        &self,
        body: &'b DrawingArea<DB, Shift>,
    ) -> std::result::Result<Chart<'b, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
        let b = self.world.bounds();
        let mut chart = ChartBuilder::on(body)
            .margin(Self::MARGIN)
            .margin_right(self.right_margin())
            .x_label_area_size(self.px(40.0))
            .y_label_area_size(self.px(50.0))
            .build_cartesian_2d(b.min[0]..b.max[0], b.min[1]..b.max[1])?;
        chart
            .configure_mesh()
            .x_desc(self.coordinates.axes()[0])
            .y_desc(self.coordinates.axes()[1])
            .label_style(self.font(12.0))
            .axis_desc_style(self.font(12.0))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(b.min[0], b.min[1]), (b.max[0], b.max[1])],
            BLACK.stroke_width(2),
        )))?;
        Ok(chart)
    }

    /// The planner's search graph (edges, vertices, samples) and the shaded tube.
    fn draw_graph_and_tube<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        legend: Option<f64>,
    ) -> DrawResult<DB> {
        if let Some(g) = &self.graph {
            let edges = chart.draw_series(g.edges.iter().map(|e| {
                PathElement::new(
                    e.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                    GRAPH.stroke_width(1),
                )
            }))?;
            labelled(edges, Key::Graph, legend);
            chart.draw_series(
                g.vertices
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), self.px(2.0), GRAPH.filled())),
            )?;
            chart.draw_series(
                g.samples
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), self.px(1.0), BLACK.mix(0.4).filled())),
            )?;
        }
        if let Some(t) = &self.uniform_tube {
            let band = chart.draw_series(
                band_polygons(&t.centres, &t.radii)
                    .into_iter()
                    .map(|p| Polygon::new(p, UNIFORM_TUBE.filled())),
            )?;
            labelled(band, Key::UniformTube(t.label.clone()), legend);
        }
        if let Some(t) = &self.tube {
            let band = chart.draw_series(
                band_polygons(&t.centres, &t.radii)
                    .into_iter()
                    .map(|p| Polygon::new(p, TUBE.filled())),
            )?;
            labelled(band, Key::Tube(t.label.clone()), legend);
        }
        Ok(())
    }

    /// The obstacles (filled) and, if asked, their outlines grown by the margin (dashed).
    fn draw_obstacles<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        legend: Option<f64>,
    ) -> DrawResult<DB> {
        let obstacles = self.world.obstacles();
        let filled = chart.draw_series(
            obstacles
                .iter()
                .flat_map(obstacle_polygons)
                .map(|p| Polygon::new(p, OBSTACLE.filled())),
        )?;
        labelled(filled, Key::Obstacles, legend);
        if let Some(m) = self.inflation {
            let dashed = chart.draw_series(
                obstacles
                    .iter()
                    .flat_map(|s| inflated_outlines(s, m))
                    .map(|p| DashedPathElement::new(p, 4, 3, INFLATED.stroke_width(1))),
            )?;
            labelled(dashed, Key::Inflated(self.coordinates.length(m)), legend);
        }
        Ok(())
    }

    /// The tracked runs (thin lines) and their collisions (diamonds).
    fn draw_runs<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        legend: Option<f64>,
    ) -> DrawResult<DB> {
        let run_style = RUN.stroke_width(self.run_width());
        if !self.runs.is_empty() {
            let runs = chart.draw_series(
                self.runs
                    .iter()
                    .map(|run| PathElement::new(run.clone(), run_style)),
            )?;
            labelled(runs, Key::Runs(self.run_width()), legend);
        }
        if !self.collisions.is_empty() {
            let d = self.px(7.0);
            let marks = chart.draw_series(self.collisions.iter().map(|&c| {
                EmptyElement::at(c)
                    + Polygon::new(vec![(-d, 0), (0, -d), (d, 0), (0, d)], COLLISION.filled())
            }))?;
            labelled(marks, Key::Collision, legend);
        }
        Ok(())
    }

    /// The planned paths (dashed), the goal region and the start.
    fn draw_plan_goal_and_start<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        legend: Option<f64>,
    ) -> DrawResult<DB> {
        let path_style = self.path_color.stroke_width(self.px(2.0) as u32);
        for path in &self.paths {
            let dashed = chart.draw_series(std::iter::once(DashedPathElement::new(
                path.points.clone(),
                self.px(8.0),
                self.px(4.0),
                path_style,
            )))?;
            labelled(
                dashed,
                Key::Path(path.label.clone(), self.path_color),
                legend,
            );
        }
        let goal = chart.draw_series(std::iter::once(PathElement::new(
            circle_points(self.goal.position, self.goal.radius),
            GOAL.stroke_width(2),
        )))?;
        labelled(goal, Key::Goal, legend);
        let start = chart.draw_series(std::iter::once(TriangleMarker::new(
            (self.start.x, self.start.y),
            self.px(9.0),
            START.filled(),
        )))?;
        labelled(start, Key::Start, legend);
        Ok(())
    }
}

/// The chart of a world figure: the world's bounds in data coordinates.
type Chart<'b, DB> = ChartContext<'b, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What drawing on a backend `DB` returns.
type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Gives `series` its legend entry `key` when the figure draws a legend (`Some(text scale)`).
fn labelled<DB: DrawingBackend>(series: &mut SeriesAnno<'_, DB>, key: Key, legend: Option<f64>) {
    if let Some(s) = legend {
        series.label(key.label()).legend(move |c| key.glyph(c, s));
    }
}

#[cfg(test)]
mod tests {
    use super::band_polygons;

    /// Whether `p` lies in the counter-clockwise convex polygon `poly` (within `tol`).
    fn inside(poly: &[(f64, f64)], p: (f64, f64), tol: f64) -> bool {
        (0..poly.len()).all(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let cross = (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
            cross >= -tol * ((b.0 - a.0).hypot(b.1 - a.1))
        })
    }

    #[test]
    fn a_narrowing_band_holds_every_swept_disc_and_no_more() {
        // From r = 0.5 at the origin to r = 0.1 at (2, 0).
        let bands = band_polygons(&[(0.0, 0.0), (2.0, 0.0)], &[0.5, 0.1]);
        assert_eq!(bands.len(), 1);
        let hull = &bands[0];
        // The polygon's chords cut a circle of 40 points by r(1 − cos(π/40)) ≈ 0.003 r.
        let chord = 0.5 * (1.0 - (std::f64::consts::PI / 40.0).cos());
        for s in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let (c, r) = (2.0 * s, 0.5 - 0.4 * s);
            for j in 0..64 {
                let a = j as f64 / 64.0 * std::f64::consts::TAU;
                let p = (c + r * a.cos(), r * a.sin());
                assert!(inside(hull, p, chord + 1e-12), "s = {s}, {p:?}");
            }
        }
        // At the middle it is about as wide as the middle disc (0.3 / cos θ ≈ 0.306 with
        // sin θ = 0.4 / 2 on the outer tangents), not as the start's 0.5.
        assert!(inside(hull, (1.0, 0.30), 0.0) && !inside(hull, (1.0, 0.32), 0.0));
        // One centre: its disc; a negative radius is drawn as a point.
        assert_eq!(band_polygons(&[(1.0, 1.0)], &[0.2]).len(), 1);
        assert!(band_polygons(&[(0.0, 0.0), (1.0, 0.0)], &[-1.0, f64::NAN])[0].len() <= 2);
    }
}
