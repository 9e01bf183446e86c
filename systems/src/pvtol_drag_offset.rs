//! The planar quadrotor's true uncertainty: drag plus a thrust offset along the thrust axis
//! (theory.md §7.2, the seed paper).
//!
//! For the PVTOL state `x = (p_x, p_z, φ, v_x, v_z, φ̇)` the per-rotor matched term is
//!
//! ```text
//! h₁(x) = h₂(x) = ½ (−c (v_x² + v_z²) + c_T),
//! ∂hᵢ/∂x = (0, 0, 0, −c v_x, −c v_z, 0),
//! ```
//!
//! so that `B h = e₅ (−c (v_x² + v_z²) + c_T)/m`: a body-vertical force with no moment (in
//! thrust/moment coordinates `h = (−c (v_x² + v_z²) + c_T, 0)`). Forces are in N, with the
//! defaults `c = 0.1` and `c_T = −0.1 m g ≈ −0.4768` N for RobustMP's `m = 0.486`, `g = 9.81`.

use cl1::{Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{zeroed_matrix, zeroed_vector};
use crate::checks;
use crate::planar_quadrotor::{DEFAULT_GRAVITY, DEFAULT_MASS};

/// Default thrust offset `c_T = −0.1 m g` in N, for the default mass and gravity.
pub const DEFAULT_THRUST_OFFSET: f64 = -0.1 * DEFAULT_MASS * DEFAULT_GRAVITY;

/// Parameters of [`PvtolDragOffset`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PvtolDragOffsetParams {
    /// Drag coefficient `c` in N s²/m² (default 0.1): total force `−c (v_x² + v_z²)`.
    pub drag_coefficient: f64,
    /// Constant total-thrust offset `c_T` in N (default [`DEFAULT_THRUST_OFFSET`]).
    pub thrust_offset: f64,
}

impl Default for PvtolDragOffsetParams {
    fn default() -> Self {
        Self {
            drag_coefficient: 0.1,
            thrust_offset: DEFAULT_THRUST_OFFSET,
        }
    }
}

impl PvtolDragOffsetParams {
    /// Checks that `drag_coefficient` is finite and non-negative and `thrust_offset` finite.
    pub fn validate(&self) -> Result<()> {
        checks::non_negative("drag_coefficient", self.drag_coefficient)?;
        checks::finite("thrust_offset", self.thrust_offset)
    }
}

/// `h₁ = h₂ = ½ (−c (v_x² + v_z²) + c_T)` for the planar quadrotor (theory.md §7.2).
///
/// Deserialises from [`PvtolDragOffsetParams`] and validates them; serialises back to them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PvtolDragOffsetParams", into = "PvtolDragOffsetParams")]
pub struct PvtolDragOffset {
    params: PvtolDragOffsetParams,
}

impl PvtolDragOffset {
    /// The quadrotor's state dimension, 6.
    pub const STATE_DIM: usize = 6;
    /// The quadrotor's input dimension, 2.
    pub const INPUT_DIM: usize = 2;
    /// Indices of the body-frame velocities `v_x, v_z` in the quadrotor's state.
    const VX: usize = 3;
    const VZ: usize = 4;

    /// The uncertainty with the given parameters; fails when
    /// [`PvtolDragOffsetParams::validate`] does.
    pub fn new(params: PvtolDragOffsetParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The (validated) parameters.
    pub fn params(&self) -> &PvtolDragOffsetParams {
        &self.params
    }
}

impl TryFrom<PvtolDragOffsetParams> for PvtolDragOffset {
    type Error = Error;

