//! Verification of a metric on a grid denser than the synthesis samples plus random states
//! (theory.md §4.3, last bullet; §9 "Metric synthesis").
//!
//! At every checked state `x` of the box it evaluates, with `F = −∂_f W + AW + WAᵀ + 2λW`:
//!
//! * the C1 margin `λ_max(B⊥ᵀ F B⊥)` (must be `< 0`; the SDP asked for `≤ −ε`);
//! * the eigenvalues of `W(x)` against the stored bounds `[w̲, w̄]`;
//! * the Killing residual `max_j ‖B⊥ᵀ(∂_{b_j}W − (∂b_j/∂x)W − W(∂b_j/∂x)ᵀ)B⊥‖` (C2, must
//!   vanish), with `∂_{b_j}W = Σ_i B_ij ∂W/∂x_i` and `(∂b_j/∂x)_{:,i} = ∂b_j/∂x_i`;
//!
//! and reports the worst value of each with the state where it occurred, and pass/fail. These
//! CCM conditions are checked at the samples only.
//!
//! The stored bounds `[w̲, w̄]` are also checked rigorously ([`RigorousWCheck`]): branch and
//! bound (`metric_bounds.rs`) bounds `inf λ_min(W)` and `sup λ_max(W)` over the box, at 0.5 %,
//! then 0.1 %, then 0.02 % until each stored bound is either proven (the rigorous bound is on
//! the right side of it) or violated (a value found beyond it). A violation found is a failure
//! like a sampled one; a bound neither proven nor violated is reported as not rigorous, not as
//! a failure.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::dense::add_scaled;
use super::metric::{Metric, MetricWorkspace};
use super::metric_bounds::{RigorousBound, w_lower_bound_with, w_upper_bound_with};
use super::sampling::Grid;
use crate::Bounds;
use crate::error::{Error, Result};
use crate::numerics::branch_and_bound::SearchSettings;
use crate::system::ControlAffineSystem;

/// What to check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerifySettings {
    /// Grid points per state coordinate (1 for unbounded coordinates).
    pub points: Vec<usize>,
    /// Additional uniformly random states in the box (unbounded coordinates in `±10`).
    pub random_states: usize,
    /// Seed of the random states.
    pub seed: u64,
    /// Wall-clock budget (s): the check stops at it and fails, saying how many states it
    /// reached (none: no budget).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_budget: Option<f64>,
}

impl VerifySettings {
    /// With a wall-clock budget of `seconds`.
    #[must_use = "a builder returns the changed value"]
    pub fn with_time_budget(mut self, seconds: f64) -> Self {
        self.time_budget = Some(seconds);
        self
    }
}

impl VerifySettings {
    /// `points` per bounded coordinate, one in unbounded ones.
    pub fn uniform(metric: &Metric, points: usize, random_states: usize) -> Self {
        let d = metric.domain();
        Self {
            points: (0..d.dim())
                .map(|i| {
                    if d.lower[i].is_finite() && d.upper[i].is_finite() {
                        points
                    } else {
                        1
                    }
                })
                .collect(),
            random_states,
            seed: 0,
            time_budget: None,
        }
    }

    /// The grid of `cl1 metric verify`: `samples` per bounded coordinate when given; else 4
    /// times denser than the synthesis grid the metric file records (`synthesis.points`, one
    /// entry per state); else 21 per bounded coordinate.
    pub fn for_metric(
        metric: &Metric,
        synthesis: Option<&serde_json::Value>,
        samples: Option<usize>,
        random_states: usize,
    ) -> Self {
        let recorded: Option<Vec<usize>> = synthesis
            .and_then(|s| s.get("points"))
            .and_then(|p| serde_json::from_value(p.clone()).ok())
            .filter(|p: &Vec<usize>| p.len() == metric.state_dim());
        match (samples, recorded) {
            (Some(n), _) => Self::uniform(metric, n, random_states),
            (None, Some(points)) => Self::denser_than(&points, 4, random_states),
            (None, None) => Self::uniform(metric, 21, random_states),
        }
    }

