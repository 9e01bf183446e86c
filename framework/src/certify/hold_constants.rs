//! The constants of the sampled-data terms (theory.md §6.8): what the predictor's held drift
//! and the held feedback miss over a control period.
//!
//! * `A ≥ |B†∂f/∂x|` entry by entry of the nominal drift, for a constant `B`: with the
//!   system's [`crate::DriftBounds`], the entrywise maximum of `|B†|·J` over the cells of a
//!   grid over the drift's coordinates (`J` the enclosure of `|∂f/∂x|` on the cell), with
//!   `f̂_j ≥ sup |f_j|` from the same cells' ranges (`branch_and_bound`); otherwise central
//!   differences at seeded samples × 1.1 (`sampled`). `L_f† = ‖A‖_F` is recorded. The
//!   predictor hold's rate is `‖A v̄‖` with `v̄_j ≥ sup |ẋ_j|` coordinate by coordinate
//!   ([`HoldConstants::predictor_hold_coefficients`]).
//! * `sup ‖B‖` and `Δ_ΘB,full = sup ‖M^{1/2}B‖` over all input directions: exact for a constant
//!   `B` (the latter by the metric's branch and bound), sampled otherwise; without directions
//!   `E` they are `‖BE‖` and `Δ_ΘB`.
//! * `Δ_k̇`, the rate of the CCM feedback `k(x_d(t), x(t))` along the loop: sampled (no proven
//!   form; [`FeedbackRates`]).

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::provenance::{Method, Provenance};
use crate::ccm::{CcmLaw, GeodesicSettings, GeodesicSolver, Metric};
use crate::learned::LearnedModel;
use crate::numerics::Bounds;

/// Cells per drift coordinate of the `L_f†` search (at most three coordinates are split).
const CELLS_PER_AXIS: usize = 16;
/// Seeded samples of the sampled forms.
const SAMPLES: usize = 2000;
/// Safety factor on sampled maxima.
const SAMPLED_FACTOR: f64 = 1.1;
/// Pairs `(x_d, x)` of the feedback-rate estimate.
const RATE_PAIRS: usize = 300;

/// `sup ‖B‖`, `Δ_ΘB,full`, `A` and `L_f† = ‖A‖_F`, with their methods written into `p`.
#[derive(Debug, Clone, PartialEq)]
struct HoldConstants {
    pub b_full_norm: f64,
    pub theta_b_full: f64,
    pub pinv_drift_jacobian: f64,
    /// `A ≥ |B†∂f/∂x|` entrywise on the set (`m × n`).
    pinv_drift_abs: DMatrix<f64>,
    /// `f̂_j ≥ sup |f_j|` on the set.
    drift_abs: DVector<f64>,
    /// `sup ‖B_{j,:}‖` and `sup ‖(BE)_{j,:}‖` per state coordinate.
    b_rows: DVector<f64>,
    be_rows: DVector<f64>,
}

