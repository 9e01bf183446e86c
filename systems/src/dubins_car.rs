//! The Dubins car with speed as a state (theory.md §7.1; C3M's `systems/system_CAR.py`).
//!
//! State `x = (p_x, p_y, θ, v)`, input `u = (ω, a)` (turn rate and acceleration):
//!
//! ```text
//! ẋ = f(x) + B u,   f(x) = (v cos θ, v sin θ, 0, 0)ᵀ,   B = [0 0; 0 0; 1 0; 0 1].
//! ```
//!
//! * `∂f/∂x` has rows `(0, 0, −v sin θ, cos θ)`, `(0, 0, v cos θ, sin θ)`, `0`, `0`;
//! * `B` is constant, so `∂B/∂x_k = 0`;
//! * `B† = [0₂ₓ₂ I₂]` and `B⊥ = [I₂; 0₂ₓ₂]` (orthonormal columns), `‖B‖ = ‖B†‖ = 1`.
//!
//! Neither the dynamics nor the metric depend on the position, so `p_x, p_y` are unbounded;
//! `θ ∈ [−π, π]`, `v ∈ [v_min, v_max]`, `ω ∈ [−ω_max, ω_max]`, `a ∈ [−a_max, a_max]`, with
//! C3M's ranges as defaults (`v ∈ [1, 2]`, `|ω| ≤ 15`, `|a| ≤ 3`).

use cl1::ccm::SynthesisPreset;
use cl1::numerics::Interval;
use cl1::{AnalyticJacobians, Bounds, ControlAffineSystem, DriftBounds, Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::zeroed_matrix;
use crate::car_kinematics;
use crate::checks;

/// Parameters of [`DubinsCar`]; every field has a default (C3M's ranges).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DubinsCarParams {
    /// Lowest admissible speed `v_min` in m/s (default 1).
    pub v_min: f64,
    /// Highest admissible speed `v_max` in m/s (default 2).
    pub v_max: f64,
    /// Turn-rate limit `ω_max` in rad/s (default 15).
    pub omega_max: f64,
    /// Acceleration limit `a_max` in m/s² (default 3).
    pub accel_max: f64,
    /// Radius of the disc the vehicle occupies, in m (default 0.1).
    pub radius: f64,
}

impl Default for DubinsCarParams {
    fn default() -> Self {
        Self {
            v_min: 1.0,
            v_max: 2.0,
            omega_max: 15.0,
            accel_max: 3.0,
            radius: 0.1,
        }
    }
}

impl DubinsCarParams {
    /// Checks that every value is finite, `v_min < v_max`, `omega_max > 0`, `accel_max > 0`
    /// and `radius ≥ 0`; the error names the offending parameter.
    pub fn validate(&self) -> Result<()> {
        checks::finite("v_min", self.v_min)?;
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
        checks::positive("omega_max", self.omega_max)?;
        checks::positive("accel_max", self.accel_max)?;
        checks::non_negative("radius", self.radius)
    }
}

/// The Dubins car `ṗ = v (cos θ, sin θ)`, `θ̇ = ω`, `v̇ = a` (theory.md §7.1).
///
/// Deserialises from [`DubinsCarParams`] and validates them; serialises back to them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DubinsCarParams", into = "DubinsCarParams")]
pub struct DubinsCar {
    params: DubinsCarParams,
}

impl DubinsCar {
    /// State dimension `n = 4`.
    pub const STATE_DIM: usize = 4;
    /// Input dimension `m = 2`.
    pub const INPUT_DIM: usize = 2;

    /// A car with the given parameters; fails when [`DubinsCarParams::validate`] does.
    pub fn new(params: DubinsCarParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The (validated) parameters.
    pub fn params(&self) -> &DubinsCarParams {
        &self.params
    }
}

impl TryFrom<DubinsCarParams> for DubinsCar {
    type Error = Error;