    /// A grid `factor` times denser than the synthesis `points` (`(p − 1)·factor + 1`).
    pub fn denser_than(points: &[usize], factor: usize, random_states: usize) -> Self {
        Self {
            points: points
                .iter()
                .map(|&p| if p > 1 { (p - 1) * factor + 1 } else { 1 })
                .collect(),
            random_states,
            seed: 0,
            time_budget: None,
        }
    }
}

/// The worst values found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// States checked.
    pub states: usize,
    /// Largest `λ_max(B⊥ᵀ F B⊥)` (negative: contracting).
    pub worst_c1: f64,
    /// Where it occurred.
    pub worst_c1_state: Vec<f64>,
    /// Smallest eigenvalue of `W` seen.
    pub w_min: f64,
    /// Where it occurred.
    pub w_min_state: Vec<f64>,
    /// Largest eigenvalue of `W` seen.
    pub w_max: f64,
    /// Where it occurred.
    pub w_max_state: Vec<f64>,
    /// Largest Killing residual.
    pub killing_residual: f64,
    /// Where it occurred.
    pub killing_state: Vec<f64>,
    /// The stored bounds `(w̲, w̄)`.
    pub stored_bounds: (f64, f64),
    /// Whether the CCM conditions (C1 margin negative, Killing residual negligible) hold at
    /// every sample (sampled, not proven).
    pub conditions_passed: bool,
    /// The rigorous check of the stored bounds (`None` if the search could not run, e.g. a
    /// coordinate of `W` without a finite box; the reason is in `notes`).
    pub rigorous: Option<RigorousWCheck>,
    /// Remarks that are not failures (a stored bound not proven rigorous, ...).
    pub notes: Vec<String>,
    /// Whether every check passed.
    pub passed: bool,
    /// One line per failed check.
    pub failures: Vec<String>,
}

/// Status of one stored bound against the rigorous search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum BoundStatus {
    /// The rigorous bound is on the safe side of the stored one.
    Proven,
    /// A value beyond the stored bound was found: the stored bound is wrong.
    Violated,
    /// Neither, at the finest tolerance tried.
    NotProven,
}

/// The rigorous bounds of `W` by branch and bound, against the stored ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigorousWCheck {
    /// Rigorous lower bound of `inf λ_min(W)` over the box.
    pub w_lower: f64,
    /// Rigorous upper bound of `sup λ_max(W)`.
    pub w_upper: f64,
    /// Smallest `λ_min(W)` found by the search (`≥ inf`).
    pub found_min: f64,
    /// Largest `λ_max(W)` found by the search (`≤ sup`).
    pub found_max: f64,
    /// The relative tolerance each search ended at.
    pub rel_tol: (f64, f64),
    /// Whether both searches converged.
    pub converged: bool,
    /// The stored `w̲`.
    pub lower_status: BoundStatus,
    /// The stored `w̄`.
    pub upper_status: BoundStatus,
}

impl RigorousWCheck {
    /// Whether both stored bounds are proven.
    pub fn verified(&self) -> bool {
        self.lower_status == BoundStatus::Proven && self.upper_status == BoundStatus::Proven
    }
}

/// Tolerances tried in turn until a stored bound is decided.
const RIGOROUS_TOLERANCES: [f64; 3] = [0.005, 0.001, 0.0002];

