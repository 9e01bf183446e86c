//! A [`Controller`] that tracks a [`Trajectory`] with the CCM law (theory.md §4.7): at every
//! control step, the geodesic from `x_d(t)` to the measured `x` (warm-started), then
//! `u = u_d(t) + k` with the min-norm `k` (or the bounded QP when input bounds are given).
//!
//! **Worst-case step.** The step's geodesic solve has a budget of
//! [`GeodesicSettings::step_evaluations`] energy evaluations (`b + 1` at worst,
//! [`GeodesicSolver::solve_within`]); everything else in the step is a fixed amount of work
//! (two model evaluations, one reference look-up, `O(nm)` arithmetic). So the step costs at
//! most `(b + 1)·t_E + t_law`, whatever the states: a cold start or a jump of `x_d` spreads
//! its descent over several steps ([`GeodesicStatus::Capped`], counted in
//! [`GeodesicStats::capped`]) instead of lengthening one. [`Controller::reset`] solves the
//! first geodesic to convergence (outside the real-time loop), so a run's first step starts
//! warm. The step does not allocate unless the bounded QP is needed (Clarabel allocates; the
//! experiments clamp instead).

use std::sync::Arc;

use nalgebra::DVector;

use super::geodesic::{GeodesicSettings, GeodesicSolver, GeodesicStats, GeodesicStatus, ProvenSet};
use super::law::{CcmLaw, QpStatus};
use super::metric::Metric;
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::numerics::Bounds;
use crate::sim::Controller;
use crate::trajectory::Trajectory;

/// The CCM tracking controller.
#[derive(Debug, Clone)]
pub struct CcmController {
    metric: Arc<Metric>,
    reference: Trajectory,
    geodesic: GeodesicSolver,
    law: CcmLaw,
    input_bounds: Option<Bounds>,
    x_d: DVector<f64>,
    u_d: DVector<f64>,
    k: DVector<f64>,
    last_qp: Option<QpStatus>,
    step_evaluations: usize,
}

impl CcmController {
    /// Tracks `reference` with `metric` on `model`; with `input_bounds`, the bounded QP.
    pub fn new(
        metric: Arc<Metric>,
        model: LearnedModel,
        reference: Trajectory,
        settings: GeodesicSettings,
        input_bounds: Option<Bounds>,
    ) -> Result<Self> {
        let sys = model.system().clone();
        let (n, m) = (sys.state_dim(), sys.input_dim());
        if metric.state_dim() != n || reference.state_dim() != n || reference.input_dim() != m {
            return Err(Error::Dimension {
                what: format!("CCM controller for `{}` (metric, reference)", sys.name()),
                expected: n,
                got: metric.state_dim().min(reference.state_dim()),
            });
        }
        let step_evaluations = settings.step_evaluations.max(1);
        let geodesic = GeodesicSolver::new(&metric, sys.angle_coordinates(), settings);
        let law = CcmLaw::new(model, metric.lambda());
        Ok(Self {
            metric,
            reference,
            geodesic,
            law,
            input_bounds,
            x_d: DVector::zeros(n),
            u_d: DVector::zeros(m),
            k: DVector::zeros(m),
            last_qp: None,
            step_evaluations,
        })
    }

    /// The Riemannian energy `E(x_d(t), x)` of the last step.
    pub fn energy(&self) -> f64 {
        self.geodesic.energy()
    }
    /// The geodesic status of the last step.
    pub fn geodesic_status(&self) -> GeodesicStatus {
        self.geodesic.status()
    }
    /// Geodesic counters (solves, poor quality, fallbacks, capped solves, evaluations).
    pub fn geodesic_stats(&self) -> GeodesicStats {
        self.geodesic.stats()
    }
    /// Keeps every step's curve in the set the certificate's constants are proven on
    /// ([`GeodesicSolver::set_proven_set`]; theory.md §4.7, "Where the curve runs").
    pub fn set_proven_set(&mut self, set: Option<ProvenSet>) -> Result<()> {
        self.geodesic.set_proven_set(set)
    }
    /// The QP status of the last step (with input bounds only).
    pub fn qp_status(&self) -> Option<QpStatus> {
        self.last_qp
    }
    /// The feedback `k = u − u_d` of the last step.
    pub fn feedback(&self) -> &DVector<f64> {
        &self.k
    }
    /// The reference state of the last step.
    pub fn reference_state(&self) -> &DVector<f64> {
        &self.x_d
    }
    /// Replaces the learned model `f + Bν` (a new GP between runs), keeping the metric,
    /// the reference and the geodesic warm start.
    pub fn set_model(&mut self, model: LearnedModel) {
        self.law = CcmLaw::new(model, self.metric.lambda());
    }
}

impl Controller for CcmController {
    /// Forgets the warm start and solves the geodesic from `x_d(t0)` to `x0` to convergence
    /// (no budget: this is before the real-time loop), so the first step starts warm.
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.geodesic.reset();
        if x0.len() == self.x_d.len() {
            self.reference.state_at(t0, &mut self.x_d);
            self.geodesic
                .solve(&self.metric, self.x_d.as_slice(), x0.as_slice());
        }
    }

    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        self.reference.state_at(t, &mut self.x_d);
        self.reference.input_at(t, &mut self.u_d);
        self.geodesic.solve_within(
            &self.metric,
            self.x_d.as_slice(),
            x.as_slice(),
            self.step_evaluations,
        );
        match &self.input_bounds {
            Some(bounds) => {
                self.last_qp = Some(self.law.bounded(
                    &self.geodesic,
                    x,
                    &self.x_d,
                    &self.u_d,
                    bounds,
                    &mut self.k,
                ))
            }
            None => self
                .law
                .min_norm(&self.geodesic, x, &self.x_d, &self.u_d, &mut self.k),
        }
        u.copy_from(&self.u_d);
        *u += &self.k;
        Ok(())
    }
}
