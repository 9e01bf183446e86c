//! The figures of a run, each in PNG and SVG:
//! * `tracks` — every mode entry in a panel of its own, with its legend, in the colours of
//!   the paper's Fig. 4 (obstacles gray, the planned trajectory dashed black, the position
//!   tube shaded orange, the runs blue, collisions as red diamonds); with a search graph
//!   (BIT*, Fig. 5) the tree's edges are drawn under them. The tube is the mode's decaying
//!   position tube `ρ_position(t_k) = κ_P ρ(t_k)` at every plan knot `t_k` (the recorded
//!   samples read linearly, theory.md §6.3 "Sampled decaying tubes"), so the band narrows
//!   along the plan; the uniform `ρ_position` is shaded lighter beneath it. The axes are the
//!   system's position coordinates, `name [unit]`; the title gives `ρ` as the bound on
//!   `‖x − x_d‖` and the drawn tube from `ρ_position(0)` to its value at the plan's end (a
//!   length with a unit only when both coordinates share one);
//! * `tracking_error` — `‖x − x_d‖` and `‖P(x − x_d)‖` against time for every kept run,
//!   with `ρ(t)` and `ρ_position(t)` (and the uniform `ρ`), one panel per mode;
//! * `gp_bound` — `Δ_h̃`, `Δ_∂h̃`, `ρ` (the bound on `‖x − x_d‖`) and the floors the decaying
//!   tubes `ρ(t)`, `ρ_position(t)` fall to, `min(b, ρ)` and `κ_P min(b, ρ)` with
//!   `b = Δ_ΘBΔ_ḣ̃/(√α̲λω) + ρ_a` (theory.md §6.3), against the data size (labelled without
//!   combining accents, which the bitmap font renderer cannot place);
//! * `comparison` — the paper's three panels side by side with one legend (see
//!   [`super::comparison_figure`]).

use std::path::Path;

use nalgebra::Point2;

use super::Experiment;
use super::{ExperimentOutcome, ModeResult, ModeRun, RunTrace, comparison_figure};
use crate::certify::{DecayingCoefficients, DecayingTube};
use crate::error::Result;
use crate::report::{Panel, PositionLabels, Series, WorldFigure, save_series_panels, state_tube};

const RUN: (u8, u8, u8) = (40, 90, 220);
/// `‖P(x − x_d)‖` and `ρ_position(t)`.
const POSITION: (u8, u8, u8) = (150, 50, 170);

/// Time bins of an error curve in `tracking_error`: far more than the panel's pixels.
const ERROR_BINS: usize = 1500;

/// A curve sampled at the control rate, reduced to at most two points per time bin — the
/// smallest and the largest value of the bin, in time order — so the figure shows the same
/// envelope (every peak of `‖x − x_d‖` stays) with a fraction of the points; the first and
/// last samples are kept.
fn envelope(times: &[f64], values: &[f64], bins: usize) -> Vec<(f64, f64)> {
    let (Some(&t0), Some(&t1)) = (times.first(), times.last()) else {
        return Vec::new();
    };
    let width = ((t1 - t0) / bins as f64).max(f64::MIN_POSITIVE);
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(2 * bins + 2);
    let mut k = 0;
    while k < times.len() {
        let bin = ((times[k] - t0) / width).floor();
        let (mut lo, mut hi) = (k, k);
        let mut j = k + 1;
        while j < times.len() && ((times[j] - t0) / width).floor() == bin {
            if values[j] < values[lo] {
                lo = j;
            }
            if values[j] > values[hi] {
                hi = j;
            }
            j += 1;
        }
        let (a, b) = (lo.min(hi), lo.max(hi));
        out.push((times[a], values[a]));
        if b != a {
            out.push((times[b], values[b]));
        }
        k = j;
    }
    if out.last().map(|p| p.0) != Some(t1) {
        out.push((t1, values[values.len() - 1]));
    }
    out
}
const RHO: (u8, u8, u8) = (220, 110, 20);
const UUB: (u8, u8, u8) = (40, 160, 70);
/// The floor of `ρ(t)` in `gp_bound`.
const FLOOR: (u8, u8, u8) = (20, 120, 120);

