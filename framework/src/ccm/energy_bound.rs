//! A proven upper bound of the energy of the geodesic solver's curve, and where the curve's
//! points lie (theory.md §4.6, "Energy bound"; §4.7, "Where the curve runs").
//!
//! The solver's curve `c(t) = Σ_{k=0}^{D} c_k T_k(t)`, `t = 2s − 1 ∈ [−1, 1]`, has the energy
//!
//! ```text
//! E_c = ∫₀¹ c_sᵀ M(c) c_s ds = ½ ∫_{−1}^{1} γ_sᵀ M(c(t)) γ_s dt,   γ_s = 2 dc/dt,
//! ```
//!
//! which the `2D + 1`-node Clenshaw–Curtis quadrature of the descent only approximates (from
//! either side). [`EnergyBound::compute`] bounds it from above. `[−1, 1]` is cut into `P`
//! equal pieces `t = t_m + h u`, `u ∈ [−1, 1]`, `h = 1/P`. On a piece each coordinate is the
//! polynomial `c_i = Σ_q b_iq u^q` (the Chebyshev series in monomials, Taylor-shifted), so
//!
//! ```text
//! c_i ∈ [b_i0 − Σ_{q≥1}|b_iq|, b_i0 + Σ_{q≥1}|b_iq|],   |c_i'| ≤ Σ_q q|b_iq| =: Z'_i,   |c_i''| ≤ Σ_q q(q−1)|b_iq| =: Z''_i
//! ```
//!
//! (derivatives in u). Each basis function along the piece, `g_k(u) = φ_k(z(u))` with `z` the
//! metric's coordinates clamped into its box, has `|g_k''| ≤ Σ_{jl} H_kjl Z'_j Z'_l +
//! Σ_j G_kj Z''_j`, with `G`, `H` the basis' gradient and Hessian bounds over the piece's box
//! (`basis_bounds.rs`). Its chord `ℓ_k` between `u = ±1` is then within `e_k = ½ sup|g_k''|`
//! of it, and since `tW_k ⪰ −|t| |W_k|` (`|W_k|` the matrix absolute value),
//!
//! ```text
//! W(z(u)) ⪰ (1 − τ) A + τ B,   A = W(z(−1)) − R,   B = W(z(1)) − R,   R = Σ_k e_k |W_k|,   τ = (1 + u)/2.
//! ```
//!
//! With `A, B ≻ 0` and `X ↦ X⁻¹` operator monotone decreasing and operator convex,
//! `M(z(u)) ⪯ ((1 − τ)A + τB)⁻¹ ⪯ (1 − τ)A⁻¹ + τB⁻¹`, so
//!
//! ```text
//! E_c ≤ Σ_m ½ h ∫_{−1}^{1} γ_sᵀ [(1 − τ)A_m⁻¹ + τB_m⁻¹] γ_s du,
//! ```
//!
//! a polynomial of degree `2D − 1` in u, integrated exactly by `D`-point Gauss–Legendre. The
//! gap is `O(h²)` per piece (the chord error `R`). A piece on which a clamped coordinate
//! crosses its box boundary (where `g_k` has a kink) uses the first-order constant bound
//! instead, `W(z) ⪰ W(c) − Σ_k d_k |W_k|` over the piece's box (`d_k` the basis' deviation
//! bounds), and so does a piece whose `A` or `B` is not positive definite; if that fails too,
//! `P` is doubled (up to [`MAX_PIECES`]) and the bound is `+∞` beyond.
//!
//! Rounding: everything is `f64`. `A`, `B` (and the constant bound) are shifted down by
//! `10⁻¹² Σ_k ‖W_k‖ (|φ_k| + e_k + Σ_j G_kj Σ_q|b_jq|)`, above the error of the summed `W`,
//! of the curve's points and of the Cholesky factorisation (`O(nKε)` relative), and the sum
//! is raised by a relative 10⁻⁹, above the `O(nκε)` of the triangular solves for condition
//! numbers `κ ≤ 10⁶`; the enclosures of `c_i` are widened by a relative 10⁻¹². As in
//! `metric_bounds.rs`, this models floating point; it is not interval arithmetic.
//!
//! The pieces' enclosures of every coordinate are kept: [`EnergyBound::inside`] says whether
//! they all lie in a given box (the set the certificate's constants are proven on), which
//! proves that the whole curve does. Allocation-free after [`EnergyBound::new`].

use nalgebra::DMatrix;

use super::dense::{add_scaled, cholesky};
use super::metric::Metric;
use crate::numerics::Bounds;

