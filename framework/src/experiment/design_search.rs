//! `cl1 certify --design`: the settings of the prior design — control rate, filter bandwidth
//! `ω` and the targets `ε`, `ρ_a` — that give the smallest certified prior tube `ρ` (mode
//! `cl1`), with the reason the smallest is not smaller.
//!
//! Plain inputs: the prior-only constants as a function of the tube radius (the closure
//! [`crate::certify::constants_fn`] returns), `r₀`, the law's `a_s`, and the candidates. For the
//! piecewise-constant law the candidates are every control rate of a list and every bandwidth
//! `ω = k/T_s` for the products `k = ωT_s` of a list (`T_s = 1/rate`); a candidate is
//! certified exactly as `cl1 certify` certifies the prior ([`recertify`] with `ω` and `T_s`
//! fixed: the minimal fixed point), and it is feasible when targets exist that the design
//! ([`design`]) accepts. The targets proposed are that fixed point's `ζ_ω` and `ζ_Ts` raised
//! by the smallest margin of [`TARGET_MARGINS`] that [`design`] accepts after rounding up to
//! four significant digits; the certified prior ρ does not depend on the targets (only on
//! `ω` and `T_s`), so the margin costs nothing.
//!
//! Within the candidates the bound favours the largest rate and the largest `ωT_s` (every
//! term of `ρ` falls with `T_s` and with `ω`), so what limits the result is the list: the
//! largest rate (a real-time budget, `cl1 bench`) and the largest `ωT_s` (how far the filter's
//! pole may sit from the loop's rate). [`DesignSearch::limits`] states which terms make up
//! the best `ρ` and which setting moves each.

use super::certificates::CertificationBasis;
use super::{Experiment, FrozenHyperparameters};
use crate::ccm::Metric;
use crate::certify::{
    LawParameters, LawRequest, PlanBounds, TubeConstants, TubeRequest, TubeSolution, derive,
    design, recertify, zeta_adaptation,
};
use crate::error::{Error, Result};
use crate::l1::AdaptationLaw;

/// Margins tried, in order, on the targets `ε = (1 + m) ζ_ω`, `ρ_a = (1 + m) ζ_Ts`: at least
/// 20 % of headroom, so that a small change of the world (a new metric, another data set)
/// still passes the targets, which are a check on the design, not the certified ρ.
pub const TARGET_MARGINS: [f64; 3] = [0.2, 0.5, 1.0];

/// The candidates of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpace {
    /// Control rates (Hz), e.g. 250, 500, 1000, 2000.
    pub rates_hz: Vec<f64>,
    /// Products `ωT_s` of the filter bandwidth and the control period, e.g. 0.05 … 0.3.
    pub omega_periods: Vec<f64>,
    /// `a_s` of the piecewise-constant law (the world's).
    pub a_s: f64,
    /// The world's plant step (s); each candidate's is the largest divisor of its `T_s` not
    /// above it.
    pub plant_step: f64,
}

/// One candidate and what certification made of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// `T_s = 1/rate` (s).
    pub sample_period: f64,
    /// Filter bandwidth `ω` (rad/s).
    pub omega: f64,
    /// The plant step that keeps `T_s` an integer multiple of it (s).
    pub plant_step: f64,
    /// The certified prior tube with `ω`, `T_s` fixed and the targets the design accepts, or
    /// why there is none.
    pub outcome: std::result::Result<Feasible, String>,
}

/// A feasible candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Feasible {
    /// The minimal prior tube (as `cl1 certify` computes it for mode `cl1`).
    pub prior: TubeSolution,
    /// The design at the proposed targets (accepted).
    pub design: TubeSolution,
    /// Proposed `[certificate] epsilon`.
    pub epsilon: f64,
    /// Proposed `[certificate] rho_a`.
    pub rho_a: f64,
}

/// The result of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSearch {
    /// Every candidate, in the order of the lists (rates outer, `ωT_s` inner).
    pub candidates: Vec<Candidate>,
    /// Index of the feasible candidate with the smallest prior `ρ` (ties: the lower rate,
    /// then the smaller `ω`), if any is feasible.
    pub best: Option<usize>,
    /// `r₀`.
    pub initial_error: f64,
}

