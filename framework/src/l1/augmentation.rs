//! The L1 adaptive augmentation `u_a = −C(s) μ̂` (theory.md §5): predictor, adaptation law and
//! low-pass filter, run at the control rate.
//!
//! At each control sample `t_k` with measured `x_k`: [`L1Augmentation::adapt`] forms
//! `x̃_k = x̂_k − x_k`, updates `μ̂` and the filter, and returns `u_a`. Once the total input
//! `u_k` (after saturation) is known, [`L1Augmentation::propagate`] advances the predictor
//! (and, for the projection law, `μ̂`) to `t_{k+1}`.
//!
//! * Piecewise-constant law (§5.3): `μ̂_k = −B†(x_k) Φ(T)⁻¹ e^{A_mT} x̃_k`; for `A_m = −a_sI`
//!   the gain is the scalar `a_s/(e^{a_sT} − 1)`.
//! * Projection law (§5.2): `μ̂̇ = Γ Proj(μ̂, −B(x)ᵀPx̃)`, `A_mᵀP + PA_m = −I`, integrated
//!   jointly with the predictor by RK4 sub-steps of length `≤ 1/√(Γ‖B‖_F²‖P‖ + ‖A_m‖²)`
//!   (`‖BᵀPB‖ ≤ ‖B‖_F²‖P‖`; the coupled loop is stiff for large `Γ`); a stage outside the
//!   ball `‖μ̂‖ ≤ θ_max` is evaluated at its radial projection and every sub-step ends in the
//!   ball (theory.md §5.2).
//!
//! Neither law allocates per control step (all work vectors live in the augmentation) once
//! [`L1Augmentation::prepare`] has computed the discretisation for the control period.

use nalgebra::{DMatrix, DVector};

use super::filter::Filter;
use super::lyapunov::solve_lyapunov;
use super::predictor::StatePredictor;
use super::projection::project;
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::numerics::{Rk4, wrap_angle};

/// Which adaptation law, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// Piecewise-constant (sample-and-hold) law.
    PiecewiseConstant,
    /// Projection-based law.
    Projection {
        /// `Γ > 0`.
        rate: f64,
        /// Radius `θ_max` of the projection ball (`√(1 + ε_θ) Δ_{h−ν}`).
        theta_max: f64,
        /// `ε_θ > 0`.
        epsilon: f64,
    },
}

/// Predictor + law + filter.
#[derive(Debug)]
pub struct L1Augmentation {
    predictor: StatePredictor,
    law: Law,
    filter: Box<dyn Filter>,
    /// `P` of the projection law.
    p: DMatrix<f64>,
    mu_hat: DVector<f64>,
    u_f: DVector<f64>,
    u_a: DVector<f64>,
    x_tilde: DVector<f64>,
    b: DMatrix<f64>,
    b_pinv: DMatrix<f64>,
    nu: DVector<f64>,
    drift: DVector<f64>,
    total_input: DVector<f64>,
    joint: DVector<f64>,
    joint_rk4: Rk4,
    scratch: Scratch,
    /// `EEᵀ`: the orthogonal projection onto the uncertainty's input directions, if known.
    projection: Option<DMatrix<f64>>,
    projected: DVector<f64>,
}

/// Work vectors of the projection law's sub-steps (no allocation per control step).
#[derive(Debug)]
struct Scratch {
    mu: DVector<f64>,
    xt: DVector<f64>,
    dx: DVector<f64>,
    px: DVector<f64>,
    y: DVector<f64>,
    pr: DVector<f64>,
    /// `(x_next − x)/dt`: the measured state's mean rate over the interval.
    rate: DVector<f64>,
}