    fn try_from(params: PvtolDragOffsetParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<PvtolDragOffset> for PvtolDragOffsetParams {
    fn from(uncertainty: PvtolDragOffset) -> Self {
        uncertainty.params
    }
}

impl Uncertainty for PvtolDragOffset {
    fn name(&self) -> &str {
        "pvtol_drag_offset"
    }

    fn state_dim(&self) -> usize {
        Self::STATE_DIM
    }

    fn input_dim(&self) -> usize {
        Self::INPUT_DIM
    }

    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        let p = &self.params;
        let (vx, vz) = (x[Self::VX], x[Self::VZ]);
        let per_rotor = 0.5 * (-p.drag_coefficient * (vx * vx + vz * vz) + p.thrust_offset);
        zeroed_vector(out, Self::INPUT_DIM);
        out.fill(per_rotor);
    }

    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let c = self.params.drag_coefficient;
        let (vx, vz) = (x[Self::VX], x[Self::VZ]);
        zeroed_matrix(out, Self::INPUT_DIM, Self::STATE_DIM);
        for rotor in 0..Self::INPUT_DIM {
            out[(rotor, Self::VX)] = -c * vx;
            out[(rotor, Self::VZ)] = -c * vz;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlanarQuadrotor;
    use approx::assert_relative_eq;
    use cl1::ControlAffineSystem;
    use cl1::numerics::central_jacobian;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn state() -> impl Strategy<Value = DVector<f64>> {
        (
            -5.0..5.0f64,
            -5.0..5.0f64,
            -PI / 4.0..PI / 4.0,
            -2.0..2.0f64,
            -1.0..1.0f64,
            -PI / 3.0..PI / 3.0,
        )
            .prop_map(|(a, b, c, d, e, f)| DVector::from_vec(vec![a, b, c, d, e, f]))
    }

    fn params() -> impl Strategy<Value = PvtolDragOffsetParams> {
        (0.0..1.0f64, -1.0..1.0f64).prop_map(|(drag_coefficient, thrust_offset)| {
            PvtolDragOffsetParams {
                drag_coefficient,
                thrust_offset,
            }
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn analytic_jacobian_matches_central_differences(x in state(), p in params()) {
            let uncertainty = PvtolDragOffset::new(p).unwrap();
            let (mut analytic, mut numeric) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
            uncertainty.dh_dx(&x, &mut analytic);
            central_jacobian(2, &x, &mut numeric, |x, y| uncertainty.h(x, y));
            prop_assert_eq!(analytic.shape(), (2, 6));
            assert_relative_eq!(analytic, numeric, epsilon = 1e-8, max_relative = 1e-6);
        }

        /// Matched through the quadrotor's `B`: a pure body-vertical force, no moment.
        #[test]
        fn b_times_h_is_a_vertical_force_without_moment(x in state(), p in params()) {
            let quad = PlanarQuadrotor::default();
            let uncertainty = PvtolDragOffset::new(p.clone()).unwrap();
            let (mut h, mut b) = (DVector::zeros(0), DMatrix::zeros(0, 0));
            uncertainty.h(&x, &mut h);
            quad.b(&x, &mut b);
            let bh = &b * &h;
            let (vx, vz) = (x[3], x[4]);
            let force = -p.drag_coefficient * (vx * vx + vz * vz) + p.thrust_offset;
            let mut expected = DVector::zeros(6);
            expected[4] = force / quad.params().mass;
            assert_relative_eq!(bh, expected, epsilon = 1e-12);
            prop_assert!(bh[5].abs() < 1e-12, "moment component {}", bh[5]);
            prop_assert_eq!(h[0], h[1]);
        }
    }

    #[test]
    fn defaults_are_math_md_suggestions() {
        let uncertainty = PvtolDragOffset::default();
        assert_eq!(uncertainty.name(), "pvtol_drag_offset");
        assert_eq!((uncertainty.state_dim(), uncertainty.input_dim()), (6, 2));
        assert_relative_eq!(DEFAULT_THRUST_OFFSET, -0.476766, epsilon = 1e-12);
        assert_eq!(uncertainty.params().drag_coefficient, 0.1);
        // At hover the uncertainty is the offset alone, split evenly.
        let mut h = DVector::zeros(2);
        uncertainty.h(&DVector::zeros(6), &mut h);
        assert_relative_eq!(h, DVector::from_element(2, -0.238383), epsilon = 1e-12);
    }

    #[test]
    fn constructor_and_deserialisation_reject_bad_parameters() {
        let cases = [
            (
                PvtolDragOffsetParams {
                    drag_coefficient: -0.1,
                    ..Default::default()
                },
                "drag_coefficient",
            ),
            (
                PvtolDragOffsetParams {
                    drag_coefficient: f64::NAN,
                    ..Default::default()
                },
                "drag_coefficient",
            ),
            (
                PvtolDragOffsetParams {
                    thrust_offset: f64::NAN,
                    ..Default::default()
                },
                "thrust_offset",
            ),
            (
                PvtolDragOffsetParams {
                    thrust_offset: f64::NEG_INFINITY,
                    ..Default::default()
                },
                "thrust_offset",
            ),
        ];
        for (params, field) in cases {
            match PvtolDragOffset::new(params.clone()) {
                Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, field),
                other => panic!("{params:?}: expected InvalidSetting, got {other:?}"),
            }
        }
        let positive_offset = PvtolDragOffsetParams {
            thrust_offset: 0.3,
            ..Default::default()
        };
        assert!(PvtolDragOffset::new(positive_offset).is_ok());
        let parsed: PvtolDragOffset = toml::from_str("thrust_offset = -0.2").unwrap();
        assert_eq!(parsed.params().thrust_offset, -0.2);
        assert_eq!(parsed.params().drag_coefficient, 0.1);
        assert!(toml::from_str::<PvtolDragOffset>("drag_coefficient = -1.0").is_err());
        assert!(toml::from_str::<PvtolDragOffsetParams>("offset = 1.0").is_err());
    }
}
