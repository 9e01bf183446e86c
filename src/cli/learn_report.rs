//! What `cl1 learn` prints and writes about its GPs (H.json, B.json), and the checks that no
//! number it reports is NaN or infinite (issue 15: such a run is a failure, exit 1, naming
//! what became non-finite and where — never a success with `NaN`/`null` in the files).

use cl1::gp::{BoundReport, FitReport, FitStart, GpOutput};
use cl1::{Error, Result};
use serde_json::{Value, json};

/// `v` when finite; otherwise the error naming `what` and `at`.
pub fn finite(v: f64, what: impl FnOnce() -> String, at: impl FnOnce() -> String) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::NonFinite {
            what: format!("{} = {v}", what()),
            at: at(),
        })
    }
}

/// Every output's likelihood and hyperparameters, and every fitted start's, are finite.
pub fn check_outputs(outputs: &[GpOutput], reports: &[Option<FitReport>]) -> Result<()> {
    for (i, o) in outputs.iter().enumerate() {
        let at = || format!("for output {i}");
        finite(
            o.log_marginal_likelihood(),
            || "the log marginal likelihood".into(),
            at,
        )?;
        for (j, t) in o.kernel().log_hyperparameters().iter().enumerate() {
            finite(*t, || format!("log-hyperparameter {j}"), at)?;
        }
        if let Some(r) = &reports[i] {
            for (k, s) in r.starts.iter().enumerate() {
                if let Some(l) = s.log_marginal_likelihood {
                    finite(
                        l,
                        || format!("the log marginal likelihood of fit start {k}"),
                        at,
                    )?;
                }
            }
        }
    }
    Ok(())
}

/// Every number of the bound report is finite ([`BoundReport::check_finite`]).
pub fn check_bound(report: &BoundReport) -> Result<()> {
    report.check_finite()
}

/// The hyperparameters `θ = (log σ_f, log ℓ.., [log σ])` as named values.
fn named(theta: &[f64], kernel_params: usize, noise_std: Option<f64>) -> Value {
    json!({
        "signal_std": theta[0].exp(),
        "lengthscales": theta[1..kernel_params].iter().map(|t| t.exp()).collect::<Vec<_>>(),
        "noise_std": noise_std.unwrap_or_else(|| theta[kernel_params].exp()),
    })
}

fn start_json(s: &FitStart, kernel_params: usize, fixed_noise: Option<f64>) -> Value {
    let mut v = json!({
        "origin": s.origin,
        "start": named(&s.initial_log_hyperparameters, kernel_params, fixed_noise),
        "end": named(&s.log_hyperparameters, kernel_params, fixed_noise),
        "iterations": s.iterations,
        "evaluations": s.evaluations,
    });
    match (s.log_marginal_likelihood, s.termination) {
        (Some(l), Some(t)) => {
            v["log_marginal_likelihood"] = json!(l);
            v["termination"] = json!(t);
        }
        _ => v["termination"] = json!("not_evaluable"),
    }
    v
}

/// H.json: per output the kernel, its hyperparameters, the likelihood and, for a fit, the box
/// and every start.
pub fn hyper_json(outputs: &[GpOutput], reports: &[Option<FitReport>]) -> Value {
    let list: Vec<_> = outputs
        .iter()
        .zip(reports)
        .map(|(o, r)| {
            let theta = o.kernel().log_hyperparameters();
            let mut v = json!({
                "kernel": o.kernel().name(),
                "signal_std": theta[0].exp(),
                "lengthscales": theta.iter().skip(1).map(|t| t.exp()).collect::<Vec<_>>(),
                "noise_std": o.noise_std(),
                "log_hyperparameters": theta.iter().collect::<Vec<_>>(),
                "log_marginal_likelihood": o.log_marginal_likelihood(),
                "data_points": o.len(),
                "jitter": o.status().jitter,
            });
            if let Some(r) = r {
                let p = theta.len();
                let fixed = (r.bounds.lower.len() == p).then_some(o.noise_std());
                v["fit_box"] = json!({
                    "lower": named(&r.bounds.lower, p, fixed),
                    "upper": named(&r.bounds.upper, p, fixed),
                });
                v["starts"] = json!(
                    r.starts
                        .iter()
                        .map(|s| start_json(s, p, fixed))
                        .collect::<Vec<_>>()
                );
            }
            v
        })
        .collect();
    json!({ "outputs": list })
}

/// One line per start of a fit.
pub fn print_fit(report: &FitReport) {
    for (k, s) in report.starts.iter().enumerate() {
        let fmt = |t: &[f64]| {
            t.iter()
                .map(|v| format!("{:.4e}", v.exp()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match (s.log_marginal_likelihood, s.termination) {
            (Some(l), Some(t)) => println!(
                "  start {k} ({:?}): log p = {l:.4} at exp θ = [{}] from [{}], {} iterations, {} evaluations, {t:?}",
                s.origin,
                fmt(&s.log_hyperparameters),
                fmt(&s.initial_log_hyperparameters),
                s.iterations,
                s.evaluations
            ),
            _ => println!(
                "  start {k} ({:?}): not evaluable at exp θ = [{}] (Gram matrix not positive definite)",
                s.origin,
                fmt(&s.initial_log_hyperparameters)
            ),
        }
    }
}

/// B.json ([`BoundReport::to_json`]); `fitted`: the hyperparameters were fitted on the
/// same data (`--fit`).
pub fn bound_json(r: &BoundReport, fitted: bool) -> Value {
    r.to_json(fitted)
}
