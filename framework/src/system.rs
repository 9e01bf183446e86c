//! The system class of the paper (theory.md §1.1) and the simulator's ground truth.
//!
//! A [`ControlAffineSystem`] is the *known* model `ẋ = f(x) + B(x) u`; an [`Uncertainty`] is
//! the unknown matched term `h(x)` of the actual plant `ẋ = f(x) + B(x)(u + h(x))`. The
//! controller and the planner only ever see the former; the simulator adds the latter.
//!
//! Conventions: states `x ∈ ℝⁿ`, inputs `u ∈ ℝᵐ`, `B(x) ∈ ℝ^{n×m}` of full column rank
//! (Assumption 2). Outputs are written into caller-provided buffers so that a control step
//! does not allocate.
//!
//! # Implementing a system
//!
//! Six methods are required; Jacobians default to central differences, `B†` and `B⊥` to
//! their numerical forms, and the optional capabilities (closed-form Jacobians, drift
//! enclosures, a synthesis preset) to none. A double integrator `ṗ = v, v̇ = u`:
//!
//! ```
//! use cl1::{Bounds, ControlAffineSystem};
//! use nalgebra::{DMatrix, DVector};
//!
//! #[derive(Debug)]
//! struct DoubleIntegrator;
//!
//! impl ControlAffineSystem for DoubleIntegrator {
//!     fn name(&self) -> &str {
//!         "double_integrator"
//!     }
//!     fn state_dim(&self) -> usize {
//!         2
//!     }
//!     fn input_dim(&self) -> usize {
//!         1
//!     }
//!     fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
//!         out[0] = x[1];
//!         out[1] = 0.0;
//!     }
//!     fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
//!         out.fill(0.0);
//!         out[(1, 0)] = 1.0;
//!     }
//!     fn state_bounds(&self) -> Bounds {
//!         Bounds::from_slices(&[-10.0, -2.0], &[10.0, 2.0]).unwrap()
//!     }
//!     fn input_bounds(&self) -> Bounds {
//!         Bounds::from_slices(&[-1.0], &[1.0]).unwrap()
//!     }
//!     fn position_coordinates(&self) -> [usize; 2] {
//!         [0, 1]
//!     }
//! }
//!
//! let sys = DoubleIntegrator;
//! let x = DVector::from_vec(vec![0.5, -0.25]);
//! // The default Jacobian is central differences of `f`: ∂f/∂x = [[0, 1], [0, 0]].
//! let mut a = DMatrix::zeros(2, 2);
//! sys.df_dx(&x, &mut a);
//! assert!((a - DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0])).amax() < 1e-6);
//! // `B†` is the left inverse of `B` and `B⊥` spans the unactuated direction.
//! let (mut b, mut pinv, mut perp) = (DMatrix::zeros(2, 1), DMatrix::zeros(1, 2), DMatrix::zeros(2, 1));
//! sys.b(&x, &mut b);
//! sys.b_pinv(&x, &mut pinv);
//! sys.b_perp(&x, &mut perp);
//! assert!((&pinv * &b)[(0, 0)] - 1.0 < 1e-12);
//! assert!((perp.transpose() * &b).amax() < 1e-12);
//! ```

use std::fmt::Debug;

use nalgebra::{DMatrix, DVector, Point2};

use crate::numerics::{Bounds, Interval, central_jacobian, central_matrix_derivative};

/// Analytic Jacobians of a system, offered through
/// [`ControlAffineSystem::analytic_jacobians`].
pub trait AnalyticJacobians: Send + Sync {
    /// `∂f/∂x (x)`, an `n × n` matrix.
    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>);
    /// `∂B/∂x_k (x)`, an `n × m` matrix (zero for the built-in models, whose `B` is constant).
    fn db_dx(&self, x: &DVector<f64>, k: usize, out: &mut DMatrix<f64>);
    /// Whether `B` does not depend on `x` (every `∂B/∂x_k = 0`), so callers may skip the
    /// `n` calls to [`AnalyticJacobians::db_dx`] (both built-in models: theory.md §1.3).
    fn input_matrix_is_constant(&self) -> bool {
        false
    }
}

/// Closed-form enclosures of the drift over a box, offered through
/// [`ControlAffineSystem::drift_bounds`]: what the certificate needs to bound `sup ‖f‖`,
/// `sup ‖f_I‖` and `sup ‖∂f_I/∂x‖` rigorously (by branch and bound over cells of the box)
/// instead of sampling them.
pub trait DriftBounds: Send + Sync {
    /// The state coordinates `f` depends on (the search splits only these).
    fn drift_coordinates(&self) -> &[usize];
    /// For every `x` in the box `cell`: `range[i].lo ≤ f_i(x) ≤ range[i].hi` (`n` entries).
    /// Coordinates outside [`DriftBounds::drift_coordinates`] may be unbounded.
    fn drift_range(&self, cell: &Bounds, range: &mut [Interval]);
    /// For every `x` in `cell`: `|∂f_i/∂x_j (x)| ≤ out[(i, j)]` (`n × n`).
    fn drift_jacobian_abs(&self, cell: &Bounds, out: &mut DMatrix<f64>);
    /// For every `x` in `cell`: `lo[(i, j)] ≤ ∂f_i/∂x_j (x) ≤ hi[(i, j)]`, if the model
    /// encloses its Jacobian with signs (returns false otherwise, the default). Used to prove
    /// the CCM condition over boxes.
    fn drift_jacobian_range(
        &self,
        _cell: &Bounds,
        _lo: &mut DMatrix<f64>,
        _hi: &mut DMatrix<f64>,
    ) -> bool {
        false
    }
}

