//! The L1 augmentation's settings: the adaptation law, the predictor pole, the adaptation
//! rate and the filter, at a control rate (theory.md §5).

use serde::{Deserialize, Serialize};

use super::Filter;

/// The adaptation law (theory.md §5.2, §5.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdaptationLaw {
    /// Projection-based law with rate `Γ`.
    Projection,
    /// Piecewise-constant law with `T_s` = the control period.
    PiecewiseConstant,
}

/// The tracking controller's settings (a world file's `[controller]`, checked).
#[derive(Debug)]
pub struct ControllerSettings {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Control period `T_s = 1/rate` (s), an integer multiple of the plant step.
    pub control_period: f64,
    /// The adaptation law.
    pub law: AdaptationLaw,
    /// Predictor pole `a_s` (`A_m = −a_s I`).
    pub a_s: f64,
    /// Adaptation rate `Γ` (projection law).
    pub adaptation_rate: Option<f64>,
    /// The low-pass filter.
    pub filter: Box<dyn Filter>,
}
