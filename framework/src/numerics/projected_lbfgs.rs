//! Box-constrained minimisation: a projected limited-memory quasi-Newton method
//! (two-metric projection, Bertsekas 1982; the L-BFGS variant of Kim, Sra & Dhillon 2010).
//!
//! Problem: `min f(x)` subject to `l ≤ x ≤ u`, with `P(x) = min(max(x, l), u)` the projection
//! onto the box. At an iterate `x` with gradient `g`:
//!
//! 1. **Stationarity.** The projected gradient `p = P(x − g) − x` vanishes exactly at the
//!    box-constrained stationary points (first-order KKT conditions); stop when
//!    `‖p‖_∞ ≤ gradient_tolerance`.
//! 2. **Active set.** With `ε = min(ε₀, ‖p‖_∞)`, coordinate `i` is held when it sits within `ε`
//!    of a face and the gradient pushes it outwards (`x_i − l_i ≤ ε, g_i > 0` or
//!    `u_i − x_i ≤ ε, g_i < 0`). The others are free (`F`).
//! 3. **Direction.** `d_F = −H_F g_F` with `H_F` the L-BFGS inverse Hessian (two-loop
//!    recursion, Nocedal & Wright Alg. 7.4) built from the stored pairs `(s, y)` restricted to
//!    `F` (pairs with `s_Fᵀy_F ≤ 10⁻¹⁰‖s_F‖‖y_F‖` are skipped), `d_i = 0` on the held set.
//!    When `d` is not a descent direction the memory is cleared and `d = −g_F`.
//! 4. **Projected Armijo search** along the arc `x(t) = P(x + t d)`:
//!    accept `f(x(t)) ≤ f(x) + 10⁻⁴ gᵀ(x(t) − x)`, backtracking from `t = 1` by a safeguarded
//!    quadratic fit (`t ← clamp(t_q, 0.1t, 0.5t)`); a point where `f` cannot be evaluated
//!    counts as `f = +∞`.
//! 5. **Stop** also when the relative decrease `(f_k − f_{k+1})/max(|f_k|, |f_{k+1}|, 1)` is at
//!    most `cost_tolerance` *and* the step is at most `step_tolerance`, measured in the
//!    original parameters when the variables are logarithms (`max_i |e^{s_i} − 1|`, the
//!    largest relative change of `e^{x_i}`), otherwise `max_i |s_i|`.
//!
//! Because the held coordinates are exactly those pushed against a face, an iterate on a face
//! leaves it as soon as the gradient points inwards — unlike a smooth change of variables
//! onto the box, whose gradient vanishes at every face. With the ε-active set, every limit
//! point of the iterates is stationary (Bertsekas 1982, Prop. 2). This file stands in for
//! L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995): on crates.io the only binding is `lbfgsb` 0.1.1,
//! a single-release FFI wrapper of a C port (build script, unsafe callbacks, no stated MSRV),
//! and argmin 0.11 has no bound constraints. For the few (≤ 10) variables of a GP's
//! hyperparameters the generalised Cauchy point buys nothing over the active-set projection.

use std::collections::VecDeque;

/// Settings of [`minimize_in_box`].
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectedLbfgsSettings {
    /// Stored `(s, y)` pairs.
    pub memory: usize,
    /// Iterations (accepted steps) at most.
    pub max_iterations: usize,
    /// Stop when `‖P(x − g) − x‖_∞` is at most this.
    pub gradient_tolerance: f64,
    /// Relative decrease of `f` below which a step counts as no progress...
    pub cost_tolerance: f64,
    /// ...when the step is also below this (see the module doc).
    pub step_tolerance: f64,
    /// The variables are logarithms of the parameters: the step test then measures the
    /// relative change of `e^{x_i}`.
    pub log_variables: bool,
}

impl Default for ProjectedLbfgsSettings {
    fn default() -> Self {
        Self {
            memory: 10,
            max_iterations: 200,
            gradient_tolerance: 1e-5,
            cost_tolerance: 1e-10,
            step_tolerance: 1e-7,
            log_variables: false,
        }
    }
}

