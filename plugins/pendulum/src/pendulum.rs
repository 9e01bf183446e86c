//! The inverted pendulum `θ̇ = ω`, `ω̇ = (g/l) sin θ + τ/(m l²)` (θ from upright), a
//! control-affine model with constant `B` and closed-form Jacobians.

use cl1::ccm::{Basis, PresetChoice, SynthesisPreset};
use cl1::{AnalyticJacobians, Bounds, ControlAffineSystem, Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Parameters of [`InvertedPendulum`] (every one has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InvertedPendulumParams {
    /// Point mass `m` (kg, default 1).
    pub mass: f64,
    /// Rod length `l` (m, default 1).
    pub length: f64,
    /// Gravity `g` (m/s², default 9.81).
    pub gravity: f64,
    /// `|θ| ≤ max_angle` (rad, default π/3): the compact set of the guarantees.
    pub max_angle: f64,
    /// `|ω| ≤ max_rate` (rad/s, default 3).
    pub max_rate: f64,
    /// `|τ| ≤ max_torque` (N·m, default 20).
    pub max_torque: f64,
}

impl Default for InvertedPendulumParams {
    fn default() -> Self {
        Self {
            mass: 1.0,
            length: 1.0,
            gravity: 9.81,
            max_angle: std::f64::consts::FRAC_PI_3,
            max_rate: 3.0,
            max_torque: 20.0,
        }
    }
}

impl InvertedPendulumParams {
    /// Every parameter finite and positive, `max_angle < π/2`.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("mass", self.mass),
            ("length", self.length),
            ("gravity", self.gravity),
            ("max_angle", self.max_angle),
            ("max_rate", self.max_rate),
            ("max_torque", self.max_torque),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::setting(
                    name,
                    format!("expected a positive finite number, got {v}"),
                ));
            }
        }
        if self.max_angle >= std::f64::consts::FRAC_PI_2 {
            return Err(Error::setting(
                "max_angle",
                format!(
                    "expected an angle below π/2 (the pendulum stays above the pivot), got {}",
                    self.max_angle
                ),
            ));
        }
        Ok(())
    }
}

/// `x = (θ, ω)`, `u = τ`: `f = (ω, (g/l) sin θ)`, `B = (0, 1/(m l²))ᵀ`.
#[derive(Debug, Clone, PartialEq)]
pub struct InvertedPendulum {
    params: InvertedPendulumParams,
    /// `1/(m l²)`.
    gain: f64,
}

impl InvertedPendulum {
    /// A pendulum with validated parameters.
    pub fn new(params: InvertedPendulumParams) -> Result<Self> {
        params.validate()?;
        let gain = 1.0 / (params.mass * params.length * params.length);
        Ok(Self { params, gain })
    }

    /// The parameters.
    pub fn params(&self) -> &InvertedPendulumParams {
        &self.params
    }
}

