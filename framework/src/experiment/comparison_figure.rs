//! `comparison.{png,svg}`: the paper's figures, three panels side by side with one legend
//! row beneath them (plan, tubes, runs, collisions, start, goal, obstacles and, for BIT*, the
//! search tree), in the paper's colours: obstacles gray, the plan dashed black, the decaying
//! position tube `ρ_position(t)` shaded orange along the plan (narrowing; theory.md §6.3,
//! §6.5) over the uniform `ρ_position` shaded lighter, the kept runs blue, collisions red
//! diamonds.
//!
//! * Without a search graph (the forest, Fig. 4): (a) `ccm`, (b) `cl1`, (c) `cl1_gp` at the
//!   largest `N` — `ccm` tracks the plan of `cl1`, so (a) and (b) differ only in the
//!   controller.
//! * With one (the bug trap, Fig. 5): `cl1` (the prior, `N = 0`) and the largest `cl1_gp`
//!   batches, three panels at most, each with its BIT* search tree.
//!
//! A panel whose mode was not run is left out; with none of them there is no comparison
//! figure. Each panel's subtitle gives its tube and how its runs ended, and how many of the
//! runs are drawn when only a selection kept its trace.

use std::path::Path;

use super::figures::{mode_figure, mode_result, position_tube};
use super::{Experiment, Mode};
use super::{ExperimentOutcome, ModeRun};
use crate::error::Result;
use crate::report::{PositionLabels, WorldFigure, state_tube};

/// Width of one panel in pixels (three make the picture).
const PANEL_WIDTH: u32 = 900;
/// Text scale of the panels: the picture is usually viewed reduced to a page or a screen.
const TEXT_SCALE: f64 = 1.4;

/// Writes `comparison.png` and `comparison.svg` into `dir` (nothing if no compared mode ran).
pub(super) fn write_comparison(
    dir: &Path,
    experiment: &Experiment,
    outcome: &ExperimentOutcome,
) -> Result<()> {
    let panels: Vec<WorldFigure<'_>> = compared_modes(&outcome.modes)
        .into_iter()
        .zip('a'..)
        .map(|(i, letter)| {
            let m = &outcome.modes[i];
            mode_figure(
                experiment,
                outcome,
                i,
                format!("({letter}) {}", panel_name(m)),
            )
            .subtitle(subtitle(experiment, outcome, i))
            .width(PANEL_WIDTH)
            .text_scale(TEXT_SCALE)
        })
        .collect();
    if panels.is_empty() {
        return Ok(());
    }
    for ext in ["png", "svg"] {
        WorldFigure::save_row(&panels, &dir.join(format!("comparison.{ext}")))?;
    }
    Ok(())
}

/// The mode entries compared, in panel order (indices into `modes`).
fn compared_modes(modes: &[ModeRun]) -> Vec<usize> {
    let find = |mode: Mode| modes.iter().position(|m| m.mode == mode);
    let mut learned: Vec<usize> = (0..modes.len())
        .filter(|&i| modes[i].mode == Mode::Cl1Gp)
        .collect();
    learned.sort_by_key(|&i| modes[i].data_size);
    if modes.iter().any(|m| m.plan.graph.is_some()) {
        let mut panels: Vec<usize> = find(Mode::Cl1).into_iter().collect();
        let room = 3 - panels.len();
        panels.extend(&learned[learned.len().saturating_sub(room)..]);
        panels
    } else {
        [find(Mode::Ccm), find(Mode::Cl1), learned.last().copied()]
            .into_iter()
            .flatten()
            .collect()
    }
}

/// "CCM", "CL1 (prior)", "CL1-GP, N = 100", "CCM (own plan)".
fn panel_name(m: &ModeRun) -> String {
    match m.mode {
        Mode::Ccm => "CCM".into(),
        Mode::CcmOwnPlan => "CCM (own plan)".into(),
        Mode::Cl1 => "CL1 (prior)".into(),
        Mode::Cl1Gp => format!("CL1-GP, N = {}", m.data_size),
    }
}

/// The tube of mode entry `i` and how its runs ended, e.g. "certified ρ = 0.460 on
/// ‖x − x_d‖, position tube 0.246 → 0.037 m · 10/10 reached the goal, 0 collided" (the
/// decaying position tube from its start to the plan's end).
fn subtitle(experiment: &Experiment, outcome: &ExperimentOutcome, i: usize) -> String {
    let m = &outcome.modes[i];
    let kind = if m.certificate.is_some() {
        "certified"
    } else {
        "nominal"
    };
    let labels = PositionLabels::of(experiment.system.as_ref());
    let result = mode_result(outcome, m);
    let tube = format!(
        "{kind} {}, {}",
        state_tube(m.tracker.tube.rho),
        position_tube(m, result, &labels)
    );
    if !m.plan.status.is_solved() {
        return format!("{tube} · no plan ({})", m.plan.status.as_str());
    }
    let Some(result) = result else {
        return tube;
    };
    let s = &result.summary;
    let mut text = format!(
        "{tube} · {}/{} reached the goal, {} collided",
        s.reached_goal, s.runs, s.collisions
    );
    let drawn = outcome.traces[i].len();
    if drawn < s.runs {
        text += &format!(" · {drawn} drawn");
    }
    text
}
