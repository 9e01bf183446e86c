//! The planar quadrotor (PVTOL) of Singh et al. 2019 (theory.md §7.2; RobustMP's
//! `PVTOL/Sim/f_pvtol.m`, identical to C3M's `systems/system_PVTOL.py`).
//!
//! State `x = (p_x, p_z, φ, v_x, v_z, φ̇)` with **body-frame** velocities `v_x, v_z` and the
//! roll angle `φ`; input `u = (u₁, u₂)`, the two rotor thrusts in N:
//!
//! ```text
//!        ⎡ v_x cos φ − v_z sin φ ⎤        ⎡ 0₄ₓ₂        ⎤
//!        ⎢ v_x sin φ + v_z cos φ ⎥        ⎢             ⎥
//! f(x) = ⎢ φ̇                     ⎥,   B = ⎢ 1/m    1/m  ⎥.
//!        ⎢ v_z φ̇ − g sin φ       ⎥        ⎣ l/J   −l/J  ⎦
//!        ⎢ −v_x φ̇ − g cos φ      ⎥
//!        ⎣ 0                     ⎦
//! ```
//!
//! * `∂f/∂x` (nonzero entries, 1-based): row 1 `(·, ·, −v_x sin φ − v_z cos φ, cos φ, −sin φ, 0)`,
//!   row 2 `(·, ·, v_x cos φ − v_z sin φ, sin φ, cos φ, 0)`, row 3 `e₆ᵀ`,
//!   row 4 `(·, ·, −g cos φ, 0, φ̇, v_z)`, row 5 `(·, ·, g sin φ, −φ̇, 0, −v_x)`;
//! * `B` is constant, so `∂B/∂x_k = 0`;
//! * `B† = [0₂ₓ₄ B₂⁻¹]` with `B₂⁻¹ = [m/2 J/(2l); m/2 −J/(2l)]`, and `B⊥ = [I₄; 0₂ₓ₄]`;
//! * hover: `f(x) + B u_eq = 0` at rest (`φ = v = φ̇ = 0`) with `u_eq = (mg/2, mg/2)`.
//!
//! Defaults are RobustMP's: `m = 0.486` kg, `J = 0.00383` kg m², `l = 0.25` m, `g = 9.81`,
//! `|φ| ≤ π/4`, `|v_x| ≤ 2`, `|v_z| ≤ 1`, `|φ̇| ≤ π/3`, `u_i ∈ [0.1 mg, 2 mg]`. Positions are
//! unbounded: the dynamics do not depend on them.

use std::f64::consts::PI;

use cl1::ccm::{Basis, PresetChoice, SynthesisPreset};
use cl1::numerics::Interval;
use cl1::{AnalyticJacobians, Bounds, ControlAffineSystem, DriftBounds, Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{write_ranges, zeroed_matrix, zeroed_vector};
use crate::checks;

/// Default mass `m` in kg (RobustMP).
pub const DEFAULT_MASS: f64 = 0.486;
/// Default moment of inertia `J` in kg m² (RobustMP).
pub const DEFAULT_INERTIA: f64 = 0.00383;
/// Default arm length `l` (rotor to centre of mass) in m (RobustMP).
pub const DEFAULT_ARM: f64 = 0.25;
/// Default gravitational acceleration `g` in m/s².
pub const DEFAULT_GRAVITY: f64 = 9.81;

/// Parameters of [`PlanarQuadrotor`]; every field has a default (RobustMP's values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanarQuadrotorParams {
    /// Mass `m` in kg (default 0.486).
    pub mass: f64,
    /// Moment of inertia `J` about the body axis, in kg m² (default 0.00383).
    pub inertia: f64,
    /// Arm length `l` from each rotor to the centre of mass, in m (default 0.25).
    pub arm: f64,
    /// Gravitational acceleration `g` in m/s² (default 9.81).
    pub gravity: f64,
    /// Radius of the disc the vehicle occupies, in m; `None` (the default) means the arm
    /// length.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Roll-angle bound `φ_max`: `|φ| ≤ φ_max`, in rad (default π/4).
    pub phi_max: f64,
    /// Body-frame horizontal speed bound `|v_x| ≤ vx_max`, in m/s (default 2).
    pub vx_max: f64,
    /// Body-frame vertical speed bound `|v_z| ≤ vz_max`, in m/s (default 1).
    pub vz_max: f64,
    /// Roll-rate bound `|φ̇| ≤ phi_dot_max`, in rad/s (default π/3).
    pub phi_dot_max: f64,
    /// Lowest rotor thrust as a multiple of the weight `mg` (default 0.1).
    pub thrust_min_factor: f64,
    /// Highest rotor thrust as a multiple of the weight `mg` (default 2).
    pub thrust_max_factor: f64,
}