/// Pieces of the first attempt: the bound's gap is `O(1/P²)` relative.
pub const BOUND_PIECES: usize = 4;
/// The most pieces a bound may use after doubling.
pub const MAX_PIECES: usize = 64;
/// Relative widening of the curve's enclosures and shift of the lower matrices.
const ENCLOSURE_MARGIN: f64 = 1e-12;
/// Relative margin on the summed bound.
const SUM_MARGIN: f64 = 1e-9;

/// The workspace and result of the energy bound of a degree-`D` Chebyshev curve.
#[derive(Debug, Clone)]
pub(super) struct EnergyBound {
    n: usize,
    d: usize,
    /// `T_k(t) = Σ_q mono[k(D+1) + q] t^q`.
    mono: Vec<f64>,
    /// Gauss–Legendre nodes and weights on `[−1, 1]` (`D` of them).
    gauss_u: Vec<f64>,
    gauss_w: Vec<f64>,
    /// `|W_k|` and `‖W_k‖`.
    abs_coeffs: Vec<DMatrix<f64>>,
    norms: Vec<f64>,
    exponents: Vec<u32>,
    /// Monomial coefficients of the curve, `n × (D+1)`, and of the current piece.
    a: Vec<f64>,
    b: Vec<f64>,
    /// Per piece (up to `MAX_PIECES`) and coordinate: the enclosure of `c_i`.
    lo: Vec<f64>,
    hi: Vec<f64>,
    pieces: usize,
    // Metric-coordinate scratch (length p) and basis scratch.
    centre: Vec<f64>,
    half: Vec<f64>,
    dz: Vec<f64>,
    ddz: Vec<f64>,
    size: Vec<f64>,
    smooth: Vec<bool>,
    z: Vec<f64>,
    powers: Vec<f64>,
    phi: Vec<f64>,
    dphi: Vec<f64>,
    grad: Vec<f64>,
    hess: Vec<f64>,
    dev: Vec<f64>,
    err: Vec<f64>,
    la: DMatrix<f64>,
    lb: DMatrix<f64>,
    r: DMatrix<f64>,
    y: Vec<f64>,
    gs: Vec<f64>,
    value: f64,
}

impl EnergyBound {
    /// The workspace for curves of degree `degree` in `metric`'s state space.
    pub(super) fn new(metric: &Metric, degree: usize) -> Self {
        let (n, d) = (metric.state_dim(), degree);
        let (k, p) = (metric.basis.len(), metric.coordinates().len());
        let mut mono = vec![0.0; (d + 1) * (d + 1)];
        mono[0] = 1.0;
        if d >= 1 {
            mono[(d + 1) + 1] = 1.0;
        }
        for r in 2..=d {
            for q in 0..=d {
                let shifted = if q > 0 {
                    mono[(r - 1) * (d + 1) + q - 1]
                } else {
                    0.0
                };
                mono[r * (d + 1) + q] = 2.0 * shifted - mono[(r - 2) * (d + 1) + q];
            }
        }
        let (gauss_u, gauss_w) = gauss_legendre(d);
        let abs_coeffs: Vec<DMatrix<f64>> = metric.coefficients.iter().map(matrix_abs).collect();
        let norms = metric
            .coefficients
            .iter()
            .map(|w| {
                let e = w.clone().symmetric_eigenvalues();
                e.max().abs().max(e.min().abs())
            })
            .collect();
        Self {
            n,
            d,
            mono,
            gauss_u,
            gauss_w,
            abs_coeffs,
            norms,
            exponents: metric.basis.exponents(),
            a: vec![0.0; n * (d + 1)],
            b: vec![0.0; n * (d + 1)],
            lo: vec![0.0; MAX_PIECES * n],
            hi: vec![0.0; MAX_PIECES * n],
            pieces: 0,
            centre: vec![0.0; p],
            half: vec![0.0; p],
            dz: vec![0.0; p],
            ddz: vec![0.0; p],
            size: vec![0.0; p],
            smooth: vec![true; p],
            z: vec![0.0; p],
            powers: vec![0.0; metric.basis.scratch_len()],
            phi: vec![0.0; k],
            dphi: vec![0.0; k * p.max(1)],
            grad: vec![0.0; k * p.max(1)],
            hess: vec![0.0; k * p.max(1) * p.max(1)],
            dev: vec![0.0; k],
            err: vec![0.0; k],
            la: DMatrix::zeros(n, n),
            lb: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            y: vec![0.0; n],
            gs: vec![0.0; n],
            value: f64::INFINITY,
        }
    }

