//! The tube of one mode: the Euclidean `ρ` of the paper, the position tube the planner clears
//! obstacles by, a margin per state coordinate the planner tightens the state bounds by, and
//! the input margins it tightens the actuator limits by (certified modes only).

use serde::{Deserialize, Serialize};

use super::ExperimentCertificates;
use crate::certify::TubeCertificate;
use crate::plan::TubeMargins;

/// What a mode plans with and is watched against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeTube {
    /// `ρ`: `‖x − x_d‖ ≤ ρ`.
    pub rho: f64,
    /// `ρ_position ≤ ρ`: `‖P(x − x_d)‖ ≤ ρ_position` over the position coordinates.
    pub rho_position: f64,
    /// `ρ_i ≤ ρ`: `|x_i − x_d,i| ≤ ρ_i`.
    pub rho_coordinates: Vec<f64>,
    /// Per input channel, the share of the actuator range kept for `u_fb + u_a`.
    pub input_margins: Vec<f64>,
    /// Whether the tube is certified (it is not for `ccm`, which ignores the uncertainty).
    pub certified: bool,
}

impl ModeTube {
    /// The tube of a certificate.
    pub fn certified(c: &TubeCertificate, state_dim: usize) -> Self {
        let rho_coordinates = if c.rho_coordinates.is_empty() {
            vec![c.rho; state_dim]
        } else {
            c.rho_coordinates.clone()
        };
        Self {
            rho: c.rho,
            rho_position: c.rho_position,
            rho_coordinates,
            input_margins: c.input_margins.clone(),
            certified: true,
        }
    }

    /// Mode `ccm`'s nominal tube `√(ᾱ/α̲) r₀` and its per-direction parts, with no input
    /// margins (it assumes no uncertainty and is not certified).
    pub fn nominal(c: &ExperimentCertificates, input_dim: usize) -> Self {
        Self {
            rho: c.nominal_rho,
            rho_position: c.nominal_rho_position,
            rho_coordinates: c.nominal_rho_coordinates.clone(),
            input_margins: vec![0.0; input_dim],
            certified: false,
        }
    }

    /// The planner's margins.
    pub fn margins(&self) -> TubeMargins {
        TubeMargins {
            state: self.rho_coordinates.clone(),
            input: self.input_margins.clone(),
        }
    }
}