impl Default for PlanarQuadrotorParams {
    fn default() -> Self {
        Self {
            mass: DEFAULT_MASS,
            inertia: DEFAULT_INERTIA,
            arm: DEFAULT_ARM,
            gravity: DEFAULT_GRAVITY,
            radius: None,
            phi_max: PI / 4.0,
            vx_max: 2.0,
            vz_max: 1.0,
            phi_dot_max: PI / 3.0,
            thrust_min_factor: 0.1,
            thrust_max_factor: 2.0,
        }
    }
}

impl PlanarQuadrotorParams {
    /// Checks that the physical constants and the state bounds are positive and finite,
    /// `phi_max ≤ π`, `radius ≥ 0` when given, and
    /// `0 ≤ thrust_min_factor ≤ ½ ≤ thrust_max_factor` with `thrust_min_factor <
    /// thrust_max_factor`, so that the hover thrust `mg/2` per rotor is admissible. The error
    /// names the offending parameter.
    pub fn validate(&self) -> Result<()> {
        checks::positive("mass", self.mass)?;
        checks::positive("inertia", self.inertia)?;
        checks::positive("arm", self.arm)?;
        checks::positive("gravity", self.gravity)?;
        if let Some(radius) = self.radius {
            checks::non_negative("radius", radius)?;
        }
        checks::positive("phi_max", self.phi_max)?;
        if self.phi_max > PI {
            return Err(Error::setting(
                "phi_max",
                format!("expected an angle bound at most π, got {}", self.phi_max),
            ));
        }
        checks::positive("vx_max", self.vx_max)?;
        checks::positive("vz_max", self.vz_max)?;
        checks::positive("phi_dot_max", self.phi_dot_max)?;
        checks::non_negative("thrust_min_factor", self.thrust_min_factor)?;
        checks::finite("thrust_max_factor", self.thrust_max_factor)?;
        if self.thrust_min_factor >= self.thrust_max_factor {
            return Err(Error::setting(
                "thrust_max_factor",
                format!(
                    "expected thrust_max_factor > thrust_min_factor = {}, got {}",
                    self.thrust_min_factor, self.thrust_max_factor
                ),
            ));
        }
        if self.thrust_min_factor > 0.5 {
            return Err(Error::setting(
                "thrust_min_factor",
                format!(
                    "expected at most 0.5 so that the hover thrust mg/2 is admissible, got {}",
                    self.thrust_min_factor
                ),
            ));
        }
        if self.thrust_max_factor < 0.5 {
            return Err(Error::setting(
                "thrust_max_factor",
                format!(
                    "expected at least 0.5 so that the hover thrust mg/2 is admissible, got {}",
                    self.thrust_max_factor
                ),
            ));
        }
        Ok(())
    }
}

/// The planar quadrotor with body-frame velocities and rotor-thrust inputs (theory.md §7.2).
///
/// Deserialises from [`PlanarQuadrotorParams`] and validates them; serialises back to them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PlanarQuadrotorParams", into = "PlanarQuadrotorParams")]
pub struct PlanarQuadrotor {
    params: PlanarQuadrotorParams,
}

impl PlanarQuadrotor {
    /// State dimension `n = 6`.
    pub const STATE_DIM: usize = 6;
    /// Input dimension `m = 2`.
    pub const INPUT_DIM: usize = 2;

