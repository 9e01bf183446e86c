//! Rest at the goal, for plans that must end at rest (`end_at_rest`, theory.md §8.4).
//!
//! A plan ends at rest when its last knot is an equilibrium of the model it was planned on,
//! `F(x_N, u_N) = f(x_N) + B(x_N)(u_N + ν(x_N)) = 0`, with `x_N` inside the (tightened) state
//! bounds and `u_N` inside the input bounds. Whether such a point exists at the goal is decided
//! before any solve: projected Levenberg–Marquardt on `½‖F(x, u)‖²` over the box of the state
//! bounds (planar position held at the goal centre) times the input bounds, from the start's
//! state and from the centre of the state box, both with the trim input. When the smallest
//! `‖F‖∞` it reaches stays above [`REST_TOLERANCE`], rest is excluded, and the message names
//! the coordinates the search found held at a bound (the Dubins car's `v ≥ v_min > 0`).
//! The search is local: a refusal says what it found, not a proof over the whole box.

use nalgebra::{DMatrix, DVector, Point2};

use crate::learned::LearnedModel;
use crate::numerics::{Bounds, CENTRAL_STEP};

/// The largest `‖F(x, u)‖∞` of a point counted as at rest by the search.
pub const REST_TOLERANCE: f64 = 1e-6;

/// Iterations of the Levenberg–Marquardt search.
const MAX_ITERATIONS: usize = 200;

/// The point nearest to rest the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct RestPoint {
    /// The state (its planar position at the goal).
    pub state: DVector<f64>,
    /// The input.
    pub input: DVector<f64>,
    /// `‖f(x) + B(x)(u + ν(x))‖∞` there.
    pub residual: f64,
    /// State coordinates held at a bound that the residual pushes against.
    pub held_states: Vec<usize>,
    /// Input channels held at a bound that the residual pushes against.
    pub held_inputs: Vec<usize>,
}

impl RestPoint {
    /// Whether the point is at rest (within [`REST_TOLERANCE`]).
    pub fn is_rest(&self) -> bool {
        self.residual <= REST_TOLERANCE
    }
}

/// The search's variables `z = (x_free, u)`: every state coordinate but the position, then
/// the inputs; the position is held at the goal.
struct Search<'a> {
    model: &'a LearnedModel,
    free: Vec<usize>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    x: DVector<f64>,
    u: DVector<f64>,
    b: DMatrix<f64>,
    nu: DVector<f64>,
}

impl<'a> Search<'a> {
    fn new(
        model: &'a LearnedModel,
        position: Point2<f64>,
        state_bounds: &Bounds,
        input_bounds: &Bounds,
    ) -> Self {
        let system = model.system();
        let (n, m) = (system.state_dim(), system.input_dim());
        let [ix, iy] = system.position_coordinates();
        let free: Vec<usize> = (0..n).filter(|&i| i != ix && i != iy).collect();
        let bound = |s: &DVector<f64>, i: &DVector<f64>| {
            DVector::from_iterator(
                free.len() + m,
                free.iter().map(|&j| s[j]).chain(i.iter().copied()),
            )
        };
        let mut x = DVector::zeros(n);
        x[ix] = position.x;
        x[iy] = position.y;
        Self {
            lower: bound(&state_bounds.lower, &input_bounds.lower),
            upper: bound(&state_bounds.upper, &input_bounds.upper),
            model,
            free,
            x,
            u: DVector::zeros(m),
            b: DMatrix::zeros(n, m),
            nu: DVector::zeros(m),
        }
    }

    /// `z` from a state and an input, clamped into the box.
    fn pack(&self, state: &DVector<f64>, input: &DVector<f64>) -> DVector<f64> {
        let mut z = DVector::from_iterator(
            self.lower.len(),
            self.free
                .iter()
                .map(|&i| state[i])
                .chain(input.iter().copied()),
        );
        self.project(&mut z);
        z
    }

    fn project(&self, z: &mut DVector<f64>) {
        for i in 0..z.len() {
            z[i] = z[i].clamp(self.lower[i], self.upper[i]);
        }
    }

    /// `F(x(z), u(z))`.
    fn residual(&mut self, z: &DVector<f64>) -> DVector<f64> {
        for (j, &i) in self.free.iter().enumerate() {
            self.x[i] = z[j];
        }
        let k = self.free.len();
        for j in 0..self.u.len() {
            self.u[j] = z[k + j];
        }
        let mut out = DVector::zeros(self.x.len());
        self.model
            .dynamics(&self.x, &self.u, &mut self.b, &mut self.nu, &mut out);
        out
    }