/// A control-affine model `ẋ = f(x) + B(x) u` (theory.md §1.1).
///
/// Object-safe: the framework holds systems as `Arc<dyn ControlAffineSystem>`. Only the
/// dimensions, `f`, `B`, the bounds and the position map are required; derivatives,
/// pseudo-inverses and annihilators have numerical defaults that a model overrides when it
/// knows them in closed form.
pub trait ControlAffineSystem: Send + Sync + Debug {
    /// The registered name (the world file's `type`).
    fn name(&self) -> &str;
    /// State dimension `n`.
    fn state_dim(&self) -> usize;
    /// Input dimension `m`.
    fn input_dim(&self) -> usize;
    /// Writes the drift `f(x)` (length `n`) into `out`.
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>);
    /// Writes the input matrix `B(x)` (`n × m`) into `out`.
    fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>);

    /// The compact set of states on which the model, the metric and the guarantees are used.
    /// Coordinates the dynamics do not depend on may be unbounded.
    fn state_bounds(&self) -> Bounds;
    /// The admissible inputs.
    fn input_bounds(&self) -> Bounds;
    /// Indices of the planar position `(p_x, p_y)` in the state (what the world sees).
    fn position_coordinates(&self) -> [usize; 2];

    /// Indices of angle coordinates, wrapped into `(−π, π]` by the simulator.
    fn angle_coordinates(&self) -> &[usize] {
        &[]
    }
    /// Human-readable state names, for tables and CSV headers.
    fn state_names(&self) -> Vec<String> {
        (0..self.state_dim()).map(|i| format!("x_{i}")).collect()
    }
    /// The unit of each state coordinate (`"m"`, `"rad"`, `"m/s"`, …), for axis labels and
    /// tables; an empty string is no unit (the label shows the name alone), the default for
    /// every coordinate. Figures label the world's axes `name [unit]` from
    /// [`ControlAffineSystem::position_coordinates`], and call the tube around the plan a
    /// *position* tube with a length unit only when both position coordinates share a unit.
    fn state_units(&self) -> Vec<String> {
        vec![String::new(); self.state_dim()]
    }
    /// Human-readable input names.
    fn input_names(&self) -> Vec<String> {
        (0..self.input_dim()).map(|i| format!("u_{i}")).collect()
    }
    /// Radius of the disc the vehicle occupies (obstacles are inflated by it).
    fn vehicle_radius(&self) -> f64 {
        0.0
    }
    /// An input that holds the vehicle at rest where it can rest (the quadrotor's hover
    /// thrust), or zero; planners use it as the reference input and the warm start.
    fn trim_input(&self) -> DVector<f64> {
        DVector::zeros(self.input_dim())
    }
    /// Closed-form Jacobians, if the model has them.
    fn analytic_jacobians(&self) -> Option<&dyn AnalyticJacobians> {
        None
    }
    /// Closed-form enclosures of `f` and `∂f/∂x` over boxes, if the model has them (the
    /// certificate then bounds the drift's suprema rigorously; otherwise it samples them and
    /// says so).
    fn drift_bounds(&self) -> Option<&dyn DriftBounds> {
        None
    }
    /// The metric-synthesis settings this model recommends when the user gives none (basis,
    /// box, λ, ε, samples: [`crate::ccm::SynthesisPreset::new`]), if it has them; without,
    /// `cl1 metric synth` and `[metric] synthesize` use the generic preset and say so.
    fn synthesis_preset(&self) -> Option<crate::Result<crate::ccm::SynthesisPreset>> {
        None
    }

    /// The model's physical parameters as a JSON object (`{"mass": 0.486, "gravity": 9.81}`),
    /// for the components built for this system that need them — a truth whose `h(x)` is
    /// stated in terms of the model's masses, lengths or gravity reads them here instead of
    /// repeating them in its own world-file table ([`read_parameters`]). `None` (the default):
    /// the model publishes none.
    ///
    /// The contract: the object holds the parameters `f` and `B` are computed from, under the
    /// names of the system's own world-file table and in its units (a built-in system returns
    /// its whole parameter table, defaults filled in), so that what a truth reads is what the
    /// model uses. It is JSON text rather than a Rust value because it crosses the plugin
    /// boundary, where only the host's and the plugin's shared types may (factories take
    /// their parameters as JSON text for the same reason).
    fn parameters(&self) -> Option<String> {
        None
    }

    /// The planar position of state `x`.
    fn position(&self, x: &DVector<f64>) -> Point2<f64> {
        let [i, j] = self.position_coordinates();
        Point2::new(x[i], x[j])
    }
    /// `∂f/∂x (x)`: analytic when offered, central differences otherwise.
    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        match self.analytic_jacobians() {
            Some(j) => j.df_dx(x, out),
            None => central_jacobian(self.state_dim(), x, out, |x, y| self.f(x, y)),
        }
    }
    /// `∂B/∂x_k (x)`: analytic when offered, central differences otherwise.
    fn db_dx(&self, x: &DVector<f64>, k: usize, out: &mut DMatrix<f64>) {
        match self.analytic_jacobians() {
            Some(j) => j.db_dx(x, k, out),
            None => {
                central_matrix_derivative(self.state_dim(), self.input_dim(), x, k, out, |x, b| {
                    self.b(x, b)
                })
            }
        }
    }
    /// The Moore–Penrose inverse `B† = (BᵀB)⁻¹Bᵀ` (`m × n`, theory.md §1.3), computed by SVD.
    fn b_pinv(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let mut b = DMatrix::zeros(self.state_dim(), self.input_dim());
        self.b(x, &mut b);
        *out = b
            .pseudo_inverse(1e-12)
            .unwrap_or_else(|_| DMatrix::zeros(self.input_dim(), self.state_dim()));
    }
    /// An annihilator `B⊥` (`n × (n−m)`, orthonormal columns) with `B⊥ᵀ B = 0`, from the SVD.
    fn b_perp(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let (n, m) = (self.state_dim(), self.input_dim());
        let mut b = DMatrix::zeros(n, m);
        self.b(x, &mut b);
        // The last n − m left singular vectors of B span ker Bᵀ.
        let full = b.clone().resize(n, n, 0.0);
        let svd = full.svd(true, false);
        let u = svd.u.expect("requested U");
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &c| svd.singular_values[c].total_cmp(&svd.singular_values[a]));
        out.resize_mut(n, n - m, 0.0);
        for (col, &k) in order[m..].iter().enumerate() {
            out.set_column(col, &u.column(k));
        }
    }
    /// The known model's vector field `f(x) + B(x) u`, written into `out`.
    fn dynamics(&self, x: &DVector<f64>, u: &DVector<f64>, out: &mut DVector<f64>) {
        self.f(x, out);
        let mut b = DMatrix::zeros(self.state_dim(), self.input_dim());
        self.b(x, &mut b);
        out.gemv(1.0, &b, u, 1.0);
    }
}

