//! Legend entries of the world figures: what each element looks like in a legend, used both
//! by the legend box inside a panel and by the shared legend row beneath side-by-side panels.

use std::borrow::Borrow;
use std::path::Path;

use plotters::coord::Shift;
use plotters::element::{DashedPathElement, Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::DrawingErrorKind;

use super::font::ensure_fonts;
use crate::error::{Error, Result};

/// Obstacles (filled).
pub(crate) const OBSTACLE: RGBColor = RGBColor(150, 150, 150);
/// The goal region (outline).
pub(crate) const GOAL: RGBColor = RGBColor(30, 150, 60);
/// The start (triangle).
pub(crate) const START: RGBColor = RGBColor(30, 80, 200);
/// Obstacles grown by the tube and the vehicle (dashed outlines).
pub(crate) const INFLATED: RGBColor = RGBColor(200, 90, 60);
/// A planner's search graph.
pub(crate) const GRAPH: RGBColor = RGBColor(120, 160, 220);
/// The tube (shaded).
pub(crate) const TUBE: RGBColor = RGBColor(253, 205, 150);
/// The uniform tube a decaying one narrows from (shaded lighter, beneath it).
pub(crate) const UNIFORM_TUBE: RGBColor = RGBColor(254, 236, 214);
/// Tracked runs.
pub(crate) const RUN: RGBColor = RGBColor(40, 90, 220);
/// Collision markers.
pub(crate) const COLLISION: RGBColor = RGBColor(220, 20, 20);

/// Width of a legend glyph at text scale 1, in pixels.
const GLYPH: f64 = 16.0;
/// Legend text size at text scale 1, in pixels.
pub(crate) const LEGEND_TEXT: f64 = 14.0;

/// One legend entry.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Key {
    /// A planner's search graph.
    Graph,
    /// The tube, with its label.
    Tube(String),
    /// The uniform tube beneath a decaying one, with its label.
    UniformTube(String),
    /// The obstacles.
    Obstacles,
    /// The obstacles grown by this margin (with its unit, if any).
    Inflated(String),
    /// Tracked runs, drawn this many pixels wide.
    Runs(u32),
    /// Collision markers.
    Collision,
    /// A planned path with its label and colour.
    Path(String, RGBColor),
    /// The goal region.
    Goal,
    /// The start.
    Start,
}

/// `v` pixels at text scale `s`, at least one.
pub(crate) fn scaled(v: f64, s: f64) -> i32 {
    (v * s).round().max(1.0) as i32
}

impl Key {
    /// The legend text.
    pub(crate) fn label(&self) -> String {
        match self {
            Key::Graph => "search tree".into(),
            Key::Tube(label) | Key::UniformTube(label) | Key::Path(label, _) => label.clone(),
            Key::Obstacles => "obstacles".into(),
            Key::Inflated(m) => format!("inflated by ρ + r_vehicle = {m}"),
            Key::Runs(_) => "runs".into(),
            Key::Collision => "collision".into(),
            Key::Goal => "goal region".into(),
            Key::Start => "start".into(),
        }
    }

    /// The glyph drawn at `(x, y)` (its left end, vertically centred) at text scale `s`.
    pub(crate) fn glyph(&self, at: (i32, i32), s: f64) -> Glyph {
        Glyph {
            key: self.clone(),
            at,
            scale: s,
        }
    }
}

/// A legend glyph: an element in pixel coordinates anchored at its left end, drawn as the
/// element of its [`Key`] (a concrete type, which plotters' legend closures need).
pub(crate) struct Glyph {
    key: Key,
    at: (i32, i32),
    scale: f64,
}

impl<'a> PointCollection<'a, (i32, i32)> for &'a Glyph {
    type Point = &'a (i32, i32);
    type IntoIter = std::iter::Once<&'a (i32, i32)>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

/// Draws the pixel-coordinate element `e` (its points are already backend coordinates).
fn draw_pixels<DB: DrawingBackend, E>(
    e: E,
    backend: &mut DB,
    parent: (u32, u32),
) -> std::result::Result<(), DrawingErrorKind<DB::ErrorType>>
where
    E: Drawable<DB>,
    for<'b> &'b E: PointCollection<'b, (i32, i32)>,
{
    let points: Vec<(i32, i32)> = (&e).point_iter().into_iter().map(|p| *p.borrow()).collect();
    e.draw(points.into_iter(), backend, parent)
}

