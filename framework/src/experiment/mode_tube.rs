//! The tube of one mode: the Euclidean `ρ` of the paper, the position tube the planner clears
//! obstacles by, a margin per state coordinate the planner tightens the state bounds by, and
//! the input margins it tightens the actuator limits by (certified modes only). With
//! `[planner] tube = "decaying"` the position tube and the coordinate margins the planner
//! uses are the decaying `ρ_position(t) = κ_P min(δ̂(t), ρ)` and `ρ_i(t) = κ_i min(δ̂(t), ρ)`
//! (theory.md §6.3, §8.3); the input margins stay those of the uniform `ρ`.

use serde::{Deserialize, Serialize};

use super::ExperimentCertificates;
use crate::certify::{DecayingTube, TubeCertificate};
use crate::plan::{TubeMargins, TubeProfile};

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
    /// The decaying tubes the mode plans with (`[planner] tube = "decaying"`), sampled over
    /// the certificates' horizon; `None`: it plans with the uniform ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decaying: Option<DecayingTube>,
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
            decaying: None,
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
            decaying: None,
        }
    }

    /// The same tube, planned with its decaying parts `decaying` (`None`: the uniform ones).
    #[must_use = "a builder returns the changed value"]
    pub fn with_decaying(mut self, decaying: Option<DecayingTube>) -> Self {
        self.decaying = decaying;
        self
    }

    /// The planner's margins: the uniform `ρ_i` and the input margins.
    pub fn margins(&self) -> TubeMargins {
        TubeMargins {
            state: self.rho_coordinates.clone(),
            input: self.input_margins.clone(),
        }
    }

    /// The position tube the planner clears obstacles by: `ρ_position(t)` capped by
    /// `ρ_position` when decaying, else the constant `ρ_position`.
    pub fn position_profile(&self) -> TubeProfile {
        match &self.decaying {
            Some(d) => d.position_profile(),
            None => TubeProfile::Constant(self.rho_position),
        }
    }

    /// The decaying margins `ρ_i(t)` per state coordinate, each capped by `κ_i ρ` and read
    /// as its samples are (linear, the last held); `None` for the uniform tube.
    pub fn coordinate_profiles(&self) -> Option<Vec<TubeProfile>> {
        let d = self.decaying.as_ref()?;
        let cap = d.coefficients.cap;
        Some(
            d.coordinate_factors
                .iter()
                .zip(&d.coordinates)
                .map(|(k, values)| TubeProfile::Decaying {
                    rho: k * cap,
                    samples: d.t.iter().copied().zip(values.iter().copied()).collect(),
                })
                .collect(),
        )
    }
}
