//! The dual contraction metric `W(x) = Σ_k φ_k(x) W_k` (theory.md §4.2–4.3), its analytic
//! derivatives `∂W/∂x_i = Σ_k ∂φ_k/∂x_i W_k`, the metric `M = W⁻¹`, and its bounds.
//!
//! The bounds `w̲ I ⪯ W(x) ⪯ w̄ I` on the synthesis box give the bounds on `M` used everywhere
//! else: `α̲ = 1/w̄`, `ᾱ = 1/w̲` (theory.md §4.2), so `α̲‖δ‖² ≤ δᵀMδ ≤ ᾱ‖δ‖²`.
//!
//! Outside the box a polynomial `W` may lose definiteness (theory.md §9, "Metric synthesis"), so
//! every coordinate the basis depends on is clamped into the box before evaluation, except a
//! coordinate the basis is periodic in (the car's heading). `W` is therefore constant in a
//! clamped coordinate outside the box, and its derivative there is zero.

use nalgebra::{DMatrix, DVector};

use super::basis::Basis;
use super::dense::add_scaled;
use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// A dual metric `W(x) = Σ φ_k(x) W_k` with its contraction rate and bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Metric {
    pub(super) system: String,
    pub(super) basis: Basis,
    pub(super) coefficients: Vec<DMatrix<f64>>,
    pub(super) lambda: f64,
    pub(super) w_lower: f64,
    pub(super) w_upper: f64,
    pub(super) domain: Bounds,
    coordinates: Vec<usize>,
    exponents: Vec<u32>,
}

/// Scratch for evaluating a [`Metric`] without allocating.
#[derive(Debug, Clone)]
pub struct MetricWorkspace {
    z: Vec<f64>,
    clamped: Vec<bool>,
    powers: Vec<f64>,
    phi: Vec<f64>,
    dphi: Vec<f64>,
}

impl Metric {
    /// A metric from its parts. `coefficients` are the symmetric `n × n` matrices `W_k`, one
    /// per basis function; `domain` is the synthesis box (dimension `n`); the bounds satisfy
    /// `0 < w_lower ≤ w_upper`.
    pub fn new(
        system: impl Into<String>,
        basis: Basis,
        coefficients: Vec<DMatrix<f64>>,
        lambda: f64,
        w_bounds: (f64, f64),
        domain: Bounds,
    ) -> Result<Self> {
        let n = domain.dim();
        if coefficients.len() != basis.len() {
            return Err(Error::Dimension {
                what: "metric coefficients (one per basis function)".into(),
                expected: basis.len(),
                got: coefficients.len(),
            });
        }
        let coordinates = basis.coordinates();
        if let Some(&i) = coordinates.iter().find(|&&i| i >= n) {
            return Err(Error::setting(
                "basis",
                format!("coordinate {i} out of range for state dimension {n}"),
            ));
        }
        for (k, w) in coefficients.iter().enumerate() {
            if w.nrows() != n || w.ncols() != n {
                return Err(Error::Dimension {
                    what: format!("metric coefficient {k} (rows·cols)"),
                    expected: n * n,
                    got: w.nrows() * w.ncols(),
                });
            }
            if w.iter().any(|v| !v.is_finite())
                || (w - w.transpose()).amax() > 1e-9 * (1.0 + w.amax())
            {
                return Err(Error::setting(
                    "coefficients",
                    format!("coefficient {k} must be finite and symmetric"),
                ));
            }
        }
        let (w_lower, w_upper) = w_bounds;
        if !(w_lower > 0.0 && w_upper >= w_lower && w_upper.is_finite()) {
            return Err(Error::setting(
                "w_lower/w_upper",
                format!("need 0 < w_lower ≤ w_upper < ∞, got {w_lower}, {w_upper}"),
            ));
        }
        if !(lambda > 0.0 && lambda.is_finite()) {
            return Err(Error::setting(
                "lambda",
                format!("must be positive, got {lambda}"),
            ));
        }
        if let Basis::CarTrig { speed, .. } = basis
            && !(domain.lower[speed] > 0.0)
        {
            return Err(Error::setting(
                "box",
                format!(
                    "the car basis needs a positive speed x{speed}: lower bound {}",
                    domain.lower[speed]
                ),
            ));
        }
        let exponents = basis.exponents();
        Ok(Self {
            system: system.into(),
            basis,
            coefficients,
            lambda,
            w_lower,
            w_upper,
            domain,
            coordinates,
            exponents,
        })
    }

