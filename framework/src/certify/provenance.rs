//! How every constant of a certificate was obtained, and whether it is a proven bound.
//!
//! `certificate.json` writes each constant as `{"value", "method", "rigorous"}`; a certificate
//! is rigorous only when every constant is. A sampled maximum can only under-estimate a
//! supremum, so it is never called rigorous. "Rigorous" means no more than that every
//! constant of the continuous-time argument is proven (theory.md §0): the sampled-data terms
//! of the loop as it runs are not counted yet ([`super::UNCOUNTED`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// How a number was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Method {
    /// A closed form, exact (e.g. a constant `B`).
    Analytic,
    /// A setting the user gives and is responsible for (`r₀`, the prior bound, `ρ`).
    Given,
    /// The maximum over the plan's knots of a piecewise-constant quantity (exact).
    Plan,
    /// Branch and bound with rigorous cell bounds (Lipschitz constants, interval
    /// arithmetic).
    BranchAndBound,
    /// A grid with a rigorous Lipschitz modulus between its nodes.
    LipschitzGrid,
    /// The GP prior's closed-form standard deviations (no data).
    Prior,
    /// Derived from other constants by a valid inequality (rigorous when they all are).
    Derived,
    /// The maximum over the plan's knots of a quantity that varies between them.
    PlanKnots,
    /// The maximum over seeded random samples (with a safety factor where stated).
    Sampled,
    /// Samples refined by local ascent.
    SampledLocalAscent,
    /// Checked at sampled states only (the metric's contraction conditions).
    SampledVerification,
}

impl Method {
    /// Whether the number is a proven bound (given its inputs) of the constant the
    /// continuous-time argument needs.
    pub fn rigorous(self) -> bool {
        matches!(
            self,
            Method::Analytic
                | Method::Given
                | Method::Plan
                | Method::BranchAndBound
                | Method::LipschitzGrid
                | Method::Prior
                | Method::Derived
        )
    }

    /// The name written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Analytic => "analytic",
            Method::Given => "given",
            Method::Plan => "plan",
            Method::BranchAndBound => "branch_and_bound",
            Method::LipschitzGrid => "lipschitz_grid",
            Method::Prior => "prior",
            Method::Derived => "derived",
            Method::PlanKnots => "plan_knots",
            Method::Sampled => "sampled",
            Method::SampledLocalAscent => "sampled_local_ascent",
            Method::SampledVerification => "sampled_verification",
        }
    }
}

/// The method of every constant, by its field name in [`super::TubeConstants`]. A constant
/// derived from others is rigorous only when they all are: its entry is [`Method::Derived`]
/// when they are, and the weakest of theirs otherwise.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance(pub BTreeMap<String, Method>);

impl Provenance {
    /// Records `name`'s method.
    pub fn set(&mut self, name: &str, method: Method) {
        self.0.insert(name.to_string(), method);
    }

    /// `name`'s method (`Sampled` if unrecorded: never claim what was not shown).
    pub fn get(&self, name: &str) -> Method {
        self.0.get(name).copied().unwrap_or(Method::Sampled)
    }

    /// Records a constant derived from `inputs`: [`Method::Derived`] if every input is
    /// rigorous, else the first non-rigorous input's method.
    pub fn derive(&mut self, name: &str, inputs: &[Method]) {
        let m = inputs
            .iter()
            .copied()
            .find(|m| !m.rigorous())
            .unwrap_or(Method::Derived);
        self.set(name, m);
    }

    /// Whether every recorded constant is rigorous.
    pub fn rigorous(&self) -> bool {
        self.0.values().all(|m| m.rigorous())
    }

    /// The constants that are not rigorous, with their methods.
    pub fn not_rigorous(&self) -> Vec<(String, Method)> {
        self.0
            .iter()
            .filter(|(_, m)| !m.rigorous())
            .map(|(k, m)| (k.clone(), *m))
            .collect()
    }
}