impl HoldConstants {
    /// `(Δ_p⁰, Δ_p¹)` with `‖B†(∂f/∂x)ẋ‖ ≤ Δ_p⁰ + Δ_p¹ W` along the loop, `W ≥ ‖u_a + h̃‖`:
    /// `|B†(∂f/∂x)ẋ| ≤ A|ẋ|` entrywise and, for `ẋ = f̄ + B(u_d + k) + BE(u_a + h̃)`,
    /// `|ẋ_j| ≤ v⁰_j + v¹_j W` with `v⁰_j = f̂_j + ‖(BE)_j‖ ν̂ + ε_j + ‖B_j‖Δ_{u_fb}` and
    /// `v¹_j = ‖(BE)_j‖`; `ε_j` is the plan's `max_k |(Bu_{d,k})_j|` when given, else
    /// `‖B_j‖Δ_{u_d}`; `ν̂ ≥ sup ‖ν‖` of the learned mean. So `Δ_p⁰ = ‖Av⁰‖`, `Δ_p¹ = ‖Av¹‖`
    /// (theory.md §6.8). A zero column of `A` ignores its coordinate's bound, even an infinite
    /// one.
    fn predictor_hold_coefficients(
        &self,
        input_effect: Option<&[f64]>,
        u_d: f64,
        u_feedback: f64,
        mean_value: f64,
    ) -> (f64, f64) {
        let n = self.drift_abs.len();
        let v0 = DVector::from_fn(n, |j, _| {
            let plan = input_effect
                .filter(|e| e.len() == n)
                .map_or(self.b_rows[j] * u_d, |e| e[j]);
            self.drift_abs[j] + self.be_rows[j] * mean_value + plan + self.b_rows[j] * u_feedback
        });
        let times = |v: &DVector<f64>| {
            let mut out = 0.0;
            for row in self.pinv_drift_abs.row_iter() {
                let s: f64 = row
                    .iter()
                    .zip(v.iter())
                    .filter(|(a, _)| **a != 0.0)
                    .map(|(a, x)| a * x)
                    .sum();
                out += s * s;
            }
            out.sqrt()
        };
        (times(&v0), times(&self.be_rows))
    }
}

/// Evaluates [`HoldConstants`] on `set`; `theta_b`, `b_norm` are the constants along the
/// directions `E` (taken as they are when there are none).
#[allow(clippy::too_many_arguments)]
fn hold_constants(
    metric: &Metric,
    model: &LearnedModel,
    set: &Bounds,
    directions: Option<&DMatrix<f64>>,
    (theta_b, b_norm): (f64, f64),
    constant_b: bool,
    p: &mut Provenance,
    seed: u64,
) -> HoldConstants {
    let system = model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5a3d_0f1e);
    let mut b = DMatrix::zeros(n, m);
    system.b(&DVector::zeros(n), &mut b);
    let (b_full_norm, theta_b_full) = if directions.is_none() {
        p.set("b_full_norm", p.get("b_norm"));
        p.set("theta_b_full", p.get("theta_b"));
        (b_norm, theta_b)
    } else if constant_b {
        p.set("b_full_norm", Method::Analytic);
        let proven = crate::ccm::sup_m_quadratic(metric, &b)
            .ok()
            .map(|r| r.value.max(0.0).sqrt());
        let theta = proven.unwrap_or_else(|| sampled_theta_b(metric, model, set, &mut rng));
        p.set(
            "theta_b_full",
            if proven.is_some() {
                Method::BranchAndBound
            } else {
                Method::Sampled
            },
        );
        (b.singular_values().max(), theta)
    } else {
        p.set("b_full_norm", Method::Sampled);
        p.set("theta_b_full", Method::Sampled);
        let mut worst: f64 = 0.0;
        for _ in 0..SAMPLES {
            system.b(&sample(set, &mut rng), &mut b);
            worst = worst.max(b.clone().singular_values().max());
        }
        (
            SAMPLED_FACTOR * worst,
            sampled_theta_b(metric, model, set, &mut rng),
        )
    };
    let (pinv_drift_abs, drift_abs) = match (constant_b, system.drift_bounds()) {
        (true, Some(bounds)) => {
            p.set("pinv_drift_jacobian", Method::BranchAndBound);
            enclosed_pinv_jacobian(model, bounds, set)
        }
        _ => {
            p.set("pinv_drift_jacobian", Method::Sampled);
            sampled_pinv_jacobian(model, set, &mut rng)
        }
    };
    let (b_rows, be_rows) = row_norms(model, set, directions, constant_b, &mut rng);
    HoldConstants {
        b_full_norm,
        theta_b_full,
        pinv_drift_jacobian: pinv_drift_abs.norm(),
        pinv_drift_abs,
        drift_abs,
        b_rows,
        be_rows,
    }
}