/// The JSON text a [`ControlAffineSystem::parameters`] implementation returns for its
/// parameter struct (`Some(serde_json::to_string(params))`; `None` only if serialisation fails,
/// which a struct of numbers cannot).
pub fn publish_parameters<T: serde::Serialize>(params: &T) -> Option<String> {
    serde_json::to_string(params).ok()
}

/// Reads the parameters `system` publishes ([`ControlAffineSystem::parameters`]) into `T`, a
/// struct of the fields the caller needs (without `deny_unknown_fields`, so the system's
/// other parameters are ignored). `who` names the caller in the error, an
/// [`crate::Error::InvalidSetting`] at `type` when the system publishes no parameters or
/// lacks one that `T` requires.
pub fn read_parameters<T: serde::de::DeserializeOwned>(
    system: &dyn ControlAffineSystem,
    who: &str,
) -> crate::Result<T> {
    let text = system.parameters().ok_or_else(|| {
        crate::Error::setting(
            "type",
            format!(
                "`{who}` reads the parameters of its system, but `{}` publishes none \
                 (ControlAffineSystem::parameters returns None)",
                system.name()
            ),
        )
    })?;
    serde_json::from_str(&text).map_err(|e| {
        crate::Error::setting(
            "type",
            format!(
                "`{who}` cannot read the parameters of `{}` ({text}): {e}",
                system.name()
            ),
        )
    })
}

/// The simulator's true matched uncertainty `h(x) ∈ ℝᵐ` (theory.md §1.1). Never visible to the
/// controller or the planner; the GP learns it from data (theory.md §1.4).
pub trait Uncertainty: Send + Sync + Debug {
    /// The registered name (the world file's `type`).
    fn name(&self) -> &str;
    /// The state dimension it expects.
    fn state_dim(&self) -> usize;
    /// The input dimension `m` of `h(x)`.
    fn input_dim(&self) -> usize;
    /// Writes `h(x)` into `out`.
    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>);
    /// `∂h/∂x (x)` (`m × n`); central differences unless the model overrides it.
    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        central_jacobian(self.input_dim(), x, out, |x, y| self.h(x, y));
    }
}