    fn try_from(params: DubinsCarParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<DubinsCar> for DubinsCarParams {
    fn from(car: DubinsCar) -> Self {
        car.params
    }
}

impl ControlAffineSystem for DubinsCar {
    fn name(&self) -> &str {
        "dubins_car"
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

    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
        out[(2, 0)] = 1.0;
        out[(3, 1)] = 1.0;
    }

    fn state_bounds(&self) -> Bounds {
        car_kinematics::state_bounds(self.params.v_min, self.params.v_max)
    }

    fn input_bounds(&self) -> Bounds {
        let p = &self.params;
        Bounds {
            lower: DVector::from_column_slice(&[-p.omega_max, -p.accel_max]),
            upper: DVector::from_column_slice(&[p.omega_max, p.accel_max]),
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

    /// [`DubinsCarParams`], defaults filled in.
    fn parameters(&self) -> Option<String> {
        cl1::system::publish_parameters(&self.params)
    }

    fn input_names(&self) -> Vec<String> {
        ["omega", "a"].map(String::from).to_vec()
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

    /// Car trig in `(θ, v)` over `θ ∈ [−π, π]`, `v ∈ [0.5, 3]` (containing the planner's box
    /// with room for the tube), `λ = 1`, `ε = 0.05`, 13 × 13 samples.
    fn synthesis_preset(&self) -> Option<Result<SynthesisPreset>> {
        Some(car_kinematics::synthesis_preset())
    }

    fn b_pinv(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::INPUT_DIM, Self::STATE_DIM);
        out[(0, 2)] = 1.0;
        out[(1, 3)] = 1.0;
    }

    fn b_perp(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM - Self::INPUT_DIM);
        out[(0, 0)] = 1.0;
        out[(1, 1)] = 1.0;
    }

    fn dynamics(&self, x: &DVector<f64>, u: &DVector<f64>, out: &mut DVector<f64>) {
        self.f(x, out);
        out[2] += u[0];
        out[3] += u[1];
    }
}

/// `f = (v cos θ, v sin θ, 0, 0)` and `∂f/∂x` (rows `(0, 0, −v sin θ, cos θ)`,
/// `(0, 0, v cos θ, sin θ)`) enclosed by interval arithmetic over a box of `(θ, v)`.
impl DriftBounds for DubinsCar {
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

impl AnalyticJacobians for DubinsCar {
    fn input_matrix_is_constant(&self) -> bool {
        true
    }

    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        car_kinematics::drift_jacobian(x, out);
    }

    fn db_dx(&self, _x: &DVector<f64>, _k: usize, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use cl1::numerics::Rk4;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn invalid_setting_name(result: Result<DubinsCar>) -> String {
        match result {
            Err(Error::InvalidSetting { name, .. }) => name,
            other => panic!("expected an InvalidSetting error, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_c3m_ranges() {
        let car = DubinsCar::new(DubinsCarParams::default()).unwrap();
        assert_eq!(car, DubinsCar::default());
        assert_eq!(car.name(), "dubins_car");
        assert_eq!((car.state_dim(), car.input_dim()), (4, 2));
        let xb = car.state_bounds();
        assert_eq!(
            xb.lower.as_slice(),
            &[f64::NEG_INFINITY, f64::NEG_INFINITY, -PI, 1.0]
        );
        assert_eq!(
            xb.upper.as_slice(),
            &[f64::INFINITY, f64::INFINITY, PI, 2.0]
        );
        let ub = car.input_bounds();
        assert_eq!(ub.lower.as_slice(), &[-15.0, -3.0]);
        assert_eq!(ub.upper.as_slice(), &[15.0, 3.0]);
        assert_eq!(car.angle_coordinates(), &[2]);
        assert_eq!(car.position_coordinates(), [0, 1]);
        assert_eq!(car.state_names(), ["p_x", "p_y", "theta", "v"]);
        assert_eq!(car.input_names(), ["omega", "a"]);
        assert_eq!(car.vehicle_radius(), 0.1);
        assert_eq!(car.trim_input(), DVector::zeros(2));
        assert!(car.analytic_jacobians().is_some());
    }

    #[test]
    fn input_matrix_is_the_constant_selector_of_theta_and_v() {
        let car = DubinsCar::default();
        let mut b = DMatrix::zeros(0, 0);
        car.b(&DVector::from_vec(vec![3.0, -1.0, 0.4, 1.5]), &mut b);
        let expected = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        assert_eq!(b, expected);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// With `ω = a = 0` the car drives straight along its heading at speed `v`.
        #[test]
        fn zero_input_drives_straight_at_speed_v(
            px in -5.0..5.0f64, py in -5.0..5.0f64, theta in -PI..PI, v in 1.0..2.0f64,
        ) {
            let car = DubinsCar::default();
            let x0 = DVector::from_vec(vec![px, py, theta, v]);
            let mut xdot = DVector::zeros(4);
            car.dynamics(&x0, &DVector::zeros(2), &mut xdot);
            let expected = DVector::from_vec(vec![v * theta.cos(), v * theta.sin(), 0.0, 0.0]);
            assert_relative_eq!(xdot, expected, epsilon = 1e-14);
            prop_assert!((xdot.rows(0, 2).norm() - v).abs() < 1e-12);

            // Integrated for 2 s, the heading and speed stay and the car covers 2v metres.
            let mut x = x0.clone();
            let mut rk = Rk4::new(4);
            for _ in 0..100 {
                rk.step(&mut x, 0.02, |x, d| car.dynamics(x, &DVector::zeros(2), d));
            }
            let straight = DVector::from_vec(vec![
                px + 2.0 * v * theta.cos(), py + 2.0 * v * theta.sin(), theta, v,
            ]);
            assert_relative_eq!(x, straight, epsilon = 1e-12);
        }

        /// The turn-rate and acceleration inputs act on `θ̇` and `v̇` only.
        #[test]
        fn inputs_act_on_heading_and_speed(
            theta in -PI..PI, v in 1.0..2.0f64, omega in -15.0..15.0f64, a in -3.0..3.0f64,
        ) {
            let car = DubinsCar::default();
            let x = DVector::from_vec(vec![0.0, 0.0, theta, v]);
            let (mut f, mut xdot) = (DVector::zeros(4), DVector::zeros(4));
            car.f(&x, &mut f);
            car.dynamics(&x, &DVector::from_vec(vec![omega, a]), &mut xdot);
            prop_assert_eq!(xdot - f, DVector::from_vec(vec![0.0, 0.0, omega, a]));
        }
    }

    // Long: one table of every parameter's bad values, read as a list.
    #[test]
    fn constructor_rejects_bad_parameters_by_name() {
        let base = DubinsCarParams::default();
        let cases = [
            (
                DubinsCarParams {
                    v_min: 2.0,
                    ..base.clone()
                },
                "v_max",
            ),
            (
                DubinsCarParams {
                    v_min: 2.5,
                    ..base.clone()
                },
                "v_max",
            ),
            (
                DubinsCarParams {
                    v_min: f64::NAN,
                    ..base.clone()
                },
                "v_min",
            ),
            (
                DubinsCarParams {
                    v_max: f64::INFINITY,
                    ..base.clone()
                },
                "v_max",
            ),
            (
                DubinsCarParams {
                    omega_max: 0.0,
                    ..base.clone()
                },
                "omega_max",
            ),
            (
                DubinsCarParams {
                    omega_max: f64::NAN,
                    ..base.clone()
                },
                "omega_max",
            ),
            (
                DubinsCarParams {
                    accel_max: -1.0,
                    ..base.clone()
                },
                "accel_max",
            ),
            (
                DubinsCarParams {
                    radius: -0.1,
                    ..base.clone()
                },
                "radius",
            ),
            (
                DubinsCarParams {
                    radius: f64::NAN,
                    ..base.clone()
                },
                "radius",
            ),
        ];
        for (params, field) in cases {
            assert_eq!(
                invalid_setting_name(DubinsCar::new(params.clone())),
                field,
                "{params:?}"
            );
        }
        assert!(
            DubinsCar::new(DubinsCarParams {
                radius: 0.0,
                v_min: -1.0,
                ..base
            })
            .is_ok()
        );
    }

    #[test]
    fn deserialisation_fills_defaults_validates_and_rejects_unknown_fields() {
        let car: DubinsCar = toml::from_str("v_max = 3.0").unwrap();
        assert_eq!(
            car.params(),
            &DubinsCarParams {
                v_max: 3.0,
                ..Default::default()
            }
        );
        let back: DubinsCarParams = toml::from_str(&toml::to_string(&car).unwrap()).unwrap();
        assert_eq!(&back, car.params());

        let err = toml::from_str::<DubinsCar>("v_min = 2.0").unwrap_err();
        assert!(err.to_string().contains("v_max"), "{err}");
        let err = toml::from_str::<DubinsCarParams>("v_maximum = 3.0").unwrap_err();
        assert!(err.to_string().contains("v_maximum"), "{err}");
    }
}
