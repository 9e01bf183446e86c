//! Certifying an experiment (math.md §6.4): the constants of §6.2 for a world file's system,
//! metric, learned model and controller, then the tube for the prior-only bound (`cl1`) — which
//! fixes `ω` — and, with `ω` and `T_s`/`Γ` unchanged, for each GP batch (`cl1_gp`).
//!
//! `𝕏_ρ ⊆ 𝕏` for every `ρ` (the planner keeps `x_d` in `𝕏` tightened coordinate by
//! coordinate by the tube's margins), so the suprema are taken over the system's state bounds
//! `𝕏` (positions over the world's bounds): valid for every `ρ`, at some loss of tightness.
//! The metric- and model-derived suprema (`Δ_ΘB`, `Δ_B†`, `‖B‖`, `‖f̄‖`, `L_I`, the feedback
//! gain of `Δ_{u_fb}`) are **sampled**, not proven; the certificate lists them under
//! `sampled_constants`. The GP bounds and the mean's suprema are proven by branch and bound
//! for GPs of at most three inputs ([`gp_bounds`]; [`HBounds::rigorous`]), else sampled.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

use super::constants::TubeConstants;
use super::plan_bounds::PlanBounds;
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
use crate::spec::Experiment;

/// The tube set `𝕏`: the system's state bounds with the positions bounded by the world.
pub fn tube_set(experiment: &Experiment) -> Result<Bounds> {
    let system = &experiment.system;
    let mut b = system.state_bounds();
    let w = experiment.world.bounds();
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// The [`SupremumMethod`] of the GP's bound (`prior`, `branch_and_bound` or `sampled`).
    #[serde(default)]
    pub gp_method: String,
    /// How the mean's suprema were taken: `branch_and_bound` (proven) or `sampled`.
    #[serde(default)]
    pub mean_method: String,
    /// Whether both the GP's supremum and the mean's are proven upper bounds (for `N = 0`
    /// the mean is 0 and the prior method is exact).
    #[serde(default)]
    pub rigorous: bool,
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
/// bound as [`HBounds`] states. The suprema over the box (math.md §3.6) are proven by branch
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
        gp_method: r.method.clone(),
        mean_method: mean.method.to_string(),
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
#[derive(Debug, Clone, Copy, PartialEq)]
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
}

/// The metric- and model-derived suprema over `set` by `samples` seeded samples; `inputs`
/// are the coordinates `I` the uncertainty depends on (the GP's inputs).
///
/// With uncertainty directions `E` (`h = Eη`, `u_a ∈ span E`) every input matrix is taken
/// along them [DER]: `Δ_ΘB = sup‖M^{1/2}BE‖`, `Δ_B† = sup‖EᵀB†‖`, `‖BE‖`, `‖B_I E‖` — the
/// comparison inequality of math.md §6.3 only ever applies `B` to `u_a + h̃ ∈ span E`.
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
    if !system
        .analytic_jacobians()
        .is_some_and(|j| j.input_matrix_is_constant())
    {
        return Err(Error::setting(
            "system",
            format!(
                "certification of `{}` needs a constant B (Δ_Ḃ† = 0)",
                system.name()
            ),
        ));
    }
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
    let q = directions.map_or(m, |e| e.ncols());
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut b_full, mut pinv_full, mut fbar, mut nu) = (
        DMatrix::zeros(n, m),
        DMatrix::zeros(m, n),
        DVector::zeros(n),
        DVector::zeros(m),
    );
    let (mut b, mut pinv) = (DMatrix::zeros(n, q), DMatrix::zeros(q, n));
    let zero = DVector::zeros(m);
    let mut s = ModelSuprema {
        theta_b: 0.0,
        b_pinv: 0.0,
        b_norm: 0.0,
        drift_norm: 0.0,
        input_drift_norm: 0.0,
        input_b_norm: 0.0,
        input_b_dir_norm: 0.0,
        input_drift_lipschitz: 0.0,
    };
    let (mut jac, mut bw, mut nuw): (DMatrix<f64>, DMatrix<f64>, DVector<f64>) = (
        DMatrix::zeros(inputs.len(), n),
        DMatrix::zeros(n, m),
        DVector::zeros(m),
    );
    let mut full_rate: DVector<f64> = DVector::zeros(n);
    for _ in 0..samples.max(1) {
        let mut x = DVector::zeros(n);
        set.sample_into(&mut rng, &mut x);
        let mm = metric.m(&x).ok_or_else(|| {
            Error::setting(
                "metric",
                "W(x) is not positive definite inside the tube set",
            )
        })?;
        model.dynamics(&x, &zero, &mut b_full, &mut nu, &mut fbar);
        system.b_pinv(&x, &mut pinv_full);
        match directions {
            Some(e) => {
                b = &b_full * e;
                pinv = e.transpose() * &pinv_full;
            }
            None => {
                b.copy_from(&b_full);
                pinv.copy_from(&pinv_full);
            }
        }
        let btmb = b.transpose() * &mm * &b;
        s.theta_b = s
            .theta_b
            .max(btmb.symmetric_eigen().eigenvalues.max().max(0.0).sqrt());
        s.b_pinv = s.b_pinv.max(pinv.singular_values().max());
        s.b_norm = s.b_norm.max(b.singular_values().max());
        s.drift_norm = s.drift_norm.max(fbar.norm());
        let norm_of_rows = |m: &DMatrix<f64>| {
            let rows = m.select_rows(inputs);
            if rows.nrows() == 0 {
                0.0
            } else {
                rows.singular_values().max()
            }
        };
        s.input_b_norm = s.input_b_norm.max(norm_of_rows(&b_full));
        s.input_b_dir_norm = s.input_b_dir_norm.max(norm_of_rows(&b));
        let fi = inputs
            .iter()
            .map(|&i| fbar[i] * fbar[i])
            .sum::<f64>()
            .sqrt();
        s.input_drift_norm = s.input_drift_norm.max(fi);
        if !inputs.is_empty() {
            central_jacobian(inputs.len(), &x, &mut jac, |x, out| {
                model.dynamics(x, &zero, &mut bw, &mut nuw, &mut full_rate);
                for (k, &i) in inputs.iter().enumerate() {
                    out[k] = full_rate[i];
                }
            });
            s.input_drift_lipschitz = s.input_drift_lipschitz.max(jac.singular_values().max());
        }
    }
    Ok(s)
}