    /// `∂F/∂z` by central differences.
    fn jacobian(&mut self, z: &DVector<f64>) -> DMatrix<f64> {
        let mut j = DMatrix::zeros(self.x.len(), z.len());
        let mut zt = z.clone();
        for c in 0..z.len() {
            let e = CENTRAL_STEP * z[c].abs().max(1.0);
            zt[c] = z[c] + e;
            let plus = self.residual(&zt);
            zt[c] = z[c] - e;
            let minus = self.residual(&zt);
            zt[c] = z[c];
            j.set_column(c, &((plus - minus) / (2.0 * e)));
        }
        j
    }

    /// Variables at a bound that the gradient `g` of `½‖F‖²` pushes outwards.
    fn held(&self, z: &DVector<f64>, g: &DVector<f64>) -> Vec<usize> {
        (0..z.len())
            .filter(|&i| {
                let at = |b: f64| (z[i] - b).abs() <= 1e-12 * b.abs().max(1.0);
                (at(self.lower[i]) && g[i] > 0.0) || (at(self.upper[i]) && g[i] < 0.0)
            })
            .collect()
    }

    /// One projected Levenberg–Marquardt step with damping `lambda`, the held variables
    /// fixed; `None` when the damped system is not positive definite.
    fn step(
        &self,
        z: &DVector<f64>,
        j: &DMatrix<f64>,
        r: &DVector<f64>,
        lambda: f64,
    ) -> Option<DVector<f64>> {
        let g = j.tr_mul(r);
        let mut a = j.tr_mul(j);
        let held = self.held(z, &g);
        let mut rhs = -g;
        for i in 0..z.len() {
            a[(i, i)] += lambda * (1.0 + a[(i, i)]);
        }
        for &i in &held {
            a.row_mut(i).fill(0.0);
            a.column_mut(i).fill(0.0);
            a[(i, i)] = 1.0;
            rhs[i] = 0.0;
        }
        let step = a.cholesky()?.solve(&rhs);
        let mut trial = z + step;
        self.project(&mut trial);
        Some(trial)
    }

    /// The search from `z`: the point reached and its residual.
    fn run(&mut self, mut z: DVector<f64>) -> (DVector<f64>, DVector<f64>) {
        let mut r = self.residual(&z);
        let mut cost = r.norm_squared();
        let mut lambda = 1e-3;
        for _ in 0..MAX_ITERATIONS {
            if r.amax() <= 1e-12 || lambda > 1e12 {
                break;
            }
            let j = self.jacobian(&z);
            let Some(trial) = self.step(&z, &j, &r, lambda) else {
                lambda *= 10.0;
                continue;
            };
            let rt = self.residual(&trial);
            let ct = rt.norm_squared();
            if ct < cost {
                (z, r, cost) = (trial, rt, ct);
                lambda = (lambda / 10.0).max(1e-12);
            } else {
                lambda *= 10.0;
            }
        }
        (z, r)
    }

    /// The point of `z` with its residual `r` and the variables held at bounds.
    fn point(&mut self, z: &DVector<f64>, r: &DVector<f64>) -> RestPoint {
        let j = self.jacobian(z);
        let held = self.held(z, &j.tr_mul(r));
        self.residual(z);
        let k = self.free.len();
        RestPoint {
            state: self.x.clone(),
            input: self.u.clone(),
            residual: r.amax(),
            held_states: held
                .iter()
                .filter(|&&i| i < k)
                .map(|&i| self.free[i])
                .collect(),
            held_inputs: held.iter().filter(|&&i| i >= k).map(|&i| i - k).collect(),
        }
    }
}

/// The point nearest to rest at `position` within the bounds (see the module doc), searched
/// from `start` (its position replaced by the goal) and from the centre of the state box.
pub fn nearest_rest(
    model: &LearnedModel,
    position: Point2<f64>,
    state_bounds: &Bounds,
    input_bounds: &Bounds,
    start: &DVector<f64>,
) -> RestPoint {
    let mut search = Search::new(model, position, state_bounds, input_bounds);
    let trim = model.system().trim_input();
    let centre = DVector::from_fn(start.len(), |i, _| {
        let (lo, hi) = (state_bounds.lower[i], state_bounds.upper[i]);
        if lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            start[i]
        }
    });
    let mut best: Option<(DVector<f64>, DVector<f64>)> = None;
    for guess in [start, &centre] {
        let z0 = search.pack(guess, &trim);
        let (z, r) = search.run(z0);
        if best.as_ref().is_none_or(|(_, rb)| r.amax() < rb.amax()) {
            best = Some((z, r));
        }
        if best
            .as_ref()
            .is_some_and(|(_, rb)| rb.amax() <= REST_TOLERANCE)
        {
            break;
        }
    }
    let (z, r) = best.expect("at least one start");
    search.point(&z, &r)
}

