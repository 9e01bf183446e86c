//! The quadratic expansion of the augmented Lagrangian at one knot (theory.md §8.1):
//! `ℓ_x`, `ℓ_xx`, `ℓ_u`, `ℓ_uu`, `ℓ_ux` of
//! `L_A = J + Σ_k [λ_kᵀ c_k + ½ c_kᵀ I_{μ,k} c_k]`, with `(I_μ)_ii = 0` for an inactive
//! inequality (`c_i < 0`, `λ_i = 0`) and `μ_i` otherwise, the Gauss–Newton constraint Hessians
//! `I_μ ∇c ∇cᵀ`, and the optional path term `½ (w_p/h) ‖p_{k+1} − p_k‖²` with
//! `∂Δp/∂x = P(A − I)`, `∂Δp/∂u = PB`. Also `L_A` itself, for the line search.

use nalgebra::{DMatrix, DVector};

use super::constraints::Gradient;
use super::solver::Altro;

/// The augmented-Lagrangian weight `I_μ` of one constraint.
pub(super) fn active(c: f64, lam: f64, mu: f64, equality: bool) -> f64 {
    if equality || c >= 0.0 || lam > 0.0 {
        mu
    } else {
        0.0
    }
}

/// Adds `w ∇c` to `lx` and `iμ ∇c∇cᵀ` to `lxx`.
fn add(
    lx: &mut DVector<f64>,
    lxx: &mut DMatrix<f64>,
    g: Gradient,
    w: f64,
    imu: f64,
    pos: [usize; 2],
) {
    match g {
        Gradient::Axis(j, s) => {
            lx[j] += w * s;
            lxx[(j, j)] += imu * s * s;
        }
        Gradient::Position(gp) => {
            for a in 0..2 {
                lx[pos[a]] += w * gp[a];
                for b in 0..2 {
                    lxx[(pos[a], pos[b])] += imu * gp[a] * gp[b];
                }
            }
        }
    }
}

/// Adds `w ∇c` to `lu` and `iμ ∇c∇cᵀ` to `luu` for a control constraint (one axis).
pub(super) fn add_input(
    lu: &mut DVector<f64>,
    luu: &mut DMatrix<f64>,
    g: Gradient,
    w: f64,
    imu: f64,
) {
    match g {
        Gradient::Axis(a, sg) => {
            lu[a] += w * sg;
            luu[(a, a)] += imu * sg * sg;
        }
        Gradient::Position(_) => unreachable!("control constraints act on one axis"),
    }
}

impl Altro {
    /// `L_A` of the trajectory `(xs, us)` (without the terminal input of `end_at_rest`).
    pub(super) fn merit(&self, xs: &[DVector<f64>], us: &[DVector<f64>]) -> f64 {
        let (px, pu, nn) = (
            self.constraints.state_len(),
            self.control_len(),
            self.intervals,
        );
        let mut total = 0.0;
        for k in 0..=nn {
            total += self.stage_cost(k, &xs[k], us.get(k).filter(|_| k < nn));
            total += self.path_term(xs, k);
            if k >= 1 {
                for i in 0..px {
                    let (c, _) =
                        self.constraints
                            .state(i, &xs[k], self.inflation[k], self.widening_at(k));
                    let j = k * px + i;
                    let (l, mu) = (self.lam_x[j], self.pen_x[j]);
                    total += l * c + 0.5 * active(c, l, mu, false) * c * c;
                }
            }
            if k < nn {
                for i in 0..pu {
                    let (c, eq) = self.control_constraint(i, &us[k]);
                    let j = k * pu + i;
                    let (l, mu) = (self.lam_u[j], self.pen_u[j]);
                    total += l * c + 0.5 * active(c, l, mu, eq) * c * c;
                }
            }
        }
        for (r, &i) in self.terminal_rows.iter().enumerate() {
            let c = xs[nn][i] - self.terminal_target[i];
            total += self.lam_t[r] * c + 0.5 * self.pen_t[r] * c * c;
        }
        total
    }

    /// The quadratic expansion of `L_A` at knot `k` of the current trajectory into the
    /// workspace (`ℓ_x`, `ℓ_xx`, and for `k < N` also `ℓ_u`, `ℓ_uu`, `ℓ_ux`).
    pub(super) fn expand(&mut self, k: usize) {
        self.expand_state(k);
        if k == self.intervals {
            self.expand_terminal_rows();
            return;
        }
        self.expand_control(k);
        if self.settings.path_cost > 0.0 {
            self.expand_path(k);
        }
    }

