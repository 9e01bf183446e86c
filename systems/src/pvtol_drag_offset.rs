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
//! defaults `c = 0.1` and `c_T = −0.1 m g`, where `m` and `g` are the quadrotor's own
//! ([`cl1::ControlAffineSystem::parameters`]): `−0.476766` N for RobustMP's `m = 0.486`,
//! `g = 9.81`. The offset is given either as that fraction of the weight
//! (`thrust_offset_fraction`, the default `−0.1`) or in N (`thrust_offset`), not both.

use cl1::{ControlAffineSystem, Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{zeroed_matrix, zeroed_vector};
use crate::checks;
use crate::planar_quadrotor::{DEFAULT_GRAVITY, DEFAULT_MASS};

/// Default thrust offset as a fraction of the weight `m g`: `c_T = −0.1 m g`.
pub const DEFAULT_THRUST_OFFSET_FRACTION: f64 = -0.1;

/// Default thrust offset `c_T = −0.1 m g` in N, for the default mass and gravity.
pub const DEFAULT_THRUST_OFFSET: f64 =
    DEFAULT_THRUST_OFFSET_FRACTION * (DEFAULT_MASS * DEFAULT_GRAVITY);

/// Parameters of [`PvtolDragOffset`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PvtolDragOffsetParams {
    /// Drag coefficient `c` in N s²/m² (default 0.1): total force `−c (v_x² + v_z²)`.
    pub drag_coefficient: f64,
    /// Constant total-thrust offset `c_T` in N, whatever the quadrotor's mass (an explicit
    /// value, as before the truth could read the system's parameters). Excludes
    /// `thrust_offset_fraction`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust_offset: Option<f64>,
    /// The offset as a multiple of the quadrotor's weight, `c_T = fraction · m g` with the
    /// system's `m` and `g` (default [`DEFAULT_THRUST_OFFSET_FRACTION`] when `thrust_offset`
    /// is not given either).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust_offset_fraction: Option<f64>,
}

impl Default for PvtolDragOffsetParams {
    fn default() -> Self {
        Self {
            drag_coefficient: 0.1,
            thrust_offset: None,
            thrust_offset_fraction: None,
        }
    }
}

impl PvtolDragOffsetParams {
    /// Checks that `drag_coefficient` is finite and non-negative, the offset (either form)
    /// finite, and that at most one form is given.
    pub fn validate(&self) -> Result<()> {
        checks::non_negative("drag_coefficient", self.drag_coefficient)?;
        if let Some(c) = self.thrust_offset {
            checks::finite("thrust_offset", c)?;
        }
        if let Some(k) = self.thrust_offset_fraction {
            checks::finite("thrust_offset_fraction", k)?;
            if self.thrust_offset.is_some() {
                return Err(Error::setting(
                    "thrust_offset_fraction",
                    "give the thrust offset once: `thrust_offset` in N or \
                     `thrust_offset_fraction` of the quadrotor's weight m g, not both",
                ));
            }
        }
        Ok(())
    }

    /// `c_T` in N for a quadrotor of weight `weight = m g`.
    fn thrust_offset_for(&self, weight: f64) -> f64 {
        self.thrust_offset.unwrap_or_else(|| {
            self.thrust_offset_fraction
                .unwrap_or(DEFAULT_THRUST_OFFSET_FRACTION)
                * weight
        })
    }
}

/// The quadrotor parameters the offset is stated in (read from the system).
#[derive(Deserialize)]
struct Weight {
    mass: f64,
    gravity: f64,
}

/// `h₁ = h₂ = ½ (−c (v_x² + v_z²) + c_T)` for the planar quadrotor (theory.md §7.2).
///
/// Deserialises from [`PvtolDragOffsetParams`] for the default quadrotor and validates them;
/// serialises back to them with the offset in N.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PvtolDragOffsetParams", into = "PvtolDragOffsetParams")]
pub struct PvtolDragOffset {
    drag_coefficient: f64,
    thrust_offset: f64,
}

