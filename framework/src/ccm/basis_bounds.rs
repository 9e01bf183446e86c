//! Rigorous bounds of how much each basis function `φ_k` can change over a cell of its
//! coordinates (the per-cell input of the branch-and-bound bounds in `metric_bounds.rs`).
//!
//! A cell is the box `|z_j − c_j| ≤ h_j` of the basis coordinates `z` (see
//! [`Basis::coordinates`]). It is convex, so by the mean value theorem along the segment from
//! `c` to `z`,
//!
//! `|φ_k(z) − φ_k(c)| ≤ Σ_j G_kj h_j`,   `G_kj = sup_cell |∂φ_k/∂z_j|`,
//!
//! (never larger than `‖G_k‖·‖h‖`, the cell-radius form). The suprema have closed forms:
//!
//! * [`Basis::Polynomial`]: `∂z^e/∂z_j = e_j z^{e − 1_j}`, a product of powers of independent
//!   coordinates, so `sup_cell |∂_j z^e| = e_j Π_l m_l^{(e − 1_j)_l}` exactly, with
//!   `m_l = |c_l| + h_l = max_{cell} |z_l|`;
//! * [`Basis::CarTrig`] in `(θ, v)`, with `v_min = c_v − h_v > 0` the cell's smallest speed,
//!   `S = sup_cell |sin θ|` and `C = sup_cell |cos θ|` (1 when the θ-interval holds an extremum
//!   of the function, else its larger end value): `sin θ·v^{−p}` has `|∂_θ| ≤ C v_min^{−p}`
//!   and `|∂_v| ≤ p S v_min^{−p−1}`, likewise `cos θ·v^{−p}` with `S` and `C` swapped;
//!   `v^{−p}` has `|∂_v| ≤ p v_min^{−p−1}`; `v` has `|∂_v| = 1`.
//!
//! The searches also use the first-order Taylor remainder
//!
//! `|φ_k(z) − φ_k(c) − ∇φ_k(c)·(z − c)| ≤ ½ Σ_{j,l} H_kjl h_j h_l`,   `H_kjl = sup_cell |∂²φ_k/∂z_j∂z_l|`
//!
//! (Lagrange form along the segment), with the same closed forms one derivative further:
//! `∂_j∂_l z^e = e_j (e_l − [j = l]) z^{e − 1_j − 1_l}`; for the car `sin θ·v^{−p}` has
//! `|∂_θθ| ≤ S v_min^{−p}`, `|∂_θv| ≤ p C v_min^{−p−1}`, `|∂_vv| ≤ p(p+1) S v_min^{−p−2}`
//! (cosine alike with `S ↔ C`), `v^{−p}` has `|∂_vv| ≤ p(p+1) v_min^{−p−2}`.
//!
//! The metric clamps non-periodic coordinates into its box; a cell inside the box needs no
//! clamping, and the searches only build such cells (a periodic coordinate over one period).
//!
//! Rounding: each bound is computed in `f64` and then multiplied by `1 + 10⁻⁹`
//! ([`DEVIATION_MARGIN`]), far above the few ulps of error of the products and sums involved.

use std::f64::consts::{FRAC_PI_2, PI};

use super::basis::Basis;

/// Relative margin applied to every deviation bound for `f64` rounding.
pub const DEVIATION_MARGIN: f64 = 1e-9;

impl Basis {
    /// The period of the functions in coordinate `j` (an index into
    /// [`Basis::coordinates`]) if they are periodic in it: `2π` for the car's heading.
    pub fn period(&self, j: usize) -> Option<f64> {
        self.is_periodic(j).then_some(2.0 * PI)
    }

