//! The tracking modes an experiment compares (seed Fig. 4).

use serde::{Deserialize, Serialize};

/// The tracking modes the experiments compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// CCM law on the nominal model, no adaptation, tracking the plan of mode `cl1` (the
    /// paper's Figs. 4a and 4b differ only in the controller).
    Ccm,
    /// CCM law on the nominal model, no adaptation, tracking its own plan, made with the
    /// nominal CCM tube `√(ᾱ/α̲) r₀` (it assumes no uncertainty).
    CcmOwnPlan,
    /// CCM + L1 with prior-only bounds.
    Cl1,
    /// Learned mean in planner and controller, L1 with the GP bounds.
    Cl1Gp,
}

impl Mode {
    /// The mode's name as written in files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Mode::Ccm => "ccm",
            Mode::CcmOwnPlan => "ccm_own_plan",
            Mode::Cl1 => "cl1",
            Mode::Cl1Gp => "cl1_gp",
        }
    }

    /// Every mode, in the order the experiments report them.
    pub const ALL: [Mode; 4] = [Mode::Ccm, Mode::CcmOwnPlan, Mode::Cl1, Mode::Cl1Gp];

    /// The mode named `name` (as written in files), if any.
    pub fn from_name(name: &str) -> Option<Mode> {
        Self::ALL.into_iter().find(|m| m.as_str() == name)
    }

    /// Whether the mode runs the CCM law alone (no certificate).
    pub fn is_baseline(&self) -> bool {
        matches!(self, Mode::Ccm | Mode::CcmOwnPlan)
    }
}
