//! What the certificate assumes about the plan (seed Assumption 1): `Δ_{u_d} ≥ ‖u_d(t)‖` and
//! the rate of the uncertainty's input coordinates along the plan,
//! `Δ_{ẋ_d} ≥ ‖(f̄(x_d) + B u_d)_I‖`, which lets `Δ_ẋ` keep the cancellation between drift
//! and input (a hovering quadrotor's `−g cos φ + (u₁ + u₂)/m ≈ 0`) instead of bounding
//! `‖f̄_I‖` and `‖B_I u_d‖` apart (theory.md §6.2 [DER, sharpened]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::learned::LearnedModel;
use crate::trajectory::Trajectory;

/// Bounds a plan must respect for the certificate to apply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanBounds {
    /// `Δ_{u_d}`.
    pub input_norm: f64,
    /// `Δ_{ẋ_d}` over the coordinates `I` at the knots (`None`: not assumed; the general form
    /// is used): `max_k max(‖g_k(x_k)‖, ‖g_k(x_{k+1})‖)`, `g_k(x) = (f̄(x) + Bu_{d,k})_I`.
    pub input_rate: Option<f64>,
    /// `max_k ‖P_D(x_{k+1} − x_k)‖` (angles wrapped) over the coordinates `D` the learned drift
    /// depends on (the system's drift coordinates and the GP's inputs; every coordinate when
    /// the system does not name them): between knots the plan's state is within half of it
    /// of a knot in those coordinates, so `Δ_{ẋ_d} + L_I·max_step/2` bounds the rate on the
    /// whole plan (the input is held between knots, and `∂f̄_I/∂x` vanishes elsewhere).
    #[serde(default)]
    pub max_step: Option<f64>,
    /// `g(L) = max_k (r_k + L·s_k/2)` at `L` = [`RATE_GRID`], with `r_k` the largest rate at
    /// the evaluated points of interval `k` (its ends and the ends of pieces no longer than
    /// 0.02) and `s_k` its piece length: the rate bound on the whole plan for a Lipschitz
    /// constant `L` of `f̄_I`, interval by interval (`None` with `input_rate`).
    #[serde(default)]
    pub rate_profile: Option<[f64; 7]>,
    /// `max_k |(B u_{d,k})_j|` per state coordinate `j` (exact for a constant `B`: the input is
    /// held between knots): the plan's share of each coordinate's rate in the predictor hold
    /// (theory.md §6.8).
    #[serde(default)]
    pub input_effect: Option<Vec<f64>>,
}

/// The longest piece of a plan interval between two evaluations of its rate (in the
/// coordinates the drift depends on).
const PIECE: f64 = 0.02;

/// The Lipschitz constants at which [`PlanBounds::rate_profile`] is kept.
pub const RATE_GRID: [f64; 7] = [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0];

impl PlanBounds {
    /// Only an input bound.
    pub fn input(input_norm: f64) -> Self {
        Self {
            input_norm,
            input_rate: None,
            max_step: None,
            rate_profile: None,
            input_effect: None,
        }
    }

    /// The bounds of `plan` on `model`: `max_k ‖u_d,k‖` (exact: the input is held between
    /// knots), the rate at the knots with the held input at both ends of each interval, and
    /// the largest step between knots.
    pub fn of(plan: &Trajectory, model: &LearnedModel, inputs: &[usize]) -> Self {
        let (n, m) = (plan.state_dim(), plan.input_dim());
        let (mut b, mut nu, mut dx) = (DMatrix::zeros(n, m), DVector::zeros(m), DVector::zeros(n));
        let (mut x, mut u) = (DVector::zeros(n), DVector::zeros(m));
        let mut delta = DVector::zeros(n);
        let (mut rate, mut step) = (0.0f64, 0.0f64);
        let mut profile = [0.0f64; 7];
        let mut effect = vec![0.0f64; n];
        let mut b_knot = DMatrix::zeros(n, m);
        let angles = model.system().angle_coordinates();
        let depends: Vec<usize> = match model.system().drift_bounds() {
            Some(d) => (0..n)
                .filter(|i| d.drift_coordinates().contains(i) || inputs.contains(i))
                .collect(),
            None => (0..n).collect(),
        };
        let mut rate_at = |x: &DVector<f64>, u: &DVector<f64>| {
            model.dynamics(x, u, &mut b, &mut nu, &mut dx);
            inputs.iter().map(|&i| dx[i] * dx[i]).sum::<f64>().sqrt()
        };
        for k in 0..plan.len() {
            u.copy_from(&plan.inputs().column(k));
            x.copy_from(&plan.states().column(k));
            model.system().b(&x, &mut b_knot);
            for (j, e) in effect.iter_mut().enumerate() {
                let row = b_knot.row(j);
                *e = e.max(
                    row.iter()
                        .zip(u.iter())
                        .map(|(a, c)| a * c)
                        .sum::<f64>()
                        .abs(),
                );
            }
            if k + 1 == plan.len() {
                let r = rate_at(&x, &u);
                rate = rate.max(r);
                for g in profile.iter_mut() {
                    *g = g.max(r);
                }
                continue;
            }
            // The interval's straight segment (angles the short way round, as the plan is
            // interpolated), evaluated at `pieces + 1` points so each piece is short.
            for i in 0..n {
                let mut d = plan.states()[(i, k + 1)] - plan.states()[(i, k)];
                if angles.contains(&i) {
                    d = crate::numerics::wrap_angle(d);
                }
                delta[i] = d;
            }
            let s = depends
                .iter()
                .map(|&i| delta[i] * delta[i])
                .sum::<f64>()
                .sqrt();
            step = step.max(s);
            let pieces = ((s / PIECE).ceil() as usize).clamp(1, 64);
            let mut r_k = 0.0f64;
            for j in 0..=pieces {
                let t = j as f64 / pieces as f64;
                let xs = &x + &delta * t;
                r_k = r_k.max(rate_at(&xs, &u));
            }
            rate = rate.max(r_k);
            let s_k = s / pieces as f64;
            for (g, l) in profile.iter_mut().zip(RATE_GRID) {
                *g = g.max(r_k + 0.5 * l * s_k);
            }
        }
        Self {
            input_norm: plan.max_input_norm(),
            input_rate: Some(rate),
            max_step: Some(step),
            rate_profile: Some(profile),
            input_effect: Some(effect),
        }
    }