    /// Pieces the last bound used.
    pub(super) fn pieces(&self) -> usize {
        self.pieces
    }

    /// Whether every piece's enclosure of the last curve lies in `set`, ignoring the
    /// coordinates in `skip` (angles) and the unbounded sides of `set`.
    pub(super) fn inside(&self, set: &Bounds, skip: &[usize]) -> bool {
        let n = self.n;
        for m in 0..self.pieces {
            for i in (0..n).filter(|i| !skip.contains(i)) {
                let (lo, hi) = (self.lo[m * n + i], self.hi[m * n + i]);
                if !(lo >= set.lower[i] && hi <= set.upper[i]) {
                    return false;
                }
            }
        }
        true
    }

    /// An upper bound of the energy of the curve with Chebyshev coefficients `coeffs`
    /// (`c_k` at `coeffs[k·n..]`), also kept in [`value`](Self::value); `+∞` when no piece
    /// count up to [`MAX_PIECES`] gives positive definite lower matrices.
    pub(super) fn compute(&mut self, metric: &Metric, coeffs: &[f64]) -> f64 {
        let (n, d) = (self.n, self.d);
        for i in 0..n {
            for q in 0..=d {
                self.a[i * (d + 1) + q] = (0..=d)
                    .map(|k| coeffs[k * n + i] * self.mono[k * (d + 1) + q])
                    .sum();
            }
        }
        let mut pieces = BOUND_PIECES;
        self.value = f64::INFINITY;
        while pieces <= MAX_PIECES {
            let mut total = 0.0;
            let mut ok = true;
            for m in 0..pieces {
                let piece = self.piece(metric, m, pieces);
                if !piece.is_finite() {
                    ok = false;
                    break;
                }
                total += piece;
            }
            self.pieces = pieces;
            if ok {
                self.value = total * (1.0 + SUM_MARGIN);
                break;
            }
            pieces *= 2;
        }
        self.value
    }

    /// The bound on piece `m` of `pieces` (`+∞` on failure); fills the piece's enclosures.
    fn piece(&mut self, metric: &Metric, m: usize, pieces: usize) -> f64 {
        let (n, d) = (self.n, self.d);
        let h = 1.0 / pieces as f64;
        let tm = -1.0 + (2 * m + 1) as f64 * h;
        self.shift(tm, h);
        for i in 0..n {
            let row = &self.b[i * (d + 1)..(i + 1) * (d + 1)];
            let spread: f64 = row[1..].iter().map(|v| v.abs()).sum();
            let pad = ENCLOSURE_MARGIN * (row[0].abs() + spread) + 1e-300;
            self.lo[m * n + i] = row[0] - spread - pad;
            self.hi[m * n + i] = row[0] + spread + pad;
        }
        let smooth = self.load_cell(metric, m);
        if smooth && self.chord_bound(metric) {
            return self.integrate(h, true);
        }
        if self.constant_bound(metric) {
            return self.integrate(h, false);
        }
        f64::INFINITY
    }

    /// `b_iq`: the coefficients of `c_i(t_m + h u)` in powers of u (Taylor shift of `a`).
    fn shift(&mut self, tm: f64, h: f64) {
        let (n, d) = (self.n, self.d);
        self.b.copy_from_slice(&self.a);
        for i in 0..n {
            let row = &mut self.b[i * (d + 1)..(i + 1) * (d + 1)];
            for q in 0..d {
                for j in (q..d).rev() {
                    row[j] += tm * row[j + 1];
                }
            }
            let mut scale = 1.0;
            for v in row.iter_mut() {
                *v *= scale;
                scale *= h;
            }
        }
    }