    /// A quadrotor with the given parameters; fails when
    /// [`PlanarQuadrotorParams::validate`] does.
    pub fn new(params: PlanarQuadrotorParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The (validated) parameters.
    pub fn params(&self) -> &PlanarQuadrotorParams {
        &self.params
    }

    /// The weight `mg` in N.
    pub fn weight(&self) -> f64 {
        self.params.mass * self.params.gravity
    }
}

impl TryFrom<PlanarQuadrotorParams> for PlanarQuadrotor {
    type Error = Error;

    fn try_from(params: PlanarQuadrotorParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<PlanarQuadrotor> for PlanarQuadrotorParams {
    fn from(quadrotor: PlanarQuadrotor) -> Self {
        quadrotor.params
    }
}

impl ControlAffineSystem for PlanarQuadrotor {
    fn name(&self) -> &str {
        "planar_quadrotor"
    }

    fn state_dim(&self) -> usize {
        Self::STATE_DIM
    }

    fn input_dim(&self) -> usize {
        Self::INPUT_DIM
    }

    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        let g = self.params.gravity;
        let (phi, vx, vz, phi_dot) = (x[2], x[3], x[4], x[5]);
        let (s, c) = phi.sin_cos();
        zeroed_vector(out, Self::STATE_DIM);
        out[0] = vx * c - vz * s;
        out[1] = vx * s + vz * c;
        out[2] = phi_dot;
        out[3] = vz * phi_dot - g * s;
        out[4] = -vx * phi_dot - g * c;
    }

    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let p = &self.params;
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
        out[(4, 0)] = 1.0 / p.mass;
        out[(4, 1)] = 1.0 / p.mass;
        out[(5, 0)] = p.arm / p.inertia;
        out[(5, 1)] = -p.arm / p.inertia;
    }

    fn state_bounds(&self) -> Bounds {
        let p = &self.params;
        let inf = f64::INFINITY;
        Bounds {
            lower: DVector::from_column_slice(&[
                -inf,
                -inf,
                -p.phi_max,
                -p.vx_max,
                -p.vz_max,
                -p.phi_dot_max,
            ]),
            upper: DVector::from_column_slice(&[
                inf,
                inf,
                p.phi_max,
                p.vx_max,
                p.vz_max,
                p.phi_dot_max,
            ]),
        }
    }

    fn input_bounds(&self) -> Bounds {
        let p = &self.params;
        let (lo, hi) = (
            p.thrust_min_factor * self.weight(),
            p.thrust_max_factor * self.weight(),
        );
        Bounds {
            lower: DVector::from_column_slice(&[lo, lo]),
            upper: DVector::from_column_slice(&[hi, hi]),
        }
    }

    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }

    fn angle_coordinates(&self) -> &[usize] {
        &[2]
    }

    fn state_names(&self) -> Vec<String> {
        ["p_x", "p_z", "phi", "v_x", "v_z", "phi_dot"]
            .map(String::from)
            .to_vec()
    }

    fn state_units(&self) -> Vec<String> {
        ["m", "m", "rad", "m/s", "m/s", "rad/s"]
            .map(String::from)
            .to_vec()
    }

    /// [`PlanarQuadrotorParams`], defaults filled in (`radius` only when given).
    fn parameters(&self) -> Option<String> {
        cl1::system::publish_parameters(&self.params)
    }

    fn input_names(&self) -> Vec<String> {
        ["u_1", "u_2"].map(String::from).to_vec()
    }

    fn vehicle_radius(&self) -> f64 {
        self.params.radius.unwrap_or(self.params.arm)
    }

    /// The hover thrust `(mg/2, mg/2)`.
    fn trim_input(&self) -> DVector<f64> {
        DVector::from_element(Self::INPUT_DIM, 0.5 * self.weight())
    }

