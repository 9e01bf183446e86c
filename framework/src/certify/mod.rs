//! Certification (theory.md §6): the tube radius `ρ = ρ_r + ρ_a` the CL1-GP controller
//! guarantees, the conditions on the filter bandwidth `ω` and the adaptation rate `Γ` (or
//! sample period `T_s`), the decaying ultimate bound, and the [`TubeCertificate`].

mod certificate;
mod conditions;
mod constants;
mod design;
mod design_search;
mod directions;
mod experiment;
mod model_bounds;
mod pipeline;
mod plan_bounds;
mod provenance;

pub use certificate::{BOUND_FORMS, TubeCertificate};
pub use conditions::{
    Derived, LawParameters, derive, minimal_bandwidth, minimal_rate, ultimate_bound,
    zeta_adaptation, zeta_omega,
};
pub use constants::TubeConstants;
pub use design::{LawRequest, TubeRequest, TubeSolution, design, recertify};
pub use design_search::{
    Candidate, DesignSearch, DesignSpace, Feasible, TARGET_MARGINS, certify_candidate,
    plant_step_for, round_up, search_design, space_for, with_prior_constants,
};
pub use directions::{DirectionMethod, TubeDirections};
pub use experiment::{
    BoundSource, HBounds, MetricSuprema, ModelSuprema, constants_fn, gp_bounds,
    sampled_model_constants, tube_set,
};
pub use model_bounds::{DriftSuprema, drift_suprema};
pub use pipeline::{
    ExperimentCertificates, certify_experiment, constants_with_provenance, plan_input_bound,
    rigour_line, sampled_constants, sampled_labels,
};
pub use plan_bounds::{PlanBounds, RATE_GRID};
pub use provenance::{Method, Provenance};
