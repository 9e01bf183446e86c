//! The Dubins car's true uncertainty: a parasitic quadratic drag (theory.md §7.1, the seed paper).
//!
//! For the car state `x = (p_x, p_y, θ, v)` the matched term acting on the inputs `(ω, a)` is
//!
//! ```text
//! h(x) = (0, −c v²)ᵀ,   ∂h/∂x = [0 0 0 0; 0 0 0 −2cv],
//! ```
//!
//! a deceleration with drag coefficient `c = 0.1` by default. On `v ≤ v_max` it is bounded by
//! `Δ_h = c v_max²` with `‖∂h/∂x‖ = 2c v_max` (0.4 and 0.4 for `v_max = 2`).

use cl1::{Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{zeroed_matrix, zeroed_vector};
use crate::checks;

/// Parameters of [`QuadraticDrag`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuadraticDragParams {
    /// Drag coefficient `c` in 1/m (default 0.1): `v̇` gains `−c v²`.
    pub coefficient: f64,
}

impl Default for QuadraticDragParams {
    fn default() -> Self {
        Self { coefficient: 0.1 }
    }
}

impl QuadraticDragParams {
    /// Checks that `coefficient` is finite and non-negative.
    pub fn validate(&self) -> Result<()> {
        checks::non_negative("coefficient", self.coefficient)
    }
}

/// `h(x) = (0, −c v²)` for the Dubins car (theory.md §7.1).
///
/// Deserialises from [`QuadraticDragParams`] and validates them; serialises back to them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "QuadraticDragParams", into = "QuadraticDragParams")]
pub struct QuadraticDrag {
    params: QuadraticDragParams,
}

impl QuadraticDrag {
    /// The car's state dimension, 4.
    pub const STATE_DIM: usize = 4;
    /// The car's input dimension, 2.
    pub const INPUT_DIM: usize = 2;
    /// Index of the speed `v` in the car's state.
    const SPEED: usize = 3;

    /// A drag term with the given parameters; fails when [`QuadraticDragParams::validate`]
    /// does.
    pub fn new(params: QuadraticDragParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The (validated) parameters.
    pub fn params(&self) -> &QuadraticDragParams {
        &self.params
    }
}

impl TryFrom<QuadraticDragParams> for QuadraticDrag {
    type Error = Error;

    fn try_from(params: QuadraticDragParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<QuadraticDrag> for QuadraticDragParams {
    fn from(drag: QuadraticDrag) -> Self {
        drag.params
    }
}

impl Uncertainty for QuadraticDrag {
    fn name(&self) -> &str {
        "quadratic_drag"
    }

    fn state_dim(&self) -> usize {
        Self::STATE_DIM
    }

    fn input_dim(&self) -> usize {
        Self::INPUT_DIM
    }

    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        let v = x[Self::SPEED];
        zeroed_vector(out, Self::INPUT_DIM);
        out[1] = -self.params.coefficient * v * v;
    }

    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let v = x[Self::SPEED];
        zeroed_matrix(out, Self::INPUT_DIM, Self::STATE_DIM);
        out[(1, Self::SPEED)] = -2.0 * self.params.coefficient * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use cl1::numerics::central_jacobian;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn value_is_minus_c_v_squared_on_the_acceleration_channel(
            theta in -3.0..3.0f64, v in 0.0..3.0f64, c in 0.0..1.0f64,
        ) {
            let drag = QuadraticDrag::new(QuadraticDragParams { coefficient: c }).unwrap();
            let mut h = DVector::zeros(0);
            drag.h(&DVector::from_vec(vec![1.0, -2.0, theta, v]), &mut h);
            prop_assert_eq!(h, DVector::from_vec(vec![0.0, -c * v * v]));
        }

        #[test]
        fn analytic_jacobian_matches_central_differences(
            px in -5.0..5.0f64, py in -5.0..5.0f64, theta in -3.2..3.2f64, v in 0.5..3.0f64,
            c in 0.0..1.0f64,
        ) {
            let drag = QuadraticDrag::new(QuadraticDragParams { coefficient: c }).unwrap();
            let x = DVector::from_vec(vec![px, py, theta, v]);
            let (mut analytic, mut numeric) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
            drag.dh_dx(&x, &mut analytic);
            central_jacobian(2, &x, &mut numeric, |x, y| drag.h(x, y));
            prop_assert_eq!(analytic.shape(), (2, 4));
            assert_relative_eq!(analytic, numeric, epsilon = 1e-8, max_relative = 1e-6);
        }
    }

    #[test]
    fn default_matches_math_md_bounds() {
        let drag = QuadraticDrag::default();
        assert_eq!(drag.name(), "quadratic_drag");
        assert_eq!((drag.state_dim(), drag.input_dim()), (4, 2));
        // At v_max = 2: Δ_h = 0.4 and ‖∂h/∂x‖ = 0.4 (theory.md §7.1).
        let x = DVector::from_vec(vec![0.0, 0.0, 0.0, 2.0]);
        let (mut h, mut dh) = (DVector::zeros(2), DMatrix::zeros(2, 4));
        drag.h(&x, &mut h);
        drag.dh_dx(&x, &mut dh);
        assert_relative_eq!(h.norm(), 0.4, epsilon = 1e-15);
        assert_relative_eq!(dh.norm(), 0.4, epsilon = 1e-15);
    }

    #[test]
    fn constructor_and_deserialisation_reject_bad_coefficients() {
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            match QuadraticDrag::new(QuadraticDragParams { coefficient: bad }) {
                Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, "coefficient"),
                other => panic!("coefficient {bad}: expected InvalidSetting, got {other:?}"),
            }
        }
        assert!(QuadraticDrag::new(QuadraticDragParams { coefficient: 0.0 }).is_ok());
        let drag: QuadraticDrag = toml::from_str("").unwrap();
        assert_eq!(drag, QuadraticDrag::default());
        assert!(toml::from_str::<QuadraticDrag>("coefficient = -1.0").is_err());
        assert!(toml::from_str::<QuadraticDragParams>("coeff = 1.0").is_err());
    }
}
