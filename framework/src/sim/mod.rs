//! The sampled-data simulator: the true plant `ẋ = f(x) + B(x)(u + h(x))` integrated by RK4
//! at the plant step, a controller called at its own (slower) rate with zero-order hold.
//!
//! Time is counted in plant steps (`t_k = k·h`, no accumulated round-off); the controller
//! runs every `T_c/h` steps and its input is held in between. After every plant step angle
//! coordinates are wrapped into `(−π, π]` and the state is checked: a non-finite state is an
//! [`Error::NonFiniteState`], never a panic. An optional Gaussian measurement noise on the
//! state the controller sees is drawn from a generator seeded by [`SimSettings::seed`], so a
//! run is a deterministic function of its inputs and seed. theory.md §9 ("Sampling time and
//! simulation"): plant at 1–2 ms with ZOH control.

mod tube_monitor;

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::numerics::{Rk4, wrap_angles};
use crate::system::{ControlAffineSystem, Uncertainty};

pub use tube_monitor::{TubeMonitor, TubeRecord, TubeViolation, excess_ratio};

/// Simulation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSettings {
    /// Plant integration step `h` (s).
    pub plant_step: f64,
    /// Controller period `T_c` (s): an integer multiple of `plant_step`.
    pub control_period: f64,
    /// Simulated duration (s).
    pub duration: f64,
    /// Seed of the measurement-noise generator.
    #[serde(default)]
    pub seed: u64,
    /// Standard deviation of the noise added to the state the controller sees.
    #[serde(default)]
    pub measurement_noise_std: f64,
    /// Clamp the controller's input to the system's input bounds before applying it.
    #[serde(default)]
    pub saturate_inputs: bool,
}

impl SimSettings {
    /// Checks the steps and returns the number of plant steps per control step.
    pub fn validate(&self) -> Result<usize> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::setting(
                    name,
                    format!("expected a positive duration in seconds, got {v}"),
                ))
            }
        };
        positive("plant_step", self.plant_step)?;
        positive("control_period", self.control_period)?;
        positive("duration", self.duration)?;
        if !(self.measurement_noise_std.is_finite() && self.measurement_noise_std >= 0.0) {
            return Err(Error::setting(
                "measurement_noise_std",
                format!(
                    "expected a non-negative number, got {}",
                    self.measurement_noise_std
                ),
            ));
        }
        let run_steps = self.duration / self.plant_step;
        if !crate::limits::within(run_steps, crate::limits::MAX_STEPS_PER_RUN) {
            return Err(Error::setting(
                "plant_step",
                format!(
                    "a run of {} s at plant_step = {} s takes {} steps; the limit is {}",
                    crate::limits::num(self.duration),
                    crate::limits::num(self.plant_step),
                    crate::limits::num(run_steps),
                    crate::limits::num(crate::limits::MAX_STEPS_PER_RUN)
                ),
            ));
        }
        let ratio = self.control_period / self.plant_step;
        let steps = ratio.round();
        if steps < 1.0 || (ratio - steps).abs() > 1e-6 * ratio {
            return Err(Error::setting(
                "control_period",
                format!(
                    "must be an integer multiple of the plant step {} s, got {} s (ratio {ratio})",
                    self.plant_step, self.control_period
                ),
            ));
        }
        Ok(steps as usize)
    }
}

/// A feedback law called at the control rate.
pub trait Controller: Send {
    /// Prepares a run starting at time `t0` from the measured state `x0`.
    fn reset(&mut self, t0: f64, x0: &DVector<f64>);
    /// Writes the input to hold until the next call, given the measured state at `t`.
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()>;
}

/// Whether a run goes on after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Keep simulating.
    Continue,
    /// End the run here (e.g. a collision).
    Stop,
}

/// Watches the run at every control step (tube monitor, collision checks, logging).
pub trait Monitor {
    /// Called with the time, the true state and the input about to be held.
    fn observe(&mut self, t: f64, x: &DVector<f64>, u: &DVector<f64>) -> Verdict;
}

/// A monitor that never stops the run.
impl Monitor for () {
    fn observe(&mut self, _: f64, _: &DVector<f64>, _: &DVector<f64>) -> Verdict {
        Verdict::Continue
    }
}

/// A simulated run, sampled at the control rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimRecord {
    /// Sample times.
    pub times: Vec<f64>,
    /// True states, `n × K`.
    pub states: DMatrix<f64>,
    /// Applied inputs (after saturation), `m × K`; the last column is the input held at the
    /// final sample.
    pub inputs: DMatrix<f64>,
    /// Whether a monitor ended the run before `duration`.
    pub stopped_early: bool,
    /// Plant steps integrated.
    pub plant_steps: usize,
}

/// The plant and its integration workspace.
#[derive(Debug)]
pub struct Simulator {
    system: Arc<dyn ControlAffineSystem>,
    truth: Option<Arc<dyn Uncertainty>>,
    settings: SimSettings,
    steps_per_control: usize,
    rk4: Rk4,
    b: DMatrix<f64>,
    h: DVector<f64>,
    total_input: DVector<f64>,
}

