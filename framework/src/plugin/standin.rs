//! Stand-ins for the components of a plugin library that was *not opened* because it is not
//! trusted, so that `cl1 check` can validate everything else of a world file (issue #20).
//!
//! Validation only asks a component for what a stand-in can answer exactly: its dimensions
//! (a stand-in uncertainty takes the system's, a stand-in kernel the inputs'), and for a
//! planner its optional problem settings (a stand-in has none, so the planner's own
//! `tube_radius` is left unchecked). A stand-in *system* cannot know its plugin's model; it
//! is built from the world file (see [`StandInShape`]) so that every check against the
//! system passes, and `cl1 check` lists those checks as not validated. Stand-ins exist only
//! inside `Experiment::inspect` (the world-file layer), which never returns an experiment holding
//! one: none of their methods is ever used for a computation.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Point2};

use crate::error::{Error, Result};
use crate::kernel::{Kernel, KernelLipschitz};
use crate::l1::{Filter, FilterNorms};
use crate::numerics::Bounds;
use crate::plan::{Plan, Planner, PlanningProblem};
use crate::system::{ControlAffineSystem, Uncertainty};

/// What a stand-in system answers, taken from the world file itself.
#[derive(Debug, Clone, PartialEq)]
pub struct StandInShape {
    /// How messages name it (`inverted_pendulum (plugin `pendulum`, not opened)`).
    pub label: String,
    /// `n`: the length of `world.start`.
    pub state_dim: usize,
    /// `m`: the length of a `learning.directions` row, else 1.
    pub input_dim: usize,
    /// The state names: the keys of `experiment.initial_error` (other than `position`),
    /// then `x<i>` up to `n`.
    pub state_names: Vec<String>,
    /// The position of every state: a point inside the bounds and outside every obstacle.
    pub free_point: Point2<f64>,
}

/// The refusal of a stand-in asked to compute.
fn not_opened(label: &str) -> Error {
    Error::setting(
        "plugin",
        format!("{label}: the plugin library was not opened (not trusted)"),
    )
}

#[derive(Debug)]
pub(crate) struct StandInSystem(pub(crate) StandInShape);

impl ControlAffineSystem for StandInSystem {
    fn name(&self) -> &str {
        &self.0.label
    }
    fn state_dim(&self) -> usize {
        self.0.state_dim
    }
    fn input_dim(&self) -> usize {
        self.0.input_dim
    }
    fn f(&self, _x: &DVector<f64>, out: &mut DVector<f64>) {
        out.fill(0.0);
    }
    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
    }
    fn state_bounds(&self) -> Bounds {
        Bounds::unbounded(self.0.state_dim)
    }
    fn input_bounds(&self) -> Bounds {
        Bounds::unbounded(self.0.input_dim)
    }
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1.min(self.0.state_dim.saturating_sub(1))]
    }
    fn state_names(&self) -> Vec<String> {
        self.0.state_names.clone()
    }
    fn vehicle_radius(&self) -> f64 {
        0.0
    }
    fn position(&self, _x: &DVector<f64>) -> Point2<f64> {
        self.0.free_point
    }
}

#[derive(Debug)]
pub(crate) struct StandInUncertainty {
    pub(crate) label: String,
    pub(crate) state_dim: usize,
    pub(crate) input_dim: usize,
}

impl StandInUncertainty {
    /// A stand-in with the dimensions of `system`.
    pub(crate) fn for_system(label: String, system: &dyn ControlAffineSystem) -> Arc<Self> {
        Arc::new(Self {
            label,
            state_dim: system.state_dim(),
            input_dim: system.input_dim(),
        })
    }
}

impl Uncertainty for StandInUncertainty {
    fn name(&self) -> &str {
        &self.label
    }
    fn state_dim(&self) -> usize {
        self.state_dim
    }
    fn input_dim(&self) -> usize {
        self.input_dim
    }
    fn h(&self, _x: &DVector<f64>, out: &mut DVector<f64>) {
        out.fill(0.0);
    }
}

#[derive(Debug, Clone)]
pub(crate) struct StandInKernel {
    pub(crate) label: String,
    pub(crate) input_dim: usize,
}

impl Kernel for StandInKernel {
    fn name(&self) -> &str {
        &self.label
    }
    fn input_dim(&self) -> usize {
        self.input_dim
    }
    fn value(&self, _x: &[f64], _y: &[f64]) -> f64 {
        0.0
    }
    fn gradient(&self, _x: &[f64], _y: &[f64], out: &mut [f64]) {
        out.fill(0.0);
    }
    fn hessian(&self, _x: &[f64], _y: &[f64], out: &mut DMatrix<f64>) {
        out.fill(0.0);
    }
    fn cross_hessian(&self, _x: &[f64], _y: &[f64], out: &mut DMatrix<f64>) {
        out.fill(0.0);
    }
    fn prior_variance(&self) -> f64 {
        0.0
    }
    fn log_hyperparameters(&self) -> DVector<f64> {
        DVector::zeros(0)
    }
    fn set_log_hyperparameters(&mut self, _theta: &DVector<f64>) -> Result<()> {
        Err(not_opened(&self.label))
    }
    fn hyperparameter_gradient(&self, _x: &[f64], _y: &[f64], out: &mut [f64]) {
        out.fill(0.0);
    }
    fn lipschitz(&self, _domain: &Bounds) -> KernelLipschitz {
        KernelLipschitz {
            value: 0.0,
            gradient: 0.0,
        }
    }
    fn box_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}

#[derive(Debug)]
pub(crate) struct StandInPlanner {
    pub(crate) label: String,
}

impl Planner for StandInPlanner {
    fn name(&self) -> &str {
        &self.label
    }
    fn plan(&self, _problem: &PlanningProblem<'_>) -> Result<Plan> {
        Err(not_opened(&self.label))
    }
}

#[derive(Debug, Clone)]
pub(crate) struct StandInFilter {
    pub(crate) label: String,
}

impl Filter for StandInFilter {
    fn name(&self) -> &str {
        &self.label
    }
    fn reset(&mut self, _channels: usize) {}
    fn step(&mut self, _input: &DVector<f64>, _dt: f64, output: &mut DVector<f64>) {
        output.fill(0.0);
    }
    fn bandwidth(&self) -> f64 {
        0.0
    }
    fn norms(&self) -> FilterNorms {
        FilterNorms {
            c: 0.0,
            one_minus_c_over_s: 0.0,
            s_c: 0.0,
        }
    }
    fn box_clone(&self) -> Box<dyn Filter> {
        Box::new(self.clone())
    }
}