impl L1Augmentation {
    /// An augmentation for states of dimension `n` and inputs of dimension `m`.
    pub fn new(
        predictor: StatePredictor,
        law: Law,
        filter: Box<dyn Filter>,
        m: usize,
    ) -> Result<Self> {
        let n = predictor.a_m().nrows();
        if let Law::Projection {
            rate,
            theta_max,
            epsilon,
        } = law
            && !(rate > 0.0
                && rate.is_finite()
                && theta_max > 0.0
                && theta_max.is_finite()
                && epsilon > 0.0
                && epsilon.is_finite())
        {
            return Err(Error::setting(
                "adaptation_rate",
                format!(
                    "the projection law needs Γ > 0, θ_max > 0, ε_θ > 0; got {rate}, {theta_max}, {epsilon}"
                ),
            ));
        }
        let p = solve_lyapunov(predictor.a_m(), &DMatrix::identity(n, n))?;
        Ok(Self {
            predictor,
            law,
            filter,
            p,
            mu_hat: DVector::zeros(m),
            u_f: DVector::zeros(m),
            u_a: DVector::zeros(m),
            x_tilde: DVector::zeros(n),
            b: DMatrix::zeros(n, m),
            b_pinv: DMatrix::zeros(m, n),
            nu: DVector::zeros(m),
            drift: DVector::zeros(n),
            total_input: DVector::zeros(m),
            joint: DVector::zeros(n + m),
            joint_rk4: Rk4::new(n + m),
            scratch: Scratch {
                mu: DVector::zeros(m),
                xt: DVector::zeros(n),
                dx: DVector::zeros(n),
                px: DVector::zeros(n),
                y: DVector::zeros(m),
                pr: DVector::zeros(m),
                rate: DVector::zeros(n),
            },
            projection: None,
            projected: DVector::zeros(m),
        })
    }

    /// Compensates only along the uncertainty's input directions `E` (`m × q`, orthonormal
    /// columns; `h = Eη`): the filter sees `EEᵀμ̂`, so `u_a ∈ span E`. Since `h̃ ∈ span E`,
    /// `‖EEᵀμ̂ − h̃‖ ≤ ‖μ̂ − h̃‖`: the estimation-error bounds of §5 still hold, and the
    /// certificate may use `‖M^{1/2}BE‖` in place of `‖M^{1/2}B‖`.
    pub fn with_directions(mut self, directions: &DMatrix<f64>) -> Result<Self> {
        let m = self.mu_hat.len();
        if directions.nrows() != m {
            return Err(Error::Dimension {
                what: "uncertainty directions (rows = inputs)".into(),
                expected: m,
                got: directions.nrows(),
            });
        }
        self.projection = Some(directions * directions.transpose());
        Ok(self)
    }

    /// Starts a run from `x₀`: `x̂ = x₀`, `μ̂ = 0`, `u_f = 0` (theory.md §9).
    pub fn reset(&mut self, x0: &DVector<f64>) {
        self.predictor.reset(x0);
        self.mu_hat.fill(0.0);
        self.u_f.fill(0.0);
        self.u_a.fill(0.0);
        self.filter.reset(self.mu_hat.len());
    }

    /// Computes the predictor's discretisation `e^{A_mT}`, `Φ(T)` and the piecewise-constant
    /// gain for the control period `T = dt` ahead of the first step. It allocates (a matrix
    /// exponential and an LU solve) and is cached per `T`, so the steps at that period then
    /// do not; [`Cl1Controller`](super::Cl1Controller) calls it when built and at each reset.
    pub fn prepare(&mut self, dt: f64) {
        self.predictor.discretisation(dt);
    }

    /// The adaptation law.
    pub fn law(&self) -> Law {
        self.law
    }

    /// The low-pass filter's bandwidth `ω`.
    pub fn filter_bandwidth(&self) -> f64 {
        self.filter.bandwidth()
    }

    /// The predictor's `A_m`.
    pub fn predictor_matrix(&self) -> &DMatrix<f64> {
        self.predictor.a_m()
    }

