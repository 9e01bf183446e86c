//! The metric's JSON file (`cl1 metric synth --out METRIC.json`, `[metric] file = …`).
//!
//! ```json
//! {
//!   "format": "cl1-metric/1",
//!   "system": "dubins_car",
//!   "state_dim": 4,
//!   "lambda": 1.0,
//!   "alpha_lower": 0.25, "alpha_upper": 4.0,
//!   "w_lower": 0.25, "w_upper": 4.0,
//!   "box": { "lower": [null, null, -3.14159, 1.0], "upper": [null, null, 3.14159, 2.0] },
//!   "basis": { "type": "car_trig", "heading": 2, "speed": 3 },
//!   "functions": ["1", "sin(x2)", …],
//!   "coefficients": [ [[1, 0, 0, 0], …], … ],
//!   "synthesis": { … }
//! }
//! ```
//!
//! `alpha_lower = 1/w_upper` and `alpha_upper = 1/w_lower` bound `M = W⁻¹` (theory.md §4.2);
//! `null` in the box means unbounded; `coefficients[k]` is `W_k` row by row, in the order of
//! `functions` (informative labels of the basis). `synthesis` is an optional free-form record
//! of how the metric was made (solver status, sample count, time). Loading checks every field
//! and reports a bad file as [`Error::BadFile`] (exit status 2 in the CLI).

use std::path::Path;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::basis::Basis;
use super::metric::Metric;
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::report::write_file_atomically;

/// The format tag written to every file.
pub const METRIC_FORMAT: &str = "cl1-metric/1";

/// Largest contraction rate `λ` (1/s) a metric file may state.
pub const MAX_LAMBDA: f64 = 1e6;
/// Largest `w̄`, `ᾱ` (and reciprocal of the smallest `w̲`, `α̲`) a metric file may state.
pub const MAX_METRIC_BOUND: f64 = 1e12;

/// A box with `null` for infinite ends (JSON has no infinity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxJson {
    /// Lower corner; `null` is `−∞`.
    pub lower: Vec<Option<f64>>,
    /// Upper corner; `null` is `+∞`.
    pub upper: Vec<Option<f64>>,
}

impl From<&Bounds> for BoxJson {
    fn from(b: &Bounds) -> Self {
        let side = |v: &DVector<f64>| v.iter().map(|x| x.is_finite().then_some(*x)).collect();
        Self {
            lower: side(&b.lower),
            upper: side(&b.upper),
        }
    }
}

impl BoxJson {
    /// The box, with `null` mapped to `∓∞`.
    pub fn to_bounds(&self) -> Result<Bounds> {
        let lo = self.lower.iter().map(|v| v.unwrap_or(f64::NEG_INFINITY));
        let hi = self.upper.iter().map(|v| v.unwrap_or(f64::INFINITY));
        Bounds::new(
            DVector::from_iterator(self.lower.len(), lo),
            DVector::from_iterator(self.upper.len(), hi),
        )
    }
}

/// The JSON document of a metric.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricFile {
    /// Always [`METRIC_FORMAT`].
    pub format: String,
    /// The system's registered name.
    pub system: String,
    /// State dimension `n`.
    pub state_dim: usize,
    /// Contraction rate `λ`.
    pub lambda: f64,
    /// `α̲ = 1/w̄`.
    pub alpha_lower: f64,
    /// `ᾱ = 1/w̲`.
    pub alpha_upper: f64,
    /// `w̲`.
    pub w_lower: f64,
    /// `w̄`.
    pub w_upper: f64,
    /// The synthesis box.
    #[serde(rename = "box")]
    pub domain: BoxJson,
    /// The basis description.
    pub basis: Basis,
    /// Labels of the basis functions (informative).
    #[serde(default)]
    pub functions: Vec<String>,
    /// `W_k`, row by row.
    pub coefficients: Vec<Vec<Vec<f64>>>,
    /// How the metric was made (free-form).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub synthesis: Option<serde_json::Value>,
}

impl Metric {
    /// The JSON document of this metric, with an optional synthesis record.
    pub fn to_file(&self, synthesis: Option<serde_json::Value>) -> MetricFile {
        MetricFile {
            format: METRIC_FORMAT.into(),
            system: self.system.clone(),
            state_dim: self.state_dim(),
            lambda: self.lambda,
            alpha_lower: self.alpha_lower(),
            alpha_upper: self.alpha_upper(),
            w_lower: self.w_lower,
            w_upper: self.w_upper,
            domain: BoxJson::from(&self.domain),
            basis: self.basis.clone(),
            functions: self.basis.labels(),
            coefficients: self
                .coefficients
                .iter()
                .map(|w| w.row_iter().map(|r| r.iter().copied().collect()).collect())
                .collect(),
            synthesis,
        }
    }

