//! The learned model `f̄ = f + Bν` (theory.md §1.2): the known system plus the learned mean
//! `ν(x)` of the matched uncertainty. The planner plans with it and the controller's CCM law
//! uses it; neither ever sees the true `h`.

use std::fmt::Debug;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::system::ControlAffineSystem;

/// A learned estimate `ν(x) ∈ ℝᵐ` of the matched uncertainty, with its Jacobian (the GP
/// posterior mean, or a user's model).
pub trait MatchedMean: Send + Sync + Debug {
    /// State dimension `n` of the argument.
    fn state_dim(&self) -> usize;
    /// Output dimension `m`.
    fn input_dim(&self) -> usize;
    /// Writes `ν(x)` into `out`.
    fn mean(&self, x: &DVector<f64>, out: &mut DVector<f64>);
    /// Writes `∂ν/∂x (x)` (`m × n`) into `out`.
    fn mean_jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>);
}

/// `ẋ = f̄(x) + B(x)u` with `f̄ = f + Bν`; with no mean it is the nominal model `f + Bu`.
#[derive(Debug, Clone)]
pub struct LearnedModel {
    system: Arc<dyn ControlAffineSystem>,
    mean: Option<Arc<dyn MatchedMean>>,
}

impl LearnedModel {
    /// The nominal model (no learned term).
    pub fn nominal(system: Arc<dyn ControlAffineSystem>) -> Self {
        Self { system, mean: None }
    }

    /// The model with a learned mean `ν`.
    pub fn with_mean(system: Arc<dyn ControlAffineSystem>, mean: Arc<dyn MatchedMean>) -> Self {
        Self {
            system,
            mean: Some(mean),
        }
    }

    /// The underlying known system.
    pub fn system(&self) -> &Arc<dyn ControlAffineSystem> {
        &self.system
    }

    /// The learned mean, if any.
    pub fn mean(&self) -> Option<&Arc<dyn MatchedMean>> {
        self.mean.as_ref()
    }

    /// `ẋ = f(x) + B(x)(u + ν(x))`, written into `out`; `b` and `nu` are caller workspaces
    /// (`n × m` and `m`) so the call does not allocate.
    pub fn dynamics(
        &self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        b: &mut DMatrix<f64>,
        nu: &mut DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        self.system.f(x, out);
        self.system.b(x, b);
        match &self.mean {
            Some(mean) => {
                mean.mean(x, nu);
                *nu += u;
            }
            None => nu.copy_from(u),
        }
        out.gemv(1.0, b, nu, 1.0);
    }
}
