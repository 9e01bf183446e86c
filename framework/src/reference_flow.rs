//! The reference between knots as a solution of the planner's model (theory.md §8.5).
//!
//! A plan carries knots `(t_k, x_k, u_k)` and holds `u_k` on `[t_k, t_{k+1})`. The CCM law
//! takes `ẋ_d = f̄(x_d) + B(x_d)u_d` (theory.md §4.7), so the reference it tracks must be a
//! solution of
//!
//! ```text
//! ẋ = F(x, u_d(t)) = f(x) + B(x)(u_d(t) + ν(x)),     x(t_0) = x_0,
//! ```
//!
//! the learned model the planner planned with. [`ReferenceFlow::solve`] integrates it interval
//! by interval from each plan knot, by RK4 (`numerics/rk4.rs`) on dense knots
//! `τ_0 < τ_1 < … < τ_J`, and **anchors** it at the next knot: the defect
//! `d_k = x_{k+1} − x(t_{k+1}⁻)`, the planner's own discretisation error (which its
//! verification bounds; the largest is [`ReferenceFlow::solve_anchored`]'s second value), is
//! spread linearly over the interval, `x_d(t) = x(t) + s d_k`, `s = (t − t_k)/(t_{k+1} − t_k)`.
//! One solution from `x_0` alone would drift from the plan by the defects amplified by the
//! model's instability (the upright cart-pole's runs all left their tubes tracking it). The
//! result is continuous and meets every plan knot; its rate differs from the model's by at
//! most `‖d_k‖/Δt_k + L‖d_k‖` (L a Lipschitz constant of the model). Each plan interval is cut into
//! `n_k = ⌈(t_{k+1} − t_k)/h_max⌉` equal sub-steps, so every plan knot is a dense knot exactly
//! and the held input switches exactly where the plan says. Every dense interval `j` stores
//! its end states and the rates at both ends under its own held input,
//! `ẋ_j⁺ = F(x_j, u_j)` and `ẋ_{j+1}⁻ = F(x_{j+1}, u_j)` (they differ only at a plan knot,
//! where the input switches). Between dense knots the state is the cubic Hermite interpolant
//! (`s = (t − τ_j)/h_j`, `h_j = τ_{j+1} − τ_j`)
//!
//! ```text
//! H(t) = (2s³ − 3s² + 1)x_j + (s³ − 2s² + s)h_j ẋ_j⁺ + (−2s³ + 3s²)x_{j+1} + (s³ − s²)h_j ẋ_{j+1}⁻,
//! ```
//!
//! exact at the dense knots in value and rate, with `|x_i(t) − H_i(t)| ≤ h_j⁴/384 ·
//! sup |x_i⁽⁴⁾|` on the interval (the input is constant inside it, so `x` is smooth there)
//! plus the RK4 global error, also `O(h⁴)`. [`ReferenceFlow::rate_at`] is `dH/dt`, equal to
//! the model's rate at the dense knots; the law's `f̄(H) + B u_d` differs from it by
//! `O(h³)`. The criterion for `h_max` is theory.md §8.5's: [`reference_step`] takes the
//! control period, which keeps `h⁴/384 · sup‖x⁽⁴⁾‖` below `10⁻⁹` on the shipped worlds.
//!
//! Angle coordinates are integrated and stored unwrapped (the solution is continuous) and
//! wrapped into `(−π, π]` on output. Outside `[τ_0, τ_J]` the state is held at the end
//! values and the rate is zero, as a plain plan's is (theory.md §8.4).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::numerics::{Rk4, wrap_angle};
use crate::trajectory::Trajectory;

/// The most dense knots [`ReferenceFlow::solve`] builds (about 2·10⁶: 17 min of plan at
/// 0.5 ms; `3n` numbers each).
pub const MAX_DENSE_KNOTS: usize = 1 << 21;