    /// `ℓ_x`, `ℓ_xx` of the state cost (`Q`, or `Q_f` at `k = N`) and, after the first knot,
    /// of the state constraints.
    fn expand_state(&mut self, k: usize) {
        let s = &self.settings;
        let pos = self.constraints.position();
        let ws = &mut self.ws;
        let q = if k == self.intervals {
            s.terminal_cost
        } else {
            s.state_cost
        };
        ws.lxx.fill(0.0);
        for i in 0..self.n {
            ws.lx[i] = q * (self.x[k][i] - self.x_ref[i]);
            ws.lxx[(i, i)] = q;
        }
        if k >= 1 {
            let px = self.constraints.state_len();
            for i in 0..px {
                let widening = &self.widening[k * self.n..(k + 1) * self.n];
                let (c, g) = self
                    .constraints
                    .state(i, &self.x[k], self.inflation[k], widening);
                let j = k * px + i;
                let imu = active(c, self.lam_x[j], self.pen_x[j], false);
                add(
                    &mut ws.lx,
                    &mut ws.lxx,
                    g,
                    self.lam_x[j] + imu * c,
                    imu,
                    pos,
                );
            }
        }
    }

    /// The terminal equality rows `x_N,i − x_goal,i = 0` added to `ℓ_x`, `ℓ_xx`.
    fn expand_terminal_rows(&mut self) {
        let nn = self.intervals;
        let pos = self.constraints.position();
        let ws = &mut self.ws;
        for (r, &i) in self.terminal_rows.iter().enumerate() {
            let c = self.x[nn][i] - self.terminal_target[i];
            let g = Gradient::Axis(i, 1.0);
            add(
                &mut ws.lx,
                &mut ws.lxx,
                g,
                self.lam_t[r] + self.pen_t[r] * c,
                self.pen_t[r],
                pos,
            );
        }
    }

    /// `ℓ_u`, `ℓ_uu` of the input (and slack) cost and the control constraints at `k < N`;
    /// `ℓ_ux` cleared.
    fn expand_control(&mut self, k: usize) {
        let s = &self.settings;
        let ws = &mut self.ws;
        ws.luu.fill(0.0);
        ws.lux.fill(0.0);
        let u = &self.u[k];
        for i in 0..self.mc {
            let (w, r0) = if i < self.m {
                (s.input_cost, self.u_ref[i])
            } else {
                (s.slack_cost, 0.0)
            };
            ws.lu[i] = w * (u[i] - r0);
            ws.luu[(i, i)] = w;
        }
        let pb = self.constraints.input_len();
        let pu = pb + (self.mc - self.m);
        for i in 0..pu {
            let j = k * pu + i;
            let (c, g, eq) = if i < pb {
                let (c, g) = self.constraints.input(i, u);
                (c, g, false)
            } else {
                (
                    u[self.m + i - pb],
                    Gradient::Axis(self.m + i - pb, 1.0),
                    true,
                )
            };
            let imu = active(c, self.lam_u[j], self.pen_u[j], eq);
            add_input(&mut ws.lu, &mut ws.luu, g, self.lam_u[j] + imu * c, imu);
        }
    }

    /// The path term's Gauss–Newton expansion at `k < N`.
    fn expand_path(&mut self, k: usize) {
        // Δ = p(x_{k+1}) − p(x_k) with x_{k+1} = φ(x_k, u_k): ∂Δ/∂x = P(A − I),
        // ∂Δ/∂u = PB; Gauss–Newton terms of ½ (w_p/h) ‖Δ‖².
        let pos = self.constraints.position();
        let ws = &mut self.ws;
        let w = self.settings.path_cost / self.h;
        let (a, b) = (&self.a[k], &self.b[k]);
        let mut delta = [0.0; 2];
        for (r, &i) in pos.iter().enumerate() {
            delta[r] = self.x[k + 1][i] - self.x[k][i];
            for j in 0..self.n {
                ws.gx[(r, j)] = a[(i, j)] - if i == j { 1.0 } else { 0.0 };
            }
            for j in 0..self.mc {
                ws.gu[(r, j)] = b[(i, j)];
            }
        }
        for (r, d) in delta.iter().enumerate() {
            for j in 0..self.n {
                ws.lx[j] += w * d * ws.gx[(r, j)];
            }
            for j in 0..self.mc {
                ws.lu[j] += w * d * ws.gu[(r, j)];
            }
        }
        ws.lxx.gemm_tr(w, &ws.gx, &ws.gx, 1.0);
        ws.luu.gemm_tr(w, &ws.gu, &ws.gu, 1.0);
        ws.lux.gemm_tr(w, &ws.gu, &ws.gx, 1.0);
    }
}