/// Writes every figure into `dir`.
pub fn write_figures(
    dir: &Path,
    experiment: &Experiment,
    outcome: &ExperimentOutcome,
) -> Result<()> {
    write_tracks(dir, experiment, outcome)?;
    write_tracking_error(dir, outcome)?;
    write_gp_bound(dir, experiment, outcome)?;
    comparison_figure::write_comparison(dir, experiment, outcome)
}

/// Writes both formats of the figure `name` with `save`.
fn both_formats(dir: &Path, name: &str, save: impl Fn(&Path) -> Result<()>) -> Result<()> {
    for ext in ["png", "svg"] {
        save(&dir.join(format!("{name}.{ext}")))?;
    }
    Ok(())
}

/// `tracks`: one world panel per mode entry, stacked when the world is wide.
fn write_tracks(dir: &Path, experiment: &Experiment, outcome: &ExperimentOutcome) -> Result<()> {
    let labels = PositionLabels::of(experiment.system.as_ref());
    let panels: Vec<WorldFigure<'_>> = (0..outcome.modes.len())
        .map(|i| {
            let m = &outcome.modes[i];
            let title = tracks_title(m, mode_result(outcome, m), &labels);
            mode_figure(experiment, outcome, i, title)
        })
        .collect();
    let vertical = {
        let [dx, dy] = experiment.world.bounds().size();
        dx > 1.5 * dy
    };
    both_formats(dir, "tracks", |path| {
        WorldFigure::save_panels(&panels, vertical, path)
    })
}

/// The title of a mode entry's `tracks` panel: its label, `ρ` (on `‖x − x_d‖`) and the tube
/// drawn in the plane of the position coordinates ([`position_tube`]).
fn tracks_title(m: &ModeRun, result: Option<&ModeResult>, labels: &PositionLabels) -> String {
    let name = match m.data_size {
        0 => m.label(),
        n => format!("{} (N = {n})", m.mode.as_str()),
    };
    format!(
        "{name}: {}, {}",
        state_tube(m.tracker.tube.rho),
        position_tube(m, result, labels)
    )
}

/// The position tube drawn for `m`: `position tube 0.246 → 0.009 m`, from `ρ_position(0)` to
/// `ρ_position` at the plan's end, or the uniform `ρ_position` without a decaying tube.
pub(super) fn position_tube(
    m: &ModeRun,
    result: Option<&ModeResult>,
    labels: &PositionLabels,
) -> String {
    match result.and_then(|r| r.decaying.as_ref()) {
        Some(d) => labels.decaying_tube(
            d.position_at(0.0),
            d.position_at(m.plan.trajectory.duration()),
        ),
        None => labels.tube(m.tracker.tube.rho_position),
    }
}

/// The `results.json` entry of mode entry `m`.
pub(super) fn mode_result<'o>(
    outcome: &'o ExperimentOutcome,
    m: &ModeRun,
) -> Option<&'o ModeResult> {
    let label = m.label();
    outcome.results.modes.iter().find(|x| x.label == label)
}

/// `tracking_error`: one panel per mode entry.
fn write_tracking_error(dir: &Path, outcome: &ExperimentOutcome) -> Result<()> {
    let panels: Vec<Panel> = outcome
        .modes
        .iter()
        .zip(&outcome.traces)
        .map(|(m, traces)| error_panel(m, mode_result(outcome, m), traces))
        .collect();
    both_formats(dir, "tracking_error", |path| {
        save_series_panels(path, &panels)
    })
}

