//! The Matérn 5/2 constants of the GP bounds (theory.md §2.4, §3.4), for `σ_f = 1` and unit
//! lengthscales; the kernel scales them by `σ_f²` and its lengthscales.
//!
//! With `z = Λ^{-1/2}(x − x')`, `r = ‖z‖`, `s = √5 r`, `k = σ_f² (1 + s + s²/3) e^{−s}` is radial
//! in `z`. Writing `D = (1/r) d/dr`, `DG = −(5/3)(1+s)e^{−s}`, `D²G = (25/3)e^{−s}`,
//! `D³G = −A e^{−s}/r`, `D⁴G = A e^{−s}(√5/r² + 1/r³)`, `D⁵G = −A e^{−s}(5/r³ + 3√5/r⁴ + 3/r⁵)`
//! with `A = 25√5/3`, every partial derivative of `k` is a sum over pairings of its indices
//! (Kronecker deltas times `z` components) of these radial factors. Suprema:
//!
//! * `sup |dk/dr| = (5/3) r*(1 + s*) e^{−s*}` at `s* = (1+√5)/2` (the golden ratio), from
//!   `d/dr [r(1+√5r)e^{−√5r}] = (1 + √5 r − 5r²) e^{−√5r}`;
//! * `sup ‖∇²k‖ = 5/3`, attained at `r = 0` (the rank-one term `(25/3) r² e^{−s} ≤ 0.903`
//!   has the opposite sign and is smaller);
//! * the third-order tensor `∂³k/∂z_j²∂z_i = (25/(3√5)) s e^{−s} (u + 2u_j e_j − s u_j² u)`
//!   (`u = z/r`) has norm at most `(25/(3√5)) s(3 − s)e^{−s}` at `u = e_j`,
//!   `s = (5 − √13)/2`: 2.979595…;
//! * the fifth-order tensors `∂⁵k/∂z_l²∂z_j²∂z_i` are bounded (discontinuous at 0) with
//!   suprema `8A` (`l = j`) and `2A` (`l ≠ j`), both at `r → 0` along `e_j`; found by a dense
//!   search over `u` and `s` (the coefficients `e^{−s}`, `(1+s)e^{−s}`, `(s²+3s+3)e^{−s}` all
//!   decrease in `s`) and checked against sampled slopes in the tests;
//! * the fourth-order kernel at `x = x'` is `(25/3)(1 + 2δ_lj)`, from the Taylor expansion
//!   `k = 1 − (5/6) r² + (25/24) r⁴ − (√5·5/9) r⁵ + …`.

/// `A = 25√5/3`, the scale of the third- to fifth-order radial factors.
pub(crate) fn a() -> f64 {
    25.0 * 5f64.sqrt() / 3.0
}

/// `sup_r |dk/dr|` (unit `σ_f`, `ℓ`): `L_K = C σ_f²/ℓ_min`, `sup|∂_j k| = C σ_f²/ℓ_j`.
pub(crate) fn value_lipschitz() -> f64 {
    let s = (1.0 + 5f64.sqrt()) / 2.0;
    5.0 / 3.0 * (s / 5f64.sqrt()) * (1.0 + s) * (-s).exp()
}

/// `sup ‖∇²k‖ = 5/3`: `∇L_K = C σ_f²/ℓ_min²`; also `k^{∂j}(x, x) = C σ_f²/ℓ_j²`.
pub(crate) const GRADIENT_LIPSCHITZ: f64 = 5.0 / 3.0;

/// `sup ‖∇ ∂²k/∂z_j²‖`: `L_{k^{∂j}} = C σ_f²/(ℓ_j² ℓ_min)`.
pub(crate) fn derivative_kernel_lipschitz() -> f64 {
    let s = (5.0 - 13f64.sqrt()) / 2.0;
    25.0 / (3.0 * 5f64.sqrt()) * s * (3.0 - s) * (-s).exp()
}

/// `∂⁴k/∂z_l²∂z_j²` at `z = 0`: `(25/3)(1 + 2δ_lj)`.
pub(crate) fn fourth_order_at_zero(same: bool) -> f64 {
    25.0 / 3.0 * if same { 3.0 } else { 1.0 }
}

/// `sup ‖∇ ∂⁴k/∂z_l²∂z_j²‖`: `8A` for `l = j`, `2A` otherwise.
pub(crate) fn fourth_order_lipschitz(same: bool) -> f64 {
    a() * if same { 8.0 } else { 2.0 }
}
