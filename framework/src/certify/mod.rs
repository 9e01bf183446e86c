//! Certification (theory.md §6): the tube radius `ρ = ρ_r + ρ_a` the CL1-GP controller
//! guarantees, the conditions on the filter bandwidth `ω` and the adaptation rate `Γ` (or
//! sample period `T_s`), the decaying ultimate bound, and the [`TubeCertificate`].
//!
//! The guarantee (theory.md §0) covers the sampled-data loop as it runs for the
//! piecewise-constant law (§6.8, [`SAMPLED_DATA_TERMS`] counted) and the continuous-time loop
//! for the projection law; a certificate is "rigorous" when every constant of its argument is
//! proven, steps not yet proven excepted ([`UNCOUNTED`]); its probability is over the GP
//! model of `h` ([`PROBABILITY`]).

mod certificate;
mod conditions;
mod constants;
mod decaying;
mod design;
mod directions;
mod experiment;
mod hold_constants;
mod model_bounds;
mod pinv_rate;
mod plan_bounds;
mod provenance;
mod rigour;
mod sampled_data;
mod targets;

pub use certificate::{BOUND_FORMS, TubeCertificate};
pub use conditions::{
    Derived, LawParameters, decaying_coefficients, derive, filter_factors, minimal_bandwidth,
    minimal_rate, ultimate_bound, with_filter, zeta_adaptation, zeta_omega,
};
pub use constants::TubeConstants;
pub use decaying::{
    CHORD_TOLERANCE, CLOSED_FORM, DecayingCoefficients, DecayingTube, INTERPOLATION, MAX_INTERVALS,
    MIN_INTERVALS, ROUNDING_MARGIN, chord_excess_bound, sample_times, sample_values,
};
pub use design::{LawRequest, TubeRequest, TubeSolution, design, recertify};
pub use directions::{DirectionMethod, TubeDirections};
pub use experiment::{
    BoundSource, HBounds, MetricSuprema, ModelSuprema, constants_fn, gp_bounds, pinv_rate_bound,
    sampled_model_constants, tube_set,
};
pub use model_bounds::{DriftSuprema, drift_suprema};
pub use pinv_rate::{actuated_dependencies, pinv_derivative_along};
pub use plan_bounds::{PlanBounds, RATE_GRID};
pub use provenance::{Method, Provenance};
pub use rigour::{
    PROBABILITY, RIGOROUS_MEANS, SAMPLED_DATA_TERMS, UNCOUNTED, constants_with_provenance, covers,
    rigour_line, rigour_lines, sampled_constants, sampled_labels, scope_fields, uncounted,
};
pub use sampled_data::{
    SampledDataTerms, estimation_error, filter_lag, filter_transient, hold_factor, law_factors,
};
pub use targets::{CertificateTargets, Suprema};
