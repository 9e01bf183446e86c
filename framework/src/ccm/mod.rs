//! Control contraction metrics (theory.md §4): the dual metric `W(x) = Σ_k φ_k(x) W_k` and its
//! basis, SDP synthesis with Clarabel, verification on dense grids, Chebyshev-pseudospectral
//! geodesics, and the CCM tracking law on the learned model `f̄ = f + Bν`.
//!
//! | file | theory.md | what |
//! |---|---|---|
//! | `basis.rs` | §4.3–4.5 | `φ_k` and `∂φ_k/∂x` (constant, polynomial, car trig) |
//! | `basis_bounds.rs` | — | rigorous `sup_cell |φ_k − φ_k(c)|` (closed-form gradient bounds) |
//! | `metric_bounds.rs` | §4.2 | rigorous `w̲`, `w̄`, `sup W_ii`, `sup λ_max(PWPᵀ)`, `sup λ_max(bᵀMb)` (branch and bound) |
//! | `metric.rs`, `metric_file.rs` | §4.2 | `W`, `∂W/∂x`, `M = W⁻¹`, bounds, JSON |
//! | `analytic.rs` | §4.4 | the car's closed-form CCM (test oracle) |
//! | `synthesis.rs`, `synthesis_layout.rs`, `sdp_form.rs`, `sampling.rs`, `search.rs` | §4.3, §4.9 | sampled-state SDP (variables and C2 by how `B` varies, Clarabel rows), grids, outer search on `λ` |
//! | `preset.rs` | §4.3, §7 | default basis/box/settings per system, world-file metrics |
//! | `verify.rs` | §4.3 | worst C1 margin, eigenvalue bounds, Killing residual |
//! | `chebyshev.rs`, `geodesic.rs`, `geodesic_energy.rs`, `geodesic_bfgs.rs` | §4.6 | nodes, weights, energy, budgeted BFGS geodesic solver |
//! | `law.rs`, `controller.rs` | §4.7 | min-norm law, bounded QP, `Controller` |
//! | `feedback_bound.rs` | §4.8 | bounds on `‖k‖` (RobustMP formula, sampled) |

// Index loops mirror the equations; negated comparisons are deliberate (NaN fails them).
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod analytic;
mod basis;
mod basis_bounds;
mod chebyshev;
mod controller;
mod dense;
mod energy_bound;
mod feedback_bound;
mod feedback_gain;
mod geodesic;
mod geodesic_bfgs;
mod geodesic_energy;
mod law;
mod metric;
mod metric_bounds;
mod metric_file;
mod preset;
mod request;
mod rigorous_c1;
mod sampling;
mod sdp_form;
mod search;
mod synthesis;
mod synthesis_layout;
mod verify;

pub use analytic::analytic_car_metric;
pub use basis::Basis;
pub use basis_bounds::DEVIATION_MARGIN;
pub use chebyshev::{chebyshev_values, clenshaw_curtis};
pub use controller::CcmController;
pub use feedback_bound::{feedback_gain_bound, learned_jacobian, sampled_feedback_bound};
pub use feedback_gain::{
    DifferentialGain, FeedbackGain, differential_gain, killing_gain, rigorous_feedback_gain,
};
pub use geodesic::{
    DEFAULT_STEP_EVALUATIONS, GeodesicSettings, GeodesicSolver, GeodesicStats, GeodesicStatus,
    ProvenSet,
};
pub use law::{CcmLaw, QpStatus};
pub use metric::{Metric, MetricWorkspace};
pub use metric_bounds::{
    ROUNDING_MARGIN, RigorousBound, SEARCH, rigorous_alpha, sup_block_lambda_max, sup_diagonal,
    sup_m_quadratic, w_lower_bound, w_lower_bound_with, w_upper_bound, w_upper_bound_with,
};
pub use metric_file::{BoxJson, METRIC_FORMAT, MetricFile};
pub use preset::{PresetChoice, PresetSource, SynthesisPreset, metric_for_world};
pub use request::{BasisKind, MetricSource, SynthesisRequest};
pub use rigorous_c1::{RigorousC1, rigorous_c1};
pub use sampling::Grid;
pub use search::{LambdaTrial, eigen_extremes, search_lambda};
pub use synthesis::{Synthesis, SynthesisSettings, SynthesisStatus, synthesize};
pub use verify::{
    BoundStatus, RigorousWCheck, Verification, VerifySettings, rigorous_w_check, verify,
};
