//! The discrete energy of the pseudospectral curve and its reduced gradient (theory.md §4.6),
//! the BFGS preconditioner and the geodesic-quality measure, for [`GeodesicSolver`].
//!
//! `E(c) = ½ Σ_j w_j γ_{s,j}ᵀ M(γ_j) γ_{s,j}`, and with `μ_j = M(γ_j)γ_{s,j}`
//! `∂E/∂c_{i,k} = Σ_j w_j [2T_k'(t_j)(μ_j)_i − ½ μ_jᵀ ∂_iW(γ_j) μ_j T_k(t_j)]`, reduced to
//! the free coefficients by `∂E/∂c_k − 1[k even] ∂E/∂c_0 − 1[k odd] ∂E/∂c_1`.

use super::dense::{cholesky, cholesky_solve, quadratic_form};
use super::geodesic::GeodesicSolver;
use super::metric::Metric;

impl GeodesicSolver {
    /// The diagonal preconditioner `H₀ = diag(1/k⁴)` (the energy's curvature in `c_k` grows
    /// like `(T_k')² ~ k⁴`), scaled by `scale`.
    pub(super) fn reset_inverse_hessian(&mut self, scale: f64) {
        self.h_inv.fill(0.0);
        for r in 0..self.z.len() {
            let k = (r / self.n + 2) as f64;
            self.h_inv[(r, r)] = scale / (k * k * k * k);
        }
    }

    /// Energy (and, when `grad` is set, the reduced gradient into `self.grad_trial`) at the
    /// free coefficients `z`; `+∞` if `W` is not positive definite somewhere on the curve.
    pub(super) fn evaluate(&mut self, metric: &Metric, use_trial: bool, with_grad: bool) -> f64 {
        let (n, d) = (self.n, self.settings.degree);
        self.load_coefficients(use_trial);
        if with_grad {
            self.full_grad.fill(0.0);
        }
        let coords = metric.coordinates();
        let mut energy = 0.0;
        for j in 0..self.nodes() {
            let r = j * (d + 1);
            let gs = &mut self.gamma_s[j * n..(j + 1) * n];
            for i in 0..n {
                let (mut g, mut s) = (0.0, 0.0);
                for k in 0..=d {
                    let c = self.coeffs[k * n + i];
                    g += c * self.t_tab[r + k];
                    s += c * self.dt_tab[r + k];
                }
                self.gamma[i] = g;
                gs[i] = 2.0 * s;
            }
            metric.eval(
                &self.gamma,
                &mut self.ws,
                &mut self.w,
                if with_grad { Some(&mut self.dw) } else { None },
            );
            if !cholesky(&mut self.w) {
                return f64::INFINITY;
            }
            let mu = &mut self.mu[j * n..(j + 1) * n];
            mu.copy_from_slice(gs);
            cholesky_solve(&self.w, mu);
            let e: f64 = gs.iter().zip(mu.iter()).map(|(a, b)| a * b).sum();
            self.speed[j] = e;
            let wj = self.weights[j];
            energy += 0.5 * wj * e;
            if with_grad {
                for k in 0..=d {
                    let dtk = self.dt_tab[r + k];
                    for i in 0..n {
                        self.full_grad[k * n + i] += wj * 2.0 * dtk * mu[i];
                    }
                }
                // The form μᵀ∂_iW μ once per node and coordinate (each gradient entry still
                // receives its two terms in the same order).
                for (jj, &i) in coords.iter().enumerate() {
                    let form = wj * 0.5 * quadratic_form(&self.dw[jj], mu);
                    for k in 0..=d {
                        self.full_grad[k * n + i] -= form * self.t_tab[r + k];
                    }
                }
            }
        }
        if with_grad {
            for k in 2..=d {
                let base = if k.is_multiple_of(2) { 0 } else { n };
                for i in 0..n {
                    self.grad_trial[(k - 2) * n + i] =
                        self.full_grad[k * n + i] - self.full_grad[base + i];
                }
            }
        }
        if energy.is_finite() {
            energy
        } else {
            f64::INFINITY
        }
    }

    /// All coefficients `c_0..c_D` from the free ones `z` (or the trial `z`) and the end
    /// points: `c_0 = (x + x_d)/2 − Σ_{k≥2 even} c_k`, `c_1 = (x − x_d)/2 − Σ_{k≥3 odd} c_k`.
    pub(super) fn load_coefficients(&mut self, use_trial: bool) {
        let (n, d) = (self.n, self.settings.degree);
        let z = if use_trial { &self.z_trial } else { &self.z };
        for k in 2..=d {
            self.coeffs[k * n..(k + 1) * n].copy_from_slice(&z[(k - 2) * n..(k - 1) * n]);
        }
        for i in 0..n {
            let (mut even, mut odd) = (0.0, 0.0);
            for k in 2..=d {
                if k.is_multiple_of(2) {
                    even += z[(k - 2) * n + i]
                } else {
                    odd += z[(k - 2) * n + i]
                }
            }
            self.coeffs[i] = 0.5 * (self.x_end[i] + self.x_start[i]) - even;
            self.coeffs[n + i] = 0.5 * (self.x_end[i] - self.x_start[i]) - odd;
        }
    }

    pub(super) fn quality_of(&self, e: f64) -> f64 {
        if e <= 1e-300 {
            return 0.0;
        }
        let s: f64 = self
            .weights
            .iter()
            .zip(&self.speed)
            .map(|(w, v)| w * (v - e) * (v - e))
            .sum();
        s.sqrt() / e
    }
}

#[cfg(test)]
mod tests {
    use super::super::geodesic::{GeodesicSettings, GeodesicSolver};
    use crate::ccm::analytic_car_metric;

    #[test]
    fn reduced_gradient_matches_finite_differences_of_the_discrete_energy() {
        let metric = analytic_car_metric(1.0, 0.5, 1.0, (0.5, 3.0)).unwrap();
        for degree in [2, 3, 5] {
            let mut s = GeodesicSolver::new(
                &metric,
                &[2],
                GeodesicSettings {
                    degree,
                    ..Default::default()
                },
            );
            s.x_start.copy_from_slice(&[0.0, 0.0, 0.3, 1.5]);
            s.x_end.copy_from_slice(&[0.4, -0.2, 0.7, 1.2]);
            for (r, z) in s.z_trial.iter_mut().enumerate() {
                *z = 0.02 * (r as f64 + 1.0).sin();
            }
            s.evaluate(&metric, true, true);
            let g = s.grad_trial.clone();
            for r in 0..g.len() {
                let h = 1e-6;
                let z0 = s.z_trial[r];
                s.z_trial[r] = z0 + h;
                let ep = s.evaluate(&metric, true, false);
                s.z_trial[r] = z0 - h;
                let em = s.evaluate(&metric, true, false);
                s.z_trial[r] = z0;
                let fd = (ep - em) / (2.0 * h);
                assert!(
                    (fd - g[r]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "D={degree} r={r}: {fd} vs {}",
                    g[r]
                );
            }
        }
    }
}