/// `‖x − x_d‖` and `‖P(x − x_d)‖` against time for every kept run of `m`, with the decaying
/// tubes `ρ(t)` and `ρ_position(t)` of its `result` (its samples, read linearly as they are
/// monitored, the last value held to the end) and the uniform `ρ`.
fn error_panel(m: &ModeRun, result: Option<&ModeResult>, traces: &[(usize, RunTrace)]) -> Panel {
    let runs = |values: fn(&RunTrace) -> &[f64], label: &str, color| -> Vec<Series> {
        traces
            .iter()
            .enumerate()
            .map(|(k, (_, t))| Series {
                points: envelope(&t.times, values(t), ERROR_BINS),
                label: if k == 0 { label.into() } else { String::new() },
                color,
                dashed: false,
                markers: false,
            })
            .collect()
    };
    let mut series = runs(|t| &t.errors, "‖x − x_d‖", RUN);
    series.extend(runs(|t| &t.position_errors, "‖P(x − x_d)‖", POSITION));
    let end = traces
        .iter()
        .filter_map(|(_, t)| t.times.last().copied())
        .fold(m.tracker.reference.duration(), f64::max);
    series.push(Series {
        points: vec![(0.0, m.tracker.tube.rho), (end, m.tracker.tube.rho)],
        label: "ρ".into(),
        color: RHO,
        dashed: true,
        markers: false,
    });
    let (full, position) = if m.certificate.is_some() {
        ("ρ(t) (decaying bound)", "ρ_position(t)")
    } else {
        ("nominal √(ᾱ/α̲) r₀ e^(−λt)", "nominal κ_P √(ᾱ/α̲) r₀ e^(−λt)")
    };
    if let Some(d) = result.and_then(|r| r.decaying.as_ref()) {
        for (values, label, color) in [(&d.full, full, UUB), (&d.position, position, POSITION)] {
            series.push(Series {
                points: held_to(&d.t, values, end),
                label: label.into(),
                color,
                dashed: true,
                markers: false,
            });
        }
    }
    Panel {
        title: format!("{}: tracking error", m.label()),
        x_label: "t [s]".into(),
        y_label: "‖x − x_d‖, ‖P(x − x_d)‖".into(),
        series,
    }
}

/// The samples `(t_j, v_j)` as a polyline (their linear reading), the last value held to `end`.
fn held_to(times: &[f64], values: &[f64], end: f64) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = times.iter().copied().zip(values.iter().copied()).collect();
    if let Some(&(t, v)) = points.last()
        && end > t
    {
        points.push((end, v));
    }
    points
}

/// `gp_bound`: `Δ_h̃`, `Δ_∂h̃`, `ρ` and the floors of the decaying tubes `ρ(t)` and
/// `ρ_position(t)` against the data size.
fn write_gp_bound(dir: &Path, experiment: &Experiment, outcome: &ExperimentOutcome) -> Result<()> {
    let b = &outcome.results.gp_bounds;
    let pts = |f: &dyn Fn(&super::GpBoundSummary) -> f64| -> Vec<(f64, f64)> {
        b.iter().map(|g| (g.data_size as f64, f(g))).collect()
    };
    let line = |points, label: &str, color, dashed| Series {
        points,
        label: label.into(),
        color,
        dashed,
        markers: true,
    };
    let (floor, position_floor) = decaying_floors(outcome);
    let panel = Panel {
        title: format!(
            "{}: GP bound, tube and decaying tube's floor against the data size",
            experiment.name
        ),
        x_label: "N (data points)".into(),
        y_label: "bound".into(),
        series: vec![
            line(pts(&|g| g.h_tilde), "sup ‖h − ν‖", RUN, false),
            line(
                pts(&|g| g.h_tilde_jacobian),
                "sup ‖∂(h − ν)/∂x‖",
                UUB,
                false,
            ),
            line(pts(&|g| g.rho), "ρ (bound on ‖x − x_d‖)", RHO, true),
            line(floor, "floor of ρ(t) (t → ∞)", FLOOR, true),
            line(position_floor, "floor of ρ_position(t)", POSITION, true),
        ],
    };
    both_formats(dir, "gp_bound", |path| {
        save_series_panels(path, std::slice::from_ref(&panel))
    })
}

/// `(data size, floor)` points of one figure's series.
type Floors = Vec<(f64, f64)>;

/// Per certificate (the prior at `N = 0`, then every batch), `(N, min(b, ρ))` and
/// `(N, κ_P min(b, ρ))`: what `ρ(t)` and `ρ_position(t)` decay to.
fn decaying_floors(outcome: &ExperimentOutcome) -> (Floors, Floors) {
    let c = &outcome.certificates;
    std::iter::once((0, &c.prior))
        .chain(c.batches.iter().map(|(n, cert)| (*n, cert)))
        .map(|(n, cert)| {
            let k = DecayingCoefficients::of_certificate(cert);
            let floor = k.floor.min(k.cap);
            let kappa = cert
                .directions
                .as_ref()
                .unwrap_or(&c.directions)
                .position_factor;
            ((n as f64, floor), (n as f64, kappa * floor))
        })
        .unzip()
}