/// Why [`minimize_in_box`] stopped (a status, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Termination {
    /// The projected gradient is below its tolerance: a stationary point of the box problem.
    ProjectedGradient,
    /// Neither the cost nor the parameters moved beyond their tolerances.
    CostAndStep,
    /// The iteration limit was reached.
    MaxIterations,
    /// No step along the steepest-descent arc decreased `f` (it is flat to rounding there).
    LineSearch,
}

/// The end of a run of [`minimize_in_box`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoxMinimum {
    /// The last (and best) iterate.
    pub x: Vec<f64>,
    /// `f(x)`.
    pub cost: f64,
    /// `‖P(x − g) − x‖_∞` there.
    pub projected_gradient: f64,
    /// Accepted steps.
    pub iterations: usize,
    /// Evaluations of `f`.
    pub evaluations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

fn project(x: &mut [f64], lower: &[f64], upper: &[f64]) {
    for ((v, l), u) in x.iter_mut().zip(lower).zip(upper) {
        *v = v.max(*l).min(*u);
    }
}

fn projected_gradient_norm(x: &[f64], g: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
    x.iter()
        .zip(g)
        .zip(lower.iter().zip(upper))
        .map(|((xi, gi), (l, u))| ((xi - gi).max(*l).min(*u) - xi).abs())
        .fold(0.0, f64::max)
}

fn dot_masked(a: &[f64], b: &[f64], free: &[bool]) -> f64 {
    a.iter()
        .zip(b)
        .zip(free)
        .filter(|(_, f)| **f)
        .map(|((x, y), _)| x * y)
        .sum()
}

/// `−H_F g_F` by the two-loop recursion over the pairs restricted to the free set.
fn lbfgs_direction(g: &[f64], free: &[bool], pairs: &VecDeque<(Vec<f64>, Vec<f64>)>) -> Vec<f64> {
    let mut q: Vec<f64> = g
        .iter()
        .zip(free)
        .map(|(v, f)| if *f { *v } else { 0.0 })
        .collect();
    let usable: Vec<(&Vec<f64>, &Vec<f64>, f64)> = pairs
        .iter()
        .filter_map(|(s, y)| {
            let sy = dot_masked(s, y, free);
            let (ss, yy) = (dot_masked(s, s, free), dot_masked(y, y, free));
            (sy > 1e-10 * (ss * yy).sqrt() && sy > 0.0).then_some((s, y, 1.0 / sy))
        })
        .collect();
    let mut alphas = Vec::with_capacity(usable.len());
    for (s, y, rho) in usable.iter().rev() {
        let a = rho * dot_masked(s, &q, free);
        for i in 0..q.len() {
            if free[i] {
                q[i] -= a * y[i];
            }
        }
        alphas.push(a);
    }
    if let Some((s, y, _)) = usable.last() {
        let gamma = dot_masked(s, y, free) / dot_masked(y, y, free);
        q.iter_mut().for_each(|v| *v *= gamma);
    }
    for ((s, y, rho), a) in usable.iter().zip(alphas.iter().rev()) {
        let b = rho * dot_masked(y, &q, free);
        for i in 0..q.len() {
            if free[i] {
                q[i] += (a - b) * s[i];
            }
        }
    }
    q.iter_mut().for_each(|v| *v = -*v);
    q
}

