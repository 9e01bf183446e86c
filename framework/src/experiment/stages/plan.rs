//! Stage 3, plan: one plan per mode with its own tube — the decaying `ρ_position(t)`, `ρ_i(t)`
//! of its certificate (theory.md §6.3; the nominal one for `ccm_own_plan`) with
//! `[planner] tube = "decaying"`, the default, or the uniform ones with `"uniform"` (§8.3) —
//! and the certify ⇄ plan iteration (§6.4 item 1), which re-certifies and re-plans with the
//! new certificates' tubes of either shape.
//!
//! A certificate assumes bounds `Δ_{u_d}`, `Δ_{ẋ_d}` on the plans it covers, and the plans
//! depend on the certificate's tube. [`certify_and_plan`] starts from the bounds of a
//! nominal plan and iterates under the [`ConvergenceRule`]: certify for the assumed bounds,
//! plan every mode, and stop when every certified plan stays within them (converged) or the
//! round limit is reached (not converged: the plans that need more are marked, their
//! certificates do not cover them, and the results say so).

use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::super::{
    Experiment, Mode, ModeTube, Progress, StageTime, explain_infeasible, plan_input_bound_noted,
};
use super::{Certified, Learned, certify};
use crate::certify::{PlanBounds, TubeCertificate};
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::plan::{Plan, ProblemSettings, TubeProfile, TubeShape};

/// When the certify ⇄ plan iteration stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergenceRule {
    /// Rounds of certify-then-plan at most (default 3).
    pub max_rounds: usize,
    /// A round whose plans need `b` beyond the assumed `a` assumes `max(a, growth · b)` next
    /// (default 1.1: ten per cent of head room, so that the next plans, made with the slightly
    /// larger tube, fit).
    pub growth: f64,
}

impl Default for ConvergenceRule {
    fn default() -> Self {
        Self {
            max_rounds: 3,
            growth: 1.1,
        }
    }
}

/// How the iteration ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Convergence {
    /// Every certified plan stays within the bounds its certificate assumed.
    Converged {
        /// Rounds taken.
        rounds: usize,
    },
    /// The round limit was reached with a plan that needs more than was assumed.
    RoundLimit {
        /// Rounds taken.
        rounds: usize,
        /// What the last round's plans need.
        needed: Box<PlanBounds>,
        /// What the last certificates assumed.
        assumed: Box<PlanBounds>,
    },
}

impl Convergence {
    /// Whether the iteration converged.
    pub fn converged(&self) -> bool {
        matches!(self, Convergence::Converged { .. })
    }

    /// One line for terminals.
    pub fn describe(&self) -> String {
        match self {
            Convergence::Converged { rounds } => {
                format!("certify ⇄ plan converged in {rounds} round(s)")
            }
            Convergence::RoundLimit {
                rounds,
                needed,
                assumed,
            } => format!(
                "certify ⇄ plan did not converge in {rounds} rounds: the plans need \
                 ‖u_d‖ ≤ {:.4}{} but the certificates assume {:.4}{}; the modes beyond \
                 the assumed bounds are marked as not covered by their certificate",
                needed.input_norm,
                rate(needed),
                assumed.input_norm,
                rate(assumed)
            ),
        }
    }
}

/// `", ‖ẋ_d,I‖ ≤ r"` when the bounds assume a rate.
fn rate(b: &PlanBounds) -> String {
    b.input_rate
        .map_or_else(String::new, |r| format!(", ‖ẋ_d,I‖ ≤ {r:.4}"))
}

impl ConvergenceRule {
    /// The next round's assumption when the plans need `needed` (`None`: stop, converged or
    /// not, after `round` rounds).
    pub fn next(&self, round: usize, assumed: PlanBounds, needed: Option<PlanBounds>) -> Step {
        match needed {
            Some(b) if !b.within(&assumed) => {
                if round < self.max_rounds {
                    Step::Again(assumed.max(b.scaled(self.growth)))
                } else {
                    Step::Stop(Convergence::RoundLimit {
                        rounds: round,
                        needed: Box::new(b),
                        assumed: Box::new(assumed),
                    })
                }
            }
            _ => Step::Stop(Convergence::Converged { rounds: round }),
        }
    }
}

/// What the rule says after a round.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Certify again for these bounds.
    Again(PlanBounds),
    /// Stop.
    Stop(Convergence),
}

/// A mode planned with its model and tube.
#[derive(Debug)]
pub struct PlannedMode {
    /// The mode.
    pub mode: Mode,
    /// GP data points (0 for the modes without learning).
    pub data_size: usize,
    /// The model the mode plans and tracks with.
    pub model: LearnedModel,
    /// The tube the mode is monitored against.
    pub tube: ModeTube,
    /// The tube the plan was made with (mode `ccm` tracks the plan of `cl1`).
    pub plan_tube: ModeTube,
    /// The plan.
    pub plan: Plan,
}

/// The certified and planned experiment.
#[derive(Debug)]
pub struct Planned {
    /// The last round's certificates.
    pub certified: Certified,
    /// Every mode entry, in the order of `[experiment].modes` (one `cl1_gp` entry per batch).
    pub modes: Vec<PlannedMode>,
    /// How the iteration ended.
    pub convergence: Convergence,
}

