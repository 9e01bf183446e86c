//! Certifying an experiment (theory.md §6.4): the constants of §6.2 for a world file's system,
//! metric, learned model and controller, then the tube for the prior-only bound (`cl1`) — which
//! fixes `ω` — and, with `ω` and `T_s`/`Γ` unchanged, for each GP batch (`cl1_gp`).
//!
//! `𝕏_ρ ⊆ 𝕏` for every `ρ` (the planner keeps `x_d` in `𝕏` tightened coordinate by
//! coordinate by the tube's margins), so the suprema are taken over the system's state bounds
//! `𝕏` (positions over the world's bounds): valid for every `ρ`, at some loss of tightness.
//! With `[certificate].suprema = "rigorous"` (the default) every constant that has a proven
//! form takes it ([`constants_fn`], theory.md §14): a declared constant `B` makes `‖B‖`,
//! `‖B†‖`, `‖B_I‖`, `‖B_I E‖` exact; a system with [`crate::DriftBounds`] gets `sup ‖f̄‖`,
//! `sup ‖f̄_I‖` and `L_I` by branch and bound; `Δ_ΘB`, `α̲`, `ᾱ` are proven by branch and bound
//! over the metric's box ([`MetricSuprema`]); the contraction rate `λ` is proven where the
//! drift does not move the metric's coordinates and the Killing condition is exact (the car),
//! and then the feedback bound `Δ_{u_fb}` is derived from the proven strong condition
//! ([`crate::ccm::FeedbackGain`]); the GP bounds and the mean's suprema are proven for GPs of
//! at most three inputs ([`gp_bounds`]; [`HBounds::rigorous`]). What has no proven form keeps
//! a sampled value (seeded samples refined by local ascent; `λ` verified on samples; the
//! feedback gain sampled on 300 pairs × 1.1 — the quadrotor's `λ` and `Δ_{u_fb}`), says so
//! in its provenance and is listed under `sampled_constants`. `suprema = "sampled"` samples
//! every supremum, for comparison. "Proven" is about the constants of the continuous-time
//! argument only; the sampled-data terms are not counted ([`super::UNCOUNTED`]).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

use super::Suprema;
use super::constants::TubeConstants;
use super::hold_constants::{HeldInputs, HeldTerms};
use super::model_bounds::drift_suprema;
use super::plan_bounds::PlanBounds;
use super::provenance::{Method, Provenance};
use crate::ccm::{Metric, sampled_feedback_bound};
use crate::error::{Error, Result};
use crate::gp::{
    BoundSettings, MeanSuprema, MeanSupremumSettings, MultiOutputGp, SupremumMethod,
    UniformErrorBound, mean_suprema as rigorous_mean_suprema, sampled_mean_suprema,
};
use crate::learned::LearnedModel;
use crate::numerics::Bounds;
use crate::numerics::branch_and_bound::SearchSettings;
use crate::numerics::central_jacobian;
use crate::system::ControlAffineSystem;
use crate::world::World;

/// The tube set `𝕏`: the system's state bounds with the positions bounded by the world.
pub fn tube_set(system: &dyn ControlAffineSystem, world: &World) -> Result<Bounds> {
    let mut b = system.state_bounds();
    let w = world.bounds();
    for (k, &i) in system.position_coordinates().iter().enumerate() {
        b.lower[i] = b.lower[i].max(w.min[k]);
        b.upper[i] = b.upper[i].min(w.max[k]);
    }
    if !b.is_compact() {
        return Err(Error::setting(
            "system",
            format!("certification needs compact state bounds, got {b:?}"),
        ));
    }
    Ok(b)
}

/// The bounds `Δ_h̃ = Δ_{h−ν}` and `Δ_∂h̃ = Δ_{∂(h−ν)}` one certificate uses, with how each
/// was obtained.
///
/// The GP's Theorem 3 bound holds with probability `≥ 1 − δ`; a known deterministic prior
/// bound `‖h‖ ≤ B_h`, `‖∂h/∂x‖ ≤ B_∂` holds surely, so on the same event the certificate may
/// take the smaller of the GP's bound and what the prior gives for `h − ν`:
/// `‖h − ν‖ ≤ ‖h‖ + ‖ν‖ ≤ B_h + sup‖ν‖` and `‖∂(h − ν)‖ ≤ B_∂ + sup‖∂ν/∂x‖` (Frobenius, as
/// the GP's Jacobian bound). For `N = 0`, `ν = 0` and the cap is the prior itself.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HBounds {
    /// The GP's own value bound (Theorem 3, supremum by `gp_method`).
    pub gp_value: f64,
    /// The GP's own Jacobian bound.
    pub gp_jacobian: f64,
    /// `sup ‖ν‖` over the GP's input box (by `mean_method`; 0 without data).
    pub mean_sup: f64,
    /// `sup ‖∂ν/∂x‖_F` over the same box (by `mean_method`; 0 without data).
    pub mean_jacobian_sup: f64,
    /// The prior bound `(B_h, B_∂)`, if the world gives one.
    pub prior: Option<(f64, f64)>,
    /// `Δ_h̃ = min(gp_value, B_h + sup‖ν‖)`.
    pub value: f64,
    /// `Δ_∂h̃ = min(gp_jacobian, B_∂ + sup‖∂ν‖)`.
    pub jacobian: f64,
    /// Which of the two gave `value`.
    pub value_source: BoundSource,
    /// Which gave `jacobian`.
    pub jacobian_source: BoundSource,
    /// How the GP's own suprema were taken (`prior`, `branch_and_bound` or `sampled`).
    pub gp_method: Method,
    /// How the mean's suprema were taken (`analytic` zeros without data,
    /// `branch_and_bound`, or `sampled`).
    pub mean_method: Method,
    /// Whether both the GP's supremum and the mean's are proven upper bounds.
    pub rigorous: bool,
}