    /// Builds the metric from a parsed document, checking every field: `lambda` in
    /// `(0, MAX_LAMBDA]`, `w` and `α` bounds in `[1/MAX_METRIC_BOUND, MAX_METRIC_BOUND]` and
    /// ordered, finite coefficients.
    pub fn from_file(file: &MetricFile) -> Result<Self> {
        check_scalars(file)?;
        file.basis
            .check_size()
            .map_err(|why| Error::setting("basis", why))?;
        let coefficients = coefficient_matrices(file)?;
        let consistent = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
        if !consistent(file.alpha_lower * file.w_upper, 1.0)
            || !consistent(file.alpha_upper * file.w_lower, 1.0)
        {
            return Err(Error::setting(
                "alpha_lower/alpha_upper",
                format!(
                    "must equal 1/w_upper and 1/w_lower (got {} and {} for w = [{}, {}])",
                    file.alpha_lower, file.alpha_upper, file.w_lower, file.w_upper
                ),
            ));
        }
        Metric::new(
            file.system.clone(),
            file.basis.clone(),
            coefficients,
            file.lambda,
            (file.w_lower, file.w_upper),
            file.domain.to_bounds()?,
        )
    }

    /// Writes the metric as JSON to `path` (atomically).
    pub fn save(&self, path: &Path, synthesis: Option<serde_json::Value>) -> Result<()> {
        let text = serde_json::to_string_pretty(&self.to_file(synthesis))
            .map_err(|e| Error::bad_file(path, format!("cannot serialise the metric: {e}")))?;
        write_file_atomically(path, text.as_bytes())
    }

    /// Reads a metric JSON; a malformed file is an [`Error::BadFile`] naming what is wrong.
    pub fn load(path: &Path) -> Result<(Self, MetricFile)> {
        let text =
            crate::io::read_text(path, crate::limits::MAX_DOCUMENT_BYTES).map_err(|e| match e {
                crate::io::TextError::Io(e) => Error::io(path, e),
                other @ crate::io::TextError::NotUtf8 { line, column, .. } => {
                    Error::bad_file(path, format!("line {line}, column {column}: {other}"))
                }
                other => Error::bad_file(path, other.to_string()),
            })?;
        let file: MetricFile = serde_json::from_str(&text)
            .map_err(|e| Error::bad_file(path, format!("not a metric file: {e}")))?;
        let metric = Metric::from_file(&file).map_err(|e| Error::bad_file(path, e.to_string()))?;
        Ok((metric, file))
    }
}

/// The format, `lambda` in `(0, MAX_LAMBDA]`, and the `w` and `α` bounds in
/// `[1/MAX_METRIC_BOUND, MAX_METRIC_BOUND]` and ordered. A contraction rate or a metric bound
/// outside these ranges is no metric anyone synthesised: its checks would overflow or pass
/// vacuously.
fn check_scalars(file: &MetricFile) -> Result<()> {
    if file.format != METRIC_FORMAT {
        return Err(Error::setting(
            "format",
            format!("expected \"{METRIC_FORMAT}\", got \"{}\"", file.format),
        ));
    }
    let num = crate::limits::num;
    if !(file.lambda.is_finite() && file.lambda > 0.0 && file.lambda <= MAX_LAMBDA) {
        return Err(Error::setting(
            "lambda",
            format!(
                "expected a contraction rate in (0, {}], got {}",
                num(MAX_LAMBDA),
                num(file.lambda)
            ),
        ));
    }
    for (name, v) in [
        ("w_lower", file.w_lower),
        ("w_upper", file.w_upper),
        ("alpha_lower", file.alpha_lower),
        ("alpha_upper", file.alpha_upper),
    ] {
        if !(v.is_finite() && (1.0 / MAX_METRIC_BOUND..=MAX_METRIC_BOUND).contains(&v)) {
            return Err(Error::setting(
                name,
                format!(
                    "expected a bound in [{}, {}], got {}",
                    num(1.0 / MAX_METRIC_BOUND),
                    num(MAX_METRIC_BOUND),
                    num(v)
                ),
            ));
        }
    }
    if file.w_lower > file.w_upper || file.alpha_lower > file.alpha_upper {
        return Err(Error::setting(
            "w_lower/w_upper",
            format!(
                "expected w_lower ≤ w_upper and alpha_lower ≤ alpha_upper, got w = [{}, {}], α = [{}, {}]",
                num(file.w_lower),
                num(file.w_upper),
                num(file.alpha_lower),
                num(file.alpha_upper)
            ),
        ));
    }
    Ok(())
}

/// The coefficients `W_k` as `n × n` matrices, each entry finite and within
/// `MAX_MAGNITUDE`, with a box of `n` entries.
fn coefficient_matrices(file: &MetricFile) -> Result<Vec<DMatrix<f64>>> {
    if let Some(k) = file.coefficients.iter().position(|rows| {
        rows.iter()
            .flatten()
            .any(|v| !v.is_finite() || v.abs() > crate::limits::MAX_MAGNITUDE)
    }) {
        return Err(Error::setting(
            "coefficients",
            format!(
                "coefficient {k} has an entry that is not finite or exceeds {} in magnitude",
                crate::limits::num(crate::limits::MAX_MAGNITUDE)
            ),
        ));
    }
    let n = file.state_dim;
    if file.domain.lower.len() != n || file.domain.upper.len() != n {
        return Err(Error::setting(
            "box",
            format!("lower and upper must have state_dim = {n} entries"),
        ));
    }
    let mut coefficients = Vec::with_capacity(file.coefficients.len());
    for (k, rows) in file.coefficients.iter().enumerate() {
        if rows.len() != n || rows.iter().any(|r| r.len() != n) {
            return Err(Error::setting(
                "coefficients",
                format!("coefficient {k} must be {n}×{n}"),
            ));
        }
        coefficients.push(DMatrix::from_fn(n, n, |r, c| rows[r][c]));
    }
    Ok(coefficients)
}
