//! The CL1-GP controller (seed §3; theory.md §4.7, §5): `u = u_c + u_a`, with `u_c` the CCM law
//! on the learned model `f̄ = f + Bν` and `u_a = −C(s)μ̂` the L1 augmentation compensating
//! `h̃ = h − ν`. Without an augmentation it is the `ccm` mode of the experiments.
//!
//! Order at each sample `t_k` (measured `x_k`): propagate the predictor over the previous
//! interval with the input that was applied and the states measured at its ends
//! ([`L1Augmentation::propagate_between`]), `u_c = u_d + k` from the geodesic, `u_a` from
//! `x̃_k`, then `u = u_c + u_a` clamped to the input bounds (the predictor sees the clamped
//! input, theory.md §9; saturation voids the guarantee). A new GP is swapped in between runs by
//! [`Cl1Controller::set_model`], with `Γ`/`T_s`, `ω` and the metric unchanged.
//!
//! A step does not allocate (`framework/tests/no_alloc_step.rs` counts): the L1
//! discretisation for the period is computed when the controller is built and at each reset,
//! the geodesic's first solve at the reset. Its work is bounded: the CCM part by the
//! geodesic's evaluation budget (`ccm/controller.rs`), the L1 part is fixed per step (the
//! piecewise-constant law: a few matrix-vector products; the projection law: `⌈T/h⌉` RK4
//! sub-steps with `h` set by `Γ‖B(x)‖_F²‖P‖`, a constant for a constant `B`, as in the
//! built-in systems).

use nalgebra::DVector;

use super::augmentation::{L1Augmentation, Law};
use crate::ccm::CcmController;
use crate::certify::{LawParameters, TubeCertificate};
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::numerics::Bounds;
use crate::sim::Controller;

/// CCM feedback plus (optionally) the L1 augmentation.
#[derive(Debug)]
pub struct Cl1Controller {
    ccm: CcmController,
    l1: Option<L1Augmentation>,
    model: LearnedModel,
    period: f64,
    input_bounds: Option<Bounds>,
    last_x: DVector<f64>,
    last_u: DVector<f64>,
    started: bool,
    saturated_steps: usize,
}

impl Cl1Controller {
    /// `ccm` and `l1` must be built on the same `model`; `period` is the control period.
    pub fn new(
        ccm: CcmController,
        mut l1: Option<L1Augmentation>,
        model: LearnedModel,
        period: f64,
        input_bounds: Option<Bounds>,
    ) -> Self {
        let (n, m) = (model.system().state_dim(), model.system().input_dim());
        if let Some(l1) = &mut l1 {
            l1.prepare(period);
        }
        Self {
            ccm,
            l1,
            model,
            period,
            input_bounds,
            last_x: DVector::zeros(n),
            last_u: DVector::zeros(m),
            started: false,
            saturated_steps: 0,
        }
    }

    /// Swaps in a new learned model for both the CCM law and the predictor.
    pub fn set_model(&mut self, model: LearnedModel) {
        self.ccm.set_model(model.clone());
        self.model = model;
    }

    /// Swaps in a new learned model **and** its certificate between runs or batches, in one
    /// call (seed §3: no retuning). The certificate must keep the running controller's filter
    /// bandwidth `ω`, predictor pole `a_s` and law (`T_s` = the control period, or `Γ`); the
    /// projection law's radius follows the new bound `θ_max`. On a mismatch nothing changes.
    pub fn swap(&mut self, model: LearnedModel, certificate: &TubeCertificate) -> Result<()> {
        let s = &certificate.solution;
        if let Some(l1) = &self.l1 {
            let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
            let a_s = -l1.predictor_matrix()[(0, 0)];
            if !same(l1.filter_bandwidth(), s.omega) {
                return Err(Error::setting(
                    "certificate",
                    format!(
                        "the certificate is for ω = {} rad/s, the controller runs ω = {} rad/s: swapping never retunes",
                        s.omega,
                        l1.filter_bandwidth()
                    ),
                ));
            }
            let law_matches = match (l1.law(), s.law) {
                (
                    Law::PiecewiseConstant,
                    LawParameters::PiecewiseConstant {
                        sample_period,
                        a_s: b,
                    },
                ) => same(sample_period, self.period) && same(a_s, b),
                (
                    Law::Projection { rate, .. },
                    LawParameters::Projection {
                        rate: r, a_s: b, ..
                    },
                ) => same(rate, r) && same(a_s, b),
                _ => false,
            };
            if !law_matches {
                return Err(Error::setting(
                    "certificate",
                    format!(
                        "the certificate's law {:?} is not the controller's {:?} (T_s = {} s, a_s = {a_s}): swapping never retunes",
                        s.law,
                        l1.law(),
                        self.period
                    ),
                ));
            }
        }
        if model.system().state_dim() != self.model.system().state_dim()
            || model.system().input_dim() != self.model.system().input_dim()
        {
            return Err(Error::Dimension {
                what: "swapped model (n·m)".into(),
                expected: self.model.system().state_dim() * self.model.system().input_dim(),
                got: model.system().state_dim() * model.system().input_dim(),
            });
        }
        if let Some(l1) = &mut self.l1 {
            l1.set_projection_radius(s.derived.theta_max)?;
        }
        self.set_model(model);
        Ok(())
    }

    /// The learned model the CCM law and the predictor use.
    pub fn model(&self) -> &LearnedModel {
        &self.model
    }

    /// The CCM part (energy, geodesic statistics).
    pub fn ccm(&self) -> &CcmController {
        &self.ccm
    }

    /// Control steps since the last reset whose input `u_c + u_a` lay outside the input
    /// bounds and was clipped (each one voids a certified tube's guarantee).
    pub fn saturated_steps(&self) -> usize {
        self.saturated_steps
    }

    /// The L1 part, if any.
    pub fn augmentation(&self) -> Option<&L1Augmentation> {
        self.l1.as_ref()
    }
}

impl Controller for Cl1Controller {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.ccm.reset(t0, x0);
        if let Some(l1) = &mut self.l1 {
            l1.reset(x0);
            l1.prepare(self.period);
        }
        self.started = false;
        self.saturated_steps = 0;
    }

    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        if let Some(l1) = &mut self.l1
            && self.started
        {
            l1.propagate_between(&self.last_x, x, &self.last_u, &self.model, self.period);
        }
        self.ccm.control(t, x, u)?;
        if let Some(l1) = &mut self.l1 {
            *u += l1.adapt(x, &self.model, self.period);
        }
        if let Some(b) = &self.input_bounds {
            if !b.contains(u) {
                self.saturated_steps += 1;
            }
            b.clamp(u);
        }
        self.last_x.copy_from(x);
        self.last_u.copy_from(u);
        self.started = true;
        Ok(())
    }
}