impl HBounds {
    /// The method behind a bound from `source`: the GP's supremum method, or (prior plus mean)
    /// the mean's method — the prior bound itself is given.
    pub fn method(&self, source: BoundSource) -> Method {
        match source {
            BoundSource::Gp => self.gp_method,
            BoundSource::PriorPlusMean => {
                if self.mean_sup == 0.0 && self.mean_jacobian_sup == 0.0 {
                    Method::Given
                } else if self.mean_method.rigorous() {
                    Method::Derived
                } else {
                    self.mean_method
                }
            }
        }
    }
}

/// Which bound a capped `Δ` came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundSource {
    /// The GP's Theorem 3 bound.
    Gp,
    /// The prior bound plus the supremum of the mean (the prior itself for `N = 0`).
    PriorPlusMean,
}

/// Samples of the GP mean's supremum when it cannot be proven (same count as the GP bound's
/// sampled supremum).
const MEAN_SAMPLES: usize = 2000;

/// Input dimensions up to which the suprema are proven by branch and bound.
const BRANCH_AND_BOUND_MAX_DIM: usize = 3;

/// Tolerance and cell budget of every branch-and-bound search of [`gp_bounds`].
const SEARCH: SearchSettings = SearchSettings {
    rel_tol: 0.01,
    abs_tol: 1e-12,
    max_cells: 200_000,
};

/// The mean's searches: 0.1 % (a cell costs `O(Nd)`, against `O(N²d)` for the GP's std;
/// with the squared exponential's second-order bounds a 2-D search takes a few thousand
/// cells), at most 50 000 cells (a kernel without a third-order constant has only a
/// first-order Jacobian bound; an unconverged search is still an upper bound).
const MEAN_SEARCH: SearchSettings = SearchSettings {
    rel_tol: 1e-3,
    abs_tol: 1e-12,
    max_cells: 50_000,
};

/// `Δ_h̃` and `Δ_∂h̃` of a GP on the tube set (its input coordinates), capped by the prior
/// bound as [`HBounds`] states. The suprema over the box (theory.md §3.6) are proven by branch
/// and bound (1 % tolerance, 200 000 cells per search) for a GP with data and at most three
/// inputs, the prior std for `N = 0`, and sampled (2000 samples) otherwise; the mean's
/// suprema likewise, to 0.1 % (`MEAN_SEARCH`, [`crate::gp::mean_suprema`]; sampled when the
/// dimension is larger or the kernel gives no finite constants).
pub fn gp_bounds(
    gp: &MultiOutputGp,
    set: &Bounds,
    prior: Option<(f64, f64)>,
    delta: f64,
    seed: u64,
) -> Result<HBounds> {
    let coords = gp.input_coordinates();
    let lo: Vec<f64> = coords.iter().map(|&i| set.lower[i]).collect();
    let hi: Vec<f64> = coords.iter().map(|&i| set.upper[i]).collect();
    let domain = Bounds::from_slices(&lo, &hi)?;
    let bound = UniformErrorBound::new(gp, domain.clone(), BoundSettings::with_delta(delta))?;
    let provable = domain.dim() <= BRANCH_AND_BOUND_MAX_DIM;
    let method = if gp.is_empty() {
        SupremumMethod::Prior
    } else if provable {
        SupremumMethod::BranchAndBound {
            rel_tol: SEARCH.rel_tol,
            max_cells: SEARCH.max_cells,
        }
    } else {
        SupremumMethod::Sampled {
            samples: 2000,
            seed,
        }
    };
    let r = bound.supremum(&method)?;
    let mean = mean_suprema(gp, &domain, provable, seed)?;
    let pick = |gp_b: f64, cap: Option<f64>| match cap {
        Some(c) if c < gp_b => (c, BoundSource::PriorPlusMean),
        _ => (gp_b, BoundSource::Gp),
    };
    let (value, value_source) = pick(r.value, prior.map(|p| p.0 + mean.value));
    let (jacobian, jacobian_source) = pick(r.gradient, prior.map(|p| p.1 + mean.jacobian));
    Ok(HBounds {
        gp_value: r.value,
        gp_jacobian: r.gradient,
        mean_sup: mean.value,
        mean_jacobian_sup: mean.jacobian,
        prior,
        value,
        jacobian,
        value_source,
        jacobian_source,
        gp_method: match method {
            SupremumMethod::Prior => Method::Prior,
            SupremumMethod::BranchAndBound { .. } => Method::BranchAndBound,
            SupremumMethod::Grid { .. } => Method::LipschitzGrid,
            SupremumMethod::Sampled { .. } => Method::Sampled,
        },
        mean_method: if gp.is_empty() {
            Method::Analytic
        } else if mean.rigorous {
            Method::BranchAndBound
        } else {
            Method::Sampled
        },
        rigorous: r.rigorous && mean.rigorous,
    })
}