/// The world's candidates: `rates_hz` and `omega_periods` as given, `a_s` and the plant step
/// the world's. Only the piecewise-constant law is searched (the projection law's `Γ` is
/// already chosen by the design, and its conditions do not involve the rate).
pub fn space_for(
    experiment: &Experiment,
    rates_hz: Vec<f64>,
    omega_periods: Vec<f64>,
) -> Result<DesignSpace> {
    let controller = experiment.controller.as_ref().ok_or_else(|| {
        Error::setting(
            "controller",
            "the design search needs a [controller] section",
        )
    })?;
    if !matches!(controller.law, AdaptationLaw::PiecewiseConstant) {
        return Err(Error::setting(
            "controller.l1.law",
            "`cl1 certify --design` searches the piecewise-constant law's rate and bandwidth; \
             this world uses the projection law, whose Γ the design already chooses",
        ));
    }
    Ok(DesignSpace {
        rates_hz,
        omega_periods,
        a_s: controller.a_s,
        plant_step: experiment.simulation.plant_step,
    })
}

/// Runs `f` with the prior-only constants of `experiment` as a function of the tube radius:
/// the same ones `cl1 certify` designs and certifies mode `cl1` with (the prior GP with the
/// frozen hyperparameters, capped by `[learning.prior_bound]`, on the tube set, with the
/// world's suprema setting), built from the driver's public functions.
pub fn with_prior_constants<R>(
    experiment: &Experiment,
    metric: &Metric,
    hyperparameters: &FrozenHyperparameters,
    plan: PlanBounds,
    f: impl FnOnce(&mut dyn FnMut(f64) -> Result<TubeConstants>) -> R,
) -> Result<R> {
    let basis = CertificationBasis::new(experiment, metric, "the design search")?;
    let prior_h = basis.prior_bounds(hyperparameters)?;
    let mut constants = basis.constants(None, &prior_h, plan)?;
    Ok(f(&mut constants))
}

/// `x` rounded up to four significant digits.
pub fn round_up(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let scale = 10f64.powi(3 - x.log10().floor() as i32);
    let r = (x * scale).ceil() / scale;
    if r < x { r + 1.0 / scale } else { r }
}

/// The largest plant step `T_s / k` (`k` a positive integer) not above `plant_step`.
pub fn plant_step_for(sample_period: f64, plant_step: f64) -> f64 {
    let k = (sample_period / plant_step - 1e-9).ceil().max(1.0);
    sample_period / k
}

fn positive_list(name: &str, values: &[f64]) -> Result<()> {
    if values.is_empty() || values.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::setting(
            name,
            format!("expected a non-empty list of positive numbers, got {values:?}"),
        ));
    }
    Ok(())
}

/// Certifies one candidate: the minimal prior tube at `ω`, `T_s`, then the smallest margin
/// whose rounded targets the design accepts.
pub fn certify_candidate(
    initial_error: f64,
    omega: f64,
    law: LawParameters,
    constants_at: &mut dyn FnMut(f64) -> Result<TubeConstants>,
) -> std::result::Result<Feasible, String> {
    // The cap of the re-certification only guards against divergence here; the design's cap
    // (10 × its ρ) is checked below with the targets.
    let prior = recertify(omega, &law, initial_error, f64::INFINITY, constants_at)
        .map_err(|e| e.to_string())?;
    let LawParameters::PiecewiseConstant { sample_period, a_s } = law else {
        return Err("only the piecewise-constant law is searched".into());
    };
    let mut last = String::new();
    for m in TARGET_MARGINS {
        let epsilon = round_up(prior.zeta_omega * (1.0 + m));
        let rho_a = round_up(prior.zeta_adaptation * (1.0 + m));
        let request = TubeRequest {
            initial_error,
            epsilon,
            rho_a,
            bandwidth: Some(omega),
            law: LawRequest::PiecewiseConstant { sample_period, a_s },
        };
        match design(&request, constants_at) {
            Ok(d) if prior.rho <= 10.0 * d.rho => {
                return Ok(Feasible {
                    prior,
                    design: d,
                    epsilon,
                    rho_a,
                });
            }
            Ok(d) => {
                last = format!(
                    "the minimal ρ = {:.4} exceeds 10 × the design's ρ = {:.4}",
                    prior.rho, d.rho
                )
            }
            Err(e) => last = e.to_string(),
        }
    }
    Err(format!(
        "no targets up to twice ζ_ω, ζ_Ts are accepted by the design: {last}"
    ))
}