    /// A new projection radius `θ_max` for the projection law (after learning shrinks
    /// `Δ_{h−ν}`); ignored by the piecewise-constant law.
    pub fn set_projection_radius(&mut self, radius: f64) -> Result<()> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::setting(
                "theta_max",
                format!("expected a positive projection radius, got {radius}"),
            ));
        }
        if let Law::Projection { theta_max, .. } = &mut self.law {
            *theta_max = radius;
        }
        Ok(())
    }

    /// `μ̂`.
    pub fn estimate(&self) -> &DVector<f64> {
        &self.mu_hat
    }

    /// `x̂`.
    pub fn predictor_state(&self) -> &DVector<f64> {
        self.predictor.state()
    }

    /// The last prediction error `x̃`.
    pub fn prediction_error(&self) -> &DVector<f64> {
        &self.x_tilde
    }

    /// `P` (`A_mᵀP + PA_m = −I`).
    pub fn lyapunov_matrix(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// At a control sample: updates `μ̂` (piecewise-constant law) and the filter and returns
    /// `u_a = −C(s)μ̂`. Does not allocate.
    pub fn adapt(&mut self, x: &DVector<f64>, model: &LearnedModel, dt: f64) -> &DVector<f64> {
        self.predictor.error(x, &mut self.x_tilde);
        if let Law::PiecewiseConstant = self.law {
            model.system().b_pinv(x, &mut self.b_pinv);
            let gain = self.predictor.piecewise_gain(dt);
            // μ̂ = −B† Φ⁻¹e^{A_mT} x̃
            self.drift.gemv(1.0, gain, &self.x_tilde, 0.0);
            self.mu_hat.gemv(-1.0, &self.b_pinv, &self.drift, 0.0);
        }
        let input = match &self.projection {
            Some(p) => {
                self.projected.gemv(1.0, p, &self.mu_hat, 0.0);
                &self.projected
            }
            None => &self.mu_hat,
        };
        self.filter.step(input, dt, &mut self.u_f);
        self.u_a.copy_from(&self.u_f);
        self.u_a.neg_mut();
        &self.u_a
    }

    /// Advances the predictor (and the projection law's `μ̂`) over `dt` with the measured
    /// `x` and the applied total input `u` held: [`L1Augmentation::propagate_between`] with
    /// the state at the end of the interval unknown (taken as `x`).
    pub fn propagate(&mut self, x: &DVector<f64>, u: &DVector<f64>, model: &LearnedModel, dt: f64) {
        self.propagate_between(x, x, u, model, dt);
    }

    /// Advances the predictor (and the projection law's `μ̂`) over the interval `[t_k, t_k +
    /// dt]` once the state `x_next` at its end has been measured: `x` and `x_next` are the
    /// measurements at its ends, `u` the total input applied over it.
    ///
    /// The piecewise-constant law holds `f̄(x)`, `B(x)` and `x` (theory.md §5.1) and does not
    /// use `x_next`. The projection law integrates `μ̂̇ = Γ Proj(μ̂, −BᵀPx̃)` with
    /// `x̃(s) = x̂(s) − x(s)` and `x(s)` interpolated linearly between the two measurements
    /// (theory.md §5.2): against a held `x`, `x̃` grows by `s ẋ` over the interval however
    /// well `μ̂` estimates `h̃`, and a large `Γ` turns that artefact into an estimate pinned to
    /// the projection ball.
    pub fn propagate_between(
        &mut self,
        x: &DVector<f64>,
        x_next: &DVector<f64>,
        u: &DVector<f64>,
        model: &LearnedModel,
        dt: f64,
    ) {
        match self.law {
            Law::PiecewiseConstant => {
                self.total_drift(x, u, model);
                self.predictor.propagate(x, &self.drift, dt);
            }
            Law::Projection {
                rate,
                theta_max,
                epsilon,
            } => {
                let projection = Projection {
                    rate,
                    theta_max,
                    epsilon,
                };
                self.propagate_projection(x, x_next, u, model, dt, projection)
            }
        }
    }

    /// `drift = f̄(x) + B(x)(u + μ̂)` into `self.drift` (and `B(x)` into `self.b`).
    fn total_drift(&mut self, x: &DVector<f64>, u: &DVector<f64>, model: &LearnedModel) {
        self.total_input.copy_from(u);
        self.total_input += &self.mu_hat;
        model.dynamics(
            x,
            &self.total_input,
            &mut self.b,
            &mut self.nu,
            &mut self.drift,
        );
    }

    fn propagate_projection(
        &mut self,
        x: &DVector<f64>,
        x_next: &DVector<f64>,
        u: &DVector<f64>,
        model: &LearnedModel,
        dt: f64,
        law: Projection,
    ) {
        // Drift without μ̂: f̄(x) + B u; μ̂ enters through B μ̂ at each sub-step.
        model.dynamics(x, u, &mut self.b, &mut self.nu, &mut self.drift);
        let (n, m) = (x.len(), self.mu_hat.len());
        let Self {
            predictor,
            b,
            p,
            drift,
            mu_hat,
            joint,
            joint_rk4,
            scratch,
            ..
        } = self;
        // The measured state's mean rate over the interval: x(s) = x + s·(x_next − x)/dt (an
        // angle's step along the shorter arc: the simulator wraps the plant's angles).
        scratch.rate.copy_from(x_next);
        scratch.rate -= x;
        for &i in model.system().angle_coordinates() {
            scratch.rate[i] = wrap_angle(scratch.rate[i]);
        }
        scratch.rate /= dt;
        // ‖BᵀPB‖ ≤ ‖B‖_F² ‖P‖_F bounds the loop gain; the sub-step keeps h·|eig| ≤ 1.
        let lam = b.norm_squared() * p.norm();
        let a_m = predictor.a_m();
        let am = a_m.norm();
        let h_max = 1.0 / (law.rate * lam + am * am).sqrt().max(1e-12);
        let steps = (dt / h_max).ceil().max(1.0) as usize;
        let h = dt / steps as f64;
        // State s = [x̂; μ̂] with ṡ = (f̄ + Bu + Bμ̂ + A_m x̃, Γ Proj(μ̂, −BᵀPx̃)).
        joint.rows_mut(0, n).copy_from(predictor.state());
        joint.rows_mut(n, m).copy_from(mu_hat);
        for step in 0..steps {
            let start = step as f64 * h;
            joint_rk4.step_in_time(joint, h, |s, st, out| {
                scratch.mu.copy_from(&st.rows(n, m));
                // A stage outside the ball is an artefact of the explicit step (the law keeps
                // ‖μ̂‖ ≤ θ_max): it is evaluated at its radial projection onto the ball, where
                // `f_p = 1` and Proj removes at most y's outward part. Beyond the ball `f_p`
                // grows with ‖μ̂‖² and Proj's inward correction `Γ f_p yᵀμ̂/‖μ̂‖` with it, a
                // stiffness the sub-step does not resolve (it made μ̂ NaN at Γ = 10⁹).
                clip(&mut scratch.mu, law.theta_max);
                // x̃ = x̂ − x(s)
                scratch.xt.copy_from(&st.rows(0, n));
                scratch.xt -= x;
                scratch.xt.axpy(-(start + s), &scratch.rate, 1.0);
                scratch.dx.copy_from(drift);
                scratch.dx.gemv(1.0, b, &scratch.mu, 1.0);
                scratch.dx.gemv(1.0, a_m, &scratch.xt, 1.0);
                scratch.px.gemv(1.0, p, &scratch.xt, 0.0);
                scratch.y.gemv_tr(-1.0, b, &scratch.px, 0.0);
                project(
                    &scratch.mu,
                    &scratch.y,
                    law.theta_max,
                    law.epsilon,
                    &mut scratch.pr,
                );
                out.rows_mut(0, n).copy_from(&scratch.dx);
                out.rows_mut(n, m).copy_from(&scratch.pr);
                out.rows_mut(n, m).scale_mut(law.rate);
            });
            // Each sub-step ends in the ball, as the continuous law does.
            scratch.mu.copy_from(&joint.rows(n, m));
            clip(&mut scratch.mu, law.theta_max);
            joint.rows_mut(n, m).copy_from(&scratch.mu);
        }
        scratch.dx.copy_from(&joint.rows(0, n));
        predictor.reset(&scratch.dx);
        mu_hat.copy_from(&joint.rows(n, m));
    }
}