    /// The name of the system the metric was synthesised for.
    pub fn system_name(&self) -> &str {
        &self.system
    }
    /// State dimension `n`.
    pub fn state_dim(&self) -> usize {
        self.domain.dim()
    }
    /// The basis.
    pub fn basis(&self) -> &Basis {
        &self.basis
    }
    /// The coefficient matrices `W_k`.
    pub fn coefficients(&self) -> &[DMatrix<f64>] {
        &self.coefficients
    }
    /// The contraction rate `λ`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }
    /// `(w̲, w̄)`: `w̲ I ⪯ W(x) ⪯ w̄ I` on the box.
    pub fn w_bounds(&self) -> (f64, f64) {
        (self.w_lower, self.w_upper)
    }
    /// `α̲ = 1/w̄`, the lower bound of `M = W⁻¹`.
    pub fn alpha_lower(&self) -> f64 {
        1.0 / self.w_upper
    }
    /// `ᾱ = 1/w̲`, the upper bound of `M = W⁻¹`.
    pub fn alpha_upper(&self) -> f64 {
        1.0 / self.w_lower
    }
    /// The synthesis box.
    pub fn domain(&self) -> &Bounds {
        &self.domain
    }
    /// The state coordinates `W` depends on (the only `i` with `∂W/∂x_i ≠ 0`).
    pub fn coordinates(&self) -> &[usize] {
        &self.coordinates
    }
    /// Whether `W` is constant (then geodesics are straight lines, theory.md §4.6).
    pub fn is_constant(&self) -> bool {
        self.coordinates.is_empty() || self.basis.len() == 1
    }

    /// A copy with other bounds (used after measuring them on a dense grid).
    pub fn with_w_bounds(mut self, w_lower: f64, w_upper: f64) -> Result<Self> {
        if !(w_lower > 0.0 && w_upper >= w_lower && w_upper.is_finite()) {
            return Err(Error::setting(
                "w_lower/w_upper",
                format!("need 0 < w_lower ≤ w_upper < ∞, got {w_lower}, {w_upper}"),
            ));
        }
        self.w_lower = w_lower;
        self.w_upper = w_upper;
        Ok(self)
    }

    /// A workspace for [`Metric::eval`].
    pub fn workspace(&self) -> MetricWorkspace {
        let (k, p) = (self.basis.len(), self.coordinates.len());
        MetricWorkspace {
            z: vec![0.0; p],
            clamped: vec![false; p],
            powers: vec![0.0; self.basis.scratch_len()],
            phi: vec![0.0; k],
            dphi: vec![0.0; k * p.max(1)],
        }
    }

    fn load_basis(&self, x: &[f64], ws: &mut MetricWorkspace) {
        for (j, &i) in self.coordinates.iter().enumerate() {
            let v = x[i];
            let (lo, hi) = (self.domain.lower[i], self.domain.upper[i]);
            let z = if self.basis.is_periodic(j) {
                v
            } else {
                v.clamp(lo, hi)
            };
            ws.clamped[j] = z != v;
            ws.z[j] = z;
        }
        self.basis.eval(
            &ws.z,
            &self.exponents,
            &mut ws.powers,
            &mut ws.phi,
            &mut ws.dphi,
        );
    }

    /// Writes `W(x)` into `w` (`n × n`, preallocated) and, when `dw` is given, `∂W/∂x_i` for
    /// each `i` of [`Metric::coordinates`] into `dw[j]`. Does not allocate.
    pub fn eval(
        &self,
        x: &[f64],
        ws: &mut MetricWorkspace,
        w: &mut DMatrix<f64>,
        dw: Option<&mut [DMatrix<f64>]>,
    ) {
        self.load_basis(x, ws);
        let p = self.coordinates.len();
        w.fill(0.0);
        for (k, wk) in self.coefficients.iter().enumerate() {
            let phi = ws.phi[k];
            if phi != 0.0 {
                add_scaled(w, phi, wk);
            }
        }
        if let Some(dw) = dw {
            for (j, d) in dw.iter_mut().enumerate().take(p) {
                d.fill(0.0);
                if ws.clamped[j] {
                    continue;
                }
                for (k, wk) in self.coefficients.iter().enumerate() {
                    let g = ws.dphi[k * p + j];
                    if g != 0.0 {
                        add_scaled(d, g, wk);
                    }
                }
            }
        }
    }

    /// `W(x)` (allocates; for tools and tests).
    pub fn w(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let n = self.state_dim();
        let mut w = DMatrix::zeros(n, n);
        self.eval(x.as_slice(), &mut self.workspace(), &mut w, None);
        w
    }

    /// `∂W/∂x_i (x)` for every `i = 0..n` (allocates; zero for coordinates `W` ignores).
    pub fn dw_dx(&self, x: &DVector<f64>) -> Vec<DMatrix<f64>> {
        let n = self.state_dim();
        let mut w = DMatrix::zeros(n, n);
        let mut dw = vec![DMatrix::zeros(n, n); self.coordinates.len()];
        self.eval(x.as_slice(), &mut self.workspace(), &mut w, Some(&mut dw));
        let mut full = vec![DMatrix::zeros(n, n); n];
        for (j, &i) in self.coordinates.iter().enumerate() {
            full[i] = dw[j].clone();
        }
        full
    }

    /// `M(x) = W(x)⁻¹`, or `None` if `W(x)` is not positive definite (allocates).
    pub fn m(&self, x: &DVector<f64>) -> Option<DMatrix<f64>> {
        self.w(x).cholesky().map(|c| c.inverse())
    }
}