/// Searches `space` for the smallest certified prior `ρ` (piecewise-constant law).
pub fn search_design(
    space: &DesignSpace,
    initial_error: f64,
    constants_at: &mut dyn FnMut(f64) -> Result<TubeConstants>,
) -> Result<DesignSearch> {
    positive_list("--rates", &space.rates_hz)?;
    positive_list("--omega-ts", &space.omega_periods)?;
    if !(space.a_s.is_finite() && space.a_s > 0.0) {
        return Err(Error::setting(
            "controller.l1.a_s",
            format!("expected a positive number, got {}", space.a_s),
        ));
    }
    let mut candidates = Vec::new();
    for &rate_hz in &space.rates_hz {
        let sample_period = 1.0 / rate_hz;
        for &k in &space.omega_periods {
            let omega = k / sample_period;
            let law = LawParameters::PiecewiseConstant {
                sample_period,
                a_s: space.a_s,
            };
            let outcome = certify_candidate(initial_error, omega, law, constants_at);
            candidates.push(Candidate {
                rate_hz,
                sample_period,
                omega,
                plant_step: plant_step_for(sample_period, space.plant_step),
                outcome,
            });
        }
    }
    let best = candidates
        .iter()
        .enumerate()
        .filter_map(|(i, c)| c.outcome.as_ref().ok().map(|f| (i, f.prior.rho)))
        .fold(None::<(usize, f64)>, |acc, (i, rho)| match acc {
            Some((_, r)) if r <= rho => acc,
            _ => Some((i, rho)),
        })
        .map(|(i, _)| i);
    Ok(DesignSearch {
        candidates,
        best,
        initial_error,
    })
}

impl DesignSearch {
    /// The best candidate, if one is feasible.
    pub fn best(&self) -> Option<(&Candidate, &Feasible)> {
        let c = &self.candidates[self.best?];
        c.outcome.as_ref().ok().map(|f| (c, f))
    }

    /// What makes up the best prior `ρ = √(ᾱ/α̲) r₀ + ζ_ω + ζ_Ts` and which setting moves each
    /// term, largest first; and the edge of the search it sits on.
    pub fn limits(&self, space: &DesignSpace) -> Vec<String> {
        let Some((c, f)) = self.best() else {
            return vec![
                "no candidate is feasible: every one's reason is listed above; a smaller \
                 `experiment.initial_error`, a smaller uncertainty bound \
                 (`learning.prior_bound`) or another metric (`[metric]`) moves all of them"
                    .into(),
            ];
        };
        let p = &f.prior;
        let nominal = p.rho_r - p.epsilon;
        // ζ_Ts at an unbounded ω: the part of the adaptation term only the rate moves.
        let floor = derive(&p.constants, &p.law).map_or(f64::NAN, |d| {
            zeta_adaptation(&p.constants, &d, &p.law, f64::INFINITY)
        });
        let mut terms = [
            (
                nominal,
                format!(
                    "√(ᾱ/α̲)·r₀ = {nominal:.4} m: the initial error r₀ = {:.4} (`experiment.initial_error`) times the metric's √(ᾱ/α̲) = {:.3} (`[metric]`, e.g. a lower `condition_cap` or λ)",
                    self.initial_error,
                    p.constants.condition_factor()
                ),
            ),
            (
                p.zeta_omega,
                format!(
                    "ζ_ω = {:.4} m (filter): falls as `controller.l1.filter.bandwidth` rises (ω = {:.1} rad/s here, ωT_s = {:.3})",
                    p.zeta_omega,
                    p.omega,
                    p.omega * c.sample_period
                ),
            ),
            (
                p.zeta_adaptation,
                format!(
                    "ζ_Ts = {:.4} m (sample period): falls as `controller.rate_hz` rises (keep `simulation.plant_step` a divisor of 1/rate_hz); at this rate no ω takes it below {floor:.4} m",
                    p.zeta_adaptation
                ),
            ),
        ];
        terms.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut lines: Vec<String> = terms.into_iter().map(|(_, s)| s).collect();
        let max_rate = space.rates_hz.iter().copied().fold(f64::NAN, f64::max);
        let max_k = space.omega_periods.iter().copied().fold(f64::NAN, f64::max);
        let k = p.omega * c.sample_period;
        let mut edges = Vec::new();
        if c.rate_hz >= max_rate {
            edges.push(format!(
                "the largest rate of the list ({} Hz; `--rates`)",
                max_rate
            ));
        }
        if (k - max_k).abs() <= 1e-9 * max_k {
            edges.push(format!(
                "the largest ωT_s of the list ({max_k}; `--omega-ts`)"
            ));
        }
        if !edges.is_empty() {
            lines.push(format!(
                "the best candidate sits at {}: that is what binds",
                edges.join(" and ")
            ));
        }
        lines
    }