/// `sup ‖ν‖` and `sup ‖∂ν/∂x‖_F` over `domain` (the GP's input coordinates): by branch and
/// bound when `provable` (proven, [`crate::gp::mean_suprema`]), else — or when the kernel
/// gives no finite constants — by seeded uniform samples and the box's corners
/// ([`sampled_mean_suprema`], `MEAN_SAMPLES` samples). Without data `ν = 0`, every constant
/// is 0 and the search ends, exact, at its first cell (in any dimension).
fn mean_suprema(
    gp: &MultiOutputGp,
    domain: &Bounds,
    provable: bool,
    seed: u64,
) -> Result<MeanSuprema> {
    if provable || gp.is_empty() {
        let settings = MeanSupremumSettings {
            search: MEAN_SEARCH,
            fallback_samples: MEAN_SAMPLES,
            seed,
        };
        rigorous_mean_suprema(gp, domain, &settings)
    } else {
        sampled_mean_suprema(gp, domain, MEAN_SAMPLES, seed)
    }
}

/// The metric- and model-derived suprema over a set (sampled).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSuprema {
    /// `Δ_ΘB = sup ‖M^{1/2}B‖`.
    pub theta_b: f64,
    /// `Δ_B† = sup ‖B†‖`.
    pub b_pinv: f64,
    /// `sup ‖B‖`.
    pub b_norm: f64,
    /// `sup ‖f̄‖`.
    pub drift_norm: f64,
    /// `sup ‖f̄_I‖` over the coordinates `I` the uncertainty depends on.
    pub input_drift_norm: f64,
    /// `sup ‖B_I‖`.
    pub input_b_norm: f64,
    /// `sup ‖B_I E‖`.
    pub input_b_dir_norm: f64,
    /// `L_I = sup ‖∂f̄_I/∂x‖` (central differences).
    pub input_drift_lipschitz: f64,
    /// `sup ‖Eᵀ ∂_{f̄} B†‖` for a state-dependent `B` (theory.md §6.7), 0 for a constant
    /// one: the pseudo-inverse's rate along the learned drift.
    pub b_pinv_rate: f64,
    /// Per input channel j, `sup ‖Eᵀ ∂_{b_j} B†‖` (`b_j` the column j of `B`): the rate per
    /// unit of `u_j + h̃_j`, zero unless `B` depends on a coordinate it actuates. `Δ_Ḃ†` is
    /// `b_pinv_rate + Σ_j w̄_j b_pinv_input_rates[j]` with `w̄_j` the bound of `|u_j + h̃_j|`
    /// ([`pinv_rate_bound`]).
    pub b_pinv_input_rates: Vec<f64>,
    /// Whether `B` is constant, and on what evidence.
    pub constancy: crate::input_matrix::Constancy,
}

/// The metric- and model-derived suprema over `set` by `samples` seeded samples, each then
/// refined by a compass search (local ascent) from its best sample; `inputs` are the
/// coordinates `I` the uncertainty depends on (the GP's inputs). Not rigorous: a maximum found
/// is only a lower bound of the supremum.
///
/// With uncertainty directions `E` (`h = Eη`, `u_a ∈ span E`) every input matrix is taken
/// along them (derived): `Δ_ΘB = sup‖M^{1/2}BE‖`, `Δ_B† = sup‖EᵀB†‖`, `‖BE‖`, `‖B_I E‖` — the
/// comparison inequality of theory.md §6.3 only ever applies `B` to `u_a + h̃ ∈ span E`.
pub fn sampled_model_constants(
    metric: &Metric,
    model: &LearnedModel,
    set: &Bounds,
    inputs: &[usize],
    directions: Option<&DMatrix<f64>>,
    samples: usize,
    seed: u64,
) -> Result<ModelSuprema> {
    let system = model.system();
    let constancy = crate::input_matrix::input_matrix_constancy(system.as_ref(), set);
    let (n, m) = (system.state_dim(), system.input_dim());
    if let Some(&i) = inputs.iter().find(|&&i| i >= n) {
        return Err(Error::Dimension {
            what: format!("uncertainty input coordinate {i}"),
            expected: n,
            got: i + 1,
        });
    }
    if let Some(e) = directions
        && e.nrows() != m
    {
        return Err(Error::Dimension {
            what: "uncertainty directions (rows = inputs)".into(),
            expected: m,
            got: e.nrows(),
        });
    }
    let mut eval = ModelEval::new(metric, model, inputs, directions);
    eval.state_dependent_b = !constancy.is_constant();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut best = [0.0f64; QUANTITIES];
    let mut argmax: Vec<DVector<f64>> = vec![DVector::zeros(n); QUANTITIES];
    let mut channel_best = vec![0.0f64; m];
    let mut channel_argmax: Vec<DVector<f64>> = vec![DVector::zeros(n); m];
    let mut x = DVector::zeros(n);
    for sample in 0..samples.max(1) {
        set.sample_into(&mut rng, &mut x);
        let v = eval.at(&x)?;
        if sample == 0 {
            // Every ascent starts inside the set, also for a quantity that is zero throughout.
            argmax.iter_mut().for_each(|a| a.copy_from(&x));
            channel_argmax.iter_mut().for_each(|a| a.copy_from(&x));
        }
        for k in 0..QUANTITIES {
            if v[k] > best[k] {
                best[k] = v[k];
                argmax[k].copy_from(&x);
            }
        }
        for j in 0..m {
            if eval.channel_rates[j] > channel_best[j] {
                channel_best[j] = eval.channel_rates[j];
                channel_argmax[j].copy_from(&x);
            }
        }
    }
    // Local ascent on the quantities that vary with the state.
    for k in [THETA_B, DRIFT, INPUT_DRIFT, LIPSCHITZ, B_PINV_RATE] {
        best[k] = best[k].max(compass_ascent(set, &argmax[k], |x| {
            eval.at(x).map(|v| v[k]).unwrap_or(0.0)
        }));
    }
    refine_channel_rates(&mut eval, set, &channel_argmax, &mut channel_best);
    Ok(ModelSuprema {
        theta_b: best[THETA_B],
        b_pinv: best[B_PINV],
        b_norm: best[B_NORM],
        drift_norm: best[DRIFT],
        input_drift_norm: best[INPUT_DRIFT],
        input_b_norm: best[INPUT_B],
        input_b_dir_norm: best[INPUT_B_DIR],
        input_drift_lipschitz: best[LIPSCHITZ],
        b_pinv_rate: best[B_PINV_RATE],
        b_pinv_input_rates: channel_best,
        constancy,
    })
}

