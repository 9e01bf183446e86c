//! The figures of a run, each in PNG and SVG:
//! * `tracks` — every mode entry in a panel of its own, with its legend, in the colours of
//!   the paper's Fig. 4 (obstacles gray, the planned trajectory dashed black, the position
//!   tube shaded orange, the runs blue, collisions as red diamonds); with a search graph
//!   (BIT*, Fig. 5) the tree's edges are drawn under them. The axes are the system's position
//!   coordinates, `name [unit]`; the title gives `ρ` as the bound on `‖x − x_d‖` and the
//!   drawn tube `ρ_position` (a length with a unit only when both coordinates share one);
//! * `tracking_error` — `‖x − x_d‖` against time for every run with `ρ` and the decaying
//!   bound, one panel per mode;
//! * `gp_bound` — `Δ_h̃`, `Δ_∂h̃` and `ρ` (the bound on `‖x − x_d‖`) against the data size
//!   (labelled without combining accents, which the bitmap font renderer cannot place);
//! * `comparison` — the paper's three panels side by side with one legend (see
//!   [`super::comparison_figure`]).

use std::path::Path;

use nalgebra::Point2;

use super::Experiment;
use super::{ExperimentOutcome, ModeRun, RunTrace, comparison_figure};
use crate::error::Result;
use crate::report::{Panel, PositionLabels, Series, WorldFigure, save_series_panels, state_tube};

const RUN: (u8, u8, u8) = (40, 90, 220);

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
            let title = tracks_title(&outcome.modes[i], &labels);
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
/// drawn, `ρ_position` in the plane of the position coordinates.
fn tracks_title(m: &ModeRun, labels: &PositionLabels) -> String {
    let name = match m.data_size {
        0 => m.label(),
        n => format!("{} (N = {n})", m.mode.as_str()),
    };
    format!(
        "{name}: {}, {}",
        state_tube(m.tracker.tube.rho),
        labels.tube(m.tracker.tube.rho_position)
    )
}

/// `tracking_error`: one panel per mode entry.
fn write_tracking_error(dir: &Path, outcome: &ExperimentOutcome) -> Result<()> {
    let panels: Vec<Panel> = outcome
        .modes
        .iter()
        .zip(&outcome.traces)
        .map(|(m, traces)| error_panel(m, traces))
        .collect();
    both_formats(dir, "tracking_error", |path| {
        save_series_panels(path, &panels)
    })
}

/// `‖x − x_d‖` against time for every kept run of `m`, with `ρ` and the decaying bound.
fn error_panel(m: &ModeRun, traces: &[(usize, RunTrace)]) -> Panel {
    let mut series: Vec<Series> = traces
        .iter()
        .map(|(_, t)| t)
        .enumerate()
        .map(|(k, t)| Series {
            points: envelope(&t.times, &t.errors, ERROR_BINS),
            label: if k == 0 {
                "‖x − x_d‖".into()
            } else {
                String::new()
            },
            color: RUN,
            dashed: false,
            markers: false,
        })
        .collect();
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
    let steps = 200;
    series.push(Series {
        points: (0..=steps)
            .map(|i| {
                let t = end * i as f64 / steps as f64;
                (t, m.tracker.bound.at(t).min(m.tracker.tube.rho))
            })
            .collect(),
        label: if m.certificate.is_some() {
            "UUB (decaying bound)".into()
        } else {
            "nominal √(ᾱ/α̲) r₀ e^(−λt)".into()
        },
        color: UUB,
        dashed: true,
        markers: false,
    });
    Panel {
        title: format!("{}: tracking error", m.label()),
        x_label: "t [s]".into(),
        y_label: "‖x − x_d‖".into(),
        series,
    }
}

/// `gp_bound`: `Δ_h̃`, `Δ_∂h̃` and `ρ` against the data size.
fn write_gp_bound(dir: &Path, experiment: &Experiment, outcome: &ExperimentOutcome) -> Result<()> {
    let b = &outcome.results.gp_bounds;
    let pts = |f: &dyn Fn(&super::GpBoundSummary) -> f64| -> Vec<(f64, f64)> {
        b.iter().map(|g| (g.data_size as f64, f(g))).collect()
    };
    let panel = Panel {
        title: format!(
            "{}: uniform GP bound and tube against the data size",
            experiment.name
        ),
        x_label: "N (data points)".into(),
        y_label: "bound".into(),
        series: vec![
            Series {
                points: pts(&|g| g.h_tilde),
                label: "sup ‖h − ν‖".into(),
                color: RUN,
                dashed: false,
                markers: true,
            },
            Series {
                points: pts(&|g| g.h_tilde_jacobian),
                label: "sup ‖∂(h − ν)/∂x‖".into(),
                color: UUB,
                dashed: false,
                markers: true,
            },
            Series {
                points: pts(&|g| g.rho),
                label: "ρ (bound on ‖x − x_d‖)".into(),
                color: RHO,
                dashed: true,
                markers: true,
            },
        ],
    };
    both_formats(dir, "gp_bound", |path| {
        save_series_panels(path, std::slice::from_ref(&panel))
    })
}

/// The world figure of mode entry `i` of `outcome`: obstacles, its plan (dashed black), its
/// position tube `rho_position` around the plan (orange), its kept runs (blue) with their
/// collisions (red diamonds), and the planner's search graph if there is one.
pub(super) fn mode_figure<'a>(
    experiment: &'a Experiment,
    outcome: &ExperimentOutcome,
    i: usize,
    title: String,
) -> WorldFigure<'a> {
    let [px, py] = experiment.system.position_coordinates();
    let (m, traces) = (&outcome.modes[i], &outcome.traces[i]);
    let r = &m.tracker.reference;
    let centres: Vec<Point2<f64>> = (0..r.len())
        .map(|k| Point2::new(r.states()[(px, k)], r.states()[(py, k)]))
        .collect();
    let radii = vec![m.tracker.tube.rho_position; centres.len()];
    let runs: Vec<Vec<Point2<f64>>> = traces
        .iter()
        .map(|(_, t)| {
            (0..t.states.ncols())
                .map(|j| Point2::new(t.states[(px, j)], t.states[(py, j)]))
                .collect()
        })
        .collect();
    let results = outcome
        .results
        .modes
        .iter()
        .find(|x| x.label == m.label())
        .map_or(&[][..], |x| &x.runs[..]);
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
    .coordinates(PositionLabels::of(experiment.system.as_ref()))
    .tube(&centres, &radii, "tube")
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