/// The world figure of mode entry `i` of `outcome`: obstacles, its plan (dashed black), its
/// decaying position tube `ρ_position(t_k)` around every plan knot `t_k` (orange, over the
/// uniform `ρ_position` shaded lighter; the uniform one alone without a decaying tube), its
/// kept runs (blue) with their collisions (red diamonds), and the planner's search graph if
/// there is one.
pub(super) fn mode_figure<'a>(
    experiment: &'a Experiment,
    outcome: &ExperimentOutcome,
    i: usize,
    title: String,
) -> WorldFigure<'a> {
    let [px, py] = experiment.system.position_coordinates();
    let (m, traces) = (&outcome.modes[i], &outcome.traces[i]);
    // The reference the runs track (and the monitor watches them against), at the plan's
    // knot times: it may be denser than the plan.
    let times = m.plan.trajectory.times();
    let reference = &m.tracker.reference;
    let mut x_d = nalgebra::DVector::zeros(reference.state_dim());
    let centres: Vec<Point2<f64>> = times
        .iter()
        .map(|&t| {
            reference.state_at(t, &mut x_d);
            Point2::new(x_d[px], x_d[py])
        })
        .collect();
    let result = mode_result(outcome, m);
    let uniform = vec![m.tracker.tube.rho_position; centres.len()];
    let decaying: Option<Vec<f64>> = result
        .and_then(|x| x.decaying.as_ref())
        .map(|d: &DecayingTube| times.iter().map(|&t| d.position_at(t)).collect());
    let runs: Vec<Vec<Point2<f64>>> = traces
        .iter()
        .map(|(_, t)| {
            (0..t.states.ncols())
                .map(|j| Point2::new(t.states[(px, j)], t.states[(py, j)]))
                .collect()
        })
        .collect();
    let results = result.map_or(&[][..], |x| &x.runs[..]);
    let collisions: Vec<Point2<f64>> = traces
        .iter()
        .filter(|(k, _)| results.get(*k).is_some_and(|r| r.collided))
        .filter_map(|(_, t)| runs_last(t, px, py))
        .collect();
    let mut fig = WorldFigure::new(
        &experiment.world,
        experiment.start_position(),
        experiment.goal,
        title,
    )
    .coordinates(PositionLabels::of(experiment.system.as_ref()));
    fig = match &decaying {
        Some(radii) => fig
            .uniform_tube(&centres, &uniform, "uniform tube ρ_position")
            .tube(&centres, radii, "decaying tube ρ_position(t)"),
        None => fig.tube(&centres, &uniform, "tube ρ_position"),
    };
    fig = fig
        .runs(runs)
        .collisions(&collisions)
        .black_paths()
        .planned_path(&centres, "plan");
    if let Some(g) = &m.plan.graph {
        fig = fig.search_graph(g);
    }
    fig
}

fn runs_last(t: &RunTrace, px: usize, py: usize) -> Option<Point2<f64>> {
    let j = t.states.ncols().checked_sub(1)?;
    Some(Point2::new(t.states[(px, j)], t.states[(py, j)]))
}

#[cfg(test)]
mod tests {
    use super::envelope;

    #[test]
    fn the_envelope_keeps_every_peak_and_the_ends_with_few_points() {
        let times: Vec<f64> = (0..=8000).map(|k| k as f64 * 1e-3).collect();
        let values: Vec<f64> = times
            .iter()
            .map(|t| (37.0 * t).sin().abs() + if (t - 3.217).abs() < 5e-4 { 2.0 } else { 0.0 })
            .collect();
        let e = envelope(&times, &values, 1500);
        assert!(e.len() <= 2 * 1500 + 2, "{}", e.len());
        assert_eq!(e.first().unwrap().0, 0.0);
        assert_eq!(e.last().unwrap().0, 8.0);
        // The one-sample spike survives, and so does the curve's maximum and minimum.
        let max = e.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let top = values.iter().copied().fold(f64::MIN, f64::max);
        assert_eq!(max, top);
        assert!(e.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
