//! The decision variables of the dual-metric SDP and how `B` shapes them (theory.md §4.2,
//! §4.3): the frame the coefficients are written in, which blocks are fixed at zero, and
//! whether the Killing condition C2 is imposed by that parametrisation or by equalities at
//! the samples.
//!
//! With `B` sampled at every state of the grid:
//!
//! * **constant `B`**, or **constant annihilator** (`B⊥(x₀)ᵀB(x_s) = 0` at every sample: the
//!   range of `B` does not move, as for the cart-pole's `B(θ)`): then `B⊥ᵀ ∂b_j/∂x = 0`, C2
//!   reduces to `Σ_i b_ij ∂_i W⊥ = 0`, and it holds exactly when `W⊥ = B⊥ᵀWB⊥` does not
//!   depend on a coordinate that `B` moves. Each `W_k = QY_kQᵀ` in the frame `Q = [B⊥ B̃]`,
//!   and `(Y_k)_⊥⊥` is no variable for a function of a moved coordinate;
//! * **varying annihilator**: every `W_k` is a free symmetric matrix, C1 uses `B⊥(x_s)` at
//!   each sample and C2 is one matrix equality per sample and input column.

use nalgebra::{DMatrix, DVector};

use super::basis::Basis;
use super::sampling::Grid;
use crate::system::ControlAffineSystem;

/// Entrywise tolerance (relative to `1 + max|B|`) of the sample comparisons.
const SAME: f64 = 1e-12;

/// How `B` varies over the samples.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum InputFrame {
    /// `B⊥` is the same at every sample (`constant_b`: `B` itself is); C2 by parametrisation.
    Fixed {
        /// The annihilator.
        b_perp: DMatrix<f64>,
        /// Whether `B` is the same at every sample.
        constant_b: bool,
    },
    /// `B⊥(x)` moves; C2 as equalities at the samples.
    Varying,
}

/// The variables of the SDP.
pub(super) struct Layout {
    /// How `B` varies.
    pub frame: InputFrame,
    /// `n − m`.
    pub p: usize,
    /// Index pairs `(r, c)`, `r ≤ c`, of the symmetric unit matrices.
    pub pairs: Vec<(usize, usize)>,
    /// `Q E_rc Qᵀ` for every pair (`Q = I` for a varying annihilator).
    pub unit: Vec<DMatrix<f64>>,
    /// `(basis function k, pair index)` of every coefficient variable.
    pub vars: Vec<(usize, usize)>,
}

impl Layout {
    /// The columns of `w̲` and `w̄` (after the coefficients).
    pub fn w_lo(&self) -> usize {
        self.vars.len()
    }
    pub fn w_up(&self) -> usize {
        self.vars.len() + 1
    }
    /// Number of decision variables.
    pub fn variables(&self) -> usize {
        self.vars.len() + 2
    }

    /// The layout for `system` on the samples of `grid`.
    pub fn new(system: &dyn ControlAffineSystem, basis: &Basis, grid: &Grid) -> Self {
        let (n, m) = (system.state_dim(), system.input_dim());
        let p = n - m;
        let (frame, q_frame, moved) = classify(system, grid);
        let coords = basis.coordinates();
        let killed: Vec<bool> = (0..basis.len())
            .map(|k| {
                matches!(frame, InputFrame::Fixed { .. })
                    && coords
                        .iter()
                        .enumerate()
                        .any(|(j, &i)| moved[i] && basis.depends_on(k, j))
            })
            .collect();
        let pairs: Vec<(usize, usize)> =
            (0..n).flat_map(|c| (0..=c).map(move |r| (r, c))).collect();
        let unit = pairs
            .iter()
            .map(|&(r, c)| {
                let mut e = DMatrix::zeros(n, n);
                e[(r, c)] = 1.0;
                e[(c, r)] = 1.0;
                &q_frame * e * q_frame.transpose()
            })
            .collect();
        let mut vars = Vec::new();
        for (k, &kill) in killed.iter().enumerate() {
            for (pi, &(r, c)) in pairs.iter().enumerate() {
                if !(kill && r < p && c < p) {
                    vars.push((k, pi));
                }
            }
        }
        Self {
            frame,
            p,
            pairs,
            unit,
            vars,
        }
    }

    /// `B⊥` at `x`: the fixed one, or the system's at `x`.
    pub fn b_perp_at(&self, system: &dyn ControlAffineSystem, x: &DVector<f64>) -> DMatrix<f64> {
        match &self.frame {
            InputFrame::Fixed { b_perp, .. } => b_perp.clone(),
            InputFrame::Varying => {
                let (n, m) = (system.state_dim(), system.input_dim());
                let mut b_perp = DMatrix::zeros(n, n - m);
                system.b_perp(x, &mut b_perp);
                b_perp
            }
        }
    }

    /// A short name of how C2 is imposed, for the synthesis record.
    pub fn killing_method(&self) -> &'static str {
        match self.frame {
            InputFrame::Fixed {
                constant_b: true, ..
            } => "parametrised_constant_b",
            InputFrame::Fixed { .. } => "parametrised_constant_annihilator",
            InputFrame::Varying => "sampled_equalities",
        }
    }
}

/// The frame, `Q`, and the coordinates `B` moves (a non-zero row at some sample).
fn classify(
    system: &dyn ControlAffineSystem,
    grid: &Grid,
) -> (InputFrame, DMatrix<f64>, Vec<bool>) {
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut x = DVector::zeros(n);
    grid.state(0, &mut x);
    let mut b0 = DMatrix::zeros(n, m);
    system.b(&x, &mut b0);
    let mut b_perp = DMatrix::zeros(n, n - m);
    system.b_perp(&x, &mut b_perp);
    let (mut constant_b, mut constant_perp) = (true, true);
    let mut moved: Vec<bool> = (0..n).map(|i| b0.row(i).amax() > 1e-14).collect();
    let mut b = DMatrix::zeros(n, m);
    for s in 1..grid.len() {
        grid.state(s, &mut x);
        system.b(&x, &mut b);
        let tol = SAME * (1.0 + b.amax().max(b0.amax()));
        constant_b &= (&b - &b0).amax() <= tol;
        constant_perp &= (b_perp.transpose() * &b).amax() <= tol;
        for (i, moved) in moved.iter_mut().enumerate() {
            *moved |= b.row(i).amax() > 1e-14;
        }
    }
    if !constant_perp {
        return (InputFrame::Varying, DMatrix::identity(n, n), moved);
    }
    let b_range = b0.clone().qr().q();
    let p = n - m;
    let mut q_frame = DMatrix::zeros(n, n);
    q_frame.view_mut((0, 0), (n, p)).copy_from(&b_perp);
    q_frame
        .view_mut((0, p), (n, m))
        .copy_from(&b_range.columns(0, m));
    let frame = InputFrame::Fixed { b_perp, constant_b };
    (frame, q_frame, moved)
}
