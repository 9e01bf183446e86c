//! Certifying an experiment (math.md §6.4): the constants of §6.2 for a world file's system,
//! metric, learned model and controller, then the tube for the prior-only bound (`cl1`) — which
//! fixes `ω` — and, with `ω` and `T_s`/`Γ` unchanged, for each GP batch (`cl1_gp`).
//!
//! `𝕏_ρ ⊆ 𝕏` for every `ρ` (the planner keeps `x_d` in `𝕏` tightened by `ρ`), so the
//! suprema are taken over the system's state bounds `𝕏` (positions over the world's bounds):
//! valid for every `ρ`, at some loss of tightness. The metric-derived suprema (`Δ_ΘB`,
//! `Δ_B†`, `‖B‖`, `‖f̄‖`, the feedback gain of `Δ_{u_fb}`) are sampled, not proven; the GP bounds use the
//! sampled supremum of §3.6. Both are recorded in the certificate's bound forms.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;

use super::constants::TubeConstants;
use super::plan_bounds::PlanBounds;
use crate::ccm::{Metric, sampled_feedback_bound};
use crate::error::{Error, Result};
use crate::gp::{BoundSettings, MultiOutputGp, SupremumMethod, UniformErrorBound};
use crate::learned::LearnedModel;
use crate::numerics::Bounds;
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

/// `Δ_h̃` and `Δ_∂h̃` of a GP on the tube set (its input coordinates), sampled supremum.
pub fn gp_bounds(gp: &MultiOutputGp, set: &Bounds, delta: f64, seed: u64) -> Result<(f64, f64)> {
    let coords = gp.input_coordinates();
    let lo: Vec<f64> = coords.iter().map(|&i| set.lower[i]).collect();
    let hi: Vec<f64> = coords.iter().map(|&i| set.upper[i]).collect();
    let domain = Bounds::from_slices(&lo, &hi)?;
    let bound = UniformErrorBound::new(gp, domain, BoundSettings::with_delta(delta))?;
    let method = if gp.is_empty() {
        SupremumMethod::Prior
    } else {
        SupremumMethod::Sampled {
            samples: 2000,
            seed,
        }
    };
    let r = bound.supremum(&method)?;
    Ok((r.value, r.gradient))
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
    // §4.8: ‖k‖ ≤ d̄·(gain), linear in the distance. The gain is sampled once at unit
    // radius (pairs within ±1 per coordinate) with a 10 % margin, so Δ_{u_fb}(ρ) = gain·ρ is
    // monotone in ρ and the fixed point of `recertify` is well defined.
    let gain = 1.1 * sampled_feedback_bound(metric, model, set, 1.0, 300, seed);
    Ok(move |rho: f64| {
        let u_feedback = gain * rho;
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
