//! The built-in planners as world-file components: `[planner] type = "altro"` and
//! `type = "bit_star"`, each the problem settings and the planner's own options.

use serde::{Deserialize, Serialize};

use super::PlannerSpec;
use crate::error::Result;
use crate::plan::altro::{AltroPlanner, AltroSettings};
use crate::plan::bit_star::{BitStarPlanner, BitStarSettings};
use crate::plan::{Planner, ProblemSettings};

/// `[planner] type = "altro"`: the problem settings and the solver's options.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AltroSpec {
    /// Fixed duration of the plan (s).
    pub horizon: f64,
    /// Knot spacing (s).
    pub time_step: f64,
    /// Wall-clock budget (s, default 5).
    #[serde(default = "default_altro_budget")]
    pub time_budget: f64,
    /// Tube radius until a certificate gives one (m, default 0.25).
    #[serde(default = "default_tube")]
    pub tube_radius: f64,
    /// Solver options (Altro.jl defaults).
    #[serde(default)]
    pub solver: AltroSettings,
}

fn default_altro_budget() -> f64 {
    5.0
}

fn default_tube() -> f64 {
    0.25
}

#[typetag::serde(name = "altro")]
impl PlannerSpec for AltroSpec {
    fn build(&self) -> Result<Box<dyn Planner>> {
        let planner = AltroPlanner::new(self.solver.clone())
            .map_err(|e| prefix("solver", e))?
            .with_problem_settings(ProblemSettings {
                horizon: self.horizon,
                time_step: self.time_step,
                time_budget: self.time_budget,
                tube_radius: self.tube_radius,
            })?;
        Ok(Box::new(planner))
    }
}

/// `[planner] type = "bit_star"`: the problem settings and BIT*'s options.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BitStarSpec {
    /// Knot spacing of the steered edges (s).
    pub time_step: f64,
    /// Wall-clock budget (s, default 30).
    #[serde(default = "default_bit_star_budget")]
    pub time_budget: f64,
    /// Tube radius until a certificate gives one (m, default 0.25).
    #[serde(default = "default_tube")]
    pub tube_radius: f64,
    /// BIT*'s options.
    #[serde(default)]
    pub search: BitStarSettings,
}

fn default_bit_star_budget() -> f64 {
    30.0
}

#[typetag::serde(name = "bit_star")]
impl PlannerSpec for BitStarSpec {
    fn build(&self) -> Result<Box<dyn Planner>> {
        let planner = BitStarPlanner::new(self.search.clone())
            .map_err(|e| prefix("search", e))?
            .with_problem_settings(ProblemSettings {
                // BIT* has no fixed horizon (each edge has its own duration); the field is
                // filled with the budget so that the settings validate, and is not used.
                horizon: self.time_budget.max(self.time_step),
                time_step: self.time_step,
                time_budget: self.time_budget,
                tube_radius: self.tube_radius,
            })?;
        Ok(Box::new(planner))
    }
}

/// An [`crate::Error::InvalidSetting`] re-anchored under `section`.
fn prefix(section: &str, e: crate::Error) -> crate::Error {
    match e {
        crate::Error::InvalidSetting { name, reason } => {
            crate::Error::setting(format!("{section}.{name}"), reason)
        }
        other => other,
    }
}
