//! How the Monte Carlo runs are drawn and simulated: the modes, the number of runs, the
//! initial-error box and its draw, the plant step, the noise and the extra time.

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::Mode;

/// The Monte Carlo settings (a world file's `[experiment]`, checked).
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// Modes to run.
    pub modes: Vec<Mode>,
    /// Runs per mode.
    pub runs: usize,
    /// Half-widths of the initial-error box, per state coordinate.
    pub initial_error: DVector<f64>,
    /// How the errors are drawn from it.
    pub initial_error_draw: InitialErrorDraw,
}

/// How a Monte Carlo run draws its initial error `e = x₀ − x_d(0)` from the box of
/// half-widths `w` (`r₀ = ‖w‖` is what the certificate assumes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialErrorDraw {
    /// Uniform in the box.
    #[default]
    Uniform,
    /// A uniformly chosen vertex `±w` of the box: `‖e‖ = r₀`, the worst initial error the
    /// certificate covers.
    Vertices,
    /// Even runs uniform in the box, odd runs at a vertex.
    Mixed,
}

/// How every run is simulated (a world file's `[simulation]`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSettings {
    /// Plant RK4 step (s, default 0.001).
    #[serde(default = "default_plant_step")]
    pub plant_step: f64,
    /// Noise on the state the controller measures (default 0).
    #[serde(default)]
    pub measurement_noise_std: f64,
    /// Clamp inputs to the system's bounds (default true; saturation voids the guarantee).
    #[serde(default = "yes")]
    pub saturate_inputs: bool,
    /// Extra time simulated after the plan ends (s, default 1).
    #[serde(default = "one_second")]
    pub extra_time: f64,
}

fn default_plant_step() -> f64 {
    0.001
}
fn yes() -> bool {
    true
}
fn one_second() -> f64 {
    1.0
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self {
            plant_step: default_plant_step(),
            measurement_noise_std: 0.0,
            saturate_inputs: true,
            extra_time: one_second(),
        }
    }
}