/// The compass ascent of every non-zero per-channel rate `‖Eᵀ ∂_{b_j}B†‖` from its best sample.
fn refine_channel_rates(
    eval: &mut ModelEval<'_>,
    set: &Bounds,
    argmax: &[DVector<f64>],
    best: &mut [f64],
) {
    for j in 0..best.len() {
        if best[j] > 0.0 {
            let refined = compass_ascent(set, &argmax[j], |x| {
                eval.at(x).map(|_| eval.channel_rates[j]).unwrap_or(0.0)
            });
            best[j] = best[j].max(refined);
        }
    }
}

/// `Δ_Ḃ† = sup ‖Eᵀ ∂_{f̄}B†‖ + Σ_j w̄_j sup ‖Eᵀ ∂_{b_j}B†‖` (theory.md §6.7): along the true
/// motion `ẋ = f̄ + B(u + h̃)`, with every applied `u_j` in the actuator box and `‖h̃‖ ≤ Δ_h̃`,
/// `|u_j + h̃_j| ≤ w̄_j = max(|u_min,j|, |u_max,j|) + Δ_h̃`. A channel whose rate is not zero
/// needs a finite actuator range.
pub fn pinv_rate_bound(s: &ModelSuprema, inputs: &Bounds, h_tilde: f64) -> Result<f64> {
    let mut rate = s.b_pinv_rate;
    for (j, &r) in s.b_pinv_input_rates.iter().enumerate() {
        if r == 0.0 {
            continue;
        }
        let w = inputs.lower[j].abs().max(inputs.upper[j].abs()) + h_tilde;
        if !w.is_finite() {
            return Err(Error::setting(
                "system",
                format!(
                    "B depends on a coordinate that input u_{j} actuates, so Δ_Ḃ† needs a bound \
                     of |u_{j}| (theory.md §6.7): give u_{j} finite input bounds"
                ),
            ));
        }
        rate += w * r;
    }
    Ok(rate)
}

const QUANTITIES: usize = 9;
const THETA_B: usize = 0;
const B_PINV: usize = 1;
const B_NORM: usize = 2;
const DRIFT: usize = 3;
const INPUT_DRIFT: usize = 4;
const INPUT_B: usize = 5;
const INPUT_B_DIR: usize = 6;
const LIPSCHITZ: usize = 7;
const B_PINV_RATE: usize = 8;

/// The nine quantities of [`ModelSuprema`] at one state, with their buffers.
struct ModelEval<'a> {
    metric: &'a Metric,
    model: &'a LearnedModel,
    inputs: &'a [usize],
    directions: Option<&'a DMatrix<f64>>,
    b_full: DMatrix<f64>,
    pinv_full: DMatrix<f64>,
    fbar: DVector<f64>,
    nu: DVector<f64>,
    zero: DVector<f64>,
    jac: DMatrix<f64>,
    bw: DMatrix<f64>,
    nuw: DVector<f64>,
    rate: DVector<f64>,
    /// Whether to evaluate the pseudo-inverse's rates (theory.md §6.7).
    state_dependent_b: bool,
    db: DMatrix<f64>,
    /// `‖Eᵀ ∂_{b_j}B†(x)‖` per channel at the last state.
    channel_rates: Vec<f64>,
    column: DVector<f64>,
}

impl<'a> ModelEval<'a> {
    fn new(
        metric: &'a Metric,
        model: &'a LearnedModel,
        inputs: &'a [usize],
        directions: Option<&'a DMatrix<f64>>,
    ) -> Self {
        let (n, m) = (model.system().state_dim(), model.system().input_dim());
        Self {
            metric,
            model,
            inputs,
            directions,
            b_full: DMatrix::zeros(n, m),
            pinv_full: DMatrix::zeros(m, n),
            fbar: DVector::zeros(n),
            nu: DVector::zeros(m),
            zero: DVector::zeros(m),
            jac: DMatrix::zeros(inputs.len(), n),
            bw: DMatrix::zeros(n, m),
            nuw: DVector::zeros(m),
            rate: DVector::zeros(n),
            state_dependent_b: false,
            db: DMatrix::zeros(n, m),
            channel_rates: vec![0.0; m],
            column: DVector::zeros(n),
        }
    }