/// The mode entries to plan: every mode, with `cl1_gp` once per batch size.
pub fn mode_entries(modes: &[Mode], sizes: &[usize]) -> Result<Vec<(Mode, usize)>> {
    let entries: Vec<(Mode, usize)> = modes
        .iter()
        .flat_map(|&m| match m {
            Mode::Cl1Gp => sizes.iter().map(|&n| (m, n)).collect::<Vec<_>>(),
            _ => vec![(m, 0)],
        })
        .collect();
    if entries.is_empty() {
        return Err(Error::setting(
            "experiment.modes",
            "mode `cl1_gp` needs a batch with N > 0 in [learning].batches",
        ));
    }
    Ok(entries)
}

/// Certifies and plans under `rule`, from the bounds of a nominal plan.
pub fn certify_and_plan(
    experiment: &Experiment,
    learned: &Learned,
    rule: ConvergenceRule,
    progress: &dyn Progress,
    timings: &mut Vec<StageTime>,
) -> Result<Planned> {
    let entries = mode_entries(&experiment.monte_carlo.modes, &learned.sizes())?;
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let inputs = learning_inputs(experiment);
    progress.begin("certify + plan", 2 * entries.len() as u64 + 1);
    let start = Instant::now();
    let mut certify_time = 0.0;
    let (mut assumed, unsolved) = plan_input_bound_noted(experiment, &nominal)?;
    let mut round = 0;
    let planned = loop {
        round += 1;
        let t = Instant::now();
        let certified = certify(experiment, learned, assumed.clone())
            .map_err(|e| explain_infeasible(e, unsolved.as_deref()))?;
        certify_time += t.elapsed().as_secs_f64();
        progress.advance();
        let modes = plan(experiment, learned, &certified, &entries, progress)?;
        let needed = modes
            .iter()
            .filter(|p| !p.mode.is_baseline() && p.plan.status.is_solved())
            .map(|p| PlanBounds::of(&p.plan.trajectory, &p.model, &inputs))
            .reduce(PlanBounds::max);
        match rule.next(round, assumed.clone(), needed) {
            Step::Again(next) => assumed = next,
            Step::Stop(convergence) => {
                break Planned {
                    certified,
                    modes,
                    convergence,
                };
            }
        }
    };
    let total = start.elapsed().as_secs_f64();
    timings.push(StageTime {
        name: "certify",
        seconds: certify_time,
    });
    timings.push(StageTime {
        name: "plan",
        seconds: total - certify_time,
    });
    progress.end();
    Ok(planned)
}

/// The state coordinates the GP sees (the plan bounds' `ẋ_d,I`).
pub(super) fn learning_inputs(experiment: &Experiment) -> Vec<usize> {
    experiment
        .learning
        .as_ref()
        .map_or_else(Vec::new, |l| l.inputs.clone())
}

/// Plans every mode entry with its own tube under `certified`.
pub fn plan(
    experiment: &Experiment,
    learned: &Learned,
    certified: &Certified,
    entries: &[(Mode, usize)],
    progress: &dyn Progress,
) -> Result<Vec<PlannedMode>> {
    let certificates = &certified.certificates;
    let (n_x, m_u) = (experiment.system.state_dim(), experiment.system.input_dim());
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let mut planned = Vec::with_capacity(entries.len());
    // With `tube = "decaying"`, each planned tube carries its decaying parts (the nominal
    // `√(ᾱ/α̲) r₀ e^{−λt}` per direction for `ccm_own_plan`), sampled over the certificates'
    // horizon and held after it.
    let decaying = experiment
        .planner
        .as_ref()
        .is_some_and(|p| p.tube_shape() == TubeShape::Decaying);
    let horizon = certificates.horizon();
    let decaying_of =
        |c: Option<&TubeCertificate>| decaying.then(|| certificates.decaying(c, horizon));
    // The plan of `cl1` (nominal model, prior certificate's tube), made once for `cl1` and
    // `ccm`.
    let mut cl1_plan: Option<Plan> = None;
    for &(mode, n) in entries {
        let (model, tube, plan_tube) = match mode {
            Mode::Ccm | Mode::Cl1 => {
                let plan_tube = ModeTube::certified(&certificates.prior, n_x)
                    .with_decaying(decaying_of(Some(&certificates.prior)));
                let tube = if mode == Mode::Ccm {
                    ModeTube::nominal(certificates, m_u)
                } else {
                    plan_tube.clone()
                };
                (nominal.clone(), tube, plan_tube)
            }
            Mode::CcmOwnPlan => {
                let tube = ModeTube::nominal(certificates, m_u).with_decaying(decaying_of(None));
                (nominal.clone(), tube.clone(), tube)
            }
            Mode::Cl1Gp => {
                let batch = learned.batch(n).ok_or_else(|| missing("batch", n))?;
                let cert = certificates
                    .for_data_size(n)
                    .ok_or_else(|| missing("certificate", n))?;
                let tube = ModeTube::certified(cert, n_x).with_decaying(decaying_of(Some(cert)));
                let model =
                    LearnedModel::with_mean(Arc::clone(&experiment.system), batch.gp.clone());
                (model, tube.clone(), tube)
            }
        };
        let plan = match (&cl1_plan, mode) {
            (Some(p), Mode::Ccm | Mode::Cl1) => p.clone(),
            _ => plan_mode(experiment, &model, &plan_tube)?,
        };
        if matches!(mode, Mode::Ccm | Mode::Cl1) {
            cl1_plan = Some(plan.clone());
        }
        progress.advance();
        planned.push(PlannedMode {
            mode,
            data_size: n,
            model,
            tube,
            plan_tube,
            plan,
        });
    }
    Ok(planned)
}

