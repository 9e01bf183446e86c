//! A kinematic bicycle: the car-like robot whose steering gain scales with its speed
//! (theory.md §7.5).
//!
//! State `x = (p_x, p_y, θ, v)`, input `u = (κ, a)` (path curvature `κ = tan δ / L` for a
//! steering angle δ and wheelbase L, and acceleration):
//!
//! ```text
//! ẋ = f(x) + B(x) u,   f(x) = (v cos θ, v sin θ, 0, 0)ᵀ,   B(x) = [0 0; 0 0; v 0; 0 1].
//! ```
//!
//! * `∂f/∂x` is the Dubins car's (rows `(0, 0, −v sin θ, cos θ)`, `(0, 0, v cos θ, sin θ)`);
//! * `B` depends on `v`, which its second column actuates: `∂B/∂v = e₂e₀ᵀ` (the `(θ, κ)`
//!   entry), zero in the other coordinates;
//! * `B† = [0 0 1/v 0; 0 0 0 1]`, `B⊥ = [I₂; 0₂ₓ₂]` (constant: B's zero rows do not move).
//!
//! With the annihilator constant and `f` the car's, the car's CCM conditions and the
//! bicycle's coincide: `B⊥ᵀ(∂_{b_κ}W − (∂b_κ/∂x)W − W(∂b_κ/∂x)ᵀ)B⊥ = v B⊥ᵀ∂_θW B⊥`, because
//! `∂b_κ/∂x = e₂e₃ᵀ` and `B⊥ᵀe₂ = 0` (theory.md §7.5). `θ ∈ [−π, π]`, `v ∈ [v_min, v_max]`
//! (`v_min > 0` keeps B of full column rank), `|κ| ≤ κ_max`, `|a| ≤ a_max`.

use cl1::ccm::SynthesisPreset;
use cl1::numerics::Interval;
use cl1::{AnalyticJacobians, Bounds, ControlAffineSystem, DriftBounds, Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::zeroed_matrix;
use crate::car_kinematics;
use crate::checks;

/// Parameters of [`KinematicBicycle`]; every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KinematicBicycleParams {
    /// Lowest admissible speed `v_min` in m/s (default 1; positive: the steering gain is v).
    pub v_min: f64,
    /// Highest admissible speed `v_max` in m/s (default 2).
    pub v_max: f64,
    /// Curvature limit `κ_max = tan δ_max / L` in 1/m (default 2: a 0.5 m turning radius).
    pub curvature_max: f64,
    /// Acceleration limit `a_max` in m/s² (default 3).
    pub accel_max: f64,
    /// Radius of the disc the vehicle occupies, in m (default 0.1).
    pub radius: f64,
}

impl Default for KinematicBicycleParams {
    fn default() -> Self {
        Self {
            v_min: 1.0,
            v_max: 2.0,
            curvature_max: 2.0,
            accel_max: 3.0,
            radius: 0.1,
        }
    }
}

impl KinematicBicycleParams {
    /// Checks that every value is finite, `0 < v_min < v_max`, `curvature_max > 0`,
    /// `accel_max > 0` and `radius ≥ 0`; the error names the offending parameter.
    pub fn validate(&self) -> Result<()> {
        checks::positive("v_min", self.v_min)?;
        checks::finite("v_max", self.v_max)?;
        if self.v_min >= self.v_max {
            return Err(Error::setting(
                "v_max",
                format!(
                    "expected v_max > v_min = {}, got {}",
                    self.v_min, self.v_max
                ),
            ));
        }
        checks::positive("curvature_max", self.curvature_max)?;
        checks::positive("accel_max", self.accel_max)?;
        checks::non_negative("radius", self.radius)
    }
}

/// The kinematic bicycle `ṗ = v (cos θ, sin θ)`, `θ̇ = vκ`, `v̇ = a` (theory.md §7.5).
///
/// Deserialises from [`KinematicBicycleParams`] and validates them; serialises back to them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "KinematicBicycleParams", into = "KinematicBicycleParams")]
pub struct KinematicBicycle {
    params: KinematicBicycleParams,
}

impl KinematicBicycle {
    /// State dimension `n = 4`.
    pub const STATE_DIM: usize = 4;
    /// Input dimension `m = 2`.
    pub const INPUT_DIM: usize = 2;

    /// A bicycle with the given parameters; fails when [`KinematicBicycleParams::validate`]
    /// does.
    pub fn new(params: KinematicBicycleParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The (validated) parameters.
    pub fn params(&self) -> &KinematicBicycleParams {
        &self.params
    }
}

impl TryFrom<KinematicBicycleParams> for KinematicBicycle {
    type Error = Error;

    fn try_from(params: KinematicBicycleParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<KinematicBicycle> for KinematicBicycleParams {
    fn from(bike: KinematicBicycle) -> Self {
        bike.params
    }
}

impl ControlAffineSystem for KinematicBicycle {
    fn name(&self) -> &str {
        "kinematic_bicycle"
    }

    fn state_dim(&self) -> usize {
        Self::STATE_DIM
    }

    fn input_dim(&self) -> usize {
        Self::INPUT_DIM
    }

    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        car_kinematics::drift(x, out);
    }

    fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
        out[(2, 0)] = x[3];
        out[(3, 1)] = 1.0;
    }

    fn state_bounds(&self) -> Bounds {
        car_kinematics::state_bounds(self.params.v_min, self.params.v_max)
    }