    /// The world-file lines of the best candidate: the keys to set in the world's
    /// `[certificate]`, `[controller]` and `[simulation]`, with the filter's bandwidth written
    /// in the layout of `world` (the world file's text): its own `l1 = { …, filter = { … } }`
    /// line with the bandwidth replaced when `l1` is an inline table (the layout the shipped
    /// worlds and `cl1 plugins new` write), a `[controller.l1.filter]` table otherwise.
    pub fn world_lines(&self, world: &str) -> Option<String> {
        let (c, f) = self.best()?;
        Some(format!(
            "[certificate]\nepsilon = {}\nrho_a = {}\n\n[controller]\nrate_hz = {}\n{}\n[simulation]\nplant_step = {}\n",
            toml_float(f.epsilon),
            toml_float(f.rho_a),
            toml_float(c.rate_hz),
            filter_lines(world, round_sig(c.omega)),
            toml_float(round_sig(c.plant_step)),
        ))
    }
}

/// The filter's `bandwidth` in the layout of `world`: its inline `l1 = { … }` with the
/// bandwidth replaced (a line for `[controller]`), or a `[controller.l1.filter]` table.
fn filter_lines(world: &str, bandwidth: f64) -> String {
    let inline = world
        .parse::<toml_edit::DocumentMut>()
        .ok()
        .and_then(|doc| doc.get("controller")?.get("l1")?.as_inline_table().cloned());
    if let Some(mut l1) = inline
        && let Some(filter) = l1.get_mut("filter").and_then(|f| f.as_inline_table_mut())
    {
        filter.insert("bandwidth", toml_edit::Value::from(bandwidth));
        l1.fmt();
        return format!("l1 = {}\n", l1.to_string().trim());
    }
    format!(
        "\n[controller.l1.filter]\nbandwidth = {}\n",
        toml_float(bandwidth)
    )
}

/// `x` to 12 significant digits (so `300.0000000001` prints `300.0`).
fn round_sig(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// A float as TOML writes it (always with a decimal point or exponent).
fn toml_float(x: f64) -> String {
    let s = format!("{x}");
    if s.contains(['.', 'e', 'E']) || !x.is_finite() {
        s
    } else {
        format!("{s}.0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_up_never_lowers_and_keeps_four_digits() {
        for x in [0.123456, 1.0, 9.99991, 3.456_789e-5, 123456.0] {
            let r = round_up(x);
            assert!(r >= x, "{r} < {x}");
            assert!((r - x) / x < 1e-3, "{r} vs {x}");
        }
        assert_eq!(round_up(0.15), 0.15);
    }

    #[test]
    fn the_plant_step_divides_the_period_and_does_not_grow() {
        for (ts, h) in [
            (0.004, 0.001),
            (0.0005, 0.001),
            (0.001, 0.0003),
            (0.002, 0.002),
        ] {
            let p = plant_step_for(ts, h);
            assert!(p <= h * (1.0 + 1e-12), "{p} > {h}");
            let ratio = ts / p;
            assert!((ratio - ratio.round()).abs() < 1e-9, "{ts}/{p}");
        }
        assert_eq!(plant_step_for(0.0005, 0.001), 0.0005);
    }
}