/// An internal inconsistency between the stages (a mode entry without its batch or
/// certificate), reported rather than assumed away.
fn missing(what: &str, n: usize) -> Error {
    Error::setting(
        "learning.batches",
        format!("no {what} for the mode entry cl1_gp with N = {n}"),
    )
}

/// The planner's problem settings (`[planner]` is required to plan).
fn planner_settings(experiment: &Experiment) -> Result<ProblemSettings> {
    let planner = experiment.planner.as_ref().ok_or_else(|| {
        Error::setting(
            "planner",
            "running an experiment needs a [planner] section to plan with",
        )
    })?;
    Ok(planner.problem_settings().cloned().unwrap_or_default())
}

/// Plans a mode (theory.md §8.3): obstacles cleared by the position tube, each state bound
/// tightened by its coordinate margin and each input bound by its channel's margin — the
/// constant `ρ_position`, `ρ_i`, or with decaying tubes `ρ_position(t)` and `ρ_i(t)` at each
/// knot's time, the input margins those of the uniform `ρ` either way. A tube that leaves no
/// admissible state or input is an infeasible plan (the run says so), not an error.
fn plan_mode(experiment: &Experiment, model: &LearnedModel, tube: &ModeTube) -> Result<Plan> {
    let settings = planner_settings(experiment)?;
    let Some(planner) = experiment.planner.as_ref() else {
        unreachable!("planner_settings checked the planner")
    };
    let problem = match experiment.planning_problem(model, tube.position_profile(), &settings) {
        Ok(p) => p,
        Err(why) => {
            // The tube does not fit the model's state bounds at all.
            let bare = experiment.planning_problem(model, TubeProfile::Constant(0.0), &settings)?;
            return Plan::infeasible(&bare, why.to_string());
        }
    };
    let margins = tube.margins();
    let problem = if margins.input.is_empty() {
        problem
    } else {
        match problem.clone().with_margins(&margins) {
            Ok(p) => p,
            Err(e) => return Plan::infeasible(&problem, e.to_string()),
        }
    };
    let Some(coordinates) = tube.coordinate_profiles() else {
        return planner.plan(&problem);
    };
    match problem.clone().with_state_margins(coordinates) {
        Ok(p) => planner.plan(&p),
        Err(e) => Plan::infeasible(&problem, e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(u: f64, x: f64) -> PlanBounds {
        PlanBounds {
            input_rate: Some(x),
            ..PlanBounds::input(u)
        }
    }

    #[test]
    fn plans_within_the_assumed_bounds_converge_at_once() {
        let rule = ConvergenceRule::default();
        let step = rule.next(1, bounds(2.0, 3.0), Some(bounds(1.0, 3.0)));
        assert_eq!(step, Step::Stop(Convergence::Converged { rounds: 1 }));
        // No certified plan at all (every certified mode unplanned): nothing to re-certify.
        assert_eq!(
            rule.next(2, bounds(2.0, 3.0), None),
            Step::Stop(Convergence::Converged { rounds: 2 })
        );
    }

    #[test]
    fn a_plan_beyond_the_bounds_raises_them_by_the_growth_factor() {
        let rule = ConvergenceRule::default();
        let Step::Again(next) = rule.next(1, bounds(2.0, 3.0), Some(bounds(4.0, 1.0))) else {
            panic!("expected another round");
        };
        assert!((next.input_norm - 4.4).abs() < 1e-12, "{next:?}");
        assert_eq!(next.input_rate, Some(3.0), "the bound already met is kept");
    }

    #[test]
    fn the_round_limit_stops_without_convergence_and_says_so() {
        let rule = ConvergenceRule {
            max_rounds: 2,
            growth: 1.1,
        };
        let step = rule.next(2, bounds(2.0, 3.0), Some(bounds(4.0, 1.0)));
        let Step::Stop(c) = step else {
            panic!("expected a stop")
        };
        assert!(!c.converged());
        assert!(
            c.describe().contains("did not converge in 2 rounds"),
            "{}",
            c.describe()
        );
    }

    #[test]
    fn cl1_gp_has_one_entry_per_batch_and_needs_one() {
        let e = mode_entries(&[Mode::Cl1, Mode::Cl1Gp], &[25, 100]).unwrap();
        assert_eq!(
            e,
            vec![(Mode::Cl1, 0), (Mode::Cl1Gp, 25), (Mode::Cl1Gp, 100)]
        );
        assert!(mode_entries(&[Mode::Cl1Gp], &[]).is_err());
    }
}