/// `(sup ‖B_{j,:}‖, sup ‖(BE)_{j,:}‖)` per state coordinate: exact for a constant `B`,
/// else the largest over seeded samples × 1.1.
fn row_norms(
    model: &LearnedModel,
    set: &Bounds,
    directions: Option<&DMatrix<f64>>,
    constant_b: bool,
    rng: &mut StdRng,
) -> (DVector<f64>, DVector<f64>) {
    let system = model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut b = DMatrix::zeros(n, m);
    let (mut rows, mut dir_rows) = (DVector::zeros(n), DVector::zeros(n));
    let samples = if constant_b { 1 } else { SAMPLES };
    for s in 0..samples {
        let x = if s == 0 && constant_b {
            DVector::zeros(n)
        } else {
            sample(set, rng)
        };
        system.b(&x, &mut b);
        let be = directions.map_or_else(|| b.clone(), |e| &b * e);
        for j in 0..n {
            rows[j] = f64::max(rows[j], b.row(j).norm());
            dir_rows[j] = f64::max(dir_rows[j], be.row(j).norm());
        }
    }
    if !constant_b {
        rows *= SAMPLED_FACTOR;
        dir_rows *= SAMPLED_FACTOR;
    }
    (rows, dir_rows)
}

/// A uniform sample of `set` (coordinates without a finite box at 0, clamped).
fn sample(set: &Bounds, rng: &mut StdRng) -> DVector<f64> {
    DVector::from_fn(set.lower.len(), |i, _| {
        let (lo, hi) = (set.lower[i], set.upper[i]);
        if lo.is_finite() && hi.is_finite() && hi > lo {
            rng.random_range(lo..hi)
        } else {
            0.0f64.clamp(lo, hi)
        }
    })
}

/// `SAMPLED_FACTOR · max √λ_max(BᵀM B)` over seeded samples.
fn sampled_theta_b(metric: &Metric, model: &LearnedModel, set: &Bounds, rng: &mut StdRng) -> f64 {
    let system = model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut b = DMatrix::zeros(n, m);
    let mut worst: f64 = 0.0;
    for _ in 0..SAMPLES {
        let x = sample(set, rng);
        system.b(&x, &mut b);
        if let Some(mm) = metric.m(&x) {
            let q = b.transpose() * mm * &b;
            worst = worst.max(q.symmetric_eigenvalues().max().max(0.0).sqrt());
        }
    }
    SAMPLED_FACTOR * worst
}

/// `(A, f̂)`: the entrywise maxima of `|B†| J(cell)` and of `|f(cell)|` over a grid of
/// [`CELLS_PER_AXIS`] cells per drift coordinate (the first three; the others are not split),
/// proven bounds of `|B†∂f/∂x|` and `|f|` on the set.
fn enclosed_pinv_jacobian(
    model: &LearnedModel,
    bounds: &dyn crate::system::DriftBounds,
    set: &Bounds,
) -> (DMatrix<f64>, DVector<f64>) {
    let system = model.system();
    let n = system.state_dim();
    let mut pinv = DMatrix::zeros(system.input_dim(), n);
    system.b_pinv(&DVector::zeros(n), &mut pinv);
    let pinv_abs = pinv.abs();
    let split: Vec<usize> = bounds
        .drift_coordinates()
        .iter()
        .copied()
        .filter(|&i| set.lower[i].is_finite() && set.upper[i].is_finite())
        .take(3)
        .collect();
    let cells = CELLS_PER_AXIS.pow(split.len() as u32);
    let mut jac = DMatrix::zeros(n, n);
    let mut cell = set.clone();
    let mut worst = DMatrix::zeros(system.input_dim(), n);
    let mut range = vec![crate::numerics::Interval::point(0.0); n];
    let mut drift = DVector::zeros(n);
    for index in 0..cells {
        let mut rest = index;
        for &i in &split {
            let j = rest % CELLS_PER_AXIS;
            rest /= CELLS_PER_AXIS;
            let width = (set.upper[i] - set.lower[i]) / CELLS_PER_AXIS as f64;
            cell.lower[i] = set.lower[i] + width * j as f64;
            cell.upper[i] = if j + 1 == CELLS_PER_AXIS {
                set.upper[i]
            } else {
                set.lower[i] + width * (j + 1) as f64
            };
        }
        bounds.drift_jacobian_abs(&cell, &mut jac);
        worst = worst.zip_map(&(&pinv_abs * &jac), f64::max);
        bounds.drift_range(&cell, &mut range);
        for (d, r) in drift.iter_mut().zip(&range) {
            *d = f64::max(*d, r.lo.abs().max(r.hi.abs()));
        }
    }
    // The products add a few roundings each; 10⁻¹² relative covers them (theory.md §6.8).
    (worst * (1.0 + 1e-12), drift)
}

