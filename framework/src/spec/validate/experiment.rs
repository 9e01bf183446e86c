//! `[experiment]`, `[certificate]` and the planner's tube: the modes (each with the sections
//! it needs), the runs, the initial-error box by state name, the certificate's targets and the
//! planner's tube radius, each radius no larger than the world's diagonal.

use std::collections::BTreeSet;

use nalgebra::DVector;

use super::Context;
use super::ranges::Range;
use crate::certify::CertificateTargets;
use crate::error::Result;
use crate::experiment::{Mode, MonteCarlo};
use crate::gp::LearningSettings;
use crate::l1::ControllerSettings;
use crate::plan::Planner;
use crate::spec::WorldFile;
use crate::system::ControlAffineSystem;

/// Checks that every mode has the sections it needs.
pub(super) fn check_modes(
    ctx: &Context<'_>,
    modes: &[Mode],
    learning: Option<&LearningSettings>,
    controller: Option<&ControllerSettings>,
) -> Result<()> {
    for mode in modes {
        if *mode == Mode::Cl1Gp && learning.is_none() {
            return Err(ctx.err(
                "experiment.modes",
                "mode `cl1_gp` needs a [learning] section",
            ));
        }
        // `run` plans `cl1_gp` once per batch with data; without one it has nothing to run.
        if *mode == Mode::Cl1Gp
            && modes.len() == 1
            && learning.is_some_and(|l| l.batches.iter().all(|&n| n == 0))
        {
            return Err(ctx.err(
                "experiment.modes",
                "mode `cl1_gp` needs a batch with N > 0 in [learning].batches",
            ));
        }
        if matches!(mode, Mode::Cl1 | Mode::Cl1Gp) && controller.is_none() {
            return Err(ctx.err(
                "experiment.modes",
                format!(
                    "mode `{}` needs a [controller] section with `l1`",
                    mode.as_str()
                ),
            ));
        }
    }
    Ok(())
}

/// Checks the certificate's targets `ε`, `ρ_a` (positive radii within the world).
pub(super) fn check_certificate(
    ctx: &Context<'_>,
    certificate: &CertificateTargets,
    diagonal: f64,
) -> Result<()> {
    for (field, v) in [
        ("certificate.epsilon", certificate.epsilon),
        ("certificate.rho_a", certificate.rho_a),
    ] {
        Range::UpToDiagonal {
            what: "radius (m)",
            diagonal,
            positive: true,
        }
        .check(v)
        .map_err(|m| ctx.err(field, m))?;
    }
    Ok(())
}

/// Checks the planner's tube radius (the planner checked its positivity) against the world,
/// and against the system's state bounds, which the planner tightens by it in every
/// coordinate (a stand-in system has none).
pub(super) fn check_planner_tube(
    ctx: &Context<'_>,
    planner: Option<&dyn Planner>,
    diagonal: f64,
    system: &dyn ControlAffineSystem,
) -> Result<()> {
    if let Some(ps) = planner.and_then(|p| p.problem_settings()) {
        Range::UpToDiagonal {
            what: "radius (m)",
            diagonal,
            positive: false,
        }
        .check(ps.tube_radius)
        .map_err(|m| ctx.err("planner.tube_radius", m))?;
        let bounds = system.state_bounds();
        let rho = DVector::from_element(system.state_dim(), ps.tube_radius);
        if bounds.tightened(&rho).is_err() {
            let num = crate::limits::num;
            let names = system.state_names();
            let narrow = (0..system.state_dim())
                .find(|&i| bounds.upper[i] - bounds.lower[i] < 2.0 * ps.tube_radius)
                .map_or_else(String::new, |i| {
                    format!(
                        " ({} ∈ [{}, {}])",
                        names.get(i).map_or("?", String::as_str),
                        num(bounds.lower[i]),
                        num(bounds.upper[i])
                    )
                });
            return Err(ctx.err(
                "planner.tube_radius",
                format!(
                    "a tube of radius {} leaves no admissible state inside the state bounds of `{}`{narrow}",
                    num(ps.tube_radius),
                    system.name()
                ),
            ));
        }
    }
    Ok(())
}

pub(super) fn check_experiment(
    ctx: &Context<'_>,
    file: &WorldFile,
    system: &dyn ControlAffineSystem,
    diagonal: f64,
) -> Result<MonteCarlo> {
    let e = &file.experiment;
    if e.runs == 0 {
        return Err(ctx.err("experiment.runs", "expected at least one run"));
    }
    if e.modes.is_empty() {
        let all: Vec<String> = Mode::ALL
            .iter()
            .map(|m| format!("\"{}\"", m.as_str()))
            .collect();
        return Err(ctx.err(
            "experiment.modes",
            format!("expected at least one of {}", all.join(", ")),
        ));
    }
    let unique: BTreeSet<_> = e.modes.iter().collect();
    if unique.len() != e.modes.len() {
        return Err(ctx.err("experiment.modes", "a mode is listed twice"));
    }
    let names = system.state_names();
    let mut spread = DVector::zeros(system.state_dim());
    for (key, &value) in &e.initial_error {
        let field = format!("experiment.initial_error.{key}");
        Range::UpToDiagonal {
            what: "half-width",
            diagonal,
            positive: false,
        }
        .check(value)
        .map_err(|m| ctx.err(&field, m))?;
        if key == "position" {
            for i in system.position_coordinates() {
                spread[i] = value;
            }
        } else if let Some(i) = names.iter().position(|s| s == key) {
            spread[i] = value;
        } else {
            return Err(ctx.err(
                &field,
                format!(
                    "unknown state `{key}`; expected `position` or one of: {}",
                    names.join(", ")
                ),
            ));
        }
    }
    Ok(MonteCarlo {
        modes: e.modes.clone(),
        runs: e.runs,
        initial_error: spread,
        initial_error_draw: e.initial_error_draw,
    })
}
