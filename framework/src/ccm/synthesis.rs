//! Sampled-state SDP synthesis of the dual metric with Clarabel (theory.md §4.2–4.3).
//!
//! Decision variables: the coefficients `W_k` of `W(x) = Σ_k φ_k(x) W_k` and the bounds
//! `w̲, w̄`. For every sample `x_s` of the box
//!
//! ```text
//! −B⊥ᵀ(−Σ_i f_i ∂_i W + A W + W Aᵀ + 2λ W)B⊥ − ε w̲ I ⪰ 0      (C1, with margin ε w̲)
//! W(x_s) − w̲ I ⪰ 0,   w̄ I − W(x_s) ⪰ 0,   w̲ ≥ 1,   [w̄ ≤ c·w̲]   (bounds, condition cap)
//! ```
//!
//! minimising `w̄` (so, with `w̲ ≥ 1` fixing the scale, the condition number bound).
//!
//! The margin is `ε w̲` rather than a fixed `ε`: the constraints are then homogeneous in
//! `(W, w̲, w̄)`, so the margin cannot be made negligible by scaling `W` up (which a condition
//! cap otherwise invites: with a cap the SDP inflates `w̲` to ~40 and a fixed `ε` is lost
//! between the samples). With the usual `w̲ ≈ 1` the two coincide.
//!
//! **Killing condition by parametrisation (C2).** The input matrix must be constant. Each
//! `W_k` is written in the orthonormal frame `Q = [B⊥ B̃]` (`B̃` spans range `B`) as
//! `W_k = Q Y_k Qᵀ`; for a basis function that depends on a coordinate `B` actuates, the
//! block `B⊥ᵀ W_k B⊥ = (Y_k)_{⊥⊥}` is not a variable (it is zero), so `W⊥ = B⊥ᵀ W B⊥` does
//! not depend on the actuated coordinates and C2 holds exactly (theory.md §4.2).
//!
//! **Clarabel form.** `min qᵀx` s.t. `s = b − A x ∈ K`; every matrix inequality
//! `G₀ + Σ_v x_v G_v ⪰ 0` of order `p` is one `PSDTriangleConeT(p)` with rows
//! `b = svec(G₀)`, `A_{:,v} = −svec(G_v)`, where `svec` stacks the upper triangle column by
//! column with off-diagonal entries times `√2` (theory.md §4.3).
//!
//! After solving, the bounds stored in the metric are *measured* on a grid four times denser
//! than the samples (inflated by 0.5 %): sampled LMIs certify nothing between samples, and
//! [`super::verify`] re-checks everything on a denser grid and random states. The solver
//! status is a value ([`SynthesisStatus`]); infeasibility is a result, not an error.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::basis::Basis;
use super::metric::Metric;
use super::sampling::Grid;
use super::search::eigen_extremes;
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::system::ControlAffineSystem;

/// Settings of one SDP solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthesisSettings {
    /// Contraction rate `λ > 0`.
    pub lambda: f64,
    /// Margin `ε > 0` of C1, relative to `w̲` (RobustMP: 0.05 absolute).
    pub epsilon: f64,
    /// Optional cap `c` on the condition number: `w̄ ≤ c·w̲`.
    pub condition_cap: Option<f64>,
    /// Samples per state coordinate (see [`Grid`]).
    pub points: Vec<usize>,
    /// Clarabel's iteration limit.
    pub max_iterations: u32,
    /// Weight `η` of the smoothing term `½η Σ_k ‖W_k‖_F²` added to the objective `w̄`
    /// (RobustMP adds `10⁻⁴‖coeffs‖₁`); smoother coefficients keep C1 between the samples.
    pub regularization: f64,
}

impl SynthesisSettings {
    /// Default samples: `per_basis_coordinate` points in each coordinate `W` depends on,
    /// `other` points in every other bounded coordinate (2 suffices where C1 is affine in
    /// the coordinate, e.g. the quadrotor's `v_z, φ̇`: an LMI affine in each such coordinate
    /// holds on a box iff it holds at its corners), one point in unbounded ones.
    pub fn default_points(
        basis: &Basis,
        domain: &Bounds,
        per_basis_coordinate: usize,
        other: usize,
    ) -> Vec<usize> {
        let coords = basis.coordinates();
        (0..domain.dim())
            .map(|i| {
                if coords.contains(&i) {
                    per_basis_coordinate
                } else if domain.lower[i].is_finite() && domain.upper[i].is_finite() {
                    other
                } else {
                    1
                }
            })
            .collect()
    }
}