/// `SAMPLED_FACTOR ·` the entrywise maxima of `|B†(x)∂f/∂x|` (central differences) and of
/// `|f(x)|` at seeded samples.
fn sampled_pinv_jacobian(
    model: &LearnedModel,
    set: &Bounds,
    rng: &mut StdRng,
) -> (DMatrix<f64>, DVector<f64>) {
    let system = model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let (mut pinv, mut jac) = (DMatrix::zeros(m, n), DMatrix::zeros(n, n));
    let (mut fp, mut fm) = (DVector::zeros(n), DVector::zeros(n));
    let mut worst = DMatrix::zeros(m, n);
    let mut drift = DVector::<f64>::zeros(n);
    for _ in 0..SAMPLES {
        let x = sample(set, rng);
        system.f(&x, &mut fp);
        drift = drift.zip_map(&fp, |d, f| d.max(f.abs()));
        system.b_pinv(&x, &mut pinv);
        for j in 0..n {
            let h = 1e-6 * (1.0 + x[j].abs());
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h;
            xm[j] -= h;
            system.f(&xp, &mut fp);
            system.f(&xm, &mut fm);
            jac.set_column(j, &((&fp - &fm) / (2.0 * h)));
        }
        worst = worst.zip_map(&(&pinv * &jac), |w: f64, a: f64| w.max(a.abs()));
    }
    (worst * SAMPLED_FACTOR, drift * SAMPLED_FACTOR)
}

/// Samples of the CCM feedback's rate along the loop, for `Δ_k̇` (theory.md §6.8).
///
/// For seeded pairs `x_d ∈ 𝕏`, `x = x_d + e` (`‖e‖` up to the radius the table was drawn
/// for) and plan inputs `‖u_d‖ ≤ Δ_{u_d}`, with `v_d = f̄(x_d) + Bu_d` and
/// `v = f̄(x) + B(u_d + k)`: the directional derivative `r = ‖(k(x_d + τv_d, x + τv) −
/// k(x_d − τv_d, x − τv))/(2τ)‖` and the input gains `g = ‖(∂k/∂x)BE‖`, `G = ‖(∂k/∂x)B‖`
/// (central differences), each pair with its Riemannian distance `D`. Over the pairs with
/// `D ≤ √α̲ρ` (at least the five closest), `1.1·max` of each gives `feedback_rate`,
/// `feedback_input_gain` and `feedback_self_gain` ([`TubeConstants::feedback_rate_at`]). A
/// sampled estimate: the min-norm law has no proven Lipschitz constant here.
///
/// [`TubeConstants::feedback_rate_at`]: super::TubeConstants::feedback_rate_at
#[derive(Debug, Clone)]
struct FeedbackRates {
    /// `(D, r, g, G)` per pair, sorted by `D`.
    pairs: Vec<(f64, f64, f64, f64)>,
}