    /// A degree-4 polynomial in `(φ, v_x)` over `|φ| ≤ π/3`, `|v_x| ≤ 2.5`, `|v_z| ≤ 1.5`,
    /// `|φ̇| ≤ π/2`, `λ = 0.8`, `ε = 5`, 9 × 9 samples and the corners of `v_z, φ̇`.
    ///
    /// `ε = 5` is large in absolute terms because C1's entries scale with `w̄·g` (`w̄ ≈ 460`):
    /// relative to them it is a margin of about `10⁻³`, which keeps C1 negative between the
    /// samples (with `ε = 0.05` the dense check finds violations). `v_z, φ̇` are sampled at
    /// the corners only: C1 is affine in each of them separately (the only product is `v_z φ̇`
    /// in `∂_f W`), and an LMI affine in each coordinate of a box holds on the box iff it holds
    /// at its corners.
    fn synthesis_preset(&self) -> Option<Result<SynthesisPreset>> {
        let inf = f64::INFINITY;
        Some(
            Bounds::from_slices(
                &[-inf, -inf, -PI / 3.0, -2.5, -1.5, -PI / 2.0],
                &[inf, inf, PI / 3.0, 2.5, 1.5, PI / 2.0],
            )
            .and_then(|domain| {
                SynthesisPreset::new(PresetChoice {
                    basis: Basis::Polynomial {
                        coordinates: vec![2, 3],
                        degree: 4,
                    },
                    domain,
                    lambda: 0.8,
                    epsilon: 5.0,
                    samples: 9,
                    other_samples: 2,
                    regularization: 0.01,
                })
            }),
        )
    }

    fn analytic_jacobians(&self) -> Option<&dyn AnalyticJacobians> {
        Some(self)
    }

    fn drift_bounds(&self) -> Option<&dyn DriftBounds> {
        Some(self)
    }

    fn b_pinv(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let p = &self.params;
        let half_mass = 0.5 * p.mass;
        let moment = p.inertia / (2.0 * p.arm);
        zeroed_matrix(out, Self::INPUT_DIM, Self::STATE_DIM);
        out[(0, 4)] = half_mass;
        out[(0, 5)] = moment;
        out[(1, 4)] = half_mass;
        out[(1, 5)] = -moment;
    }

    fn b_perp(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM - Self::INPUT_DIM);
        for i in 0..Self::STATE_DIM - Self::INPUT_DIM {
            out[(i, i)] = 1.0;
        }
    }

    fn dynamics(&self, x: &DVector<f64>, u: &DVector<f64>, out: &mut DVector<f64>) {
        let p = &self.params;
        self.f(x, out);
        out[4] += (u[0] + u[1]) / p.mass;
        out[5] += p.arm * (u[0] - u[1]) / p.inertia;
    }
}

/// `f = (v_x c − v_z s, v_x s + v_z c, φ̇, v_z φ̇ − g s, −v_x φ̇ − g c, 0)` (`s, c` of `φ`) and
/// its Jacobian enclosed by interval arithmetic over a box of `(φ, v_x, v_z, φ̇)`.
impl DriftBounds for PlanarQuadrotor {
    fn drift_coordinates(&self) -> &[usize] {
        &[2, 3, 4, 5]
    }

    fn drift_range(&self, cell: &Bounds, range: &mut [Interval]) {
        let g = self.params.gravity;
        let iv = |i: usize| Interval::new(cell.lower[i], cell.upper[i]);
        let (phi, vx, vz, w) = (iv(2), iv(3), iv(4), iv(5));
        let (s, c) = (phi.sin(), phi.cos());
        range[0] = vx * c - vz * s;
        range[1] = vx * s + vz * c;
        range[2] = w;
        range[3] = vz * w - s.scale(g);
        range[4] = -(vx * w) - c.scale(g);
        range[5] = Interval::point(0.0);
    }