/// The sub-step of the reference for a loop sampled every `control_period` seconds: the
/// period itself (theory.md §8.5). The Hermite bound `h⁴/384 · sup‖x⁽⁴⁾‖` is then
/// `2.6·10⁻¹³ · sup‖x⁽⁴⁾‖` at 1 ms and `1.6·10⁻¹⁴ · sup‖x⁽⁴⁾‖` at 0.5 ms; the reference is
/// never stored coarser than the controller samples it.
pub fn reference_step(control_period: f64) -> f64 {
    control_period
}

/// A dense solution of the planner's model under a plan's held input (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FlowFile")]
pub struct ReferenceFlow {
    /// Dense knot times `τ_0 < … < τ_J` (the plan's knots among them).
    times: Vec<f64>,
    /// `n × (J + 1)`, the solution at the dense knots, angles unwrapped.
    states: DMatrix<f64>,
    /// `n × J`, `ẋ_j⁺ = F(x_j, u_j)`: the rate at the start of dense interval `j`.
    start_rates: DMatrix<f64>,
    /// `n × J`, `ẋ_{j+1}⁻ = F(x_{j+1}, u_j)`: the rate at its end, under the same input.
    end_rates: DMatrix<f64>,
    /// The angle coordinates, wrapped on output.
    angle_coordinates: Vec<usize>,
}

/// The serialised form, checked by [`ReferenceFlow::from_parts`] when read.
#[derive(Deserialize)]
struct FlowFile {
    times: Vec<f64>,
    states: DMatrix<f64>,
    start_rates: DMatrix<f64>,
    end_rates: DMatrix<f64>,
    angle_coordinates: Vec<usize>,
}

impl TryFrom<FlowFile> for ReferenceFlow {
    type Error = Error;
    fn try_from(f: FlowFile) -> Result<Self> {
        Self::from_parts(
            f.times,
            f.states,
            f.start_rates,
            f.end_rates,
            f.angle_coordinates,
        )
    }
}

/// `(n, m)` of `plan`, which `model` must share.
fn same_dimensions(plan: &Trajectory, model: &LearnedModel) -> Result<(usize, usize)> {
    let system = model.system();
    let (n, m) = (plan.state_dim(), plan.input_dim());
    if system.state_dim() != n || system.input_dim() != m {
        return Err(Error::Trajectory(format!(
            "a {n}-state, {m}-input plan cannot follow the model of `{}` ({} states, {} inputs)",
            system.name(),
            system.state_dim(),
            system.input_dim()
        )));
    }
    Ok((n, m))
}

/// Anchors plan interval `k` (dense knots `first..=last`) at the plan's knot `k + 1`: with
/// the defect `d = x_{k+1} − x(t_{k+1}⁻)` (angles the short way, so the solution stays
/// unwrapped), adds `s_j d` to the state at dense knot `j` (`s_j = (τ_j − t_k)/Δt_k`) and
/// `d/Δt_k` to every rate of the interval, so the Hermite interpolant becomes
/// `H + s(t)d` exactly (it reproduces linear functions). Returns `‖d‖`.
fn spread_defect(
    [states, start_rates, end_rates]: &mut [&mut DMatrix<f64>; 3],
    (first, last): (usize, usize),
    dense_times: &[f64],
    plan: &Trajectory,
    k: usize,
    angles: &[usize],
) -> f64 {
    let (t0, t1) = (plan.times()[k], plan.times()[k + 1]);
    let span = t1 - t0;
    let mut size = 0.0;
    for i in 0..states.nrows() {
        let mut d = plan.states()[(i, k + 1)] - states[(i, last)];
        if angles.contains(&i) {
            d = wrap_angle(d);
        }
        size += d * d;
        for j in first + 1..=last {
            states[(i, j)] += (dense_times[j] - t0) / span * d;
        }
        for j in first..last {
            start_rates[(i, j)] += d / span;
            end_rates[(i, j)] += d / span;
        }
    }
    f64::sqrt(size)
}

/// The workspaces of one model evaluation `F(x, u)`.
struct Rates<'a> {
    model: &'a LearnedModel,
    b: DMatrix<f64>,
    nu: DVector<f64>,
}