/// Minimises `f` over the box `[lower, upper]` from `x0` (projected into the box first).
/// `f` returns the cost and its gradient, or `None` where it cannot be evaluated (that point
/// is then treated as `f = +∞`). Returns `None` when `f` cannot be evaluated at the start.
pub fn minimize_in_box<F>(
    mut f: F,
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    settings: &ProjectedLbfgsSettings,
) -> Option<BoxMinimum>
where
    F: FnMut(&[f64]) -> Option<(f64, Vec<f64>)>,
{
    let n = x0.len();
    let mut evaluations = 0;
    let mut eval = |x: &[f64]| {
        evaluations += 1;
        f(x).filter(|(c, g)| c.is_finite() && g.len() == n && g.iter().all(|v| v.is_finite()))
    };
    let mut x = x0.to_vec();
    project(&mut x, lower, upper);
    let (mut cost, mut g) = eval(&x)?;
    let mut pairs: VecDeque<(Vec<f64>, Vec<f64>)> = VecDeque::new();
    let mut iterations = 0;
    let termination = loop {
        let pg = projected_gradient_norm(&x, &g, lower, upper);
        if pg <= settings.gradient_tolerance {
            break Termination::ProjectedGradient;
        }
        if iterations >= settings.max_iterations {
            break Termination::MaxIterations;
        }
        let free = free_coordinates(&x, &g, lower, upper, pg.min(1e-3));
        let d = search_direction(&g, &free, &mut pairs);
        let Some((xt, ct, gt)) = line_search(&mut eval, &x, cost, &g, &d, lower, upper) else {
            if pairs.is_empty() {
                break Termination::LineSearch;
            }
            pairs.clear();
            continue;
        };
        iterations += 1;
        let s: Vec<f64> = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let decrease = (cost - ct) / cost.abs().max(ct.abs()).max(1.0);
        let step = largest_step(&s, settings.log_variables);
        remember_pair(&mut pairs, s, y, settings.memory);
        x = xt;
        cost = ct;
        g = gt;
        if decrease <= settings.cost_tolerance && step <= settings.step_tolerance {
            break Termination::CostAndStep;
        }
    };
    let projected_gradient = projected_gradient_norm(&x, &g, lower, upper);
    Some(BoxMinimum {
        x,
        cost,
        projected_gradient,
        iterations,
        evaluations,
        termination,
    })
}

/// The coordinates free to move: all but those within `eps` of a bound whose gradient
/// pushes outward.
fn free_coordinates(x: &[f64], g: &[f64], lower: &[f64], upper: &[f64], eps: f64) -> Vec<bool> {
    (0..x.len())
        .map(|i| {
            let at_lower = x[i] - lower[i] <= eps && g[i] > 0.0;
            let at_upper = upper[i] - x[i] <= eps && g[i] < 0.0;
            !(at_lower || at_upper)
        })
        .collect()
}

/// The L-BFGS direction on the free coordinates, or (when it is not a descent direction) the
/// steepest descent with the memory cleared; after a reset at most one unit per coordinate.
fn search_direction(
    g: &[f64],
    free: &[bool],
    pairs: &mut VecDeque<(Vec<f64>, Vec<f64>)>,
) -> Vec<f64> {
    let mut d = lbfgs_direction(g, free, pairs);
    let slope = dot_masked(g, &d, free);
    let gn = dot_masked(g, g, free).sqrt();
    let dn = dot_masked(&d, &d, free).sqrt();
    let descent = slope < -1e-12 * gn * dn;
    if !descent {
        pairs.clear();
        d = g
            .iter()
            .zip(free)
            .map(|(v, f)| if *f { -v } else { 0.0 })
            .collect();
    }
    if pairs.is_empty() {
        // First step (or after a reset): at most one unit per coordinate.
        let largest = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if largest > 1.0 {
            d.iter_mut().for_each(|v| *v /= largest);
        }
    }
    d
}

/// Keeps the step `s` and gradient change `y` (at most `memory` pairs) when the curvature
/// `sᵀy > ε yᵀy` keeps the inverse-Hessian approximation positive definite.
fn remember_pair(
    pairs: &mut VecDeque<(Vec<f64>, Vec<f64>)>,
    s: Vec<f64>,
    y: Vec<f64>,
    memory: usize,
) {
    let sy: f64 = s.iter().zip(&y).map(|(a, b)| a * b).sum();
    let yy: f64 = y.iter().map(|v| v * v).sum();
    if sy > f64::EPSILON * yy {
        if pairs.len() == memory {
            pairs.pop_front();
        }
        pairs.push_back((s, y));
    }
}

/// `max_i |s_i|`, or the largest relative change `max_i |e^{s_i} − 1|` of log variables.
fn largest_step(s: &[f64], log_variables: bool) -> f64 {
    s.iter()
        .map(|v| {
            if log_variables {
                v.exp_m1().abs()
            } else {
                v.abs()
            }
        })
        .fold(0.0, f64::max)
}

type Trial = (Vec<f64>, f64, Vec<f64>);