/// Everything [`TubeConstants`] needs except `ρ`: a closure `ρ ↦ constants` for the design;
/// `inputs` are the coordinates the uncertainty depends on, `directions` its input
/// directions `E` (see [`sampled_model_constants`]).
#[allow(clippy::too_many_arguments)]
pub fn constants_fn<'a>(
    metric: &'a Metric,
    model: &'a LearnedModel,
    set: &'a Bounds,
    inputs: &[usize],
    directions: Option<&DMatrix<f64>>,
    h_bounds: (f64, f64),
    plan: PlanBounds,
    seed: u64,
) -> Result<impl FnMut(f64) -> Result<TubeConstants> + 'a> {
    let s = sampled_model_constants(metric, model, set, inputs, directions, 2000, seed)?;
    // §4.8: ‖k‖ ≤ gain·D with D = √E the Riemannian distance, and inside the tube
    // D ≤ D̄ = √α̲ ρ (every term of §6.3 bounds D; ρ = D̄/√α̲). The gain max ‖k‖/√E is sampled
    // once at unit radius (pairs within ±1 per coordinate) with a 10 % margin, so
    // Δ_{u_fb}(ρ) = gain·√α̲·ρ is monotone in ρ and the fixed point of `recertify` is well
    // defined.
    let gain = 1.1 * sampled_feedback_bound(metric, model, set, 1.0, 300, seed);
    let distance_per_rho = metric.alpha_lower().sqrt();
    Ok(move |rho: f64| {
        let u_feedback = gain * distance_per_rho * rho;
        Ok(TubeConstants {
            alpha_lower: metric.alpha_lower(),
            alpha_upper: metric.alpha_upper(),
            lambda: metric.lambda(),
            theta_b: s.theta_b,
            b_pinv: s.b_pinv,
            b_pinv_rate: 0.0,
            b_norm: s.b_norm,
            drift_norm: s.drift_norm,
            input_drift_norm: s.input_drift_norm,
            input_b_norm: s.input_b_norm,
            input_b_dir_norm: s.input_b_dir_norm,
            h_tilde: h_bounds.0,
            h_tilde_jacobian: h_bounds.1,
            u_d: plan.input_norm,
            u_feedback,
            rho,
            reference_rate: plan.input_rate,
            input_drift_lipschitz: s.input_drift_lipschitz,
        })
    })
}