    fn input_bounds(&self) -> Bounds {
        let p = &self.params;
        Bounds {
            lower: DVector::from_column_slice(&[-p.curvature_max, -p.accel_max]),
            upper: DVector::from_column_slice(&[p.curvature_max, p.accel_max]),
        }
    }

    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }

    fn angle_coordinates(&self) -> &[usize] {
        &[2]
    }

    fn state_names(&self) -> Vec<String> {
        ["p_x", "p_y", "theta", "v"].map(String::from).to_vec()
    }

    fn state_units(&self) -> Vec<String> {
        ["m", "m", "rad", "m/s"].map(String::from).to_vec()
    }

    /// [`KinematicBicycleParams`], defaults filled in.
    fn parameters(&self) -> Option<String> {
        cl1::system::publish_parameters(&self.params)
    }

    fn input_names(&self) -> Vec<String> {
        ["kappa", "a"].map(String::from).to_vec()
    }

    fn vehicle_radius(&self) -> f64 {
        self.params.radius
    }

    fn analytic_jacobians(&self) -> Option<&dyn AnalyticJacobians> {
        Some(self)
    }

    fn drift_bounds(&self) -> Option<&dyn DriftBounds> {
        Some(self)
    }

    /// The Dubins car's preset (the same CCM conditions, module doc): car trig in `(θ, v)`
    /// over `θ ∈ [−π, π]`, `v ∈ [0.5, 3]`, `λ = 1`, `ε = 0.05`, 13 × 13 samples.
    fn synthesis_preset(&self) -> Option<Result<SynthesisPreset>> {
        Some(car_kinematics::synthesis_preset())
    }

    fn b_pinv(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::INPUT_DIM, Self::STATE_DIM);
        out[(0, 2)] = 1.0 / x[3];
        out[(1, 3)] = 1.0;
    }

    fn b_perp(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM - Self::INPUT_DIM);
        out[(0, 0)] = 1.0;
        out[(1, 1)] = 1.0;
    }

    fn dynamics(&self, x: &DVector<f64>, u: &DVector<f64>, out: &mut DVector<f64>) {
        self.f(x, out);
        out[2] += x[3] * u[0];
        out[3] += u[1];
    }
}

/// The car's drift `f = (v cos θ, v sin θ, 0, 0)` and `∂f/∂x`, enclosed by interval
/// arithmetic over a box of `(θ, v)`.
impl DriftBounds for KinematicBicycle {
    fn drift_coordinates(&self) -> &[usize] {
        &[2, 3]
    }

    fn drift_range(&self, cell: &Bounds, range: &mut [Interval]) {
        car_kinematics::drift_range(cell, range);
    }

    fn drift_jacobian_abs(&self, cell: &Bounds, out: &mut DMatrix<f64>) {
        car_kinematics::drift_jacobian_abs(cell, out);
    }

    fn drift_jacobian_range(
        &self,
        cell: &Bounds,
        lo: &mut DMatrix<f64>,
        hi: &mut DMatrix<f64>,
    ) -> bool {
        car_kinematics::drift_jacobian_range(cell, lo, hi);
        true
    }
}

impl AnalyticJacobians for KinematicBicycle {
    fn input_matrix_is_constant(&self) -> bool {
        false
    }

    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        car_kinematics::drift_jacobian(x, out);
    }

    fn db_dx(&self, _x: &DVector<f64>, k: usize, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
        if k == 3 {
            out[(2, 0)] = 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The analytic `∂B/∂x_k`, `B†` and `B⊥` against central differences and definitions.
    #[test]
    fn input_matrix_derivatives_pseudo_inverse_and_annihilator() {
        let bike = KinematicBicycle::default();
        let x = DVector::from_vec(vec![0.3, -0.2, 0.7, 1.4]);
        let (mut b, mut db, mut pinv, mut perp) = (
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
        );
        bike.b(&x, &mut b);
        bike.b_pinv(&x, &mut pinv);
        bike.b_perp(&x, &mut perp);
        assert_relative_eq!(&pinv * &b, DMatrix::identity(2, 2), epsilon = 1e-14);
        assert_relative_eq!(perp.transpose() * &b, DMatrix::zeros(2, 2), epsilon = 1e-14);
        for k in 0..4 {
            AnalyticJacobians::db_dx(&bike, &x, k, &mut db);
            let h = 1e-6;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            let (mut bp, mut bm) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
            bike.b(&xp, &mut bp);
            bike.b(&xm, &mut bm);
            assert_relative_eq!(db, (bp - bm) / (2.0 * h), epsilon = 1e-8);
        }
        // θ̇ = vκ: at v = 1.4 a curvature of 0.5 turns at 0.7 rad/s.
        let mut xdot = DVector::zeros(4);
        bike.dynamics(&x, &DVector::from_vec(vec![0.5, 0.0]), &mut xdot);
        assert_relative_eq!(xdot[2], 0.7, epsilon = 1e-14);
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        let base = KinematicBicycleParams::default();
        for (params, name) in [
            (
                KinematicBicycleParams {
                    v_min: 0.0,
                    ..base.clone()
                },
                "v_min",
            ),
            (
                KinematicBicycleParams {
                    v_max: 0.5,
                    ..base.clone()
                },
                "v_max",
            ),
            (
                KinematicBicycleParams {
                    curvature_max: -1.0,
                    ..base.clone()
                },
                "curvature_max",
            ),
        ] {
            match KinematicBicycle::new(params) {
                Err(Error::InvalidSetting { name: got, .. }) => assert_eq!(got, name),
                other => panic!("expected a refusal of {name}, got {other:?}"),
            }
        }
    }
}