/// The rigorous check of `metric`'s stored `(w̲, w̄)`.
pub fn rigorous_w_check(metric: &Metric) -> Result<RigorousWCheck> {
    let (lo, hi) = metric.w_bounds();
    let decide = |search: &dyn Fn(&SearchSettings) -> Result<RigorousBound>,
                  proven: &dyn Fn(&RigorousBound) -> bool,
                  violated: &dyn Fn(&RigorousBound) -> bool|
     -> Result<(RigorousBound, f64, BoundStatus)> {
        let mut last = None;
        for tol in RIGOROUS_TOLERANCES {
            let settings = SearchSettings {
                rel_tol: tol,
                abs_tol: 1e-12,
                max_cells: 1_000_000,
            };
            let r = search(&settings)?;
            let status = if proven(&r) {
                BoundStatus::Proven
            } else if violated(&r) {
                BoundStatus::Violated
            } else {
                BoundStatus::NotProven
            };
            let done = status != BoundStatus::NotProven || !r.converged;
            last = Some((r, tol, status));
            if done {
                break;
            }
        }
        Ok(last.expect("at least one tolerance"))
    };
    // The sampled check's tolerance: a violation must exceed rounding.
    let (lower, lower_tol, lower_status) = decide(
        &|s| w_lower_bound_with(metric, s),
        &|r| r.value >= lo,
        &|r| r.attained < lo * (1.0 - 1e-9),
    )?;
    let (upper, upper_tol, upper_status) = decide(
        &|s| w_upper_bound_with(metric, s),
        &|r| r.value <= hi,
        &|r| r.attained > hi * (1.0 + 1e-9),
    )?;
    Ok(RigorousWCheck {
        w_lower: lower.value,
        w_upper: upper.value,
        found_min: lower.attained,
        found_max: upper.attained,
        rel_tol: (lower_tol, upper_tol),
        converged: lower.converged && upper.converged,
        lower_status,
        upper_status,
    })
}

/// Checks `metric` for `system` on the grid and random states of `settings`.
pub fn verify(
    system: &dyn ControlAffineSystem,
    metric: &Metric,
    settings: &VerifySettings,
) -> Result<Verification> {
    let n = system.state_dim();
    if metric.state_dim() != n {
        return Err(Error::Dimension {
            what: format!("metric for `{}`", system.name()),
            expected: n,
            got: metric.state_dim(),
        });
    }
    let states = verification_states(metric.domain(), settings)?;
    let deadline = deadline(settings.time_budget)?;
    let mut out = Verification::unchecked(states.len(), metric.w_bounds());
    let mut conditions = PointwiseConditions::new(system, metric);
    let mut checked = 0;
    for x in &states {
        if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
            break;
        }
        checked += 1;
        conditions.record(x, &mut out);
    }
    out.states = checked;
    judge_samples(&mut out, settings, states.len());
    judge_rigorously(&mut out, metric);
    out.passed = out.failures.is_empty();
    Ok(out)
}

/// The grid of `settings.points` on `domain`, then `settings.random_states` uniform states
/// (seeded; an unbounded coordinate drawn in `±10` and clamped to its bounds).
fn verification_states(domain: &Bounds, settings: &VerifySettings) -> Result<Vec<DVector<f64>>> {
    let n = domain.dim();
    let grid = Grid::new(domain, &settings.points)?;
    let mut states = grid.states();
    let mut rng = StdRng::seed_from_u64(settings.seed);
    for _ in 0..settings.random_states {
        states.push(DVector::from_fn(n, |i, _| {
            let (lo, hi) = (domain.lower[i], domain.upper[i]);
            if lo.is_finite() && hi.is_finite() {
                if hi > lo {
                    rng.random_range(lo..hi)
                } else {
                    lo
                }
            } else {
                rng.random_range(-10.0..10.0f64).clamp(lo, hi)
            }
        }));
    }
    Ok(states)
}

/// The instant a time budget of `seconds` from now ends (`None`: no budget).
fn deadline(seconds: Option<f64>) -> Result<Option<std::time::Instant>> {
    let Some(t) = seconds else {
        return Ok(None);
    };
    let budget = std::time::Duration::try_from_secs_f64(t).map_err(|_| {
        Error::setting(
            "time_budget",
            format!(
                "expected a finite number of seconds ≥ 0, got {}",
                crate::limits::num(t)
            ),
        )
    })?;
    Ok(Some(std::time::Instant::now() + budget))
}

