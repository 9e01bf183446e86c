//! The run settings a caller may change on a loaded experiment before running it — the seed,
//! the Monte Carlo runs per mode and the modes — checked before any work is spent. `cl1 run`
//! (`--seed`, `--runs`, `--modes`) and the Python bindings (`World.run(seed=, runs=, modes=)`)
//! both apply them with [`RunOverrides::apply`], each naming its own arguments in the errors.

use super::{Experiment, Mode};
use crate::error::{Error, Result};

/// The names a caller's errors give the overridden settings (`--runs` on the command line,
/// `runs` in Python).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OverrideNames {
    /// The runs-per-mode argument.
    pub runs: &'static str,
    /// The modes argument.
    pub modes: &'static str,
}

impl OverrideNames {
    /// The command line's flags: `--runs`, `--modes`.
    pub const CLI: OverrideNames = OverrideNames {
        runs: "--runs",
        modes: "--modes",
    };
}

/// Settings that replace the experiment's own (`None`: keep the experiment's).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunOverrides {
    /// The master seed.
    pub seed: Option<u64>,
    /// Monte Carlo runs per mode (at least one).
    pub runs: Option<usize>,
    /// Mode names (`ccm`, `ccm_own_plan`, `cl1`, `cl1_gp`; at least one).
    pub modes: Option<Vec<String>>,
}

/// The modes named by `names`; an unknown name is an [`Error::InvalidSetting`] called `flag`.
pub fn parse_modes(names: &[String], flag: &str) -> Result<Vec<Mode>> {
    names
        .iter()
        .map(|n| {
            Mode::from_name(n.trim()).ok_or_else(|| {
                Error::setting(
                    flag,
                    format!(
                        "unknown mode `{}`; expected one of {}",
                        n.trim(),
                        Mode::ALL.map(|m| m.as_str()).join(", ")
                    ),
                )
            })
        })
        .collect()
}

impl RunOverrides {
    /// Applies the overrides to `experiment`, refusing zero runs, no modes, an unknown mode
    /// and work beyond [`Experiment::limits`] (a runs limit is named `names.runs` when the
    /// runs were overridden), before any work is spent. On error `experiment` may be
    /// partly changed.
    pub fn apply(&self, experiment: &mut Experiment, names: OverrideNames) -> Result<()> {
        if let Some(s) = self.seed {
            experiment.seed = s;
        }
        if let Some(r) = self.runs {
            if r == 0 {
                return Err(Error::setting(names.runs, "expected at least one run"));
            }
            experiment.monte_carlo.runs = r;
        }
        if let Some(m) = self
            .modes
            .as_deref()
            .map(|m| parse_modes(m, names.modes))
            .transpose()?
        {
            if m.is_empty() {
                return Err(Error::setting(names.modes, "expected at least one mode"));
            }
            experiment.monte_carlo.modes = m;
        }
        if let Some((field, reason)) = experiment.work_estimate().first_excess(&experiment.limits) {
            let name = match field {
                "experiment.runs" if self.runs.is_some() => names.runs,
                other => other,
            };
            return Err(Error::setting(name, reason));
        }
        Ok(())
    }
}