/// The projection law's parameters (those of [`Law::Projection`]).
#[derive(Debug, Clone, Copy)]
struct Projection {
    rate: f64,
    theta_max: f64,
    epsilon: f64,
}

/// `μ` scaled onto the ball `‖μ‖ ≤ radius` if it lies outside (the Euclidean projection).
fn clip(mu: &mut DVector<f64>, radius: f64) {
    let norm = mu.norm();
    if norm > radius {
        *mu *= radius / norm;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// theory.md §5.2: `‖clip(μ) − θ*‖ ≤ ‖μ − θ*‖` for every `θ*` in the ball, so clipping never
    /// increases the adaptation term of the Lyapunov function; and a clipped `μ` is in the
    /// ball, unchanged when it was inside.
    #[test]
    fn clipping_onto_the_ball_never_moves_away_from_its_points() {
        let mut rng = StdRng::seed_from_u64(21);
        let radius = 0.7;
        let mut outside = 0;
        for _ in 0..10_000 {
            let m = rng.random_range(1..=4);
            let mu = DVector::from_fn(m, |_, _| rng.random_range(-2.0..2.0));
            let mut star = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
            if star.norm() > radius {
                star *= rng.random_range(0.0..=1.0) * radius / star.norm();
            }
            let mut clipped = mu.clone();
            clip(&mut clipped, radius);
            assert!(clipped.norm() <= radius * (1.0 + 1e-15));
            if mu.norm() <= radius {
                assert_eq!(clipped, mu);
            } else {
                outside += 1;
            }
            assert!((&clipped - &star).norm() <= (&mu - &star).norm() + 1e-12);
        }
        assert!(outside > 1000, "the samples reach outside the ball");
    }
}
