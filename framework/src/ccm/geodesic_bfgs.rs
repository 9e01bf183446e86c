//! The BFGS descent of the discrete geodesic energy `E(z)` over the free Chebyshev
//! coefficients `z = (c_2, …, c_D)` (theory.md §4.6), with an optional budget of energy
//! evaluations, for [`GeodesicSolver`].
//!
//! Each iteration takes `p = −H∇E` (`H` the inverse-Hessian estimate; reset to the
//! preconditioner when `p` is not a descent direction), backtracks `α = 1, ½, ¼, …` (at most
//! 40 trials) until Armijo's `E(z + αp) ≤ E(z) + 10⁻⁴ α ∇Eᵀp` holds, and updates
//! `H ← (I − ρsyᵀ)H(I − ρysᵀ) + ρssᵀ`, `ρ = 1/sᵀy`, when `sᵀy > 0`. It stops when
//! `‖∇E‖∞ ≤ gradient_tolerance · √E`, after `max_iterations`, when a line search finds no
//! decrease, or when the budget is spent.
//!
//! **Monotone.** Only Armijo-accepted points replace `z`, so the curve kept at any stop has
//! energy at most that of the starting curve (the warm start with the new end points): a
//! capped descent returns a genuine curve from `x_d` to `x` whose energy is an upper bound
//! of the geodesic energy, never a worse curve than it started from.
//!
//! **Budget.** With `budget = b` the descent evaluates the energy at most `b` times, plus once
//! more to restore the buffers of the kept curve when the budget ran out inside a line
//! search: `b + 1` in the worst case.

use super::geodesic::GeodesicSolver;
use super::metric::Metric;

/// How a descent ended.
#[derive(Debug, Clone, Copy)]
pub(super) struct Descent {
    /// The energy of the kept curve (`+∞` if the starting curve left the metric's domain).
    pub(super) energy: f64,
    /// The gradient test passed (or, after a failed line search, its relaxed form).
    pub(super) converged: bool,
    /// The budget ran out before the gradient test passed.
    pub(super) capped: bool,
    /// BFGS iterations.
    pub(super) iterations: usize,
    /// Energy evaluations, the restoring one included.
    pub(super) evaluations: usize,
}

/// Armijo's sufficient-decrease constant and the line search's trial limit.
const ARMIJO: f64 = 1e-4;
const MAX_TRIALS: usize = 40;

impl GeodesicSolver {
    fn gradient_small(&self, e: f64, relax: f64) -> bool {
        let gmax = self.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        gmax <= relax * self.settings.gradient_tolerance * e.sqrt()
    }

    /// `p = −H g` into `self.direction` and its slope `gᵀp` (resetting `H` if `gᵀp ≥ 0`).
    fn descent_direction(&mut self) -> f64 {
        let nf = self.z.len();
        let mut slope = 0.0;
        for r in 0..nf {
            let mut s = 0.0;
            for c in 0..nf {
                s += self.h_inv[(r, c)] * self.grad[c];
            }
            self.direction[r] = -s;
            slope -= s * self.grad[r];
        }
        if !(slope < 0.0) {
            self.reset_inverse_hessian(1.0);
            slope = 0.0;
            for r in 0..nf {
                self.direction[r] = -self.h_inv[(r, r)] * self.grad[r];
                slope += self.direction[r] * self.grad[r];
            }
        }
        slope
    }

    /// The BFGS update of `H` with `s = z_trial − z`, `y = g_trial − g` (skipped unless
    /// `sᵀy > 0`); on the first step of a cold start `H` is first rescaled to
    /// `(sᵀy / yᵀH₀y) H₀`.
    fn update_inverse_hessian(&mut self, first_of_cold_start: bool) {
        let nf = self.z.len();
        let (mut sy, mut yy) = (0.0, 0.0);
        for r in 0..nf {
            let s = self.z_trial[r] - self.z[r];
            let y = self.grad_trial[r] - self.grad[r];
            sy += s * y;
            yy += y * y;
        }
        if !(sy > 1e-14 * yy.max(1e-300) && sy > 0.0) {
            return;
        }
        if first_of_cold_start {
            self.reset_inverse_hessian(1.0);
            let ydy: f64 = (0..nf)
                .map(|r| self.h_inv[(r, r)] * (self.grad_trial[r] - self.grad[r]).powi(2))
                .sum();
            self.reset_inverse_hessian(sy / ydy);
        }
        let rho = 1.0 / sy;
        for r in 0..nf {
            let mut s = 0.0;
            for c in 0..nf {
                s += self.h_inv[(r, c)] * (self.grad_trial[c] - self.grad[c]);
            }
            self.hy[r] = s;
        }
        let yhy: f64 = (0..nf)
            .map(|r| (self.grad_trial[r] - self.grad[r]) * self.hy[r])
            .sum();
        let factor = rho * rho * yhy + rho;
        for r in 0..nf {
            let sr = self.z_trial[r] - self.z[r];
            for c in 0..nf {
                let sc = self.z_trial[c] - self.z[c];
                self.h_inv[(r, c)] += factor * sr * sc - rho * (self.hy[r] * sc + sr * self.hy[c]);
            }
        }
    }

    /// BFGS from the current `z` with at most `budget` energy evaluations (`usize::MAX`: no
    /// budget). On return `z`, the energy buffers and `self.grad` describe the kept curve.
    pub(super) fn descend(&mut self, metric: &Metric, budget: usize) -> Descent {
        let fresh = !self.warm;
        let mut e = self.evaluate(metric, false, true);
        self.grad.copy_from_slice(&self.grad_trial);
        let mut out = Descent {
            energy: e,
            converged: false,
            capped: false,
            iterations: 0,
            evaluations: 1,
        };
        let nf = self.z.len();
        while e.is_finite() && out.iterations < self.settings.max_iterations {
            let gmax = self.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
            if gmax <= self.settings.gradient_tolerance * e.sqrt() + 1e-300 {
                out.converged = true;
                break;
            }
            if out.evaluations >= budget {
                out.capped = true;
                break;
            }
            out.iterations += 1;
            let slope = self.descent_direction();
            let mut alpha = 1.0;
            let (mut accepted, mut cut) = (false, false);
            for _ in 0..MAX_TRIALS {
                if out.evaluations >= budget {
                    cut = true;
                    break;
                }
                for r in 0..nf {
                    self.z_trial[r] = self.z[r] + alpha * self.direction[r];
                }
                let et = self.evaluate(metric, true, true);
                out.evaluations += 1;
                if et <= e + ARMIJO * alpha * slope {
                    accepted = true;
                    self.update_inverse_hessian(fresh && out.iterations == 1);
                    self.z.copy_from_slice(&self.z_trial);
                    self.grad.copy_from_slice(&self.grad_trial);
                    e = et;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                // A search that failed on the budget's last evaluation counts as cut too, so
                // that a fallback after it cannot exceed `b + 1` evaluations.
                cut |= out.evaluations >= budget;
                // The buffers hold the last rejected trial: restore those of `z`.
                e = self.evaluate(metric, false, true);
                out.evaluations += 1;
                if cut {
                    out.capped = true;
                } else {
                    // No decrease along the direction: stationary to rounding, or a bad H.
                    out.converged = self.gradient_small(e, 1e3);
                }
                break;
            }
        }
        out.energy = e;
        out
    }
}