impl<DB: DrawingBackend> Drawable<DB> for Glyph {
    fn draw<I: Iterator<Item = (i32, i32)>>(
        &self,
        mut anchor: I,
        backend: &mut DB,
        parent: (u32, u32),
    ) -> std::result::Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = anchor.next() else {
            return Ok(());
        };
        let px = |v: f64| scaled(v, self.scale);
        let (w, half) = (px(GLYPH), px(5.0));
        let width = px(1.0) as u32;
        let line = |color: RGBColor, width: u32| {
            PathElement::new(vec![(x, y), (x + w, y)], color.stroke_width(width))
        };
        match &self.key {
            Key::Graph => draw_pixels(line(GRAPH, width), backend, parent),
            Key::Inflated(_) => draw_pixels(line(INFLATED, width), backend, parent),
            Key::Runs(run_width) => draw_pixels(line(RUN, *run_width), backend, parent),
            Key::Tube(_) => draw_pixels(
                Rectangle::new([(x, y - half), (x + w, y + half)], TUBE.filled()),
                backend,
                parent,
            ),
            Key::UniformTube(_) => draw_pixels(
                Rectangle::new([(x, y - half), (x + w, y + half)], UNIFORM_TUBE.filled()),
                backend,
                parent,
            ),
            Key::Obstacles => draw_pixels(
                Rectangle::new([(x, y - half), (x + w, y + half)], OBSTACLE.filled()),
                backend,
                parent,
            ),
            Key::Collision => {
                let d = px(6.0);
                draw_pixels(
                    Polygon::new(
                        vec![(x, y), (x + d, y - d), (x + 2 * d, y), (x + d, y + d)],
                        COLLISION.filled(),
                    ),
                    backend,
                    parent,
                )
            }
            Key::Path(_, color) => draw_pixels(
                DashedPathElement::new(
                    vec![(x, y), (x + w, y)],
                    px(5.0),
                    px(3.0),
                    color.stroke_width(px(2.0) as u32),
                ),
                backend,
                parent,
            ),
            Key::Goal => draw_pixels(
                Circle::new((x + w / 2, y), px(6.0), GOAL.stroke_width(px(2.0) as u32)),
                backend,
                parent,
            ),
            Key::Start => draw_pixels(
                TriangleMarker::new((x + w / 2, y), px(6.0), START.filled()),
                backend,
                parent,
            ),
        }
    }
}

/// A legend laid out in centred lines beneath side-by-side panels: every entry is its glyph
/// and its text, the lines are broken where the next entry would not fit.
#[derive(Debug, Clone)]
pub(crate) struct LegendRow {
    /// Per line, the entries with their text widths in pixels.
    lines: Vec<Vec<(Key, i32)>>,
    scale: f64,
    width: i32,
}

impl LegendRow {
    /// Lays out `keys` for the picture at `path`, `width` pixels wide, at text scale `scale`.
    pub(crate) fn new(keys: Vec<Key>, scale: f64, width: u32, path: &Path) -> Result<Self> {
        ensure_fonts();
        let font = ("sans-serif", f64::from(scaled(LEGEND_TEXT, scale))).into_font();
        let width = width as i32;
        let usable = width - scaled(40.0, scale);
        let mut lines: Vec<Vec<(Key, i32)>> = vec![Vec::new()];
        let mut used = 0;
        for key in keys {
            let (text_w, _) = font.box_size(&key.label()).map_err(|e| Error::Figure {
                path: path.to_path_buf(),
                message: format!("measuring the legend text: {e}"),
            })?;
            let item = Self::item_width(text_w as i32, scale);
            let line = lines.last_mut().expect("at least one line");
            if !line.is_empty() && used + item > usable {
                lines.push(vec![(key, text_w as i32)]);
                used = item;
            } else {
                line.push((key, text_w as i32));
                used += item;
            }
        }
        Ok(Self {
            lines,
            scale,
            width,
        })
    }

    /// The pixels one entry takes: glyph, gap, text and the space to the next entry.
    fn item_width(text_w: i32, s: f64) -> i32 {
        scaled(GLYPH + 8.0 + 28.0, s) + text_w
    }

    fn line_height(&self) -> i32 {
        scaled(28.0, self.scale)
    }

    fn padding(&self) -> i32 {
        scaled(10.0, self.scale)
    }

    /// Height of the legend row in pixels.
    pub(crate) fn height(&self) -> u32 {
        (self.lines.len() as i32 * self.line_height() + 4 * self.padding()) as u32
    }

    /// Draws the legend, boxed, centred on `area`.
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let s = self.scale;
        let font = ("sans-serif", f64::from(scaled(LEGEND_TEXT, s)))
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let gap = scaled(28.0, s);
        let line_widths: Vec<i32> = self
            .lines
            .iter()
            .map(|l| l.iter().map(|(_, w)| Self::item_width(*w, s)).sum::<i32>() - gap)
            .collect();
        let widest = line_widths.iter().copied().max().unwrap_or(0);
        let (pad, lh) = (self.padding(), self.line_height());
        let x0 = (self.width - widest) / 2 - pad;
        area.draw(&Rectangle::new(
            [
                (x0, pad),
                (
                    x0 + widest + 2 * pad,
                    pad + self.lines.len() as i32 * lh + 2 * pad,
                ),
            ],
            BLACK.stroke_width(1),
        ))?;
        for (i, (line, line_w)) in self.lines.iter().zip(&line_widths).enumerate() {
            let y = 2 * pad + i as i32 * lh + lh / 2;
            let mut x = (self.width - line_w) / 2;
            for (key, text_w) in line {
                area.draw(&key.glyph((x, y), s))?;
                area.draw(&Text::new(
                    key.label(),
                    (x + scaled(GLYPH + 8.0, s), y),
                    font.clone(),
                ))?;
                x += Self::item_width(*text_w, s);
            }
        }
        Ok(())
    }
}
