//! Which of a certificate's tubes the experiments plan with (`[planner] tube`, theory.md §8.3):
//! the decaying tubes `ρ_position(t) = κ_P min(δ̂(t), ρ)` and `ρ_i(t) = κ_i min(δ̂(t), ρ)`
//! (§6.3, §6.5), which collapse from the initial error to the floor learning controls — the
//! paper's choice — or the uniform `ρ_position`, `ρ_i`. Input margins are those of the uniform
//! `ρ` either way (the L1 constants are evaluated on the uniform tube).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The tube a mode plans with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TubeShape {
    /// `ρ_position(t)`, `ρ_i(t)`: the certificate's decaying tubes (for `ccm_own_plan`, the
    /// nominal `√(ᾱ/α̲) r₀ e^{−λt}` per direction).
    #[default]
    Decaying,
    /// The constant `ρ_position`, `ρ_i` (for `ccm_own_plan`, the constant nominal tube).
    Uniform,
}

impl TubeShape {
    /// Every shape, in the order the world file's error lists them.
    pub const ALL: [TubeShape; 2] = [TubeShape::Decaying, TubeShape::Uniform];

    /// The name a world file writes.
    pub fn as_str(self) -> &'static str {
        match self {
            TubeShape::Decaying => "decaying",
            TubeShape::Uniform => "uniform",
        }
    }

    /// `expected "decaying" or "uniform", got {what}`: the refusal of any other value.
    pub fn refusal(field: &str, what: &str) -> Error {
        let names: Vec<String> = Self::ALL
            .iter()
            .map(|s| format!("\"{}\"", s.as_str()))
            .collect();
        Error::setting(
            field,
            format!("expected {}, got {what}", names.join(" or ")),
        )
    }
}

impl fmt::Display for TubeShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for TubeShape {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|shape| shape.as_str() == s)
            .ok_or_else(|| Self::refusal("tube", &format!("a string {s:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_others_are_refused_naming_both() {
        for shape in TubeShape::ALL {
            assert_eq!(shape.as_str().parse::<TubeShape>().unwrap(), shape);
        }
        let e = "narrow".parse::<TubeShape>().unwrap_err().to_string();
        assert!(
            e.contains("tube") && e.contains("\"decaying\" or \"uniform\""),
            "{e}"
        );
    }
}
