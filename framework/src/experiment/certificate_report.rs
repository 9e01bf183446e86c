//! `cl1 certify` as a library call: the certificates of a world's experiment (the metric,
//! the plan's input bound on the nominal model, the frozen hyperparameters, every positive
//! GP batch of `[learning]`, then [`certify_experiment`]) and the `certificate.json`
//! document built from them. The command line prints and writes it; the Python bindings
//! return it (`World.certify()`), so both give the same document.

use std::sync::Arc;

use serde_json::{Value, json};

use super::{
    Experiment, ExperimentCertificates, FrozenHyperparameters, LearnedBatch, certify_experiment,
    explain_infeasible, plan_input_bound_noted,
};
use crate::ccm::metric_for_world;
use crate::certify::Suprema;
use crate::error::{Error, Result};
use crate::learned::LearnedModel;

/// The `[certificate]` settings a caller may change before certifying (`None`: keep the
/// world file's): the targets `ε`, `ρ_a` (m) and how the metric suprema are taken
/// (`rigorous` or `sampled`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CertifyOverrides {
    /// The target `ε` (m, positive).
    pub epsilon: Option<f64>,
    /// The target `ρ_a` (m, positive).
    pub rho_a: Option<f64>,
    /// `rigorous` or `sampled`.
    pub suprema: Option<String>,
}

impl CertifyOverrides {
    /// Applies the overrides to `experiment.certificate`, refusing a non-positive radius or
    /// an unknown suprema method with an [`Error::InvalidSetting`] called by the caller's
    /// name in `names` (`[epsilon, rho_a, suprema]`, e.g. `["--epsilon", "--rho-a",
    /// "--suprema"]`).
    pub fn apply(&self, experiment: &mut Experiment, names: [&str; 3]) -> Result<()> {
        match self.suprema.as_deref() {
            None => {}
            Some("rigorous") => experiment.certificate.suprema = Suprema::Rigorous,
            Some("sampled") => experiment.certificate.suprema = Suprema::Sampled,
            Some(other) => {
                return Err(Error::setting(
                    names[2],
                    format!("expected `rigorous` or `sampled`, got `{other}`"),
                ));
            }
        }
        for (name, v) in [(names[0], self.epsilon), (names[1], self.rho_a)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(Error::setting(
                    name,
                    format!("expected a positive radius (m), got {v}"),
                ));
            }
        }
        if let Some(e) = self.epsilon {
            experiment.certificate.epsilon = e;
        }
        if let Some(r) = self.rho_a {
            experiment.certificate.rho_a = r;
        }
        Ok(())
    }
}

/// Certifies `experiment` as `cl1 certify` does. The caller checks first that the file can
/// feed the command (`Experiment::require(Command::Certify)` in `cl1::spec`); a missing
/// `[metric]` or `[learning]` is still refused here, as bad input naming the section.
pub fn certify_world(experiment: &Experiment) -> Result<ExperimentCertificates> {
    let source = experiment
        .metric
        .as_ref()
        .ok_or_else(|| Error::setting("metric", "certification needs a [metric] section"))?;
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "certification needs a [learning] section"))?;
    let (metric, _) = metric_for_world(experiment.system.as_ref(), source)?;
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let (u_d, unsolved) = plan_input_bound_noted(experiment, &nominal)?;
    // The hyperparameters are settled before any batch (given, or fitted on their own data).
    let frozen = FrozenHyperparameters::for_experiment(experiment)?;
    let batches = learning
        .batches
        .iter()
        .filter(|&&n| n > 0)
        .map(|&n| LearnedBatch::learn(experiment, &frozen, n))
        .collect::<Result<Vec<_>>>()?;
    certify_experiment(experiment, &metric, &frozen, &batches, u_d)
        .map_err(|e| explain_infeasible(e, unsolved.as_deref()))
}

/// The `certificate.json` document of `certificates` for `experiment`: the world, cl1's
/// version, `r₀`, the nominal tube (constant, and decaying per direction, not certified), the
/// prior design, the hyperparameters and every certificate entry
/// ([`ExperimentCertificates::entries`], each with its decaying tubes).
pub fn certificate_json(experiment: &Experiment, certificates: &ExperimentCertificates) -> Value {
    json!({
        "world": { "name": experiment.name, "file_hash": experiment.file_hash },
        "version": env!("CARGO_PKG_VERSION"),
        "initial_error": certificates.initial_error,
        "nominal_rho": certificates.nominal_rho,
        "nominal_rho_position": certificates.nominal_rho_position,
        "nominal_decaying": certificates.decaying(None, certificates.horizon()),
        "design": certificates.design_entry(),
        "hyperparameters": certificates.hyperparameters,
        "certificates": certificates.entries(),
    })
}
