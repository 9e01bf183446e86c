//! Time-stamped reference trajectories `(x_d(t), u_d(t))`: what a planner returns and the
//! tracking controller follows.
//!
//! Knots `t_0 < t_1 < … < t_K` carry states and inputs. The input is held between knots
//! (zero-order hold, `u_d(t) = u_k` on `[t_k, t_{k+1})`), which is exactly how a planner that
//! discretises with a held input produced it. The state between knots is either
//!
//! * linear (angle coordinates along the shorter arc): a plain plan, as a planner returns it;
//! * or the planner model's solution under the held input, carried densely by a
//!   [`ReferenceFlow`] ([`Trajectory::model_solution`], theory.md §8.5): cubic Hermite between
//!   dense knots, so that the law's `ẋ_d = f̄(x_d) + B u_d` is the reference's derivative.
//!   This is what the tracking controller follows.
//!
//! Outside `[t_0, t_K]` state and input are held at the end values. The knots
//! ([`Trajectory::times`], [`Trajectory::states`]) stay the plan's either way.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::numerics::wrap_angle;
use crate::reference_flow::ReferenceFlow;

/// A reference trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TrajectoryFile")]
pub struct Trajectory {
    times: Vec<f64>,
    /// `n × K`, one column per knot.
    states: DMatrix<f64>,
    /// `m × K`, one column per knot (the last one is held past the end).
    inputs: DMatrix<f64>,
    angle_coordinates: Vec<usize>,
    /// The model's solution between the knots (absent in a plain plan, and in its file).
    #[serde(
        skip_serializing_if = "Option::is_none",
        serialize_with = "serialize_flow"
    )]
    flow: Option<Arc<ReferenceFlow>>,
}

/// The serialised form, checked by [`Trajectory::new`] (and the flow against the knots) when
/// read; a plan file without `flow` is a plain plan.
#[derive(Deserialize)]
struct TrajectoryFile {
    times: Vec<f64>,
    states: DMatrix<f64>,
    inputs: DMatrix<f64>,
    angle_coordinates: Vec<usize>,
    #[serde(default)]
    flow: Option<ReferenceFlow>,
}

impl TryFrom<TrajectoryFile> for Trajectory {
    type Error = Error;
    fn try_from(f: TrajectoryFile) -> Result<Self> {
        let plan = Self::new(f.times, f.states, f.inputs, f.angle_coordinates)?;
        match f.flow {
            None => Ok(plan),
            Some(flow) => plan.with_flow(flow),
        }
    }
}

fn serialize_flow<S: Serializer>(
    flow: &Option<Arc<ReferenceFlow>>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    flow.as_deref().serialize(s)
}