impl Verification {
    /// Nothing checked yet: worst values at their neutral elements, no verdict.
    fn unchecked(states: usize, stored_bounds: (f64, f64)) -> Self {
        Self {
            states,
            worst_c1: f64::NEG_INFINITY,
            worst_c1_state: vec![],
            w_min: f64::INFINITY,
            w_min_state: vec![],
            w_max: f64::NEG_INFINITY,
            w_max_state: vec![],
            killing_residual: 0.0,
            killing_state: vec![],
            stored_bounds,
            conditions_passed: false,
            rigorous: None,
            notes: vec![],
            passed: false,
            failures: vec![],
        }
    }
}

/// The buffers of the pointwise conditions (the module docs' C1 margin, eigenvalues of `W`
/// and Killing residual) at one state.
struct PointwiseConditions<'a> {
    system: &'a dyn ControlAffineSystem,
    metric: &'a Metric,
    coords: Vec<usize>,
    ws: MetricWorkspace,
    w: DMatrix<f64>,
    dw: Vec<DMatrix<f64>>,
    f: DVector<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    b_perp: DMatrix<f64>,
    db: DMatrix<f64>,
}

impl<'a> PointwiseConditions<'a> {
    fn new(system: &'a dyn ControlAffineSystem, metric: &'a Metric) -> Self {
        let (n, m) = (system.state_dim(), system.input_dim());
        let coords = metric.coordinates().to_vec();
        Self {
            system,
            metric,
            dw: vec![DMatrix::zeros(n, n); coords.len()],
            coords,
            ws: metric.workspace(),
            w: DMatrix::zeros(n, n),
            f: DVector::zeros(n),
            a: DMatrix::zeros(n, n),
            b: DMatrix::zeros(n, m),
            b_perp: DMatrix::zeros(n, n - m),
            db: DMatrix::zeros(n, m),
        }
    }

    /// Evaluates the conditions at `x` and keeps each worst value in `out` with its state.
    fn record(&mut self, x: &DVector<f64>, out: &mut Verification) {
        let system = self.system;
        let n = system.state_dim();
        self.metric
            .eval(x.as_slice(), &mut self.ws, &mut self.w, Some(&mut self.dw));
        system.f(x, &mut self.f);
        system.df_dx(x, &mut self.a);
        system.b(x, &mut self.b);
        system.b_perp(x, &mut self.b_perp);
        let mut lie = DMatrix::zeros(n, n);
        for (j, &i) in self.coords.iter().enumerate() {
            add_scaled(&mut lie, self.f[i], &self.dw[j]);
        }
        let aw = &self.a * &self.w;
        let big_f = -lie + &aw + aw.transpose() + 2.0 * self.metric.lambda() * &self.w;
        let c1 = (self.b_perp.transpose() * big_f * &self.b_perp)
            .symmetric_eigenvalues()
            .max();
        let here = || x.iter().copied().collect::<Vec<_>>();
        if c1 > out.worst_c1 {
            out.worst_c1 = c1;
            out.worst_c1_state = here();
        }
        let eig = self.w.clone().symmetric_eigenvalues();
        if eig.min() < out.w_min {
            out.w_min = eig.min();
            out.w_min_state = here();
        }
        if eig.max() > out.w_max {
            out.w_max = eig.max();
            out.w_max_state = here();
        }
        let killing = self.killing_residual(x);
        if killing > out.killing_residual {
            out.killing_residual = killing;
            out.killing_state = here();
        }
    }