    fn at(&mut self, x: &DVector<f64>) -> Result<[f64; QUANTITIES]> {
        let mm = self.metric.m(x).ok_or_else(|| {
            Error::setting(
                "metric",
                "W(x) is not positive definite inside the tube set",
            )
        })?;
        self.model.dynamics(
            x,
            &self.zero,
            &mut self.b_full,
            &mut self.nu,
            &mut self.fbar,
        );
        self.model.system().b_pinv(x, &mut self.pinv_full);
        let (b, pinv) = match self.directions {
            Some(e) => (&self.b_full * e, e.transpose() * &self.pinv_full),
            None => (self.b_full.clone(), self.pinv_full.clone()),
        };
        let btmb = b.transpose() * &mm * &b;
        let rows_norm = |m: &DMatrix<f64>, inputs: &[usize]| {
            let rows = m.select_rows(inputs);
            if rows.nrows() == 0 {
                0.0
            } else {
                rows.singular_values().max()
            }
        };
        let mut v = [0.0; QUANTITIES];
        v[THETA_B] = btmb.symmetric_eigen().eigenvalues.max().max(0.0).sqrt();
        v[B_PINV] = pinv.singular_values().max();
        v[B_NORM] = b.singular_values().max();
        v[DRIFT] = self.fbar.norm();
        v[INPUT_DRIFT] = self
            .inputs
            .iter()
            .map(|&i| self.fbar[i] * self.fbar[i])
            .sum::<f64>()
            .sqrt();
        v[INPUT_B] = rows_norm(&self.b_full, self.inputs);
        v[INPUT_B_DIR] = rows_norm(&b, self.inputs);
        if !self.inputs.is_empty() {
            let (model, zero, inputs) = (self.model, &self.zero, self.inputs);
            let (bw, nuw, rate) = (&mut self.bw, &mut self.nuw, &mut self.rate);
            central_jacobian(inputs.len(), x, &mut self.jac, |x, out| {
                model.dynamics(x, zero, bw, nuw, rate);
                for (k, &i) in inputs.iter().enumerate() {
                    out[k] = rate[i];
                }
            });
            v[LIPSCHITZ] = self.jac.singular_values().max();
        }
        if self.state_dependent_b {
            v[B_PINV_RATE] = self.pinv_rate(x)?;
        }
        Ok(v)
    }
}

impl ModelEval<'_> {
    /// `‖Eᵀ ∂_{f̄} B†(x)‖`, the pseudo-inverse's rate along the learned drift, and into
    /// `channel_rates` `‖Eᵀ ∂_{b_j}B†(x)‖` per input channel (theory.md §6.7; exact zeros
    /// when `B` depends only on coordinates it does not actuate).
    fn pinv_rate(&mut self, x: &DVector<f64>) -> Result<f64> {
        let system = self.model.system();
        let along = |v: &DVector<f64>, db: &mut DMatrix<f64>| -> Result<f64> {
            let d = super::pinv_rate::pinv_derivative_along(system.as_ref(), x, v, db);
            let d = match self.directions {
                Some(e) => e.transpose() * d,
                None => d,
            };
            if d.iter().all(|v| v.is_finite()) {
                Ok(d.singular_values().max())
            } else {
                Err(Error::setting(
                    "system",
                    format!(
                        "`{}`: the rate of B† is not finite at x = {:?} (does B lose column \
                         rank there?)",
                        system.name(),
                        x.as_slice()
                    ),
                ))
            }
        };
        let tol = 1e-9 * (1.0 + self.b_full.amax());
        let actuated = super::pinv_rate::actuated_dependencies(system.as_ref(), x, tol);
        for j in 0..self.channel_rates.len() {
            self.channel_rates[j] = if actuated.is_empty() {
                0.0
            } else {
                self.column.copy_from(&self.b_full.column(j));
                along(&self.column, &mut self.db)?
            };
        }
        along(&self.fbar, &mut self.db)
    }
}

/// A compass search for a local maximum of `f` in `set` from `x0`: steps of 5 % of each
/// finite side, halved when no coordinate move improves, down to 10⁻⁴ of the side.
fn compass_ascent(set: &Bounds, x0: &DVector<f64>, mut f: impl FnMut(&DVector<f64>) -> f64) -> f64 {
    let n = x0.len();
    let side: Vec<f64> = (0..n)
        .map(|i| {
            let w = set.upper[i] - set.lower[i];
            if w.is_finite() { w } else { 0.0 }
        })
        .collect();
    let mut x = x0.clone();
    let mut best = f(&x);
    let mut scale = 0.05;
    while scale > 1e-4 {
        let mut improved = false;
        for i in (0..n).filter(|&i| side[i] > 0.0) {
            for sign in [-1.0, 1.0] {
                let old = x[i];
                x[i] = (old + sign * scale * side[i]).clamp(set.lower[i], set.upper[i]);
                let v = f(&x);
                if v > best {
                    best = v;
                    improved = true;
                } else {
                    x[i] = old;
                }
            }
        }
        if !improved {
            scale *= 0.5;
        }
    }
    best
}

