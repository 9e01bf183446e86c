//! What the framework knows about a system's input matrix `B(x)` and its derivatives
//! (theory.md §1.6): whether `B` is constant — declared by the system or established on
//! samples — and whether `∂f/∂x`, `∂B/∂x` are analytic or central differences.
//!
//! Nothing optional is required: a system that offers no [`crate::AnalyticJacobians`] gets
//! central differences ([`ControlAffineSystem::df_dx`], [`ControlAffineSystem::db_dx`]), and
//! one that does not declare `B` constant has it tested: `B(x)` at [`CONSTANCY_SAMPLES`]
//! seeded states of the set (uniform in finite ranges, in `±10` in unbounded ones, plus the
//! centre) must agree with `B` at the first of them to [`CONSTANCY_TOLERANCE`]
//! `· (1 + max|B|)` entrywise. That establishes constancy on samples, not between them, and
//! the provenance says so ([`Constancy::Sampled`]).

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::numerics::Bounds;
use crate::system::ControlAffineSystem;

/// Seeded states (besides the centre) at which an undeclared `B` is compared.
pub const CONSTANCY_SAMPLES: usize = 64;
/// Entrywise tolerance of the comparison, relative to `1 + max|B|`.
pub const CONSTANCY_TOLERANCE: f64 = 1e-12;
/// Seed of the constancy samples.
const CONSTANCY_SEED: u64 = 0x000b_c0de;

/// How `B` was found to be constant, or that it is not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Constancy {
    /// [`crate::AnalyticJacobians::input_matrix_is_constant`] returns true.
    Declared,
    /// `B` agreed at every sample (see the module documentation): constant on samples.
    Sampled,
    /// `B` differs between two samples (or the system says `∂B/∂x ≠ 0` and the samples
    /// confirm it): state-dependent.
    StateDependent,
}

impl Constancy {
    /// Whether `B` is treated as constant.
    pub fn is_constant(self) -> bool {
        self != Constancy::StateDependent
    }

    /// Whether the constancy rests on the system's declaration (so a single evaluation of
    /// `B` is exact).
    pub fn is_declared(self) -> bool {
        self == Constancy::Declared
    }
}

/// Whether `system`'s `B` is constant on `set`: declared, or compared at seeded samples.
pub fn input_matrix_constancy(system: &dyn ControlAffineSystem, set: &Bounds) -> Constancy {
    if system
        .analytic_jacobians()
        .is_some_and(|j| j.input_matrix_is_constant())
    {
        return Constancy::Declared;
    }
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut rng = StdRng::seed_from_u64(CONSTANCY_SEED);
    let mut x = DVector::from_fn(n, |i, _| centre(set, i));
    let mut b0 = DMatrix::zeros(n, m);
    system.b(&x, &mut b0);
    let tol = CONSTANCY_TOLERANCE * (1.0 + b0.amax());
    let mut b = DMatrix::zeros(n, m);
    for _ in 0..CONSTANCY_SAMPLES {
        for i in 0..n {
            let (lo, hi) = finite_range(set, i);
            x[i] = if hi > lo {
                rng.random_range(lo..=hi)
            } else {
                lo
            };
        }
        system.b(&x, &mut b);
        if (&b - &b0).amax() > tol {
            return Constancy::StateDependent;
        }
    }
    Constancy::Sampled
}

/// The range sampled in coordinate `i`: the set's, with infinite ends at `±10`.
fn finite_range(set: &Bounds, i: usize) -> (f64, f64) {
    let lo = if set.lower[i].is_finite() {
        set.lower[i]
    } else {
        -10.0f64.min(set.upper[i])
    };
    let hi = if set.upper[i].is_finite() {
        set.upper[i]
    } else {
        10.0f64.max(lo)
    };
    (lo, hi.max(lo))
}

fn centre(set: &Bounds, i: usize) -> f64 {
    let (lo, hi) = finite_range(set, i);
    0.5 * (lo + hi)
}

/// The note to report once when `system` offers no analytic Jacobians (`None` when it does).
pub fn finite_difference_note(system: &dyn ControlAffineSystem) -> Option<String> {
    system.analytic_jacobians().is_none().then(|| {
        format!(
            "`{}` offers no analytic Jacobians (ControlAffineSystem::analytic_jacobians): \
             ∂f/∂x and ∂B/∂x are central differences",
            system.name()
        )
    })
}

/// The note to report once when constancy of `B` was established on samples.
pub fn sampled_constancy_note(system: &dyn ControlAffineSystem) -> String {
    format!(
        "`{}` does not declare B constant (AnalyticJacobians::input_matrix_is_constant); B \
         agreed at {} seeded states to {:e} relative, so it is treated as constant (on \
         samples)",
        system.name(),
        CONSTANCY_SAMPLES + 1,
        CONSTANCY_TOLERANCE
    )
}