impl Simulator {
    /// A simulator of `system` with true uncertainty `truth` (none: the nominal plant).
    pub fn new(
        system: Arc<dyn ControlAffineSystem>,
        truth: Option<Arc<dyn Uncertainty>>,
        settings: SimSettings,
    ) -> Result<Self> {
        let steps_per_control = settings.validate()?;
        let (n, m) = (system.state_dim(), system.input_dim());
        if let Some(h) = &truth
            && (h.state_dim() != n || h.input_dim() != m)
        {
            return Err(Error::Dimension {
                what: format!(
                    "uncertainty `{}` for system `{}` (n·m)",
                    h.name(),
                    system.name()
                ),
                expected: n * m,
                got: h.state_dim() * h.input_dim(),
            });
        }
        Ok(Self {
            system,
            truth,
            settings,
            steps_per_control,
            rk4: Rk4::new(n),
            b: DMatrix::zeros(n, m),
            h: DVector::zeros(m),
            total_input: DVector::zeros(m),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// Simulates from `x0` under `controller`, with `monitor` watching every control step.
    pub fn run(
        &mut self,
        x0: &DVector<f64>,
        controller: &mut dyn Controller,
        monitor: &mut dyn Monitor,
    ) -> Result<SimRecord> {
        let (n, m) = (self.system.state_dim(), self.system.input_dim());
        if x0.len() != n {
            return Err(Error::Dimension {
                what: "initial state".into(),
                expected: n,
                got: x0.len(),
            });
        }
        let h = self.settings.plant_step;
        let total_steps = (self.settings.duration / h).round() as usize;
        let samples = total_steps / self.steps_per_control + 1;
        let mut times = Vec::with_capacity(samples);
        let mut states = Vec::with_capacity(samples * n);
        let mut inputs = Vec::with_capacity(samples * m);
        let mut rng = StdRng::seed_from_u64(self.settings.seed);
        let input_bounds = self.system.input_bounds();
        let angles = self.system.angle_coordinates().to_vec();

        let mut x = x0.clone();
        wrap_angles(&mut x, &angles);
        let mut measured = x.clone();
        let mut u = DVector::zeros(m);
        controller.reset(0.0, &x);
        let mut stopped_early = false;
        let mut step = 0usize;
        loop {
            let t = step as f64 * h;
            if step.is_multiple_of(self.steps_per_control) {
                self.measure(&x, &mut rng, &mut measured);
                controller.control(t, &measured, &mut u)?;
                if u.iter().any(|v| !v.is_finite()) {
                    return Err(Error::NonFiniteInput {
                        time: t,
                        input: u.iter().copied().collect(),
                    });
                }
                if self.settings.saturate_inputs {
                    input_bounds.clamp(&mut u);
                }
                times.push(t);
                states.extend(x.iter());
                inputs.extend(u.iter());
                if monitor.observe(t, &x, &u) == Verdict::Stop {
                    stopped_early = step < total_steps;
                    break;
                }
            }
            if step >= total_steps {
                break;
            }
            step += 1;
            self.advance(&mut x, &u, step as f64 * h)?;
        }
        let k = times.len();
        Ok(SimRecord {
            times,
            states: DMatrix::from_vec(n, k, states),
            inputs: DMatrix::from_vec(m, k, inputs),
            stopped_early,
            plant_steps: step,
        })
    }

    /// The controller's measurement of `x`: `x + σ z`, `z ~ N(0, I)` from `rng` (exactly `x`
    /// when `measurement_noise_std` is 0, drawing nothing).
    fn measure(&self, x: &DVector<f64>, rng: &mut StdRng, measured: &mut DVector<f64>) {
        measured.copy_from(x);
        if self.settings.measurement_noise_std > 0.0 {
            for v in measured.iter_mut() {
                let z: f64 = StandardNormal.sample(rng);
                *v += self.settings.measurement_noise_std * z;
            }
        }
    }

    /// Advances the true plant from `x` at time `t` over `periods` control periods with `u`
    /// held, as [`Simulator::run`] does between two control steps (RK4 at the plant step,
    /// angles wrapped after each step, a non-finite state an error): the robot a real-time
    /// loop drives when there is none (`framework/examples/robot_loop.rs`).
    pub fn hold(
        &mut self,
        x: &mut DVector<f64>,
        u: &DVector<f64>,
        t: f64,
        periods: u64,
    ) -> Result<()> {
        let h = self.settings.plant_step;
        let steps = periods as usize * self.steps_per_control;
        for k in 1..=steps {
            self.advance(x, u, t + k as f64 * h)?;
        }
        Ok(())
    }

    /// One plant step to time `t_after`, the angles wrapped; a non-finite state is an error.
    fn advance(&mut self, x: &mut DVector<f64>, u: &DVector<f64>, t_after: f64) -> Result<()> {
        self.plant_step(x, u);
        wrap_angles(x, self.system.angle_coordinates());
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFiniteState {
                time: t_after,
                state: x.iter().copied().collect(),
            });
        }
        Ok(())
    }

    /// One RK4 step of `ẋ = f(x) + B(x)(u + h(x))` with `u` held.
    fn plant_step(&mut self, x: &mut DVector<f64>, u: &DVector<f64>) {
        let Self {
            system,
            truth,
            rk4,
            b,
            h,
            total_input,
            settings,
            ..
        } = self;
        rk4.step(x, settings.plant_step, |x, dx| {
            system.f(x, dx);
            system.b(x, b);
            total_input.copy_from(u);
            if let Some(truth) = truth {
                truth.h(x, h);
                *total_input += &*h;
            }
            dx.gemv(1.0, b, total_input, 1.0);
        });
    }
}