    /// Calls `visit(k, j, G_kj)` with a rigorous bound `G_kj ≥ sup_cell |∂φ_k/∂z_j|` (before
    /// the rounding margin) for every pair whose derivative is not identically zero, over the
    /// cell of centre `centre` and half-widths `half`; returns `false` (visiting nothing) for
    /// a car cell that reaches `v ≤ 0`, where the functions of `v` are unbounded.
    fn visit_gradient_bounds(
        &self,
        centre: &[f64],
        half: &[f64],
        exponents: &[u32],
        mut visit: impl FnMut(usize, usize, f64),
    ) -> bool {
        match self {
            Basis::Constant => true,
            Basis::Polynomial { .. } => {
                let p = centre.len();
                if p == 0 {
                    return true;
                }
                for (k, e) in exponents.chunks(p).enumerate() {
                    for j in 0..p {
                        if e[j] == 0 {
                            continue;
                        }
                        let mut g = e[j] as f64;
                        for l in 0..p {
                            let power = if l == j { e[l] - 1 } else { e[l] };
                            if power > 0 {
                                g *= (centre[l].abs() + half[l]).powi(power as i32);
                            }
                        }
                        visit(k, j, g);
                    }
                }
                true
            }
            Basis::CarTrig { .. } => {
                let (s, c) = heading_suprema(centre, half);
                let v_min = centre[1] - half[1];
                if !(v_min > 0.0) {
                    return false;
                }
                let r = 1.0 / v_min;
                let r2 = r * r;
                // (1, sin θ, cos θ, 1/v, sin θ/v, cos θ/v, 1/v², v) in (θ, v).
                for (k, j, g) in [
                    (1, 0, c),
                    (2, 0, s),
                    (3, 1, r2),
                    (4, 0, c * r),
                    (4, 1, s * r2),
                    (5, 0, s * r),
                    (5, 1, c * r2),
                    (6, 1, 2.0 * r2 * r),
                    (7, 1, 1.0),
                ] {
                    visit(k, j, g);
                }
                true
            }
        }
    }

    /// Writes into `grad[k·p + j]` (`p` = the number of basis coordinates) a rigorous bound of
    /// `sup_cell |∂φ_k/∂z_j|` over the cell of centre `centre` and half-widths `half` (see
    /// [`Basis::deviation_bounds`] for the arguments); `+∞` for every function of `v` on a car
    /// cell that reaches `v ≤ 0`.
    pub fn gradient_bounds(
        &self,
        centre: &[f64],
        half: &[f64],
        exponents: &[u32],
        grad: &mut [f64],
    ) {
        let p = centre.len().max(1);
        grad.fill(0.0);
        let scale = 1.0 + DEVIATION_MARGIN;
        if !self.visit_gradient_bounds(centre, half, exponents, |k, j, g| {
            grad[k * p + j] = g * scale
        }) {
            // The car's functions 3..=6 depend on v; sin θ, cos θ and v stay bounded.
            grad.fill(f64::INFINITY);
            for (k, j, g) in [
                (0, 0, 0.0),
                (0, 1, 0.0),
                (1, 1, 0.0),
                (2, 1, 0.0),
                (1, 0, 1.0),
                (2, 0, 1.0),
                (7, 0, 0.0),
                (7, 1, 1.0),
            ] {
                grad[k * p + j] = g * scale;
            }
        }
    }

    /// Writes into `dev[k]` a rigorous bound of `sup_cell |φ_k(z) − φ_k(c)|` over the cell of
    /// centre `centre` and half-widths `half` (both over [`Basis::coordinates`]; `half ≥ 0`):
    /// `Σ_j G_kj h_j` with the gradient bounds `G` of [`Basis::gradient_bounds`].
    /// `exponents` is [`Basis::exponents`]. A car cell reaching `v ≤ 0` gets `+∞` for every
    /// function that depends on `v`.
    pub fn deviation_bounds(
        &self,
        centre: &[f64],
        half: &[f64],
        exponents: &[u32],
        dev: &mut [f64],
    ) {
        let scale = 1.0 + DEVIATION_MARGIN;
        dev.fill(0.0);
        let bounded = self.visit_gradient_bounds(centre, half, exponents, |k, j, g| {
            if half[j] != 0.0 {
                dev[k] += g * half[j];
            }
        });
        if !bounded {
            let (ht, hv) = (half[0], half[1]);
            let (s, c) = heading_suprema(centre, half);
            dev[..8].copy_from_slice(&[
                0.0,
                c * ht,
                s * ht,
                f64::INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                hv,
            ]);
        }
        for d in dev.iter_mut() {
            *d *= scale;
        }
    }
}

