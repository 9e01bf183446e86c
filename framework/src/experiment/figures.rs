//! The figures of a run, each in PNG and SVG:
//! * `tracks` — every mode entry in a panel of its own, with its legend, in the colours of
//!   the paper's Fig. 4 (obstacles gray, the planned trajectory dashed black, the position
//!   tube shaded orange, the runs blue, collisions as red diamonds); with a search graph
//!   (BIT*, Fig. 5) the tree's edges are drawn under them;
//! * `tracking_error` — `‖x − x_d‖` against time for every run with `ρ` and the decaying
//!   bound, one panel per mode;
//! * `gp_bound` — `Δ_h̃`, `Δ_∂h̃` and `ρ` against the data size (labelled without combining
//!   accents, which the bitmap font renderer cannot place);
//! * `comparison` — the paper's three panels side by side with one legend (see
//!   [`super::comparison_figure`]).

use std::path::Path;

use nalgebra::Point2;

use super::Experiment;
use super::{ExperimentOutcome, comparison_figure};
use crate::error::Result;
use crate::report::{Panel, Series, WorldFigure, save_series_panels};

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
    let mut panels = Vec::new();
    for (i, m) in outcome.modes.iter().enumerate() {
        let title = match m.data_size {
            0 => format!(
                "{}: ρ = {:.3} m, position tube {:.3} m",
                m.label(),
                m.tracker.tube.rho,
                m.tracker.tube.rho_position
            ),
            n => format!(
                "{} (N = {n}): ρ = {:.3} m, position tube {:.3} m",
                m.mode.as_str(),
                m.tracker.tube.rho,
                m.tracker.tube.rho_position
            ),
        };
        panels.push(mode_figure(experiment, outcome, i, title));
    }
    let vertical = {
        let [dx, dy] = experiment.world.bounds().size();
        dx > 1.5 * dy
    };
    for ext in ["png", "svg"] {
        WorldFigure::save_panels(&panels, vertical, &dir.join(format!("tracks.{ext}")))?;
    }

    let error_panels: Vec<Panel> = outcome
        .modes
        .iter()
        .zip(&outcome.traces)
        .map(|(m, traces)| {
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
        })
        .collect();
    for ext in ["png", "svg"] {
        save_series_panels(&dir.join(format!("tracking_error.{ext}")), &error_panels)?;
    }

    let b = &outcome.results.gp_bounds;
    let pts = |f: &dyn Fn(&super::GpBoundSummary) -> f64| -> Vec<(f64, f64)> {
        b.iter().map(|g| (g.data_size as f64, f(g))).collect()
    };
    let bound_panel = Panel {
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
                label: "ρ [m]".into(),
                color: RHO,
                dashed: true,
                markers: true,
            },
        ],
    };
    for ext in ["png", "svg"] {
        save_series_panels(
            &dir.join(format!("gp_bound.{ext}")),
            std::slice::from_ref(&bound_panel),
        )?;
    }
    comparison_figure::write_comparison(dir, experiment, outcome)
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

fn runs_last(t: &super::RunTrace, px: usize, py: usize) -> Option<Point2<f64>> {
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