/// Outcome of the SDP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SynthesisStatus {
    /// Solved (to full or reduced accuracy): a metric was produced.
    Solved,
    /// The constraints cannot be met at this `λ`, `ε`, condition cap and basis.
    Infeasible,
    /// The solver stopped without an answer (iterations, numerical trouble).
    Failed,
}

/// The result of [`synthesize`].
#[derive(Debug, Clone)]
pub struct Synthesis {
    /// What happened.
    pub status: SynthesisStatus,
    /// Clarabel's own status.
    pub solver_status: String,
    /// The metric, when solved.
    pub metric: Option<Metric>,
    /// The settings used.
    pub settings: SynthesisSettings,
    /// `(w̲, w̄)` of the SDP solution (at the samples).
    pub sdp_bounds: (f64, f64),
    /// Number of sampled states of C1.
    pub samples: usize,
    /// Number of decision variables.
    pub variables: usize,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall-clock seconds (build + solve).
    pub seconds: f64,
}

impl Synthesis {
    /// A JSON record for the metric file's `synthesis` field.
    pub fn record(&self) -> serde_json::Value {
        serde_json::json!({
            "status": self.status,
            "solver_status": self.solver_status,
            "lambda": self.settings.lambda,
            "epsilon": self.settings.epsilon,
            "condition_cap": self.settings.condition_cap,
            "regularization": self.settings.regularization,
            "points": self.settings.points,
            "samples": self.samples,
            "variables": self.variables,
            "iterations": self.iterations,
            "seconds": self.seconds,
            "sdp_w_lower": self.sdp_bounds.0,
            "sdp_w_upper": self.sdp_bounds.1,
        })
    }
}

/// `svec` index of entry `(r, c)`, `r ≤ c`, of a symmetric matrix (upper triangle, column by
/// column).
fn svec_index(r: usize, c: usize) -> usize {
    c * (c + 1) / 2 + r
}

/// Appends `sign · svec(g)` as column `col` from row `row0` on.
fn push_svec(g: &DMatrix<f64>, sign: f64, row0: usize, col: usize, t: &mut Triplets) {
    let p = g.nrows();
    for c in 0..p {
        for r in 0..=c {
            let v = if r == c {
                g[(r, c)]
            } else {
                std::f64::consts::SQRT_2 * g[(r, c)]
            };
            if v.abs() > 1e-14 {
                t.push(row0 + svec_index(r, c), col, sign * v);
            }
        }
    }
}

#[derive(Default)]
struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    fn push(&mut self, r: usize, c: usize, v: f64) {
        self.rows.push(r);
        self.cols.push(c);
        self.vals.push(v);
    }
}