    /// The piece's box over the metric's coordinates (clamped into the metric's box): centre,
    /// half-widths, derivative bounds `Z'`, `Z''` (zero for a coordinate clamped to a
    /// constant) and the magnitudes `Σ_q |b_jq|`. False when a clamped coordinate crosses its
    /// box boundary on the piece.
    fn load_cell(&mut self, metric: &Metric, m: usize) -> bool {
        let (n, d) = (self.n, self.d);
        let mut smooth = true;
        for (j, &i) in metric.coordinates().iter().enumerate() {
            let row = &self.b[i * (d + 1)..(i + 1) * (d + 1)];
            let (mut lo, mut hi) = (self.lo[m * n + i], self.hi[m * n + i]);
            let scale = 1.0 + ENCLOSURE_MARGIN;
            self.dz[j] = scale * (1..=d).map(|q| q as f64 * row[q].abs()).sum::<f64>();
            self.ddz[j] = scale
                * (2..=d)
                    .map(|q| (q * (q - 1)) as f64 * row[q].abs())
                    .sum::<f64>();
            self.size[j] = row.iter().map(|v| v.abs()).sum();
            self.smooth[j] = true;
            if !metric.basis.is_periodic(j) {
                let (blo, bhi) = (metric.domain.lower[i], metric.domain.upper[i]);
                if hi <= blo || lo >= bhi {
                    // Clamped to a constant over the whole piece.
                    self.dz[j] = 0.0;
                    self.ddz[j] = 0.0;
                } else if lo < blo || hi > bhi {
                    self.smooth[j] = false;
                    smooth = false;
                }
                lo = lo.clamp(blo, bhi);
                hi = hi.clamp(blo, bhi);
            }
            self.centre[j] = 0.5 * (lo + hi);
            self.half[j] = 0.5 * (hi - lo);
        }
        smooth
    }

    /// `W` at the metric coordinates `self.z` (clamped) into `w`; returns the rounding scale
    /// `Σ_k ‖W_k‖ |φ_k|`.
    fn load_w(&mut self, metric: &Metric, which: MatrixSlot) -> f64 {
        for (j, &i) in metric.coordinates().iter().enumerate() {
            if !metric.basis.is_periodic(j) {
                self.z[j] = self.z[j].clamp(metric.domain.lower[i], metric.domain.upper[i]);
            }
        }
        metric.basis.eval(
            &self.z,
            &self.exponents,
            &mut self.powers,
            &mut self.phi,
            &mut self.dphi,
        );
        let w = match which {
            MatrixSlot::A => &mut self.la,
            MatrixSlot::B => &mut self.lb,
        };
        w.fill(0.0);
        let mut scale = 0.0;
        for (k, wk) in metric.coefficients.iter().enumerate() {
            if self.phi[k] != 0.0 {
                add_scaled(w, self.phi[k], wk);
                scale += self.norms[k] * self.phi[k].abs();
            }
        }
        scale
    }

    /// `A = W(z(−1)) − R − σI`, `B = W(z(1)) − R − σI`, factored into `la`, `lb`; false if
    /// either is not positive definite (or a bound is not finite).
    fn chord_bound(&mut self, metric: &Metric) -> bool {
        let (p, d) = (self.centre.len(), self.d);
        metric
            .basis
            .gradient_bounds(&self.centre, &self.half, &self.exponents, &mut self.grad);
        metric
            .basis
            .hessian_bounds(&self.centre, &self.half, &self.exponents, &mut self.hess);
        let pp = p.max(1);
        let mut extra = 0.0;
        self.r.fill(0.0);
        for k in 0..self.norms.len() {
            let mut s = 0.0;
            let mut moved = 0.0;
            for j in 0..p {
                let g = self.grad[k * pp + j];
                if self.dz[j] != 0.0 || self.ddz[j] != 0.0 {
                    s += g * self.ddz[j];
                    moved += g * self.size[j];
                    for l in 0..p {
                        s += self.hess[(k * pp + j) * pp + l] * self.dz[j] * self.dz[l];
                    }
                }
            }
            self.err[k] = 0.5 * s;
            if !self.err[k].is_finite() {
                return false;
            }
            if self.err[k] != 0.0 {
                add_scaled(&mut self.r, self.err[k], &self.abs_coeffs[k]);
            }
            extra += self.norms[k] * (self.err[k] + moved);
        }
        for (slot, u) in [(MatrixSlot::A, -1.0), (MatrixSlot::B, 1.0)] {
            let coords = metric.coordinates();
            for (j, &i) in coords.iter().enumerate() {
                let row = &self.b[i * (d + 1)..(i + 1) * (d + 1)];
                self.z[j] = row.iter().rev().fold(0.0, |acc, c| acc * u + c);
            }
            let scale = self.load_w(metric, slot);
            let sigma = ENCLOSURE_MARGIN * (scale + extra);
            let r = &self.r;
            let w = match slot {
                MatrixSlot::A => &mut self.la,
                MatrixSlot::B => &mut self.lb,
            };
            add_scaled(w, -1.0, r);
            for q in 0..w.nrows() {
                w[(q, q)] -= sigma;
            }
            if !cholesky(w) {
                return false;
            }
        }
        true
    }

