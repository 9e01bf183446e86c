//! What moves a certified plan that failed: for each way its check failed, the bound that
//! stopped it and the world-file keys that move that bound, as certify's refusals name theirs.
//!
//! The tube enters a certified plan three ways (theory.md §8.3): obstacles and the world's
//! edges are inflated by `ρ_position(t)` plus the vehicle's radius, every state bound is
//! tightened by `ρ_i(t)`, and every actuator range by the channel's input margin
//! `Δ_u_fb + θ_max‖e_j‖`. Each shrinks with `ρ`, which the certificate's targets
//! (`[certificate] rho_a`, `epsilon`), the data (`[learning] batches`) and the metric's rate
//! and conditioning (`[metric]`) set.

use crate::experiment::ModeTube;
use crate::plan::{Plan, PlanStatus, VerificationFailure};
use crate::system::ControlAffineSystem;

/// The keys that make `ρ` smaller, in the words every remedy uses.
const SMALLER_TUBE: &str = "a smaller ρ: `[certificate] rho_a` and `epsilon` (the design's \
     targets), more data in `[learning] batches`, or a metric with a larger λ or a smaller \
     condition number (`[metric]`, `cl1 metric synth`)";

/// One phrase per failure kind of `plan`, naming the bound and the keys that move it (empty
/// for a solved plan).
pub(crate) fn remedies(
    plan: &Plan,
    tube: &ModeTube,
    system: &dyn ControlAffineSystem,
    planner: &str,
) -> Vec<String> {
    let mut out = Vec::new();
    if plan.status.is_solved() {
        return out;
    }
    let horizon = if planner == "altro" {
        "a longer `[planner] horizon` (slower motion needs less input and turns wider)"
    } else {
        "a lower `[planner.search] nominal_speed` or a longer `min_edge_duration` (slower edges)"
    };
    let failures = plan
        .verification
        .as_ref()
        .map_or(&[][..], |v| v.failures.as_slice());
    let (mut input, mut state, mut collision, mut dynamics, mut goal) =
        (false, false, false, false, false);
    for f in failures {
        match f {
            VerificationFailure::InputBound { coordinate, .. } if !input => {
                input = true;
                out.push(input_remedy(*coordinate, tube, system, horizon));
            }
            VerificationFailure::StateBound { coordinate, .. } if !state => {
                state = true;
                out.push(state_remedy(*coordinate, tube, system, horizon));
            }
            VerificationFailure::Collision { required, time, .. } if !collision => {
                collision = true;
                out.push(format!(
                    "the tube closes a gap: at t = {time:.3} s the plan needs {required:.3} m of \
                     clearance (ρ_position(t) + the vehicle's radius); {}{SMALLER_TUBE}, or \
                     {horizon}",
                    decaying_hint(tube)
                ));
            }
            VerificationFailure::Dynamics { .. } if !dynamics => {
                dynamics = true;
                out.push(
                    "the plan does not follow the learned model between knots: a smaller \
                     `[planner] time_step`"
                        .to_string(),
                );
            }
            VerificationFailure::Goal { .. } if !goal => {
                goal = true;
                out.push(format!(
                    "the plan ends outside the goal: {horizon}, or a larger `goal` radius"
                ));
            }
            _ => {}
        }
    }
    match plan.status {
        PlanStatus::MaxIterations => out.push(if planner == "altro" {
            "ALTRO stopped at its limits: `[planner] time_budget`, `[planner.solver] \
             iterations`, `iterations_outer`, `iterations_inner`"
                .to_string()
        } else {
            "BIT* stopped at its limits: `[planner] time_budget`, `[planner.search] \
             max_batches`, `batch_size`"
                .to_string()
        }),
        PlanStatus::Infeasible if out.is_empty() => out.push(format!(
            "the tightened problem has no room (see the detail): {SMALLER_TUBE}"
        )),
        _ => {}
    }
    out
}

/// The input channel `j` left its tightened range.
fn input_remedy(
    j: usize,
    tube: &ModeTube,
    system: &dyn ControlAffineSystem,
    horizon: &str,
) -> String {
    let b = system.input_bounds();
    let (lo, hi) = (b.lower[j], b.upper[j]);
    let margin = tube.input_margins.get(j).copied().unwrap_or(0.0);
    let share = if (hi - lo).is_finite() && hi > lo {
        format!(" ({:.0} % of it)", 100.0 * 2.0 * margin / (hi - lo))
    } else {
        String::new()
    };
    format!(
        "input u_{j}: the tube's input margin {margin:.4} (Δ_u_fb + θ_max‖e_{j}‖) is kept free \
         at both ends of its range [{lo}, {hi}]{share}; {SMALLER_TUBE}, a wider range of the \
         system's input bounds, or {horizon}"
    )
}

/// The state coordinate `i` left its tightened bounds (or, for a position, the world less the
/// tube).
fn state_remedy(
    i: usize,
    tube: &ModeTube,
    system: &dyn ControlAffineSystem,
    horizon: &str,
) -> String {
    if system.position_coordinates().contains(&i) {
        return format!(
            "position x_{i} leaves the world's `bounds` less ρ_position(t) + the vehicle's \
             radius ({:.3} m uniform); {SMALLER_TUBE}, or larger world `bounds`",
            tube.rho_position
        );
    }
    let b = system.state_bounds();
    let margin = tube.rho_coordinates.get(i).copied().unwrap_or(tube.rho);
    format!(
        "state x_{i}: its bounds [{}, {}] are tightened by ρ_{i} = {margin:.4} at each end; \
         {}{SMALLER_TUBE}, wider state bounds of the system, or {horizon}",
        b.lower[i],
        b.upper[i],
        decaying_hint(tube)
    )
}

/// Suggests the decaying tube when the mode planned with the uniform one.
fn decaying_hint(tube: &ModeTube) -> &'static str {
    if tube.decaying.is_none() {
        "`[planner] tube = \"decaying\"` (the tube narrows after the start), "
    } else {
        ""
    }
}