impl ControlAffineSystem for InvertedPendulum {
    fn name(&self) -> &str {
        "inverted_pendulum"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out.resize_vertically_mut(2, 0.0);
        out[0] = x[1];
        out[1] = self.params.gravity / self.params.length * x[0].sin();
    }
    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.resize_mut(2, 1, 0.0);
        out[(0, 0)] = 0.0;
        out[(1, 0)] = self.gain;
    }
    /// A degree-2 polynomial in θ over the state bounds, `λ = 1`, `ε = 0.1`, 9 × 3 samples:
    /// the settings `worlds/metrics/inverted_pendulum.json` was synthesised with.
    fn synthesis_preset(&self) -> Option<Result<SynthesisPreset>> {
        Some(SynthesisPreset::new(PresetChoice {
            basis: Basis::Polynomial {
                coordinates: vec![0],
                degree: 2,
            },
            domain: self.state_bounds(),
            lambda: 1.0,
            epsilon: 0.1,
            samples: 9,
            other_samples: 3,
            regularization: 0.0,
        }))
    }
    fn state_bounds(&self) -> Bounds {
        let (a, r) = (self.params.max_angle, self.params.max_rate);
        Bounds::from_slices(&[-a, -r], &[a, r]).expect("validated positive bounds")
    }
    fn input_bounds(&self) -> Bounds {
        let t = self.params.max_torque;
        Bounds::from_slices(&[-t], &[t]).expect("validated positive bound")
    }
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }
    fn state_names(&self) -> Vec<String> {
        vec!["theta".into(), "omega".into()]
    }
    fn state_units(&self) -> Vec<String> {
        vec!["rad".into(), "rad/s".into()]
    }
    /// [`InvertedPendulumParams`], defaults filled in: what the truth's `mass_error` needs.
    fn parameters(&self) -> Option<String> {
        cl1::system::publish_parameters(&self.params)
    }
    fn input_names(&self) -> Vec<String> {
        vec!["tau".into()]
    }
    fn analytic_jacobians(&self) -> Option<&dyn AnalyticJacobians> {
        Some(self)
    }
    fn b_pinv(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.resize_mut(1, 2, 0.0);
        out[(0, 0)] = 0.0;
        out[(0, 1)] = 1.0 / self.gain;
    }
    fn b_perp(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.resize_mut(2, 1, 0.0);
        out[(0, 0)] = 1.0;
        out[(1, 0)] = 0.0;
    }
}

impl AnalyticJacobians for InvertedPendulum {
    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.resize_mut(2, 2, 0.0);
        out[(0, 0)] = 0.0;
        out[(0, 1)] = 1.0;
        out[(1, 0)] = self.params.gravity / self.params.length * x[0].cos();
        out[(1, 1)] = 0.0;
    }
    fn db_dx(&self, _x: &DVector<f64>, _k: usize, out: &mut DMatrix<f64>) {
        out.resize_mut(2, 1, 0.0);
        out.fill(0.0);
    }
    fn input_matrix_is_constant(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cl1::numerics::central_jacobian;

    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let p = InvertedPendulum::new(InvertedPendulumParams::default()).unwrap();
        for x in [[0.3, -1.0], [-0.9, 2.0], [0.0, 0.0]] {
            let x = DVector::from_column_slice(&x);
            let mut analytic = DMatrix::zeros(2, 2);
            AnalyticJacobians::df_dx(&p, &x, &mut analytic);
            let mut fd = DMatrix::zeros(0, 0);
            central_jacobian(2, &x, &mut fd, |x, y| p.f(x, y));
            assert!((&analytic - &fd).amax() < 1e-8, "{analytic} vs {fd}");
        }
    }

    #[test]
    fn upright_is_an_equilibrium_and_b_helpers_are_consistent() {
        let p = InvertedPendulum::new(InvertedPendulumParams {
            mass: 2.0,
            length: 0.5,
            ..Default::default()
        })
        .unwrap();
        let x = DVector::from_column_slice(&[0.2, 0.1]);
        let mut f = DVector::zeros(2);
        p.f(&DVector::zeros(2), &mut f);
        assert_eq!(f.amax(), 0.0);
        let (mut b, mut pinv, mut perp) = (
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
        );
        p.b(&x, &mut b);
        p.b_pinv(&x, &mut pinv);
        p.b_perp(&x, &mut perp);
        assert!(((&pinv * &b)[(0, 0)] - 1.0).abs() < 1e-12);
        assert!((perp.transpose() * &b).amax() < 1e-15);
        assert!((b[(1, 0)] - 2.0).abs() < 1e-12); // 1/(2 · 0.25)
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let e = InvertedPendulum::new(InvertedPendulumParams {
            length: -1.0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(
            matches!(e, Error::InvalidSetting { ref name, .. } if name == "length"),
            "{e}"
        );
        assert!(
            InvertedPendulum::new(InvertedPendulumParams {
                max_angle: 2.0,
                ..Default::default()
            })
            .is_err()
        );
    }
}