/// The metric's proven quantities for a certificate (rigorous suprema only).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MetricSuprema {
    /// Whether the metric's stored `α̲`, `ᾱ` are proven by branch and bound.
    pub alpha_proven: bool,
    /// A proven `Δ_ΘB = sup ‖M^{1/2}BE‖` (constant `B`), if computed.
    pub theta_b: Option<f64>,
    /// Whether the contraction condition C1 at the metric's `λ` is proven on the tube set
    /// (Killing condition exact in the coefficients; see [`crate::ccm::rigorous_c1`]).
    pub lambda_proven: bool,
    /// The constants of the proven feedback bound, when the contraction is proven and the
    /// strong condition too ([`crate::ccm::rigorous_feedback_gain`]).
    pub feedback: Option<crate::ccm::FeedbackGain>,
}

impl MetricSuprema {
    /// Proves what it can of `metric` for a constant `B` of `model` along `directions`;
    /// nothing (all `None`/false) with `suprema = Sampled`.
    pub fn of(
        metric: &Metric,
        model: &LearnedModel,
        set: &Bounds,
        directions: Option<&DMatrix<f64>>,
        suprema: Suprema,
    ) -> Result<Self> {
        if suprema == Suprema::Sampled {
            return Ok(Self::default());
        }
        let system = model.system();
        let alpha_proven = crate::ccm::rigorous_w_check(metric)
            .map(|c| c.verified())
            .unwrap_or(false);
        let constant_b = system
            .analytic_jacobians()
            .is_some_and(|j| j.input_matrix_is_constant());
        let theta_b = if constant_b {
            let n = system.state_dim();
            let mut b = DMatrix::zeros(n, system.input_dim());
            system.b(&DVector::zeros(n), &mut b);
            let be = directions.map_or_else(|| b.clone(), |e| &b * e);
            crate::ccm::sup_m_quadratic(metric, &be)
                .ok()
                .map(|r| r.value.max(0.0).sqrt())
        } else {
            None
        };
        let lambda_proven = constant_b
            && killing_exact(metric, system.as_ref())
            && crate::ccm::rigorous_c1(metric, system.as_ref(), set)?.is_some_and(|r| r.proven());
        let feedback = if lambda_proven {
            crate::ccm::rigorous_feedback_gain(metric, system.as_ref(), set)?
        } else {
            None
        };
        Ok(Self {
            alpha_proven,
            theta_b,
            lambda_proven,
            feedback,
        })
    }
}

/// The Killing condition for a constant `B`, `B⊥ᵀ (∂_{b_j}W) B⊥ = 0`: with
/// `W = Σ_k φ_k W_k` it holds exactly when `B⊥ᵀ W_k B⊥ = 0` for every basis function that
/// varies along an input column `b_j` (checked on the coefficients, to 10⁻¹² of their size).
fn killing_exact(metric: &Metric, system: &dyn crate::system::ControlAffineSystem) -> bool {
    let (n, m) = (system.state_dim(), system.input_dim());
    let zero = DVector::zeros(n);
    let mut b = DMatrix::zeros(n, m);
    system.b(&zero, &mut b);
    let mut b_perp = DMatrix::zeros(n, n - m);
    system.b_perp(&zero, &mut b_perp);
    // The coordinates an input moves: rows of B with a non-zero entry.
    let moved: Vec<usize> = (0..n).filter(|&i| b.row(i).amax() > 0.0).collect();
    let coords = metric.coordinates();
    let basis = metric.basis();
    let scale = metric
        .coefficients()
        .iter()
        .map(|w| w.amax())
        .fold(0.0, f64::max);
    // Every function that varies along a moved coordinate must leave B⊥ᵀWB⊥ untouched.
    metric.coefficients().iter().enumerate().all(|(k, w)| {
        let varies = coords
            .iter()
            .enumerate()
            .any(|(j, i)| moved.contains(i) && basis.depends_on(k, j));
        !varies || (b_perp.transpose() * w * &b_perp).amax() <= 1e-12 * scale
    })
}

