//! The augmented-Lagrangian bookkeeping of ALTRO's outer loop (theory.md §8.1): the dual and
//! penalty updates `λ_i ← max(0, λ_i + μ_i c_i)` (inequalities), `λ_i ← λ_i + μ_i c_i`
//! (equalities), `|λ| ≤ λ_max`, `μ ← min(φμ, μ_max)`; the largest violation
//! (`max(c, 0)` or `|c|`); and the objective `J` with its optional path term. The terminal
//! equilibrium of a solve that ends at rest keeps its own (`equilibrium.rs`).

use nalgebra::DVector;

use super::solver::Altro;

impl Altro {
    pub(super) fn update_duals(&mut self) {
        let s = &self.settings;
        let (lmax, pmax, phi) = (s.dual_max, s.penalty_max, s.penalty_scaling);
        let (px, pu, nn) = (
            self.constraints.state_len(),
            self.control_len(),
            self.intervals,
        );
        for k in 1..=nn {
            for i in 0..px {
                let (c, _) =
                    self.constraints
                        .state(i, &self.x[k], self.inflation[k], self.widening_at(k));
                let j = k * px + i;
                self.lam_x[j] = (self.lam_x[j] + self.pen_x[j] * c).clamp(0.0, lmax);
                self.pen_x[j] = (self.pen_x[j] * phi).min(pmax);
            }
        }
        for k in 0..nn {
            for i in 0..pu {
                let (c, eq) = self.control_constraint(i, &self.u[k]);
                let j = k * pu + i;
                let l = self.lam_u[j] + self.pen_u[j] * c;
                self.lam_u[j] = if eq {
                    l.clamp(-lmax, lmax)
                } else {
                    l.clamp(0.0, lmax)
                };
                self.pen_u[j] = (self.pen_u[j] * phi).min(pmax);
            }
        }
        for r in 0..self.terminal_rows.len() {
            let i = self.terminal_rows[r];
            let c = self.x[nn][i] - self.terminal_target[i];
            self.lam_t[r] = (self.lam_t[r] + self.pen_t[r] * c).clamp(-lmax, lmax);
            self.pen_t[r] = (self.pen_t[r] * phi).min(pmax);
        }
        if self.end_at_rest {
            self.rest_update_duals();
        }
    }

    /// Control constraint `i`: `(value, is_equality)`; bounds first, then slacks `s = 0`.
    pub(super) fn control_constraint(&self, i: usize, u: &DVector<f64>) -> (f64, bool) {
        let pb = self.constraints.input_len();
        if i < pb {
            (self.constraints.input(i, u).0, false)
        } else {
            (u[self.m + i - pb], true)
        }
    }

    /// The largest violation of the current trajectory.
    pub fn max_violation(&self) -> f64 {
        let (px, pu, nn) = (
            self.constraints.state_len(),
            self.control_len(),
            self.intervals,
        );
        let mut v: f64 = 0.0;
        for k in 1..=nn {
            for i in 0..px {
                v = v.max(
                    self.constraints
                        .state(i, &self.x[k], self.inflation[k], self.widening_at(k))
                        .0,
                );
            }
        }
        for k in 0..nn {
            for i in 0..pu {
                let (c, eq) = self.control_constraint(i, &self.u[k]);
                v = v.max(if eq { c.abs() } else { c });
            }
        }
        for &i in &self.terminal_rows {
            v = v.max((self.x[nn][i] - self.terminal_target[i]).abs());
        }
        if self.end_at_rest {
            v = v.max(self.rest_violation());
        }
        v
    }

    /// The objective `J` of the current trajectory (with the terminal input's cost when it
    /// ends at rest).
    pub(super) fn cost_only(&self) -> f64 {
        let j: f64 = (0..=self.intervals)
            .map(|k| self.stage_cost(k, &self.x[k], self.u.get(k)) + self.path_term(&self.x, k))
            .sum();
        if self.end_at_rest {
            j + self.rest_cost()
        } else {
            j
        }
    }

    /// `½ (w_p/h) ‖p_{k+1} − p_k‖²` (zero at the last knot).
    pub(super) fn path_term(&self, xs: &[DVector<f64>], k: usize) -> f64 {
        if k >= self.intervals || self.settings.path_cost == 0.0 {
            return 0.0;
        }
        let [ix, iy] = self.constraints.position();
        let (dx, dy) = (xs[k + 1][ix] - xs[k][ix], xs[k + 1][iy] - xs[k][iy]);
        0.5 * self.settings.path_cost / self.h * (dx * dx + dy * dy)
    }

    /// `½(x−x_g)ᵀQ(x−x_g) + ½(u−u_ref)ᵀR(u−u_ref)` (terminal: `Q_f`, no input).
    pub(super) fn stage_cost(&self, k: usize, x: &DVector<f64>, u: Option<&DVector<f64>>) -> f64 {
        let s = &self.settings;
        let terminal = k == self.intervals;
        let q = if terminal {
            s.terminal_cost
        } else {
            s.state_cost
        };
        let mut j = 0.0;
        for i in 0..self.n {
            j += 0.5 * q * (x[i] - self.x_ref[i]).powi(2);
        }
        if !terminal && let Some(u) = u {
            for i in 0..self.m {
                j += 0.5 * s.input_cost * (u[i] - self.u_ref[i]).powi(2);
            }
            for i in self.m..u.len() {
                j += 0.5 * s.slack_cost * u[i] * u[i];
            }
        }
        j
    }
}
