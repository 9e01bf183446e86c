//! What `cl1 learn --bound` writes of Theorem 3's bound (`B.json`) and the check that none of
//! its numbers is NaN or infinite (issue 15: such a bound is a failure naming what became
//! non-finite, never a result with `null` in it). The Python bindings return the same
//! document (`GaussianProcess.uniform_bound`).
//!
//! Theorem 3 holds with probability `≥ 1 − δ` under the GP model: the target a draw from
//! GP(0, k) with the hyperparameters known beforehand (the paper's Assumption 4). `"rigorous"`
//! says only that the suprema are proven given those hyperparameters. When they were fitted
//! on the very data the bound is conditioned on (`cl1 learn --fit --bound`, Python's
//! `fit(optimize=True)` then `uniform_bound`), the prior depends on the data and Theorem 3
//! does not cover the result (theory.md §2.5): `B.json` says so in
//! `"hyperparameters_from_same_data": true`, and [`BoundReport::label`] in words.

use serde_json::{Value, json};

use super::uniform_bound::BoundReport;
use crate::error::{Error, Result};

/// The first `null` in `value` (serde_json writes NaN and ±∞ as `null`), as a path.
fn first_null(value: &Value, path: &str) -> Option<String> {
    match value {
        Value::Null => Some(path.to_string()),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, v)| first_null(v, &format!("{path}[{i}]"))),
        Value::Object(map) => map
            .iter()
            .find_map(|(k, v)| first_null(v, &format!("{path}.{k}"))),
        _ => None,
    }
}

fn finite(v: f64, what: &str, at: &dyn Fn() -> String) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite {
            what: format!("{what} = {v}"),
            at: at(),
        })
    }
}

/// What the probability of Theorem 3's bound is over (`B.json`'s `"probability"`).
pub const BOUND_PROBABILITY: &str = "under the GP model of the target with known \
     hyperparameters (Assumption 4): the target is treated as a draw from the GP prior";

impl BoundReport {
    /// `B.json`: the method, whether its suprema are proven (`rigorous`, given the
    /// hyperparameters), whether the hyperparameters were fitted on the same data
    /// (`hyperparameters_from_same_data`), what the probability is over, `δ`, `τ`, the box,
    /// the suprema `Δ_(h−ν)` and `Δ_∂(h−ν)`, and per output its suprema and constants.
    pub fn to_json(&self, hyperparameters_from_same_data: bool) -> Value {
        json!({
            "method": self.method,
            "rigorous": self.rigorous,
            "hyperparameters_from_same_data": hyperparameters_from_same_data,
            "probability": BOUND_PROBABILITY,
            "delta": self.delta,
            "tau": self.tau,
            "box": { "lower": self.box_lower, "upper": self.box_upper },
            "value": self.value,
            "gradient": self.gradient,
            "outputs": self.outputs.iter().map(|o| json!({
                "value": o.value,
                "gradient": o.gradient,
                "sup_std": o.std,
                "sup_gradient_std": o.entry_std,
                "constants": o.constants,
            })).collect::<Vec<_>>(),
        })
    }

    /// How the bound is labelled in print: whether its suprema are proven, always "given the
    /// hyperparameters", and when those were fitted on the same data, that Theorem 3 does not
    /// cover them.
    pub fn label(&self, hyperparameters_from_same_data: bool) -> String {
        let proven = if self.rigorous {
            "rigorous given the hyperparameters"
        } else {
            "not rigorous (sampled suprema)"
        };
        if hyperparameters_from_same_data {
            format!("{proven}; they were fitted on these data, which Theorem 3 does not cover")
        } else {
            format!("{proven}; probability under the GP model (Assumption 4)")
        }
    }

    /// `Ok` when every number of the report is finite; else [`Error::NonFinite`] naming the
    /// first that is not and the box.
    pub fn check_finite(&self) -> Result<()> {
        let at = || format!("over the box {:?}..{:?}", self.box_lower, self.box_upper);
        finite(self.value, "the bound Δ_(h−ν)", &at)?;
        finite(self.gradient, "the bound Δ_∂(h−ν)", &at)?;
        finite(self.tau, "the grid constant τ", &at)?;
        if let Some(path) = first_null(&self.to_json(false), "bound") {
            return Err(Error::NonFinite {
                what: format!("`{path}` = NaN or ±∞"),
                at: at(),
            });
        }
        Ok(())
    }
}