impl Trajectory {
    /// A trajectory from knot times, states (`n × K`) and inputs (`m × K`). Times must be
    /// finite and strictly increasing, all values finite, and every angle index `< n`.
    pub fn new(
        times: Vec<f64>,
        states: DMatrix<f64>,
        inputs: DMatrix<f64>,
        angle_coordinates: Vec<usize>,
    ) -> Result<Self> {
        let k = times.len();
        if k == 0 {
            return Err(Error::Trajectory("no knots".into()));
        }
        if states.ncols() != k || inputs.ncols() != k {
            return Err(Error::Trajectory(format!(
                "{k} knot times but {} state and {} input columns",
                states.ncols(),
                inputs.ncols()
            )));
        }
        if let Some(i) = (1..k)
            .find(|&i| times[i].partial_cmp(&times[i - 1]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(Error::Trajectory(format!(
                "knot times must increase strictly: t[{}] = {} then t[{i}] = {}",
                i - 1,
                times[i - 1],
                times[i]
            )));
        }
        if times
            .iter()
            .chain(states.iter())
            .chain(inputs.iter())
            .any(|v| !v.is_finite())
        {
            return Err(Error::Trajectory(
                "non-finite value in times, states or inputs".into(),
            ));
        }
        if let Some(&a) = angle_coordinates.iter().find(|&&a| a >= states.nrows()) {
            return Err(Error::Trajectory(format!(
                "angle coordinate {a} out of range for state dimension {}",
                states.nrows()
            )));
        }
        Ok(Self {
            times,
            states,
            inputs,
            angle_coordinates,
            flow: None,
        })
    }

    /// `plan` with the state between its knots replaced by the solution of the planner's
    /// model `ẋ = f̄(x) + B(x)u_d(t)` from its first knot under its held input, RK4 with
    /// sub-steps no longer than `max_step` ([`ReferenceFlow::solve`]; choose `max_step` with
    /// [`crate::reference_flow::reference_step`]). Knots and inputs are the plan's; at a knot
    /// the state is the model's solution, which differs from the plan's knot state by the
    /// planner's own discretisation error.
    pub fn model_solution(plan: &Trajectory, model: &LearnedModel, max_step: f64) -> Result<Self> {
        let flow = ReferenceFlow::solve(plan, model, max_step)?;
        Self {
            flow: None,
            ..plan.clone()
        }
        .with_flow(flow)
    }

    /// Attaches `flow` after checking that it spans exactly the knots' times, has the state
    /// dimension and angle coordinates, and has every plan knot among its dense knots.
    fn with_flow(mut self, flow: ReferenceFlow) -> Result<Self> {
        let dense = flow.times();
        let bad = |what: &str| Err(Error::Trajectory(format!("reference flow: {what}")));
        if flow.state_dim() != self.state_dim() {
            return bad("its state dimension is not the plan's");
        }
        if flow.angle_coordinates() != self.angle_coordinates.as_slice() {
            return bad("its angle coordinates are not the plan's");
        }
        if self
            .times
            .iter()
            .any(|t| dense.binary_search_by(|s| s.total_cmp(t)).is_err())
            || dense.first() != self.times.first()
            || dense.last() != self.times.last()
        {
            return bad("its dense knots do not span the plan's knots exactly");
        }
        self.flow = Some(Arc::new(flow));
        Ok(self)
    }

    /// The model's solution between the knots, if this trajectory carries one.
    pub fn flow(&self) -> Option<&ReferenceFlow> {
        self.flow.as_deref()
    }

    /// The plain trajectory through the dense knots of [`Trajectory::flow`] (states wrapped,
    /// the held input at each), or a copy of this one when it carries no flow: what
    /// [`crate::certify::PlanBounds::of`] evaluates for the reference the controller tracks.
    pub fn dense_knots(&self) -> Result<Trajectory> {
        let Some(flow) = self.flow() else {
            return Ok(Self {
                flow: None,
                ..self.clone()
            });
        };
        let mut states = flow.states().clone();
        for mut column in states.column_iter_mut() {
            for &i in &self.angle_coordinates {
                column[i] = wrap_angle(column[i]);
            }
        }
        let mut u = DVector::zeros(self.input_dim());
        let mut inputs = DMatrix::zeros(self.input_dim(), flow.len());
        for (j, &t) in flow.times().iter().enumerate() {
            self.input_at(t, &mut u);
            inputs.set_column(j, &u);
        }
        Self::new(
            flow.times().to_vec(),
            states,
            inputs,
            self.angle_coordinates.clone(),
        )
    }

    /// Number of knots.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are no knots (never true for a constructed trajectory).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// State dimension.
    pub fn state_dim(&self) -> usize {
        self.states.nrows()
    }

    /// Input dimension.
    pub fn input_dim(&self) -> usize {
        self.inputs.nrows()
    }

    /// Knot times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Knot states, one column per knot.
    pub fn states(&self) -> &DMatrix<f64> {
        &self.states
    }

    /// Knot inputs, one column per knot.
    pub fn inputs(&self) -> &DMatrix<f64> {
        &self.inputs
    }

    /// First knot time.
    pub fn start_time(&self) -> f64 {
        self.times[0]
    }

    /// Last knot time.
    pub fn end_time(&self) -> f64 {
        self.times[self.times.len() - 1]
    }

    /// `t_K − t_0`.
    pub fn duration(&self) -> f64 {
        self.end_time() - self.start_time()
    }

    /// Index `k` of the interval `[t_k, t_{k+1})` containing `t` (clamped to the knots).
    fn interval(&self, t: f64) -> usize {
        match self.times.partition_point(|&s| s <= t) {
            0 => 0,
            p => (p - 1).min(self.times.len() - 1),
        }
    }

    /// `x_d(t)` written into `out`: the model's solution ([`ReferenceFlow::state_at`]) when
    /// the trajectory carries one, else linearly interpolated (angles along the shorter arc).
    /// Does not allocate.
    pub fn state_at(&self, t: f64, out: &mut DVector<f64>) {
        if let Some(flow) = &self.flow {
            return flow.state_at(t, out);
        }
        let k = self.interval(t);
        out.copy_from(&self.states.column(k));
        if k + 1 >= self.len() || t <= self.times[k] {
            return;
        }
        let s = ((t - self.times[k]) / (self.times[k + 1] - self.times[k])).clamp(0.0, 1.0);
        for i in 0..self.state_dim() {
            let a = self.states[(i, k)];
            let mut delta = self.states[(i, k + 1)] - a;
            if self.angle_coordinates.contains(&i) {
                delta = wrap_angle(delta);
            }
            out[i] = a + s * delta;
        }
        for &i in &self.angle_coordinates {
            out[i] = wrap_angle(out[i]);
        }
    }

    /// `ẋ_d(t)`, the derivative of [`Trajectory::state_at`] (from the right at a knot), written
    /// into `out`: with a flow the model's rate ([`ReferenceFlow::rate_at`]), else the slope
    /// `(x_{k+1} − x_k)/(t_{k+1} − t_k)` (angles the short way); zero outside `[t_0, t_K)`.
    /// Does not allocate.
    pub fn rate_at(&self, t: f64, out: &mut DVector<f64>) {
        if let Some(flow) = &self.flow {
            return flow.rate_at(t, out);
        }
        let k = self.interval(t);
        if k + 1 >= self.len() || t < self.times[0] {
            out.fill(0.0);
            return;
        }
        let dt = self.times[k + 1] - self.times[k];
        for i in 0..self.state_dim() {
            let mut delta = self.states[(i, k + 1)] - self.states[(i, k)];
            if self.angle_coordinates.contains(&i) {
                delta = wrap_angle(delta);
            }
            out[i] = delta / dt;
        }
    }

    /// `u_d(t)` under zero-order hold, written into `out`.
    pub fn input_at(&self, t: f64, out: &mut DVector<f64>) {
        out.copy_from(&self.inputs.column(self.interval(t)));
    }

    /// `max_k ‖u_d(t_k)‖`: the input bound `Δ_{u_d}` of the plan (seed Assumption 1).
    pub fn max_input_norm(&self) -> f64 {
        (0..self.inputs.ncols())
            .map(|k| self.inputs.column(k).norm())
            .fold(0.0, f64::max)
    }

    /// Total planar path length of the given position coordinates, summed over knots.
    pub fn path_length(&self, position: [usize; 2]) -> f64 {
        (1..self.len())
            .map(|k| {
                let dx = self.states[(position[0], k)] - self.states[(position[0], k - 1)];
                let dy = self.states[(position[1], k)] - self.states[(position[1], k - 1)];
                dx.hypot(dy)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn traj() -> Trajectory {
        let states = DMatrix::from_column_slice(2, 3, &[0.0, 3.0, 1.0, 3.1, 3.0, -3.1]);
        let inputs = DMatrix::from_column_slice(1, 3, &[10.0, 20.0, 30.0]);
        Trajectory::new(vec![0.0, 1.0, 3.0], states, inputs, vec![1]).unwrap()
    }

    #[test]
    fn linear_interpolation_and_zero_order_hold() {
        let t = traj();
        let mut x = DVector::zeros(2);
        let mut u = DVector::zeros(1);
        t.state_at(0.25, &mut x);
        assert!((x[0] - 0.25).abs() < 1e-12);
        t.input_at(0.25, &mut u);
        assert_eq!(u[0], 10.0);
        t.input_at(1.0, &mut u);
        assert_eq!(u[0], 20.0, "the input switches at the knot");
        t.state_at(2.0, &mut x);
        assert!((x[0] - 2.0).abs() < 1e-12);
        // Held past the ends.
        t.state_at(10.0, &mut x);
        assert_eq!(x[0], 3.0);
        t.input_at(-1.0, &mut u);
        assert_eq!(u[0], 10.0);
    }

    #[test]
    fn angles_interpolate_along_the_shorter_arc() {
        // From 3.1 to −3.1 rad the short way crosses ±π, not 0.
        let t = traj();
        let mut x = DVector::zeros(2);
        t.state_at(2.0, &mut x);
        assert!(
            (x[1].abs() - PI).abs() < 1e-9,
            "midpoint {} should be ±π",
            x[1]
        );
    }

    #[test]
    fn malformed_trajectories_are_errors() {
        let s = DMatrix::zeros(1, 2);
        let u = DMatrix::zeros(1, 2);
        assert!(Trajectory::new(vec![0.0, 0.0], s.clone(), u.clone(), vec![]).is_err());
        assert!(Trajectory::new(vec![0.0], s.clone(), u.clone(), vec![]).is_err());
        assert!(Trajectory::new(vec![0.0, 1.0], s.clone(), u.clone(), vec![3]).is_err());
        assert!(Trajectory::new(vec![0.0, f64::NAN], s, u, vec![]).is_err());
    }
}