/// Projected backtracking (Armijo) along `P(x + t d)`.
fn line_search<E>(
    eval: &mut E,
    x: &[f64],
    cost: f64,
    g: &[f64],
    d: &[f64],
    lower: &[f64],
    upper: &[f64],
) -> Option<Trial>
where
    E: FnMut(&[f64]) -> Option<(f64, Vec<f64>)>,
{
    let mut t = 1.0;
    for _ in 0..40 {
        let mut xt: Vec<f64> = x.iter().zip(d).map(|(a, b)| a + t * b).collect();
        project(&mut xt, lower, upper);
        let moved: f64 = xt
            .iter()
            .zip(g)
            .zip(x)
            .map(|((a, gi), b)| gi * (a - b))
            .sum();
        if xt.iter().zip(x).all(|(a, b)| a == b) {
            return None;
        }
        match eval(&xt) {
            Some((ct, gt)) if ct <= cost + 1e-4 * moved => return Some((xt, ct, gt)),
            Some((ct, _)) => {
                // Quadratic through f(0), the slope along the (projected) step and f(t).
                let slope = moved / t;
                let tq = -slope * t * t / (2.0 * (ct - cost - slope * t));
                t = if tq.is_finite() {
                    tq.clamp(0.1 * t, 0.5 * t)
                } else {
                    0.5 * t
                };
            }
            None => t *= 0.25,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock in the box `[−2, 0.5] × [−1, 2]`: the constrained minimum is on the face
    /// `x₀ = 0.5` at `x₁ = 0.25`, where the projected gradient vanishes but the gradient does not.
    #[test]
    fn finds_a_minimum_on_a_face() {
        let rosen = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            let c = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
            let g = vec![
                -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                200.0 * (b - a * a),
            ];
            Some((c, g))
        };
        let settings = ProjectedLbfgsSettings::default();
        let m =
            minimize_in_box(rosen, &[-1.5, 1.5], &[-2.0, -1.0], &[0.5, 2.0], &settings).unwrap();
        assert_eq!(m.termination, Termination::ProjectedGradient, "{m:?}");
        assert!((m.x[0] - 0.5).abs() < 1e-12, "{m:?}");
        assert!((m.x[1] - 0.25).abs() < 1e-5, "{m:?}");
    }

    /// A start on the face that the gradient points away from leaves it, and an unconstrained
    /// quadratic minimum inside the box is found to the tolerance.
    #[test]
    fn leaves_a_face_when_the_gradient_points_inwards() {
        let q = |x: &[f64]| {
            let c = (x[0] - 1.0).powi(2) + 10.0 * (x[1] + 2.0).powi(2) + x[0] * x[1];
            Some((
                c,
                vec![2.0 * (x[0] - 1.0) + x[1], 20.0 * (x[1] + 2.0) + x[0]],
            ))
        };
        let m = minimize_in_box(
            q,
            &[-5.0, 5.0],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            &ProjectedLbfgsSettings::default(),
        )
        .unwrap();
        // Stationary point of the quadratic: [2 1; 1 20] x = [2, −40].
        let det = 39.0;
        let (a, b) = ((2.0 * 20.0 + 40.0) / det, (-80.0 - 2.0) / det);
        assert!(
            (m.x[0] - a).abs() < 1e-5 && (m.x[1] - b).abs() < 1e-5,
            "{m:?}"
        );
    }

    /// Points where `f` cannot be evaluated are stepped back from; an unevaluable start is `None`.
    #[test]
    fn unevaluable_points_are_avoided() {
        // f = x² − log(1 − x) exists for x < 1 only; f' = 2x + 1/(1 − x) = 0 at
        // x = (1 − √3)/2. From x = 0.9 the first unit step lands beyond x = 1.
        let f = |x: &[f64]| {
            (x[0] < 1.0).then(|| {
                (
                    x[0] * x[0] - (1.0 - x[0]).ln(),
                    vec![2.0 * x[0] + 1.0 / (1.0 - x[0])],
                )
            })
        };
        let s = ProjectedLbfgsSettings::default();
        let m = minimize_in_box(f, &[0.9], &[-10.0], &[10.0], &s).unwrap();
        assert!((m.x[0] - (1.0 - 3f64.sqrt()) / 2.0).abs() < 1e-5, "{m:?}");
        assert!(minimize_in_box(f, &[2.0], &[-10.0], &[10.0], &s).is_none());
    }
}