impl Default for PvtolDragOffset {
    fn default() -> Self {
        Self {
            drag_coefficient: PvtolDragOffsetParams::default().drag_coefficient,
            thrust_offset: DEFAULT_THRUST_OFFSET,
        }
    }
}

impl PvtolDragOffset {
    /// The quadrotor's state dimension, 6.
    pub const STATE_DIM: usize = 6;
    /// The quadrotor's input dimension, 2.
    pub const INPUT_DIM: usize = 2;
    /// Indices of the body-frame velocities `v_x, v_z` in the quadrotor's state.
    const VX: usize = 3;
    const VZ: usize = 4;

    /// The uncertainty for the default quadrotor (`m = 0.486`, `g = 9.81`); fails when
    /// [`PvtolDragOffsetParams::validate`] does.
    pub fn new(params: PvtolDragOffsetParams) -> Result<Self> {
        Self::with_weight(params, DEFAULT_MASS * DEFAULT_GRAVITY)
    }

    /// The uncertainty for `system`, whose published `mass` and `gravity`
    /// ([`ControlAffineSystem::parameters`]) give the weight a `thrust_offset_fraction` is
    /// a fraction of.
    pub fn for_system(
        params: PvtolDragOffsetParams,
        system: &dyn ControlAffineSystem,
    ) -> Result<Self> {
        params.validate()?;
        let w: Weight = cl1::system::read_parameters(system, "pvtol_drag_offset")?;
        Self::with_weight(params, w.mass * w.gravity)
    }