    fn drift_jacobian_abs(&self, cell: &Bounds, out: &mut DMatrix<f64>) {
        let g = self.params.gravity;
        let iv = |i: usize| Interval::new(cell.lower[i], cell.upper[i]);
        let (phi, vx, vz, w) = (iv(2), iv(3), iv(4), iv(5));
        let (s, c) = (phi.sin(), phi.cos());
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM);
        out[(0, 2)] = (-(vx * s) - vz * c).abs_max();
        out[(0, 3)] = c.abs_max();
        out[(0, 4)] = s.abs_max();
        out[(1, 2)] = (vx * c - vz * s).abs_max();
        out[(1, 3)] = s.abs_max();
        out[(1, 4)] = c.abs_max();
        out[(2, 5)] = 1.0;
        out[(3, 2)] = c.scale(g).abs_max();
        out[(3, 4)] = w.abs_max();
        out[(3, 5)] = vz.abs_max();
        out[(4, 2)] = s.scale(g).abs_max();
        out[(4, 3)] = w.abs_max();
        out[(4, 5)] = vx.abs_max();
    }

    fn drift_jacobian_range(
        &self,
        cell: &Bounds,
        lo: &mut DMatrix<f64>,
        hi: &mut DMatrix<f64>,
    ) -> bool {
        let g = self.params.gravity;
        let iv = |i: usize| Interval::new(cell.lower[i], cell.upper[i]);
        let (phi, vx, vz, w) = (iv(2), iv(3), iv(4), iv(5));
        let (s, c) = (phi.sin(), phi.cos());
        write_ranges(
            lo,
            hi,
            Self::STATE_DIM,
            &[
                ((0, 2), -(vx * s) - vz * c),
                ((0, 3), c),
                ((0, 4), -s),
                ((1, 2), vx * c - vz * s),
                ((1, 3), s),
                ((1, 4), c),
                ((2, 5), Interval::point(1.0)),
                ((3, 2), -c.scale(g)),
                ((3, 4), w),
                ((3, 5), vz),
                ((4, 2), s.scale(g)),
                ((4, 3), -w),
                ((4, 5), -vx),
            ],
        );
        true
    }
}