/// Everything [`TubeConstants`] needs except `ρ`: a closure `ρ ↦ constants` for the design;
/// `inputs` are the coordinates the uncertainty depends on, `directions` its input
/// directions `E` (see [`sampled_model_constants`]), `h` the GP bounds of the model's mean.
///
/// With `suprema = Rigorous`, every constant that has a proven form takes it, and the
/// provenance says which did:
/// * a constant `B` makes `‖B‖`, `‖B†‖`, `‖B_I‖`, `‖B_I E‖` exact (`analytic`);
/// * a system with [`crate::DriftBounds`] gets `sup ‖f̄‖`, `sup ‖f̄_I‖` and `L_I` by branch and
///   bound plus the mean's suprema (`model_bounds`);
/// * the plan rate `Δ_{ẋ_d}` covers the whole plan, not only its knots:
///   `+ L_I·max_step/2`;
/// * a metric whose contraction is proven gets the feedback bound of
///   [`crate::ccm::FeedbackGain`] (`Δ_{u_fb}` from a proven strong condition);
/// * the rest keeps its sampled value and says so.
// Long: one literal names every constant of `TubeConstants` beside its source, in the
// struct's order; split, the provenance of each field would be read in another function.
#[allow(clippy::too_many_arguments)]
pub fn constants_fn<'a>(
    metric: &'a Metric,
    model: &'a LearnedModel,
    set: &'a Bounds,
    inputs: &[usize],
    directions: Option<&DMatrix<f64>>,
    h: &HBounds,
    plan: PlanBounds,
    suprema: Suprema,
    proven: MetricSuprema,
    seed: u64,
) -> Result<impl FnMut(f64) -> Result<TubeConstants> + use<'a>> {
    let mut s = sampled_model_constants(metric, model, set, inputs, directions, 2000, seed)?;
    let mut p = Provenance::default();
    let constant_b = s.constancy.is_constant();
    input_matrix_provenance(&mut p, &s);
    // Sampled, then refined by local ascent (see `sampled_model_constants`).
    for name in [
        "theta_b",
        "drift_norm",
        "input_drift_norm",
        "input_drift_lipschitz",
    ] {
        p.set(name, Method::SampledLocalAscent);
    }
    // The mean's suprema: exact zeros for the nominal model.
    let mean = if model.mean().is_none() {
        MeanBounds {
            value: 0.0,
            jacobian: 0.0,
            method: Method::Analytic,
        }
    } else {
        MeanBounds {
            value: h.mean_sup,
            jacobian: h.mean_jacobian_sup,
            method: h.mean_method,
        }
    };
    if suprema == Suprema::Rigorous && s.constancy.is_declared() {
        bound_drift_rigorously(&mut s, &mut p, model, set, inputs, &mean)?;
    }
    let alpha = metric_provenance(&mut p, &mut s, &proven);
    given_provenance(&mut p, h);
    let reference_rate = reference_rate(&mut p, suprema, &plan, &s, constant_b);
    let gain = feedback_gain(&mut p, metric, model, set, &proven, &mean, alpha, seed);
    let rigorous_gain = proven.feedback;
    let (mean_sup, mean_jac_sup) = (mean.value, mean.jacobian);
    let distance_per_rho = metric.alpha_lower().sqrt();
    let (h_value, h_jacobian) = (h.value, h.jacobian);
    let input_norm = plan.input_norm;
    let b_pinv_rate = pinv_rate_bound(&s, &model.system().input_bounds(), h_value)?;
    // The sampled-data terms' constants (theory.md §6.8).
    let mut held = HeldTerms::new(
        HeldInputs {
            metric,
            model,
            set,
            directions,
            along: (s.theta_b, s.b_norm),
            constant_b,
            input_norm,
            input_effect: plan.input_effect.as_deref(),
            mean: (mean_sup, mean.method),
            seed,
        },
        &mut p,
    );
    Ok(move |rho: f64| {
        let distance = distance_per_rho * rho;
        let u_feedback = rigorous_gain.map_or(gain * distance, |g| {
            g.bound(distance, input_norm, mean_sup, mean_jac_sup)
        });
        let h = held.at(rho, distance, u_feedback);
        Ok(TubeConstants {
            alpha_lower: metric.alpha_lower(),
            alpha_upper: metric.alpha_upper(),
            lambda: metric.lambda(),
            theta_b: s.theta_b,
            b_pinv: s.b_pinv,
            b_pinv_rate,
            b_norm: s.b_norm,
            drift_norm: s.drift_norm,
            input_drift_norm: s.input_drift_norm,
            input_b_norm: s.input_b_norm,
            input_b_dir_norm: s.input_b_dir_norm,
            h_tilde: h_value,
            h_tilde_jacobian: h_jacobian,
            u_d: plan.input_norm,
            u_feedback,
            rho,
            reference_rate,
            input_drift_lipschitz: s.input_drift_lipschitz,
            theta_b_full: h.theta_b_full,
            b_full_norm: h.b_full_norm,
            mean_jacobian: mean_jac_sup,
            pinv_drift_jacobian: h.pinv_drift_jacobian,
            predictor_hold_base: h.predictor_hold[0],
            predictor_hold_slope: h.predictor_hold[1],
            feedback_rate: h.feedback[0],
            feedback_input_gain: h.feedback[1],
            feedback_self_gain: h.feedback[2],
            provenance: p.clone(),
        })
    })
}

/// `sup ‖μ‖` and `sup ‖∂μ/∂x‖` of the model's mean over the tube set, and how they were
/// obtained (exact zeros for the nominal model).
struct MeanBounds {
    value: f64,
    jacobian: f64,
    method: Method,
}

/// The provenance of the input-matrix constants: a declared constant `B` makes one
/// evaluation exact; constant on samples, or state-dependent: the sampled maxima (theory.md
/// §1.6, §6.7); `Δ_Ḃ†` of a state-dependent `B` is refined by local ascent.
fn input_matrix_provenance(p: &mut Provenance, s: &ModelSuprema) {
    let b_method = if s.constancy.is_declared() {
        Method::Analytic
    } else {
        Method::Sampled
    };
    for name in ["b_pinv", "b_norm", "input_b_norm", "input_b_dir_norm"] {
        p.set(name, b_method);
    }
    p.set(
        "b_pinv_rate",
        if s.constancy.is_constant() {
            b_method
        } else {
            Method::SampledLocalAscent
        },
    );
}