    /// A bound of the plan's rate `‖(f̄(x_d(t)) + Bu_d(t))_I‖` at every `t`, for a Lipschitz
    /// constant `lipschitz` of `f̄_I`: `g(L)` is convex and piecewise linear in `L` (a maximum
    /// of affine functions), so linear interpolation between the kept values bounds it from
    /// above, and beyond the grid its slope is at most `max_step/2`. `None` without a profile.
    pub fn rate_bound(&self, lipschitz: f64) -> Option<f64> {
        let g = self.rate_profile?;
        let l = lipschitz.max(0.0);
        let last = RATE_GRID.len() - 1;
        if l >= RATE_GRID[last] {
            return Some(g[last] + 0.5 * (l - RATE_GRID[last]) * self.max_step.unwrap_or(0.0));
        }
        let k = RATE_GRID.partition_point(|&v| v <= l).max(1);
        let (l0, l1) = (RATE_GRID[k - 1], RATE_GRID[k]);
        Some(g[k - 1] + (g[k] - g[k - 1]) * (l - l0) / (l1 - l0))
    }

    /// Both bounds scaled by `factor` (a margin).
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            input_norm: factor * self.input_norm,
            input_rate: self.input_rate.map(|r| factor * r),
            max_step: self.max_step.map(|s| factor * s),
            rate_profile: self.rate_profile.map(|g| g.map(|v| factor * v)),
            input_effect: self
                .input_effect
                .map(|e| e.into_iter().map(|v| factor * v).collect()),
        }
    }

    /// Whether `self` respects `assumed`.
    pub fn within(&self, assumed: &PlanBounds) -> bool {
        let le = |mine: Option<f64>, theirs: Option<f64>| match (mine, theirs) {
            (_, None) => true,
            (Some(r), Some(a)) => r <= a,
            (None, Some(_)) => false,
        };
        let profile_le = match (self.rate_profile, assumed.rate_profile) {
            (_, None) => true,
            (Some(a), Some(b)) => a.iter().zip(b).all(|(x, y)| *x <= y),
            (None, Some(_)) => false,
        };
        let effect_le = match (&self.input_effect, &assumed.input_effect) {
            (_, None) => true,
            (Some(a), Some(b)) => a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x <= y),
            (None, Some(_)) => false,
        };
        self.input_norm <= assumed.input_norm
            && effect_le
            && le(self.input_rate, assumed.input_rate)
            && le(self.max_step, assumed.max_step)
            && profile_le
    }

    /// The componentwise maximum.
    pub fn max(self, other: PlanBounds) -> Self {
        Self {
            input_norm: self.input_norm.max(other.input_norm),
            input_rate: match (self.input_rate, other.input_rate) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
            max_step: match (self.max_step, other.max_step) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
            rate_profile: match (self.rate_profile, other.rate_profile) {
                (Some(a), Some(b)) => Some(std::array::from_fn(|i| a[i].max(b[i]))),
                (a, b) => a.or(b),
            },
            input_effect: match (self.input_effect, other.input_effect) {
                (Some(a), Some(b)) if a.len() == b.len() => {
                    Some(a.iter().zip(&b).map(|(x, y)| x.max(*y)).collect())
                }
                (Some(_), Some(_)) => None,
                (a, b) => a.or(b),
            },
        }
    }
}