impl FeedbackRates {
    /// Draws the pairs within Euclidean radius `radius`.
    #[allow(clippy::too_many_arguments)]
    fn draw(
        metric: &Metric,
        model: &LearnedModel,
        set: &Bounds,
        directions: Option<&DMatrix<f64>>,
        input_norm: f64,
        radius: f64,
        seed: u64,
    ) -> Self {
        let system = model.system().clone();
        let (n, m) = (system.state_dim(), system.input_dim());
        let mut law = CcmLaw::new(model.clone(), metric.lambda());
        let mut geo = GeodesicSolver::new(
            metric,
            system.angle_coordinates(),
            GeodesicSettings::default(),
        );
        let mut rng = StdRng::seed_from_u64(seed ^ 0x0fee_d8ac);
        let mut b = DMatrix::zeros(n, m);
        let mut nu = DVector::zeros(m);
        let (mut vd, mut v) = (DVector::zeros(n), DVector::zeros(n));
        let (mut k, mut kp, mut km) = (DVector::zeros(m), DVector::zeros(m), DVector::zeros(m));
        let mut feedback =
            |xd: &DVector<f64>, x: &DVector<f64>, ud: &DVector<f64>, out: &mut DVector<f64>| {
                geo.solve(metric, xd.as_slice(), x.as_slice());
                law.min_norm(&geo, x, xd, ud, out);
                geo.energy()
            };
        let mut pairs = Vec::with_capacity(RATE_PAIRS);
        for _ in 0..RATE_PAIRS {
            let xd = sample(set, &mut rng);
            let dir = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
            let x = &xd + dir.normalize() * (radius * rng.random_range(0.0..1.0));
            let ud = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
            let ud = if ud.norm() > 0.0 {
                ud.normalize() * (input_norm * rng.random_range(0.0..1.0))
            } else {
                ud
            };
            let energy = feedback(&xd, &x, &ud, &mut k);
            if !(energy.is_finite() && energy >= 0.0) {
                continue;
            }
            model.dynamics(&xd, &ud, &mut b, &mut nu, &mut vd);
            model.dynamics(&x, &(&ud + &k), &mut b, &mut nu, &mut v);
            let tau = 1e-4 / vd.norm().max(v.norm()).max(1.0);
            feedback(&(&xd + &vd * tau), &(&x + &v * tau), &ud, &mut kp);
            feedback(&(&xd - &vd * tau), &(&x - &v * tau), &ud, &mut km);
            let rate = (&kp - &km).norm() / (2.0 * tau);
            let mut gain_along = |be: &DMatrix<f64>| {
                let mut gain = DMatrix::zeros(m, be.ncols());
                for j in 0..be.ncols() {
                    let col = be.column(j).into_owned();
                    let h = 1e-4 / col.norm().max(1e-12);
                    feedback(&xd, &(&x + &col * h), &ud, &mut kp);
                    feedback(&xd, &(&x - &col * h), &ud, &mut km);
                    gain.set_column(j, &((&kp - &km) / (2.0 * h)));
                }
                gain.singular_values().max()
            };
            let full = gain_along(&b);
            let along = directions.map_or(full, |e| gain_along(&(&b * e)));
            pairs.push((energy.sqrt(), rate, along, full));
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        Self { pairs }
    }

    /// `1.1·(max r, max g, max G)` over the pairs with `D ≤ distance` (at least five).
    fn at(&self, distance: f64) -> [f64; 3] {
        let within = self.pairs.partition_point(|p| p.0 <= distance).max(5);
        self.pairs
            .iter()
            .take(within)
            .fold([0.0f64; 3], |[r, g, gf], p| {
                [r.max(p.1), g.max(p.2), gf.max(p.3)]
            })
            .map(|v| SAMPLED_FACTOR * v)
    }
}

/// What [`HeldTerms::new`] needs: the metric, model and set, the directions `E`, the
/// constants along them `(Δ_ΘB, ‖BE‖)`, whether `B` is constant, the plan's `Δ_{u_d}` and
/// per-coordinate input effect, the mean's `(sup ‖ν‖, method)` and the seed.
pub(super) struct HeldInputs<'a, 'b> {
    pub metric: &'a Metric,
    pub model: &'a LearnedModel,
    pub set: &'a Bounds,
    pub directions: Option<&'b DMatrix<f64>>,
    pub along: (f64, f64),
    pub constant_b: bool,
    pub input_norm: f64,
    pub input_effect: Option<&'b [f64]>,
    pub mean: (f64, Method),
    pub seed: u64,
}

/// The sampled-data constants at one `ρ` ([`HeldTerms::at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct HeldValues {
    pub theta_b_full: f64,
    pub b_full_norm: f64,
    pub pinv_drift_jacobian: f64,
    /// `(Δ_p⁰, Δ_p¹)`.
    pub predictor_hold: [f64; 2],
    /// `(feedback_rate, feedback_input_gain, feedback_self_gain)`.
    pub feedback: [f64; 3],
}

