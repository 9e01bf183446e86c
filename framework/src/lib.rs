//! # cl1 — contraction-theory L1-adaptive control with Gaussian-process learning
//!
//! The library behind the `cl1` tool: control-affine models `ẋ = f(x) + B(x)(u + h(x))`
//! whose matched uncertainty `h` is learned by Gaussian processes, tracked by a
//! control-contraction-metric law with an L1 adaptive augmentation inside a certified tube,
//! and planned around obstacles with the learned mean model (see `docs/theory.md` for every
//! equation and its derivation).
//!
//! Extension points are object-safe traits: [`ControlAffineSystem`], [`Uncertainty`],
//! [`Kernel`], [`Planner`] and [`Filter`]. World files choose implementations by `type`;
//! [`plugin`] loads more of them from libraries at run time.
//!
//! Contraction metrics (synthesis, verification, geodesics, the CCM law) live in [`ccm`].
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod ard;
pub mod ccm;
pub mod certify;
pub mod error;
pub mod experiment;
pub mod gp;
pub mod input_error;
pub mod input_matrix;
pub mod interrupt;
pub mod io;
pub mod kernel;
pub mod l1;
pub mod learned;
pub mod limits;
pub mod numerics;
pub mod pacer;
pub mod plan;
pub mod plugin;
pub mod reference_flow;
pub mod report;
pub mod sim;
pub mod spec;
pub mod system;
pub mod trajectory;
pub mod world;

/// nalgebra, at the exact version cl1 is built against (its types cross the plugin
/// boundary; [`plugin::DEPENDENCY_VERSIONS`]): a plugin writes `cl1::nalgebra::DVector`
/// and needs no nalgebra dependency of its own.
pub use nalgebra;
/// serde, for a plugin's parameter structs (`#[derive(cl1::serde::Deserialize)]` with
/// `#[serde(crate = "cl1::serde")]`; [`plugin::parse_params`] reads them).
pub use serde;

pub use ccm::{CcmController, CcmLaw, GeodesicSolver, Metric};
pub use error::{Error, Result};
pub use kernel::{Kernel, KernelLipschitz, SquaredExponential};
pub use l1::{Filter, FilterNorms, FirstOrderLowPass};
pub use learned::{LearnedModel, MatchedMean};
pub use numerics::Bounds;
pub use plan::{GoalRegion, Plan, PlanStatus, Planner, PlanningProblem, TubeProfile};
pub use system::{AnalyticJacobians, ControlAffineSystem, DriftBounds, Uncertainty};
pub use trajectory::Trajectory;
pub use world::{Region, Shape, World};