    fn with_weight(params: PvtolDragOffsetParams, weight: f64) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            drag_coefficient: params.drag_coefficient,
            thrust_offset: params.thrust_offset_for(weight),
        })
    }

    /// The drag coefficient `c` in N s²/m².
    pub fn drag_coefficient(&self) -> f64 {
        self.drag_coefficient
    }

    /// The thrust offset `c_T` in N.
    pub fn thrust_offset(&self) -> f64 {
        self.thrust_offset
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
        Self {
            drag_coefficient: uncertainty.drag_coefficient,
            thrust_offset: Some(uncertainty.thrust_offset),
            thrust_offset_fraction: None,
        }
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
        let (vx, vz) = (x[Self::VX], x[Self::VZ]);
        let per_rotor = 0.5 * (-self.drag_coefficient * (vx * vx + vz * vz) + self.thrust_offset);
        zeroed_vector(out, Self::INPUT_DIM);
        out.fill(per_rotor);
    }

    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let c = self.drag_coefficient;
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
                thrust_offset: Some(thrust_offset),
                thrust_offset_fraction: None,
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
            let force = -p.drag_coefficient * (vx * vx + vz * vz) + p.thrust_offset.unwrap();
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
        assert_eq!(uncertainty.drag_coefficient(), 0.1);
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
                    thrust_offset: Some(f64::NAN),
                    ..Default::default()
                },
                "thrust_offset",
            ),
            (
                PvtolDragOffsetParams {
                    thrust_offset: Some(f64::NEG_INFINITY),
                    ..Default::default()
                },
                "thrust_offset",
            ),
            (
                PvtolDragOffsetParams {
                    thrust_offset_fraction: Some(f64::NAN),
                    ..Default::default()
                },
                "thrust_offset_fraction",
            ),
            (
                PvtolDragOffsetParams {
                    thrust_offset: Some(-0.4),
                    thrust_offset_fraction: Some(-0.1),
                    ..Default::default()
                },
                "thrust_offset_fraction",
            ),
        ];
        for (params, field) in cases {
            match PvtolDragOffset::new(params.clone()) {
                Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, field),
                other => panic!("{params:?}: expected InvalidSetting, got {other:?}"),
            }
        }
        let positive_offset = PvtolDragOffsetParams {
            thrust_offset: Some(0.3),
            ..Default::default()
        };
        assert!(PvtolDragOffset::new(positive_offset).is_ok());
        let parsed: PvtolDragOffset = toml::from_str("thrust_offset = -0.2").unwrap();
        assert_eq!(parsed.thrust_offset(), -0.2);
        assert_eq!(parsed.drag_coefficient(), 0.1);
        assert!(toml::from_str::<PvtolDragOffset>("drag_coefficient = -1.0").is_err());
        assert!(toml::from_str::<PvtolDragOffsetParams>("offset = 1.0").is_err());
    }

    /// The offset the bug-trap world states as `−0.1 m g` reads `m` and `g` from the system:
    /// the truth built without the repeated weight (`thrust_offset_fraction`, or nothing)
    /// gives bit for bit the `h(x)` of the one that repeats it in N (`thrust_offset =
    /// −0.476766`), and it follows the quadrotor's mass where the repeated value would not.
    #[test]
    fn the_offset_follows_the_systems_weight_and_equals_the_repeated_value() {
        let quad = PlanarQuadrotor::default();
        let repeated = PvtolDragOffsetParams {
            thrust_offset: Some(-0.476766),
            ..Default::default()
        };
        let fraction = PvtolDragOffsetParams {
            thrust_offset_fraction: Some(-0.1),
            ..Default::default()
        };
        let x = DVector::from_vec(vec![0.3, -0.2, 0.1, 0.8, -0.4, 0.2]);
        let h_of = |p: PvtolDragOffsetParams, sys: &dyn ControlAffineSystem| {
            let mut h = DVector::zeros(0);
            PvtolDragOffset::for_system(p, sys).unwrap().h(&x, &mut h);
            h
        };
        let want = h_of(repeated.clone(), &quad);
        assert_eq!(h_of(fraction.clone(), &quad), want);
        assert_eq!(h_of(PvtolDragOffsetParams::default(), &quad), want);
        assert_eq!(PvtolDragOffset::default().thrust_offset(), -0.476766);

        // A heavier quadrotor: the fraction follows its weight; an explicit offset in N is
        // kept as given (documented: `thrust_offset` is the offset whatever the mass).
        let heavy = PlanarQuadrotor::new(crate::PlanarQuadrotorParams {
            mass: 0.6,
            ..Default::default()
        })
        .unwrap();
        let follows = PvtolDragOffset::for_system(fraction, &heavy).unwrap();
        assert_eq!(follows.thrust_offset(), -0.1 * (0.6 * 9.81));
        let kept = PvtolDragOffset::for_system(repeated, &heavy).unwrap();
        assert_eq!(kept.thrust_offset(), -0.476766);
    }

    /// A system that publishes no parameters cannot give the weight: a clear error at `type`.
    #[test]
    fn a_system_without_parameters_is_a_clear_error() {
        #[derive(Debug)]
        struct Anonymous(PlanarQuadrotor);
        impl ControlAffineSystem for Anonymous {
            fn name(&self) -> &str {
                "anonymous"
            }
            fn state_dim(&self) -> usize {
                6
            }
            fn input_dim(&self) -> usize {
                2
            }
            fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
                self.0.f(x, out)
            }
            fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
                self.0.b(x, out)
            }
            fn state_bounds(&self) -> cl1::Bounds {
                self.0.state_bounds()
            }
            fn input_bounds(&self) -> cl1::Bounds {
                self.0.input_bounds()
            }
            fn position_coordinates(&self) -> [usize; 2] {
                [0, 1]
            }
        }
        let e = PvtolDragOffset::for_system(
            PvtolDragOffsetParams::default(),
            &Anonymous(PlanarQuadrotor::default()),
        )
        .unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(e, Error::InvalidSetting { ref name, .. } if name == "type"),
            "{text}"
        );
        assert!(text.contains("publishes none"), "{text}");
    }
}