/// `Some(reason)` when the search finds no rest at the goal centre `position` within the
/// bounds (see the module doc); the reason names the coordinates held at a bound.
pub fn rest_excluded(
    model: &LearnedModel,
    position: Point2<f64>,
    state_bounds: &Bounds,
    input_bounds: &Bounds,
    start: &DVector<f64>,
) -> Option<String> {
    let point = nearest_rest(model, position, state_bounds, input_bounds, start);
    if point.is_rest() {
        return None;
    }
    let system = model.system();
    let (states, inputs) = (system.state_names(), system.input_names());
    let describe = |name: &str, v: f64, lo: f64, hi: f64| {
        let side = if (v - lo).abs() <= (v - hi).abs() {
            "lower"
        } else {
            "upper"
        };
        format!("`{name}` held at its {side} bound {v} of [{lo}, {hi}]")
    };
    let mut held: Vec<String> = point
        .held_states
        .iter()
        .map(|&i| {
            let (lo, hi) = (state_bounds.lower[i], state_bounds.upper[i]);
            describe(&states[i], point.state[i], lo, hi)
        })
        .collect();
    held.extend(point.held_inputs.iter().map(|&j| {
        let (lo, hi) = (input_bounds.lower[j], input_bounds.upper[j]);
        describe(&inputs[j], point.input[j], lo, hi)
    }));
    let which = if !point.held_states.is_empty() {
        "the state bounds exclude rest"
    } else if !point.held_inputs.is_empty() {
        "the input bounds exclude rest"
    } else {
        "no rest was found"
    };
    let why = if held.is_empty() {
        "no coordinate at a bound".to_string()
    } else {
        held.join(", ")
    };
    Some(format!(
        "{which} at the goal ({:.3}, {:.3}): the smallest ‖f(x) + B(x)(u + ν(x))‖∞ found within \
         the state and input bounds is {:.3} ({why}), and ending at rest needs 0",
        position.x, position.y, point.residual
    ))
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::system::ControlAffineSystem;

    /// A double integrator in the plane with a drift `−c v` on each axis and the input bounded:
    /// rest needs `v = 0` (then `u = 0`), so `v ≥ v_min > 0` excludes it.
    #[derive(Debug)]
    struct Glider {
        v_min: f64,
    }

    impl ControlAffineSystem for Glider {
        fn name(&self) -> &str {
            "glider"
        }
        fn state_dim(&self) -> usize {
            3
        }
        fn input_dim(&self) -> usize {
            1
        }
        fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
            out[0] = x[2];
            out[1] = 0.0;
            out[2] = -0.5 * x[2];
        }
        fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
            out.fill(0.0);
            out[(2, 0)] = 1.0;
        }
        fn state_bounds(&self) -> Bounds {
            Bounds::from_slices(&[-10.0, -10.0, self.v_min], &[10.0, 10.0, 2.0]).unwrap()
        }
        fn input_bounds(&self) -> Bounds {
            Bounds::from_slices(&[-1.0], &[1.0]).unwrap()
        }
        fn position_coordinates(&self) -> [usize; 2] {
            [0, 1]
        }
        fn state_names(&self) -> Vec<String> {
            vec!["p_x".into(), "p_y".into(), "v".into()]
        }
    }

    fn check(v_min: f64) -> (RestPoint, Option<String>) {
        let system: Arc<dyn ControlAffineSystem> = Arc::new(Glider { v_min });
        let model = LearnedModel::nominal(Arc::clone(&system));
        let (sb, ib) = (system.state_bounds(), system.input_bounds());
        let start = DVector::from_vec(vec![0.0, 0.0, 1.5]);
        let goal = Point2::new(3.0, 1.0);
        (
            nearest_rest(&model, goal, &sb, &ib, &start),
            rest_excluded(&model, goal, &sb, &ib, &start),
        )
    }

    /// With `v` free to reach 0 the search lands on rest at the goal; with `v ≥ 0.5` it stops
    /// at the bound and names it.
    #[test]
    fn rest_is_found_when_admissible_and_the_blocking_bound_named_otherwise() {
        let (point, reason) = check(-1.0);
        assert!(point.is_rest(), "{point:?}");
        assert!(reason.is_none());
        assert_eq!((point.state[0], point.state[1]), (3.0, 1.0));
        assert!(point.state[2].abs() < 1e-9 && point.input[0].abs() < 1e-9);
        let (point, reason) = check(0.5);
        assert!((point.residual - 0.5).abs() < 1e-9, "{point:?}");
        assert_eq!(point.held_states, vec![2]);
        let reason = reason.unwrap();
        assert!(
            reason.contains("the state bounds exclude rest")
                && reason.contains("`v` held at its lower bound 0.5"),
            "{reason}"
        );
    }
}