impl AnalyticJacobians for PlanarQuadrotor {
    fn input_matrix_is_constant(&self) -> bool {
        true
    }

    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let g = self.params.gravity;
        let (phi, vx, vz, phi_dot) = (x[2], x[3], x[4], x[5]);
        let (s, c) = phi.sin_cos();
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM);
        out[(0, 2)] = -vx * s - vz * c;
        out[(0, 3)] = c;
        out[(0, 4)] = -s;
        out[(1, 2)] = vx * c - vz * s;
        out[(1, 3)] = s;
        out[(1, 4)] = c;
        out[(2, 5)] = 1.0;
        out[(3, 2)] = -g * c;
        out[(3, 4)] = phi_dot;
        out[(3, 5)] = vz;
        out[(4, 2)] = g * s;
        out[(4, 3)] = -phi_dot;
        out[(4, 5)] = -vx;
    }

    fn db_dx(&self, _x: &DVector<f64>, _k: usize, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn invalid_setting_name(result: Result<PlanarQuadrotor>) -> String {
        match result {
            Err(Error::InvalidSetting { name, .. }) => name,
            other => panic!("expected an InvalidSetting error, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_robustmp_values() {
        let quad = PlanarQuadrotor::new(PlanarQuadrotorParams::default()).unwrap();
        assert_eq!(quad, PlanarQuadrotor::default());
        assert_eq!(quad.name(), "planar_quadrotor");
        assert_eq!((quad.state_dim(), quad.input_dim()), (6, 2));
        let mg = 0.486 * 9.81;
        assert_relative_eq!(quad.weight(), mg);
        let xb = quad.state_bounds();
        let inf = f64::INFINITY;
        assert_eq!(
            xb.lower.as_slice(),
            &[-inf, -inf, -PI / 4.0, -2.0, -1.0, -PI / 3.0]
        );
        assert_eq!(
            xb.upper.as_slice(),
            &[inf, inf, PI / 4.0, 2.0, 1.0, PI / 3.0]
        );
        let ub = quad.input_bounds();
        assert_relative_eq!(ub.lower, DVector::from_element(2, 0.1 * mg));
        assert_relative_eq!(ub.upper, DVector::from_element(2, 2.0 * mg));
        assert!(ub.contains(&quad.trim_input()));
        assert_eq!(quad.angle_coordinates(), &[2]);
        assert_eq!(quad.position_coordinates(), [0, 1]);
        assert_eq!(
            quad.state_names(),
            ["p_x", "p_z", "phi", "v_x", "v_z", "phi_dot"]
        );
        assert_eq!(quad.input_names(), ["u_1", "u_2"]);
        assert_eq!(quad.vehicle_radius(), 0.25);
        assert!(quad.analytic_jacobians().is_some());
    }

    #[test]
    fn vehicle_radius_follows_the_arm_unless_given() {
        let longer = PlanarQuadrotor::new(PlanarQuadrotorParams {
            arm: 0.4,
            ..Default::default()
        });
        assert_eq!(longer.unwrap().vehicle_radius(), 0.4);
        let given = PlanarQuadrotorParams {
            arm: 0.4,
            radius: Some(0.3),
            ..Default::default()
        };
        assert_eq!(PlanarQuadrotor::new(given).unwrap().vehicle_radius(), 0.3);
    }

    #[test]
    fn input_matrix_and_its_pseudo_inverse_match_math_md() {
        let quad = PlanarQuadrotor::default();
        let x = DVector::zeros(6);
        let (mut b, mut b_pinv) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
        quad.b(&x, &mut b);
        quad.b_pinv(&x, &mut b_pinv);
        let (m, j, l) = (0.486, 0.00383, 0.25);
        let mut expected = DMatrix::zeros(6, 2);
        expected[(4, 0)] = 1.0 / m;
        expected[(4, 1)] = 1.0 / m;
        expected[(5, 0)] = l / j;
        expected[(5, 1)] = -l / j;
        assert_relative_eq!(b, expected);
        // theory.md §7.2: ‖B‖ = √2 l/J = 92.3 and ‖B†‖ = m/√2 = 0.3437.
        assert!((b.svd(false, false).singular_values.max() - 92.3).abs() < 0.05);
        assert!((b_pinv.svd(false, false).singular_values.max() - 0.3437).abs() < 5e-5);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// At rest (level, zero velocities) anywhere, the hover thrust cancels gravity.
        #[test]
        fn hover_thrust_holds_the_vehicle_at_rest(px in -5.0..5.0f64, pz in -5.0..5.0f64) {
            let quad = PlanarQuadrotor::default();
            for x in [DVector::zeros(6), DVector::from_vec(vec![px, pz, 0.0, 0.0, 0.0, 0.0])] {
                let mut xdot = DVector::from_element(6, f64::NAN);
                quad.dynamics(&x, &quad.trim_input(), &mut xdot);
                assert_relative_eq!(xdot, DVector::zeros(6), epsilon = 1e-14);
                // The same through f + B u_eq with the trait's generic pieces.
                let (mut f, mut b) = (DVector::zeros(0), DMatrix::zeros(0, 0));
                quad.f(&x, &mut f);
                quad.b(&x, &mut b);
                assert_relative_eq!(f + b * quad.trim_input(), DVector::zeros(6), epsilon = 1e-14);
            }
        }

        /// The position rates are the body-frame velocities rotated by `φ`, so the speed is
        /// frame-independent; the roll rate integrates into `φ`.
        #[test]
        fn position_rate_is_the_rotated_body_velocity(
            phi in -PI / 4.0..PI / 4.0, vx in -2.0..2.0f64, vz in -1.0..1.0f64,
            phi_dot in -PI / 3.0..PI / 3.0,
        ) {
            let quad = PlanarQuadrotor::default();
            let mut f = DVector::zeros(6);
            quad.f(&DVector::from_vec(vec![0.0, 0.0, phi, vx, vz, phi_dot]), &mut f);
            prop_assert!((f.rows(0, 2).norm() - (vx * vx + vz * vz).sqrt()).abs() < 1e-12);
            prop_assert_eq!(f[2], phi_dot);
            prop_assert_eq!(f[5], 0.0);
            // Gravity seen in the body frame has magnitude g.
            let gravity = nalgebra::Vector2::new(f[3] - vz * phi_dot, f[4] + vx * phi_dot);
            prop_assert!((gravity.norm() - 9.81).abs() < 1e-12);
        }
    }

    // Long: one table of every parameter's bad values, read as a list.
    #[test]
    fn constructor_rejects_bad_parameters_by_name() {
        let base = PlanarQuadrotorParams::default();
        let cases = [
            (
                PlanarQuadrotorParams {
                    mass: -0.486,
                    ..base.clone()
                },
                "mass",
            ),
            (
                PlanarQuadrotorParams {
                    mass: f64::NAN,
                    ..base.clone()
                },
                "mass",
            ),
            (
                PlanarQuadrotorParams {
                    inertia: 0.0,
                    ..base.clone()
                },
                "inertia",
            ),
            (
                PlanarQuadrotorParams {
                    arm: f64::INFINITY,
                    ..base.clone()
                },
                "arm",
            ),
            (
                PlanarQuadrotorParams {
                    gravity: -9.81,
                    ..base.clone()
                },
                "gravity",
            ),
            (
                PlanarQuadrotorParams {
                    radius: Some(-1.0),
                    ..base.clone()
                },
                "radius",
            ),
            (
                PlanarQuadrotorParams {
                    phi_max: 4.0,
                    ..base.clone()
                },
                "phi_max",
            ),
            (
                PlanarQuadrotorParams {
                    phi_max: f64::NAN,
                    ..base.clone()
                },
                "phi_max",
            ),
            (
                PlanarQuadrotorParams {
                    vx_max: 0.0,
                    ..base.clone()
                },
                "vx_max",
            ),
            (
                PlanarQuadrotorParams {
                    vz_max: -1.0,
                    ..base.clone()
                },
                "vz_max",
            ),
            (
                PlanarQuadrotorParams {
                    phi_dot_max: f64::NAN,
                    ..base.clone()
                },
                "phi_dot_max",
            ),
            (
                PlanarQuadrotorParams {
                    thrust_min_factor: -0.1,
                    ..base.clone()
                },
                "thrust_min_factor",
            ),
            (
                PlanarQuadrotorParams {
                    thrust_min_factor: 0.6,
                    ..base.clone()
                },
                "thrust_min_factor",
            ),
            (
                PlanarQuadrotorParams {
                    thrust_max_factor: 0.4,
                    ..base.clone()
                },
                "thrust_max_factor",
            ),
            (
                PlanarQuadrotorParams {
                    thrust_max_factor: 0.1,
                    ..base.clone()
                },
                "thrust_max_factor",
            ),
            (
                PlanarQuadrotorParams {
                    thrust_max_factor: f64::NAN,
                    ..base.clone()
                },
                "thrust_max_factor",
            ),
        ];
        for (params, field) in cases {
            assert_eq!(
                invalid_setting_name(PlanarQuadrotor::new(params.clone())),
                field,
                "{params:?}"
            );
        }
    }

    #[test]
    fn deserialisation_fills_defaults_validates_and_rejects_unknown_fields() {
        let quad: PlanarQuadrotor = toml::from_str("mass = 1.0\nradius = 0.3").unwrap();
        let expected = PlanarQuadrotorParams {
            mass: 1.0,
            radius: Some(0.3),
            ..Default::default()
        };
        assert_eq!(quad.params(), &expected);
        let back: PlanarQuadrotorParams = toml::from_str(&toml::to_string(&quad).unwrap()).unwrap();
        assert_eq!(&back, quad.params());
        let default_back: PlanarQuadrotor =
            toml::from_str(&toml::to_string(&PlanarQuadrotor::default()).unwrap()).unwrap();
        assert_eq!(default_back, PlanarQuadrotor::default());

        let err = toml::from_str::<PlanarQuadrotor>("mass = -1.0").unwrap_err();
        assert!(err.to_string().contains("mass"), "{err}");
        let err = toml::from_str::<PlanarQuadrotorParams>("masss = 1.0").unwrap_err();
        assert!(err.to_string().contains("masss"), "{err}");
    }
}