impl Basis {
    /// Calls `visit(k, j, l, H_kjl)` with a rigorous bound
    /// `H_kjl ≥ sup_cell |∂²φ_k/∂z_j∂z_l|` (before the rounding margin) for every ordered pair
    /// `(j, l)` whose second derivative is not identically zero; returns `false` (visiting
    /// nothing) for a car cell that reaches `v ≤ 0`.
    fn visit_hessian_bounds(
        &self,
        centre: &[f64],
        half: &[f64],
        exponents: &[u32],
        mut visit: impl FnMut(usize, usize, usize, f64),
    ) -> bool {
        match self {
            Basis::Constant => true,
            Basis::Polynomial { .. } => {
                let p = centre.len();
                if p == 0 {
                    return true;
                }
                for (k, e) in exponents.chunks(p).enumerate() {
                    for j in 0..p {
                        for l in 0..p {
                            // ∂_j∂_l z^e = e_j (e_l − [j = l]) z^{e − 1_j − 1_l}.
                            let after = e[l] as i64 - i64::from(j == l);
                            if e[j] == 0 || after <= 0 {
                                continue;
                            }
                            let mut g = e[j] as f64 * after as f64;
                            for q in 0..p {
                                let power = e[q] as i64 - i64::from(q == j) - i64::from(q == l);
                                if power > 0 {
                                    g *= (centre[q].abs() + half[q]).powi(power as i32);
                                }
                            }
                            visit(k, j, l, g);
                        }
                    }
                }
                true
            }
            Basis::CarTrig { .. } => {
                let (s, c) = heading_suprema(centre, half);
                let v_min = centre[1] - half[1];
                if !(v_min > 0.0) {
                    return false;
                }
                let r = 1.0 / v_min;
                let (r2, r3) = (r * r, r * r * r);
                // (θθ, θv, vv) of (1, sin θ, cos θ, 1/v, sin θ/v, cos θ/v, 1/v², v).
                let rows: [(f64, f64, f64); 8] = [
                    (0.0, 0.0, 0.0),
                    (s, 0.0, 0.0),
                    (c, 0.0, 0.0),
                    (0.0, 0.0, 2.0 * r3),
                    (s * r, c * r2, 2.0 * s * r3),
                    (c * r, s * r2, 2.0 * c * r3),
                    (0.0, 0.0, 6.0 * r2 * r2),
                    (0.0, 0.0, 0.0),
                ];
                for (k, (tt, tv, vv)) in rows.into_iter().enumerate() {
                    for (j, l, g) in [(0, 0, tt), (0, 1, tv), (1, 0, tv), (1, 1, vv)] {
                        if g != 0.0 {
                            visit(k, j, l, g);
                        }
                    }
                }
                true
            }
        }
    }

    /// Writes into `hess[(k·p + j)·p + l]` (`p` = the number of basis coordinates) a rigorous
    /// bound of `sup_cell |∂²φ_k/∂z_j∂z_l|` (see [`Basis::deviation_bounds`] for the
    /// arguments); `+∞` everywhere for a car cell that reaches `v ≤ 0`.
    pub fn hessian_bounds(
        &self,
        centre: &[f64],
        half: &[f64],
        exponents: &[u32],
        hess: &mut [f64],
    ) {
        let p = centre.len().max(1);
        hess.fill(0.0);
        let scale = 1.0 + DEVIATION_MARGIN;
        if !self.visit_hessian_bounds(centre, half, exponents, |k, j, l, g| {
            hess[(k * p + j) * p + l] = g * scale
        }) {
            hess.fill(f64::INFINITY);
        }
    }

    /// Writes into `rem[k]` a rigorous bound of
    /// `sup_cell |φ_k(z) − φ_k(c) − ∇φ_k(c)·(z − c)|` over the cell of centre `centre` and
    /// half-widths `half` (see [`Basis::deviation_bounds`] for the arguments):
    /// `½ Σ_{j,l} H_kjl h_j h_l` with the bounds of [`Basis::hessian_bounds`].
    pub fn remainder_bounds(
        &self,
        centre: &[f64],
        half: &[f64],
        exponents: &[u32],
        rem: &mut [f64],
    ) {
        let scale = 0.5 * (1.0 + DEVIATION_MARGIN);
        rem.fill(0.0);
        let bounded = self.visit_hessian_bounds(centre, half, exponents, |k, j, l, g| {
            rem[k] += g * half[j] * half[l];
        });
        if !bounded {
            let ht = half[0];
            let (s, c) = heading_suprema(centre, half);
            rem[..8].copy_from_slice(&[
                0.0,
                s * ht * ht,
                c * ht * ht,
                f64::INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                0.0,
            ]);
        }
        for d in rem.iter_mut() {
            *d *= scale;
        }
    }
}

/// Slack on the test "the interval holds a multiple of `π` (or `π/2 + kπ`)": a near miss
/// counts as a hit, which only makes the bound 1 (always valid).
const EXTREMUM_SLACK: f64 = 1e-9;

/// `(sup |sin θ|, sup |cos θ|)` over the car cell's heading interval `centre[0] ± half[0]`.
fn heading_suprema(centre: &[f64], half: &[f64]) -> (f64, f64) {
    let (a, b) = (centre[0] - half[0], centre[0] + half[0]);
    (sup_abs_sin(a, b), sup_abs_cos(a, b))
}