impl Rates<'_> {
    fn eval(&mut self, x: &DVector<f64>, u: &DVector<f64>, out: &mut DVector<f64>) {
        self.model.dynamics(x, u, &mut self.b, &mut self.nu, out);
    }
}

impl ReferenceFlow {
    /// A flow from its parts: times finite and strictly increasing, `states` `n × (J + 1)`,
    /// both rate matrices `n × J`, all values finite, every angle index `< n`.
    pub fn from_parts(
        times: Vec<f64>,
        states: DMatrix<f64>,
        start_rates: DMatrix<f64>,
        end_rates: DMatrix<f64>,
        angle_coordinates: Vec<usize>,
    ) -> Result<Self> {
        let (n, knots) = (states.nrows(), times.len());
        let bad = |what: String| Err(Error::Trajectory(format!("reference flow: {what}")));
        if knots == 0 || states.ncols() != knots {
            return bad(format!(
                "{knots} dense knot times but {} state columns",
                states.ncols()
            ));
        }
        for r in [&start_rates, &end_rates] {
            if r.nrows() != n || r.ncols() + 1 != knots {
                return bad(format!(
                    "rates are {} × {}, expected {n} × {}",
                    r.nrows(),
                    r.ncols(),
                    knots - 1
                ));
            }
        }
        if times
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return bad("dense knot times must increase strictly".into());
        }
        if times
            .iter()
            .chain(states.iter())
            .chain(start_rates.iter())
            .chain(end_rates.iter())
            .any(|v| !v.is_finite())
        {
            return bad("non-finite time, state or rate".into());
        }
        if let Some(&a) = angle_coordinates.iter().find(|&&a| a >= n) {
            return bad(format!(
                "angle coordinate {a} out of range for dimension {n}"
            ));
        }
        Ok(Self {
            times,
            states,
            start_rates,
            end_rates,
            angle_coordinates,
        })
    }

    /// The solution of `ẋ = f̄(x) + B(x)u_d(t)` from `plan`'s first knot under its held input,
    /// by RK4 with sub-steps no longer than `max_step` (module docs). Errors: a model whose
    /// dimensions differ from the plan's, a `max_step` that is not positive and finite, more
    /// than [`MAX_DENSE_KNOTS`] dense knots, or a solution that leaves the finite numbers.
    pub fn solve(plan: &Trajectory, model: &LearnedModel, max_step: f64) -> Result<Self> {
        Self::solve_anchored(plan, model, max_step).map(|(flow, _)| flow)
    }

    /// [`ReferenceFlow::solve`] with the largest knot defect `max_k ‖x(t_{k+1}⁻) − x_{k+1}‖`
    /// (angles wrapped): the gap between the model's solution from knot `k` and the plan's next
    /// knot, which the last sub-step of each plan interval absorbs (module docs).
    pub fn solve_anchored(
        plan: &Trajectory,
        model: &LearnedModel,
        max_step: f64,
    ) -> Result<(Self, f64)> {
        let system = model.system();
        let (n, m) = same_dimensions(plan, model)?;
        let times = plan.times();
        let steps = substeps(plan, max_step)?;
        let total: usize = steps.iter().sum();
        let mut dense_times = Vec::with_capacity(total + 1);
        let mut states = DMatrix::zeros(n, total + 1);
        let mut start_rates = DMatrix::zeros(n, total);
        let mut end_rates = DMatrix::zeros(n, total);
        let mut rates = Rates {
            model,
            b: DMatrix::zeros(n, m),
            nu: DVector::zeros(m),
        };
        let (mut x, mut u, mut dx) = (
            plan.states().column(0).into_owned(),
            DVector::zeros(m),
            DVector::zeros(n),
        );
        let mut rk4 = Rk4::new(n);
        dense_times.push(times[0]);
        states.set_column(0, &x);
        let mut j = 0;
        let mut defect = 0.0f64;
        let angles = system.angle_coordinates();
        for (k, &n_k) in steps.iter().enumerate() {
            u.copy_from(&plan.inputs().column(k));
            let h = (times[k + 1] - times[k]) / n_k as f64;
            for i in 0..n_k {
                rates.eval(&x, &u, &mut dx);
                start_rates.set_column(j, &dx);
                rk4.step(&mut x, h, |x, out| rates.eval(x, &u, out));
                rates.eval(&x, &u, &mut dx);
                end_rates.set_column(j, &dx);
                if x.iter().chain(dx.iter()).any(|v| !v.is_finite()) {
                    return Err(Error::Trajectory(format!(
                        "the model's solution under the plan's input is not finite at t = {}",
                        times[k] + (i + 1) as f64 * h
                    )));
                }
                j += 1;
                states.set_column(j, &x);
                // The plan's knot exactly at an interval's end; sub-steps in between.
                dense_times.push(if i + 1 == n_k {
                    times[k + 1]
                } else {
                    times[k] + (i + 1) as f64 * h
                });
            }
            let first = j - n_k;
            let gap = spread_defect(
                &mut [&mut states, &mut start_rates, &mut end_rates],
                (first, j),
                &dense_times,
                plan,
                k,
                angles,
            );
            defect = defect.max(gap);
            x.copy_from(&states.column(j));
        }
        let flow = Self::from_parts(
            dense_times,
            states,
            start_rates,
            end_rates,
            system.angle_coordinates().to_vec(),
        )?;
        Ok((flow, defect))
    }

    /// Number of dense knots `J + 1`.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are no dense knots (never true for a constructed flow).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// State dimension.
    pub fn state_dim(&self) -> usize {
        self.states.nrows()
    }

    /// The dense knot times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The solution at the dense knots, one column each (angles unwrapped).
    pub fn states(&self) -> &DMatrix<f64> {
        &self.states
    }

    /// The angle coordinates.
    pub fn angle_coordinates(&self) -> &[usize] {
        &self.angle_coordinates
    }

    /// The longest dense interval `max_j h_j`.
    pub fn max_interval(&self) -> f64 {
        self.times
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(0.0, f64::max)
    }

    /// The dense interval `j` with `t ∈ [τ_j, τ_{j+1})` and `s = (t − τ_j)/h_j ∈ [0, 1)`, or
    /// `None` outside `[τ_0, τ_J)`.
    fn locate(&self, t: f64) -> Option<(usize, f64, f64)> {
        let p = self.times.partition_point(|&s| s <= t);
        if p == 0 || p >= self.times.len() {
            return None;
        }
        let j = p - 1;
        let h = self.times[j + 1] - self.times[j];
        Some((j, ((t - self.times[j]) / h).clamp(0.0, 1.0), h))
    }

    /// The held end value: the first state before `τ_0`, the last from `τ_J` on.
    fn end_column(&self, t: f64) -> usize {
        if t < self.times[0] { 0 } else { self.len() - 1 }
    }

    /// `x_d(t) = H(t)` (module docs), angles wrapped, written into `out` (length `n`). Does not
    /// allocate.
    pub fn state_at(&self, t: f64, out: &mut DVector<f64>) {
        match self.locate(t) {
            None => out.copy_from(&self.states.column(self.end_column(t))),
            Some((j, s, h)) => {
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10) = (2.0 * s3 - 3.0 * s2 + 1.0, (s3 - 2.0 * s2 + s) * h);
                let (h01, h11) = (-2.0 * s3 + 3.0 * s2, (s3 - s2) * h);
                for i in 0..self.state_dim() {
                    out[i] = h00 * self.states[(i, j)]
                        + h10 * self.start_rates[(i, j)]
                        + h01 * self.states[(i, j + 1)]
                        + h11 * self.end_rates[(i, j)];
                }
            }
        }
        for &i in &self.angle_coordinates {
            out[i] = wrap_angle(out[i]);
        }
    }

    /// `ẋ_d(t) = dH/dt` (the model's rate `F(x_j, u_j)` at a dense knot, the right
    /// derivative where the input switches), written into `out`; zero outside `[τ_0, τ_J)`,
    /// where the reference is held. Does not allocate.
    pub fn rate_at(&self, t: f64, out: &mut DVector<f64>) {
        match self.locate(t) {
            None => out.fill(0.0),
            Some((j, s, h)) => {
                let s2 = s * s;
                let (d00, d10) = ((6.0 * s2 - 6.0 * s) / h, 3.0 * s2 - 4.0 * s + 1.0);
                let (d01, d11) = ((-6.0 * s2 + 6.0 * s) / h, 3.0 * s2 - 2.0 * s);
                for i in 0..self.state_dim() {
                    out[i] = d00 * self.states[(i, j)]
                        + d10 * self.start_rates[(i, j)]
                        + d01 * self.states[(i, j + 1)]
                        + d11 * self.end_rates[(i, j)];
                }
            }
        }
    }
}

