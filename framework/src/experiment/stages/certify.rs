//! Stage 2, certify: the prior design and every batch's certificate (theory.md §6.4) for the
//! bounds on the plans' `‖u_d‖` and `‖ẋ_d‖` that the certificate assumes.

use serde::{Deserialize, Serialize};

use super::super::{Experiment, ExperimentCertificates, certify_experiment};
use super::Learned;
use crate::certify::PlanBounds;
use crate::error::Result;

/// The certificates of an experiment and the plan bounds they assume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certified {
    /// The certificates: the nominal tube, the prior, every batch.
    pub certificates: ExperimentCertificates,
    /// The bounds `Δ_{u_d}`, `Δ_{ẋ_d}` on every certified plan that the certificates assume.
    pub assumed: PlanBounds,
}

/// Certifies the experiment for plans within `assumed`.
pub fn certify(
    experiment: &Experiment,
    learned: &Learned,
    assumed: PlanBounds,
) -> Result<Certified> {
    let certificates = certify_experiment(
        experiment,
        &learned.metric,
        &learned.hyperparameters,
        &learned.batches,
        assumed.clone(),
    )?;
    Ok(Certified {
        certificates,
        assumed,
    })
}