/// The sampled-data constants as a function of `ρ` (theory.md §6.8): [`HoldConstants`] once,
/// the feedback-rate pairs drawn within `2·2^⌈log₂ ρ⌉` (a power of two at least `2ρ`) and kept
/// per power, so the constants at `ρ` do not depend on which `ρ` were asked before (the design
/// search and `cl1 certify` agree). They may jump where `ρ` crosses a power of two, and a
/// fixed point that straddles one does not settle (the certificate is then refused).
pub(super) struct HeldTerms<'a> {
    hold: HoldConstants,
    /// `(⌈log₂ ρ⌉, pairs)` drawn so far.
    rates: Vec<(i32, FeedbackRates)>,
    metric: &'a Metric,
    model: &'a LearnedModel,
    set: &'a Bounds,
    directions: Option<DMatrix<f64>>,
    input_norm: f64,
    input_effect: Option<Vec<f64>>,
    mean_value: f64,
    seed: u64,
}

impl<'a> HeldTerms<'a> {
    /// Evaluates [`HoldConstants`] and writes every sampled-data constant's method into `p`.
    pub(super) fn new(i: HeldInputs<'a, '_>, p: &mut Provenance) -> Self {
        let hold = hold_constants(
            i.metric,
            i.model,
            i.set,
            i.directions,
            i.along,
            i.constant_b,
            p,
            i.seed,
        );
        p.set("mean_jacobian", i.mean.1);
        for name in ["feedback_rate", "feedback_input_gain", "feedback_self_gain"] {
            p.set(name, Method::Sampled);
        }
        p.set("predictor_hold_base", Method::Derived);
        p.set("predictor_hold_slope", Method::Derived);
        Self {
            hold,
            rates: Vec::new(),
            metric: i.metric,
            model: i.model,
            set: i.set,
            directions: i.directions.cloned(),
            input_norm: i.input_norm,
            // A plan's knot values bound `|(Bu_d)_j|` between knots only for a constant B.
            input_effect: i.input_effect.filter(|_| i.constant_b).map(<[f64]>::to_vec),
            mean_value: i.mean.0,
            seed: i.seed,
        }
    }

    /// The constants at `ρ` (Riemannian distance `distance = √α̲ρ`, feedback bound
    /// `u_feedback`).
    pub(super) fn at(&mut self, rho: f64, distance: f64, u_feedback: f64) -> HeldValues {
        let power = rho.max(1e-3).log2().ceil() as i32;
        let index = match self.rates.iter().position(|(p, _)| *p == power) {
            Some(i) => i,
            None => {
                let pairs = FeedbackRates::draw(
                    self.metric,
                    self.model,
                    self.set,
                    self.directions.as_ref(),
                    self.input_norm,
                    2.0 * 2f64.powi(power),
                    self.seed,
                );
                self.rates.push((power, pairs));
                self.rates.len() - 1
            }
        };
        let feedback = self.rates[index].1.at(distance);
        let (base, slope) = self.hold.predictor_hold_coefficients(
            self.input_effect.as_deref(),
            self.input_norm,
            u_feedback,
            self.mean_value,
        );
        HeldValues {
            theta_b_full: self.hold.theta_b_full,
            b_full_norm: self.hold.b_full_norm,
            pinv_drift_jacobian: self.hold.pinv_drift_jacobian,
            predictor_hold: [base, slope],
            feedback,
        }
    }
}