/// `sup_{θ ∈ [a, b]} |cos θ|`: 1 if the interval holds some `kπ`, else the larger end value.
fn sup_abs_cos(a: f64, b: f64) -> f64 {
    if b - a >= PI {
        return 1.0;
    }
    let k = (a / PI - EXTREMUM_SLACK).ceil();
    if k * PI <= b + EXTREMUM_SLACK {
        1.0
    } else {
        a.cos().abs().max(b.cos().abs())
    }
}

/// `sup_{θ ∈ [a, b]} |sin θ|`: 1 if the interval holds some `π/2 + kπ`, else the larger end
/// value.
fn sup_abs_sin(a: f64, b: f64) -> f64 {
    if b - a >= PI {
        return 1.0;
    }
    let k = ((a - FRAC_PI_2) / PI - EXTREMUM_SLACK).ceil();
    if FRAC_PI_2 + k * PI <= b + EXTREMUM_SLACK {
        1.0
    } else {
        a.sin().abs().max(b.sin().abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    fn values(basis: &Basis, z: &[f64], exps: &[u32], out: &mut [f64]) {
        let mut powers = vec![0.0; basis.scratch_len()];
        let mut dphi = vec![0.0; basis.len() * z.len().max(1)];
        basis.eval(z, exps, &mut powers, out, &mut dphi);
    }

    fn gradient(basis: &Basis, z: &[f64], exps: &[u32]) -> Vec<f64> {
        let mut powers = vec![0.0; basis.scratch_len()];
        let mut phi = vec![0.0; basis.len()];
        let mut dphi = vec![0.0; basis.len() * z.len().max(1)];
        basis.eval(z, exps, &mut powers, &mut phi, &mut dphi);
        dphi
    }

    /// Central differences of the gradient at `z` against the Hessian bounds `hess` of a cell
    /// holding `z`.
    fn check_hessian_bounds(basis: &Basis, z: &[f64], exps: &[u32], hess: &[f64]) {
        let (p, k) = (z.len(), basis.len());
        for l in 0..p {
            let step = 1e-6 * (1.0 + z[l].abs());
            let (mut up, mut down) = (z.to_vec(), z.to_vec());
            up[l] += step;
            down[l] -= step;
            let (gu, gd) = (gradient(basis, &up, exps), gradient(basis, &down, exps));
            for q in 0..k {
                for j in 0..p {
                    let fd = (gu[q * p + j] - gd[q * p + j]) / (2.0 * step);
                    let bound = hess[(q * p + j) * p + l];
                    assert!(
                        fd.abs() <= bound * (1.0 + 1e-4) + 1e-6,
                        "{basis:?} ∂²φ_{q}/∂z_{j}∂z_{l} ≈ {fd} above {bound} at {z:?}"
                    );
                }
            }
        }
    }

    /// The gradient at `z` within the gradient bounds `grad` of a cell holding `z`.
    fn check_gradient_bounds(basis: &Basis, z: &[f64], exps: &[u32], grad: &[f64]) {
        for (q, g) in gradient(basis, z, exps).iter().enumerate() {
            assert!(
                g.abs() <= grad[q],
                "{basis:?} ∂φ entry {q}: {g} above its bound {} at {z:?}",
                grad[q]
            );
        }
    }

    /// On random cells the deviation and remainder bounds are at least the largest values seen
    /// on dense samples of the cell (and the deviation bound not wildly above it).
    fn check(basis: &Basis, ranges: &[(f64, f64)], seed: u64) {
        let p = ranges.len();
        let k = basis.len();
        let exps = basis.exponents();
        let mut rng = StdRng::seed_from_u64(seed);
        let (mut phi_c, mut phi, mut dev, mut rem) =
            (vec![0.0; k], vec![0.0; k], vec![0.0; k], vec![0.0; k]);
        let mut worst_ratio = 0.0f64;
        for cell in 0..300 {
            // Cells of every size, from the whole range down to 10⁻³ of it.
            let size = 10f64.powf(-3.0 * (cell as f64) / 300.0);
            let mut centre = vec![0.0; p];
            let mut half = vec![0.0; p];
            for j in 0..p {
                let (lo, hi) = ranges[j];
                half[j] = 0.5 * (hi - lo) * size * rng.random_range(0.2..1.0);
                centre[j] = rng.random_range(lo + half[j]..=hi - half[j]);
            }
            values(basis, &centre, &exps, &mut phi_c);
            let grad_c = gradient(basis, &centre, &exps);
            basis.deviation_bounds(&centre, &half, &exps, &mut dev);
            basis.remainder_bounds(&centre, &half, &exps, &mut rem);
            let mut grad = vec![0.0; k * p.max(1)];
            basis.gradient_bounds(&centre, &half, &exps, &mut grad);
            let mut hess = vec![0.0; k * p * p];
            basis.hessian_bounds(&centre, &half, &exps, &mut hess);
            let mut seen = vec![0.0f64; k];
            let mut seen_rem = vec![0.0f64; k];
            let mut z = vec![0.0; p];
            for s in 0..2000 {
                for j in 0..p {
                    // Corners first, then uniform points.
                    z[j] = if s < (1 << p) {
                        centre[j] + if (s >> j) & 1 == 1 { half[j] } else { -half[j] }
                    } else {
                        centre[j] + half[j] * rng.random_range(-1.0..=1.0)
                    };
                }
                values(basis, &z, &exps, &mut phi);
                if s < 100 {
                    check_hessian_bounds(basis, &z, &exps, &hess);
                }
                check_gradient_bounds(basis, &z, &exps, &grad);
                for q in 0..k {
                    seen[q] = seen[q].max((phi[q] - phi_c[q]).abs());
                    let linear: f64 = (0..p).map(|j| grad_c[q * p + j] * (z[j] - centre[j])).sum();
                    seen_rem[q] = seen_rem[q].max((phi[q] - phi_c[q] - linear).abs());
                }
            }
            for q in 0..k {
                assert!(
                    dev[q] >= seen[q],
                    "{basis:?} function {q}: bound {} < sampled {} on cell {centre:?} ± {half:?}",
                    dev[q],
                    seen[q]
                );
                // The sampled remainder carries the rounding of φ(z) − φ(c) − linear.
                let slack =
                    1e-13 * (1.0 + phi_c[q].abs() + phi.iter().fold(0.0f64, |m, v| m.max(v.abs())));
                assert!(
                    rem[q] + slack >= seen_rem[q],
                    "{basis:?} function {q}: remainder bound {} < sampled {} on cell {centre:?} ± {half:?}",
                    rem[q],
                    seen_rem[q]
                );
                if seen[q] > 1e-9 {
                    worst_ratio = worst_ratio.max(dev[q] / seen[q]);
                }
            }
        }
        // First-order bounds: a few times the true deviation at most, on these cells.
        assert!(
            worst_ratio < 50.0,
            "{basis:?}: bound / sampled up to {worst_ratio}"
        );
    }

    #[test]
    fn car_deviation_bounds_cover_dense_samples() {
        let b = Basis::CarTrig {
            heading: 2,
            speed: 3,
        };
        check(&b, &[(-PI, PI), (0.5, 3.0)], 1);
        check(&b, &[(-7.0, 7.0), (0.05, 0.3)], 2);
    }

    #[test]
    fn polynomial_deviation_bounds_cover_dense_samples() {
        let b = Basis::Polynomial {
            coordinates: vec![2, 3],
            degree: 4,
        };
        check(&b, &[(-1.05, 1.05), (-2.5, 2.5)], 3);
        let b3 = Basis::Polynomial {
            coordinates: vec![0, 1, 2],
            degree: 3,
        };
        check(&b3, &[(-1.0, 0.5), (0.2, 2.0), (-3.0, -1.0)], 4);
    }

    #[test]
    fn trig_suprema_on_intervals() {
        assert_eq!(sup_abs_cos(-0.1, 0.1), 1.0);
        assert_eq!(sup_abs_cos(3.0, 3.2), 1.0);
        assert!((sup_abs_cos(0.5, 1.0) - 0.5f64.cos()).abs() < 1e-15);
        assert_eq!(sup_abs_sin(1.5, 1.6), 1.0);
        assert_eq!(sup_abs_sin(-1.6, -1.5), 1.0);
        assert!((sup_abs_sin(0.2, 0.4) - 0.4f64.sin()).abs() < 1e-15);
        assert!((sup_abs_sin(-0.4, 0.1) - 0.4f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn constant_basis_never_deviates() {
        let mut dev = [1.0];
        Basis::Constant.deviation_bounds(&[], &[], &[], &mut dev);
        assert_eq!(dev, [0.0]);
        Basis::Constant.remainder_bounds(&[], &[], &[], &mut dev);
        assert_eq!(dev, [0.0]);
    }
}