    /// `max_j ‖B⊥ᵀ(∂_{b_j}W − (∂b_j/∂x)W − W(∂b_j/∂x)ᵀ)B⊥‖` at `x` (after [`Self::record`]
    /// filled `W`, `∂W` and `B⊥` there).
    fn killing_residual(&mut self, x: &DVector<f64>) -> f64 {
        let (n, m) = (self.system.state_dim(), self.system.input_dim());
        let mut dbj = vec![DMatrix::zeros(n, n); m];
        for i in 0..n {
            self.system.db_dx(x, i, &mut self.db);
            for (j, d) in dbj.iter_mut().enumerate() {
                d.set_column(i, &self.db.column(j));
            }
        }
        let mut worst = 0.0_f64;
        for (j, dbj) in dbj.iter().enumerate() {
            let mut along = DMatrix::zeros(n, n);
            for (jj, &i) in self.coords.iter().enumerate() {
                add_scaled(&mut along, self.b[(i, j)], &self.dw[jj]);
            }
            let dw_b = dbj * &self.w;
            let k = self.b_perp.transpose() * (along - &dw_b - dw_b.transpose()) * &self.b_perp;
            let r = k.norm();
            if r > worst {
                worst = r;
            }
        }
        worst
    }
}

/// The sampled verdict: the time budget, C1, the stored eigenvalue bounds and the Killing
/// residual, one failure line each (`total`: the states there were to check).
fn judge_samples(out: &mut Verification, settings: &VerifySettings, total: usize) {
    let (lo, hi) = out.stored_bounds;
    let checked = out.states;
    if checked < total {
        out.failures.push(format!(
            "time budget of {} s spent after {checked} of {total} states: not verified",
            crate::limits::num(settings.time_budget.unwrap_or(0.0)),
        ));
    }
    if !(out.worst_c1 < 0.0) {
        out.failures.push(format!(
            "C1 fails: λ_max(B⊥ᵀFB⊥) = {:.3e} ≥ 0 at {:?}",
            out.worst_c1, out.worst_c1_state
        ));
    }
    let killing_ok = out.killing_residual <= 1e-9 * (1.0 + hi);
    out.conditions_passed = out.worst_c1 < 0.0 && killing_ok && checked == total;
    if !(out.w_min >= lo * (1.0 - 1e-9)) {
        out.failures.push(format!(
            "λ_min(W) = {:.6e} < w_lower = {lo:.6e} at {:?}",
            out.w_min, out.w_min_state
        ));
    }
    if !(out.w_max <= hi * (1.0 + 1e-9)) {
        out.failures.push(format!(
            "λ_max(W) = {:.6e} > w_upper = {hi:.6e} at {:?}",
            out.w_max, out.w_max_state
        ));
    }
    if !killing_ok {
        out.failures.push(format!(
            "Killing residual {:.3e} at {:?}",
            out.killing_residual, out.killing_state
        ));
    }
}

/// The rigorous verdict on the stored `(w̲, w̄)` ([`rigorous_w_check`]): a violated bound is a
/// failure, a bound not proven a note.
fn judge_rigorously(out: &mut Verification, metric: &Metric) {
    let (lo, hi) = out.stored_bounds;
    let check = match rigorous_w_check(metric) {
        Ok(check) => check,
        Err(e) => {
            out.notes.push(format!("no rigorous bounds of W: {e}"));
            return;
        }
    };
    if check.lower_status == BoundStatus::Violated {
        out.failures.push(format!(
            "rigorous search: λ_min(W) = {:.6e} < w_lower = {lo:.6e}",
            check.found_min
        ));
    }
    if check.upper_status == BoundStatus::Violated {
        out.failures.push(format!(
            "rigorous search: λ_max(W) = {:.6e} > w_upper = {hi:.6e}",
            check.found_max
        ));
    }
    if check.lower_status == BoundStatus::NotProven {
        out.notes.push(format!(
            "stored w_lower = {lo:.6e} is not rigorous: the rigorous lower bound is \
             {:.6e} (λ_min found down to {:.6e})",
            check.w_lower, check.found_min
        ));
    }
    if check.upper_status == BoundStatus::NotProven {
        out.notes.push(format!(
            "stored w_upper = {hi:.6e} is not rigorous: the rigorous upper bound is \
             {:.6e} (λ_max found up to {:.6e})",
            check.w_upper, check.found_max
        ));
    }
    out.rigorous = Some(check);
}