/// `n_k = ⌈(t_{k+1} − t_k)/h_max⌉` sub-steps per plan interval; errors for a `max_step` that is
/// not positive and finite or for more than [`MAX_DENSE_KNOTS`] dense knots in all.
fn substeps(plan: &Trajectory, max_step: f64) -> Result<Vec<usize>> {
    if !(max_step.is_finite() && max_step > 0.0) {
        return Err(Error::setting(
            "reference max_step",
            format!("expected a positive finite step, got {max_step}"),
        ));
    }
    let times = plan.times();
    let steps: Vec<usize> = times
        .windows(2)
        .map(|w| ((w[1] - w[0]) / max_step).ceil().max(1.0))
        .map(|s| s.min(MAX_DENSE_KNOTS as f64) as usize)
        .collect();
    let total = steps.iter().fold(0usize, |a, &s| a.saturating_add(s));
    if total >= MAX_DENSE_KNOTS {
        return Err(Error::setting(
            "reference max_step",
            format!(
                "{max_step} s over a {} s plan needs more than {MAX_DENSE_KNOTS} dense knots",
                plan.duration()
            ),
        ));
    }
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ẋ = a` on one coordinate: the Hermite cubic of a line is the line, and `rate_at` its slope.
    #[test]
    fn a_flow_interpolates_a_line_exactly_and_holds_its_ends() {
        let flow = ReferenceFlow::from_parts(
            vec![0.0, 1.0],
            DMatrix::from_column_slice(1, 2, &[1.0, 3.0]),
            DMatrix::from_element(1, 1, 2.0),
            DMatrix::from_element(1, 1, 2.0),
            vec![],
        )
        .unwrap();
        let mut x = DVector::zeros(1);
        flow.state_at(0.25, &mut x);
        assert!((x[0] - 1.5).abs() < 1e-15);
        flow.rate_at(0.25, &mut x);
        assert!((x[0] - 2.0).abs() < 1e-14);
        flow.state_at(7.0, &mut x);
        assert_eq!(x[0], 3.0);
        flow.rate_at(7.0, &mut x);
        assert_eq!(x[0], 0.0);
        flow.state_at(-1.0, &mut x);
        assert_eq!(x[0], 1.0);
    }

    #[test]
    fn malformed_flows_are_errors() {
        let s = DMatrix::zeros(1, 2);
        let r = DMatrix::zeros(1, 1);
        let flow = |t: Vec<f64>, s: &DMatrix<f64>, r: &DMatrix<f64>, a: Vec<usize>| {
            ReferenceFlow::from_parts(t, s.clone(), r.clone(), r.clone(), a)
        };
        assert!(flow(vec![0.0, 1.0], &s, &r, vec![]).is_ok());
        assert!(flow(vec![0.0, 0.0], &s, &r, vec![]).is_err());
        assert!(flow(vec![0.0], &s, &r, vec![]).is_err());
        assert!(flow(vec![0.0, 1.0], &s, &DMatrix::zeros(1, 2), vec![]).is_err());
        assert!(flow(vec![0.0, 1.0], &s, &r, vec![1]).is_err());
        assert!(flow(vec![0.0, f64::NAN], &s, &r, vec![]).is_err());
    }
}