    /// `L = W(c) − Σ_k d_k|W_k| − σI` over the piece's (clamped) box, factored into `la`;
    /// false if it is not positive definite.
    fn constant_bound(&mut self, metric: &Metric) -> bool {
        metric
            .basis
            .deviation_bounds(&self.centre, &self.half, &self.exponents, &mut self.dev);
        self.z.copy_from_slice(&self.centre);
        let scale = self.load_w(metric, MatrixSlot::A);
        let mut extra = 0.0;
        for k in 0..self.norms.len() {
            if !self.dev[k].is_finite() {
                return false;
            }
            if self.dev[k] != 0.0 {
                add_scaled(&mut self.la, -self.dev[k], &self.abs_coeffs[k]);
            }
            extra += self.norms[k] * self.dev[k];
        }
        let sigma = ENCLOSURE_MARGIN * (scale + extra);
        for q in 0..self.n {
            self.la[(q, q)] -= sigma;
        }
        cholesky(&mut self.la)
    }

    /// `½ h Σ_g w_g γ_sᵀ N(u_g) γ_s` with `N = (1 − τ)A⁻¹ + τB⁻¹` (`chord`) or `A⁻¹`.
    fn integrate(&mut self, h: f64, chord: bool) -> f64 {
        let (n, d) = (self.n, self.d);
        let mut total = 0.0;
        for g in 0..self.gauss_u.len() {
            let u = self.gauss_u[g];
            // γ_s = 2 dc/dt = (2/h) dc/du.
            for i in 0..n {
                let row = &self.b[i * (d + 1)..(i + 1) * (d + 1)];
                let mut v = 0.0;
                for q in (1..=d).rev() {
                    v = v * u + q as f64 * row[q];
                }
                self.gs[i] = 2.0 / h * v;
            }
            let qa = forward_norm2(&self.la, &self.gs, &mut self.y);
            let value = if chord {
                let qb = forward_norm2(&self.lb, &self.gs, &mut self.y);
                let tau = 0.5 * (1.0 + u);
                (1.0 - tau) * qa + tau * qb
            } else {
                qa
            };
            total += self.gauss_w[g] * value;
        }
        0.5 * h * total
    }
}

/// Which lower matrix [`EnergyBound::load_w`] writes.
#[derive(Clone, Copy)]
enum MatrixSlot {
    A,
    B,
}

/// `‖L⁻¹v‖²` for the lower Cholesky factor `l` (forward substitution into `y`).
fn forward_norm2(l: &DMatrix<f64>, v: &[f64], y: &mut [f64]) -> f64 {
    let n = l.nrows();
    let mut total = 0.0;
    for i in 0..n {
        let mut s = v[i];
        for k in 0..i {
            s -= l[(i, k)] * y[k];
        }
        y[i] = s / l[(i, i)];
        total += y[i] * y[i];
    }
    total
}

/// `|W| = Q|Λ|Qᵀ` for a symmetric `W = QΛQᵀ`.
fn matrix_abs(w: &DMatrix<f64>) -> DMatrix<f64> {
    let eig = w.clone().symmetric_eigen();
    let q = &eig.eigenvectors;
    let lam = DMatrix::from_diagonal(&eig.eigenvalues.map(f64::abs));
    let out = q * lam * q.transpose();
    0.5 * (&out + out.transpose())
}

/// The `count`-point Gauss–Legendre rule on `[−1, 1]` (exact for degree `2·count − 1`), by
/// Newton's method on `P_count` from Chebyshev guesses.
fn gauss_legendre(count: usize) -> (Vec<f64>, Vec<f64>) {
    let nf = count as f64;
    let mut nodes = vec![0.0; count];
    let mut weights = vec![0.0; count];
    for i in 0..count {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // P_count(x) and its derivative by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=count {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let p = if count == 0 { 1.0 } else { p1 };
            let prev = if count <= 1 { 1.0 } else { p0 };
            dp = nf * (x * p - prev) / (x * x - 1.0);
            let step = p / dp;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
    (nodes, weights)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_up_to_degree_2n_minus_1() {
        for count in 1..=6 {
            let (u, w) = gauss_legendre(count);
            for p in 0..2 * count {
                let quad: f64 = u.iter().zip(&w).map(|(u, w)| w * u.powi(p as i32)).sum();
                let exact = if p % 2 == 0 {
                    2.0 / (p as f64 + 1.0)
                } else {
                    0.0
                };
                assert!((quad - exact).abs() < 1e-13, "n={count} p={p}: {quad}");
            }
        }
    }
}