/// Solves the SDP for `system` over `domain` with the given basis and settings.
pub fn synthesize(
    system: &dyn ControlAffineSystem,
    basis: &Basis,
    domain: &Bounds,
    settings: &SynthesisSettings,
) -> Result<Synthesis> {
    let start = Instant::now();
    let (n, m) = (system.state_dim(), system.input_dim());
    if domain.dim() != n {
        return Err(Error::Dimension {
            what: "synthesis box".into(),
            expected: n,
            got: domain.dim(),
        });
    }
    if !(settings.lambda > 0.0 && settings.epsilon > 0.0) {
        return Err(Error::setting(
            "lambda/epsilon",
            format!(
                "need λ > 0 and ε > 0, got {}, {}",
                settings.lambda, settings.epsilon
            ),
        ));
    }
    if let Some(c) = settings.condition_cap
        && !(c >= 1.0)
    {
        return Err(Error::setting(
            "condition_cap",
            format!("need a cap ≥ 1, got {c}"),
        ));
    }
    let coords = basis.coordinates();
    if let Some(&i) = coords.iter().find(|&&i| i >= n) {
        return Err(Error::setting(
            "basis",
            format!("coordinate {i} out of range for state dimension {n}"),
        ));
    }
    let grid = Grid::new(domain, &settings.points)?;
    let bound_points: Vec<usize> = (0..n)
        .map(|i| {
            if coords.contains(&i) {
                settings.points[i]
            } else {
                1
            }
        })
        .collect();
    let bound_grid = Grid::new(domain, &bound_points)?;

    // Constant B, its annihilator and the frame Q = [B⊥ B̃].
    let mut x = DVector::zeros(n);
    grid.state(0, &mut x);
    let mut b0 = DMatrix::zeros(n, m);
    system.b(&x, &mut b0);
    let mut b = DMatrix::zeros(n, m);
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        system.b(&x, &mut b);
        if (&b - &b0).amax() > 1e-12 * (1.0 + b0.amax()) {
            return Err(Error::setting(
                "system",
                format!(
                    "SDP synthesis needs a constant input matrix B; `{}` has a state-dependent one",
                    system.name()
                ),
            ));
        }
    }
    let mut b_perp = DMatrix::zeros(n, n - m);
    system.b_perp(&x, &mut b_perp);
    let b_range = b0.clone().qr().q();
    let p = n - m;
    let mut q_frame = DMatrix::zeros(n, n);
    q_frame.view_mut((0, 0), (n, p)).copy_from(&b_perp);
    q_frame
        .view_mut((0, p), (n, m))
        .copy_from(&b_range.columns(0, m));

    // Killed blocks: functions that depend on an actuated coordinate.
    let actuated: Vec<bool> = (0..n).map(|i| b0.row(i).amax() > 1e-14).collect();
    let kb = basis.len();
    let killed: Vec<bool> = (0..kb)
        .map(|k| {
            coords
                .iter()
                .enumerate()
                .any(|(j, &i)| actuated[i] && basis.depends_on(k, j))
        })
        .collect();

    // Symmetric unit matrices in the Q frame and the variable list.
    let mut pairs = Vec::new();
    for c in 0..n {
        for r in 0..=c {
            pairs.push((r, c));
        }
    }
    let unit: Vec<DMatrix<f64>> = pairs
        .iter()
        .map(|&(r, c)| {
            let mut e = DMatrix::zeros(n, n);
            e[(r, c)] = 1.0;
            e[(c, r)] = 1.0;
            &q_frame * e * q_frame.transpose()
        })
        .collect();
    let mut vars: Vec<(usize, usize)> = Vec::new(); // (function k, pair index)
    for k in 0..kb {
        for (pi, &(r, c)) in pairs.iter().enumerate() {
            if killed[k] && r < p && c < p {
                continue;
            }
            vars.push((k, pi));
        }
    }
    let nv = vars.len() + 2;
    let (w_lo, w_up) = (vars.len(), vars.len() + 1);

    let exps = basis.exponents();
    let mut powers = vec![0.0; basis.scratch_len()];
    let mut phi = vec![0.0; kb];
    let np = coords.len();
    let mut dphi = vec![0.0; kb * np.max(1)];
    let mut z = vec![0.0; np];
    let mut eval_basis = |x: &DVector<f64>, phi: &mut [f64], dphi: &mut [f64]| {
        for (j, &i) in coords.iter().enumerate() {
            z[j] = x[i];
        }
        basis.eval(&z, &exps, &mut powers, phi, dphi);
    };

    let mut t = Triplets::default();
    let mut bvec = Vec::new();
    let mut cones = Vec::new();
    // w̲ ≥ 1  ⇔  s = −1 − (−w̲) ≥ 0.
    t.push(0, w_lo, -1.0);
    bvec.push(-1.0);
    let mut rows_nonneg = 1;
    if let Some(cap) = settings.condition_cap {
        // c·w̲ − w̄ ≥ 0.
        t.push(1, w_lo, -cap);
        t.push(1, w_up, 1.0);
        bvec.push(0.0);
        rows_nonneg += 1;
    }
    cones.push(SupportedConeT::NonnegativeConeT(rows_nonneg));
    let mut row = rows_nonneg;

    // C1 at every sample.
    let tri_p = p * (p + 1) / 2;
    let mut f = DVector::zeros(n);
    let mut a = DMatrix::zeros(n, n);
    let lambda = settings.lambda;
    let contrib: Vec<DMatrix<f64>> = unit
        .iter()
        .map(|s| b_perp.transpose() * s * &b_perp)
        .collect();
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        eval_basis(&x, &mut phi, &mut dphi);
        system.f(&x, &mut f);
        system.df_dx(&x, &mut a);
        let lie: Vec<f64> = (0..kb)
            .map(|k| (0..np).map(|j| f[coords[j]] * dphi[k * np + j]).sum())
            .collect();
        let sym: Vec<DMatrix<f64>> = unit
            .iter()
            .map(|s| {
                let h = b_perp.transpose() * &a * s * &b_perp;
                &h + h.transpose()
            })
            .collect();
        for (v, &(k, pi)) in vars.iter().enumerate() {
            if phi[k] == 0.0 && lie[k] == 0.0 {
                continue;
            }
            let g = phi[k] * (&sym[pi] + 2.0 * lambda * &contrib[pi]) - lie[k] * &contrib[pi];
            push_svec(&g, 1.0, row, v, &mut t);
        }
        bvec.extend(std::iter::repeat_n(0.0, tri_p));
        // Margin ε·w̲ (scale-invariant): s = −Σ x_v G_v − ε w̲ I, so A_{:,w̲} = +ε svec(I).
        for i in 0..p {
            t.push(row + svec_index(i, i), w_lo, settings.epsilon);
        }
        cones.push(SupportedConeT::PSDTriangleConeT(p));
        row += tri_p;
    }

    // Bounds at every sample of the coordinates W depends on.
    let tri_n = n * (n + 1) / 2;
    let identity = DMatrix::<f64>::identity(n, n);
    for s in 0..bound_grid.len() {
        bound_grid.state(s, &mut x);
        eval_basis(&x, &mut phi, &mut dphi);
        // W − w̲ I ⪰ 0: s = Σ φ_k S_v − w̲ I.
        for (v, &(k, pi)) in vars.iter().enumerate() {
            if phi[k] != 0.0 {
                push_svec(&(phi[k] * &unit[pi]), -1.0, row, v, &mut t);
            }
        }
        push_svec(&identity, 1.0, row, w_lo, &mut t);
        bvec.extend(std::iter::repeat_n(0.0, tri_n));
        cones.push(SupportedConeT::PSDTriangleConeT(n));
        row += tri_n;
        // w̄ I − W ⪰ 0.
        for (v, &(k, pi)) in vars.iter().enumerate() {
            if phi[k] != 0.0 {
                push_svec(&(phi[k] * &unit[pi]), 1.0, row, v, &mut t);
            }
        }
        push_svec(&identity, -1.0, row, w_up, &mut t);
        bvec.extend(std::iter::repeat_n(0.0, tri_n));
        cones.push(SupportedConeT::PSDTriangleConeT(n));
        row += tri_n;
    }
    debug_assert_eq!(bvec.len(), row);

    let a_mat = CscMatrix::new_from_triplets(row, nv, t.rows, t.cols, t.vals);
    let reg = settings.regularization.max(0.0);
    let p_mat = if reg > 0.0 {
        let d: Vec<usize> = (0..vars.len()).collect();
        // Off-diagonal unit entries count twice in the Frobenius norm (Q is orthonormal).
        let vals: Vec<f64> = vars
            .iter()
            .map(|&(_, pi)| {
                if pairs[pi].0 == pairs[pi].1 {
                    reg
                } else {
                    2.0 * reg
                }
            })
            .collect();
        CscMatrix::new_from_triplets(nv, nv, d.clone(), d, vals)
    } else {
        CscMatrix::zeros((nv, nv))
    };
    let mut q = vec![0.0; nv];
    q[w_up] = 1.0;
    let solver_settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(settings.max_iterations)
        .build()
        .map_err(|e| Error::setting("max_iterations", format!("{e:?}")))?;
    // Clarabel's PSD cones call OpenBLAS: one thread unless the user asks for more.
    crate::numerics::lapack::single_threaded_unless_asked();
    let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &bvec, &cones, solver_settings)
        .map_err(|e| Error::setting("synthesis", format!("the SDP could not be set up: {e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => SynthesisStatus::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            SynthesisStatus::Infeasible
        }
        _ => SynthesisStatus::Failed,
    };
    let sdp_bounds = (sol.x[w_lo], sol.x[w_up]);
    let mut metric = None;
    if status == SynthesisStatus::Solved {
        let mut coefficients = vec![DMatrix::zeros(n, n); kb];
        for (v, &(k, pi)) in vars.iter().enumerate() {
            coefficients[k] += sol.x[v] * &unit[pi];
        }
        for w in &mut coefficients {
            let sym = 0.5 * (&*w + w.transpose());
            *w = sym;
        }
        let draft = Metric::new(
            system.name(),
            basis.clone(),
            coefficients,
            lambda,
            (1.0, 1.0),
            domain.clone(),
        )?;
        let dense: Vec<usize> = bound_points
            .iter()
            .map(|&k| if k > 1 { 4 * (k - 1) + 1 } else { 1 })
            .collect();
        let (lo, hi) = eigen_extremes(&draft, &Grid::new(domain, &dense)?);
        metric = Some(if lo > 0.0 {
            draft.with_w_bounds(lo / 1.005, hi * 1.005)?
        } else {
            draft.with_w_bounds(
                sdp_bounds.0.max(1e-12),
                sdp_bounds.1.max(sdp_bounds.0.max(1e-12)),
            )?
        });
    }
    Ok(Synthesis {
        status,
        solver_status: format!("{:?}", sol.status),
        metric,
        settings: settings.clone(),
        sdp_bounds,
        samples: grid.len(),
        variables: nv,
        iterations: sol.iterations,
        seconds: start.elapsed().as_secs_f64(),
    })
}
