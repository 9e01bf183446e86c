//! An experiment as plain library values: the robot, the truth, the world, the metric's
//! source, the learning, controller and certificate settings, the planner and the Monte Carlo
//! settings. A world file is read into one (`cl1::spec`), or it is built in code
//! ([`Experiment::new`], `examples/forest_in_code.rs`); nothing in here knows about files.

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{DVector, Point2};

use super::{Mode, MonteCarlo, SimulationSettings};
use crate::ccm::MetricSource;
use crate::certify::CertificateTargets;
use crate::error::Result;
use crate::gp::LearningSettings;
use crate::l1::ControllerSettings;
use crate::learned::LearnedModel;
use crate::limits::Limits;
use crate::plan::{GoalRegion, Planner, PlanningProblem, ProblemSettings, TubeProfile};
use crate::system::{ControlAffineSystem, Uncertainty};
use crate::world::World;

/// An experiment, ready to run.
#[derive(Debug)]
pub struct Experiment {
    /// Experiment name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Where it came from: the world file, or a name for an experiment built in code.
    pub file: PathBuf,
    /// SHA-256 of the world file's bytes (hex); empty for an experiment built in code.
    pub file_hash: String,
    /// Master seed.
    pub seed: u64,
    /// The robot model.
    pub system: Arc<dyn ControlAffineSystem>,
    /// The simulator's true uncertainty.
    pub truth: Option<Arc<dyn Uncertainty>>,
    /// Obstacles and bounds.
    pub world: World,
    /// `x_d(0)`.
    pub start: DVector<f64>,
    /// The goal region.
    pub goal: GoalRegion,
    /// The metric's source.
    pub metric: Option<MetricSource>,
    /// Learning settings.
    pub learning: Option<LearningSettings>,
    /// Controller settings.
    pub controller: Option<ControllerSettings>,
    /// The certificate's targets.
    pub certificate: CertificateTargets,
    /// The planner.
    pub planner: Option<Box<dyn Planner>>,
    /// Plant integration settings.
    pub simulation: SimulationSettings,
    /// Monte Carlo settings.
    pub monte_carlo: MonteCarlo,
    /// The work ceilings (a world file's `[limits]`, else the defaults).
    pub limits: Limits,
}

impl Experiment {
    /// An experiment of `system` in `world` from `start` to `goal`, named `name`, with every
    /// setting at the world file's default and no metric, learning, controller, truth or
    /// planner yet: set those fields before running it.
    pub fn new(
        name: impl Into<String>,
        system: Arc<dyn ControlAffineSystem>,
        world: World,
        start: DVector<f64>,
        goal: GoalRegion,
    ) -> Self {
        let name = name.into();
        let n = system.state_dim();
        Self {
            file: PathBuf::from(format!("<{name}: built in code>")),
            name,
            description: String::new(),
            file_hash: String::new(),
            seed: 0,
            system,
            truth: None,
            world,
            start,
            goal,
            metric: None,
            learning: None,
            controller: None,
            certificate: CertificateTargets::default(),
            planner: None,
            simulation: SimulationSettings::default(),
            monte_carlo: MonteCarlo {
                modes: Mode::ALL.to_vec(),
                runs: 10,
                initial_error: DVector::zeros(n),
                initial_error_draw: Default::default(),
            },
            limits: Limits::default(),
        }
    }

    /// The planning problem of this experiment's world, start, goal and seed for `model` and
    /// `tube` ([`PlanningProblem::new`]).
    pub fn planning_problem<'a>(
        &'a self,
        model: &'a LearnedModel,
        tube: TubeProfile,
        settings: &ProblemSettings,
    ) -> Result<PlanningProblem<'a>> {
        PlanningProblem::new(
            model,
            &self.world,
            self.start.clone(),
            self.goal,
            tube,
            settings,
            self.seed,
        )
    }

    /// The start position.
    pub fn start_position(&self) -> Point2<f64> {
        self.system.position(&self.start)
    }
}
