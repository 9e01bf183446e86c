//! What `cl1 learn --bound` writes of Theorem 3's bound (`B.json`) and the check that none of
//! its numbers is NaN or infinite (issue 15: such a bound is a failure naming what became
//! non-finite, never a result with `null` in it). The Python bindings return the same
//! document (`GaussianProcess.uniform_bound`).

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

impl BoundReport {
    /// `B.json`: the method, whether it is rigorous, `δ`, `τ`, the box, the suprema
    /// `Δ_(h−ν)` and `Δ_∂(h−ν)`, and per output its suprema and constants.
    pub fn to_json(&self) -> Value {
        json!({
            "method": self.method,
            "rigorous": self.rigorous,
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

    /// `Ok` when every number of the report is finite; else [`Error::NonFinite`] naming the
    /// first that is not and the box.
    pub fn check_finite(&self) -> Result<()> {
        let at = || format!("over the box {:?}..{:?}", self.box_lower, self.box_upper);
        finite(self.value, "the bound Δ_(h−ν)", &at)?;
        finite(self.gradient, "the bound Δ_∂(h−ν)", &at)?;
        finite(self.tau, "the grid constant τ", &at)?;
        if let Some(path) = first_null(&self.to_json(), "bound") {
            return Err(Error::NonFinite {
                what: format!("`{path}` = NaN or ±∞"),
                at: at(),
            });
        }
        Ok(())
    }
}