/// With [`crate::DriftBounds`]: `sup ‖f̄‖`, `sup ‖f̄_I‖` and `L_I` by branch and bound plus
/// the mean's suprema, `f̄ = f + Bμ` (a search that ran out of cells still returns an upper
/// bound, looser). Without, the sampled values stay.
fn bound_drift_rigorously(
    s: &mut ModelSuprema,
    p: &mut Provenance,
    model: &LearnedModel,
    set: &Bounds,
    inputs: &[usize],
    mean: &MeanBounds,
) -> Result<()> {
    let Some(d) = drift_suprema(model.system().as_ref(), set, inputs)? else {
        return Ok(());
    };
    s.drift_norm = d.drift_norm + s.b_norm * mean.value;
    s.input_drift_norm = d.input_drift_norm + s.input_b_dir_norm * mean.value;
    s.input_drift_lipschitz = d.input_drift_jacobian + s.input_b_dir_norm * mean.jacobian;
    for name in ["drift_norm", "input_drift_norm", "input_drift_lipschitz"] {
        p.derive(name, &[Method::BranchAndBound, mean.method]);
    }
    Ok(())
}

/// The metric's constants: `α̲, ᾱ` proven or sampled, `Θ_B` proven where the search ran,
/// `λ` proven or verified on samples. Returns the method of `α̲, ᾱ`.
fn metric_provenance(p: &mut Provenance, s: &mut ModelSuprema, proven: &MetricSuprema) -> Method {
    let alpha = if proven.alpha_proven {
        Method::BranchAndBound
    } else {
        Method::Sampled
    };
    p.set("alpha_lower", alpha);
    p.set("alpha_upper", alpha);
    if let Some(theta_b) = proven.theta_b {
        s.theta_b = theta_b;
        p.set("theta_b", Method::BranchAndBound);
    }
    p.set(
        "lambda",
        if proven.lambda_proven {
            Method::BranchAndBound
        } else {
            Method::SampledVerification
        },
    );
    alpha
}

/// `Δ_{ẋ_d}` at the knots, widened to the whole plan interval by interval when rigorous:
/// `max_k (r_k + L_I·s_k/2)` ([`PlanBounds::rate_bound`]). The plan-rate form of `Δ_ẋ`
/// needs a constant `B` (theory.md §6.2); without, only the general form is used (`None`).
fn reference_rate(
    p: &mut Provenance,
    suprema: Suprema,
    plan: &PlanBounds,
    s: &ModelSuprema,
    constant_b: bool,
) -> Option<f64> {
    let plan_rate = plan.input_rate.filter(|_| constant_b);
    match (
        suprema,
        plan_rate,
        plan.rate_bound(s.input_drift_lipschitz)
            .filter(|_| constant_b),
    ) {
        (Suprema::Rigorous, Some(_), Some(bound)) => {
            p.derive(
                "reference_rate",
                &[Method::Plan, p.get("input_drift_lipschitz")],
            );
            Some(bound)
        }
        (_, Some(r), _) => {
            p.set("reference_rate", Method::PlanKnots);
            Some(r)
        }
        (_, None, _) => None,
    }
}

/// The provenance of the constants that are given rather than bounded: the GP's `h̃` and
/// `h̃'` (as [`HBounds`] obtained them), the plan's `u_d`, the design's `ρ`, and the sampled
/// feedback bound until [`feedback_gain`] proves it.
fn given_provenance(p: &mut Provenance, h: &HBounds) {
    p.set("h_tilde", h.method(h.value_source));
    p.set("h_tilde_jacobian", h.method(h.jacobian_source));
    p.set("u_d", Method::Plan);
    p.set("rho", Method::Given);
    p.set("u_feedback", Method::Sampled);
}

/// The sampled gain of `Δ_{u_fb}(ρ)` (0 when the proven bound replaces it).
///
/// §4.8: ‖k‖ ≤ gain·D with D = √E the Riemannian distance, and inside the tube
/// D ≤ D̄ = √α̲ ρ (every term of §6.3 bounds D; ρ = D̄/√α̲). The gain max ‖k‖/√E is sampled
/// once at unit radius (pairs within ±1 per coordinate) with a 10 % margin, so
/// Δ_{u_fb}(ρ) = gain·√α̲·ρ is monotone in ρ and the fixed point of `recertify` is well
/// defined.
///
/// With rigorous suprema and a metric whose contraction is proven (constant `B`, Killing
/// condition exact), the bound of [`crate::ccm::FeedbackGain`] replaces the sample: the
/// differential feedback it integrates meets the contraction condition pointwise, so
/// the law's minimum-norm `k` is no larger (theory.md §4.8, "Feedback bound, proven"). The
/// bound also rests on α̲ and ᾱ (c_ν, √α̲ρ and κ's metric units), so it is rigorous only
/// when they are.
#[allow(clippy::too_many_arguments)]
fn feedback_gain(
    p: &mut Provenance,
    metric: &Metric,
    model: &LearnedModel,
    set: &Bounds,
    proven: &MetricSuprema,
    mean: &MeanBounds,
    alpha: Method,
    seed: u64,
) -> f64 {
    if proven.feedback.is_some() {
        p.derive(
            "u_feedback",
            &[Method::BranchAndBound, mean.method, Method::Plan, alpha],
        );
        0.0
    } else {
        1.1 * sampled_feedback_bound(metric, model, set, 1.0, 300, seed)
    }
}
