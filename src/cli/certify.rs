//! `cl1 certify WORLD [--out DIR]`: the tube the CL1-GP controller guarantees for a world
//! file (theory.md §6.4) — designed on the prior-only bound (mode `cl1`) with the world's
//! filter bandwidth `ω` and `[certificate]` targets, which fixes the law's `T_s`/`Γ`, then
//! re-certified with those fixed for every GP batch of `[learning]` (mode `cl1_gp`). Writes
//! `DIR/certificate.json` and prints a table of every constant.
//!
//! `cl1 certify WORLD --design [--rates …] [--omega-ts …]`: searches the control rate, the
//! filter bandwidth and the targets for the smallest certified prior ρ
//! (`cl1::certify::search_design`), says what limits it and prints the world-file lines.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use cl1::ccm::metric_for_world;
use cl1::certify::{DirectionMethod, Method, Suprema, TubeCertificate, rigour_line, rigour_lines};
use cl1::experiment::{
    CertifyOverrides, DesignSearch, ExperimentCertificates, FrozenHyperparameters,
    certificate_json, certify_world, plan_input_bound, search_design, space_for,
    with_prior_constants,
};
use cl1::report::{PositionLabels, coordinate_label, write_file_atomically};
use cl1::{Error, LearnedModel, Result};

fn row(name: &str, v: f64, method: Option<Method>) {
    match method {
        Some(m) => println!(
            "  {name:<34} {v:>14.6e}  {:<22} {}",
            m.as_str(),
            if m.rigorous() { "" } else { "sampled" }
        ),
        None => println!("  {name:<34} {v:>14.6e}"),
    }
}

/// One printed row: the name, the value and how it was obtained (none for a design value).
type Row<'a> = (&'a str, f64, Option<Method>);

/// Prints every constant of a certificate under `label`, with how it was obtained (a
/// "sampled" mark on each that is not a proven bound); `position_unit` is the unit both
/// position coordinates share (empty when they do not share one).
pub fn print(label: &str, c: &TubeCertificate, position_unit: &str) {
    println!("{label}");
    println!("  {:<34} {:>14}  {:<22} sampled?", "", "value", "method");
    let position = format!(
        "{} (obstacle tube)",
        coordinate_label("ρ_position", position_unit)
    );
    for (n, v, m) in tube_rows(c, &position)
        .into_iter()
        .chain(constant_rows(c))
        .chain(gp_rows(c))
        .chain(rate_rows(c))
    {
        row(n, v, m);
    }
    if let Some(d) = &c.directions {
        println!(
            "  {:<34} {:>14.6e}  {:<22} {}",
            "κ_P (position factor)",
            d.position_factor,
            format!("{:?}", d.method).to_lowercase(),
            if d.method != DirectionMethod::SampledGrid {
                ""
            } else {
                "sampled"
            }
        );
    }
    for (name, values) in [
        ("ρ_i per coordinate", &c.rho_coordinates),
        ("input margins Δ_u_fb + θ_max‖e_j‖", &c.input_margins),
    ] {
        if !values.is_empty() {
            let list: Vec<String> = values.iter().map(|r| format!("{r:.4}")).collect();
            println!("  {name:<34} [{}]", list.join(", "));
        }
    }
    let [first, second] = rigour_lines([c]);
    println!("  {first}\n    {second}");
}

/// The tube and the design values it was certified with (`position` names the position
/// tube's row).
fn tube_rows<'a>(c: &TubeCertificate, position: &'a str) -> [Row<'a>; 9] {
    let s = &c.solution;
    [
        ("ρ", c.rho, None),
        (position, c.rho_position, None),
        ("ρ_r", c.rho_r, None),
        ("ρ_a", c.rho_a, None),
        ("ε", c.epsilon, None),
        ("r₀", s.initial_error, None),
        ("ω (rad/s)", s.omega, None),
        ("ζ_ω", s.zeta_omega, None),
        ("ζ_Γ / ζ_Ts", s.zeta_adaptation, None),
    ]
}

/// The metric's and the model's constants, each with its provenance.
fn constant_rows(c: &TubeCertificate) -> [Row<'static>; 12] {
    let k = &c.solution.constants;
    let p = |name: &str| Some(k.provenance.get(name));
    [
        ("α̲", k.alpha_lower, p("alpha_lower")),
        ("ᾱ", k.alpha_upper, p("alpha_upper")),
        ("λ", k.lambda, p("lambda")),
        ("Δ_ΘB", k.theta_b, p("theta_b")),
        ("Δ_B†", k.b_pinv, p("b_pinv")),
        ("sup ‖B‖", k.b_norm, p("b_norm")),
        ("sup ‖B_I‖", k.input_b_norm, p("input_b_norm")),
        ("sup ‖f̄‖", k.drift_norm, p("drift_norm")),
        ("sup ‖f̄_I‖", k.input_drift_norm, p("input_drift_norm")),
        (
            "L_I = sup ‖∂f̄_I/∂x‖",
            k.input_drift_lipschitz,
            p("input_drift_lipschitz"),
        ),
        ("Δ_h̃", k.h_tilde, p("h_tilde")),
        ("Δ_∂h̃", k.h_tilde_jacobian, p("h_tilde_jacobian")),
    ]
}

/// The learned model's own bounds beside the ones certified (NaN without a GP).
fn gp_rows(c: &TubeCertificate) -> [Row<'static>; 4] {
    let h = c.h_bounds;
    [
        (
            "  GP's own Δ_h̃",
            h.map_or(f64::NAN, |h| h.gp_value),
            h.map(|h| h.gp_method),
        ),
        (
            "  GP's own Δ_∂h̃",
            h.map_or(f64::NAN, |h| h.gp_jacobian),
            h.map(|h| h.gp_method),
        ),
        (
            "  sup ‖ν‖",
            h.map_or(f64::NAN, |h| h.mean_sup),
            h.map(|h| h.mean_method),
        ),
        (
            "  sup ‖∂ν/∂x‖",
            h.map_or(f64::NAN, |h| h.mean_jacobian_sup),
            h.map(|h| h.mean_method),
        ),
    ]
}

/// The input and rate bounds, the feedback bound and the law's derived values, `δ` and the last UUB.
fn rate_rows(c: &TubeCertificate) -> [Row<'static>; 8] {
    let s = &c.solution;
    let k = &s.constants;
    [
        ("Δ_u_d", k.u_d, Some(k.provenance.get("u_d"))),
        (
            "Δ_ẋ_d (plan rate)",
            k.reference_rate.unwrap_or(f64::NAN),
            k.reference_rate.map(|_| k.provenance.get("reference_rate")),
        ),
        ("Δ_u_fb", k.u_feedback, Some(k.provenance.get("u_feedback"))),
        ("θ_max", s.derived.theta_max, None),
        ("Δ_ẋ (GP inputs)", s.derived.state_rate, None),
        ("Δ_ḣ̃", s.derived.h_tilde_rate, None),
        ("δ", c.delta, None),
        (
            "UUB at the last sample",
            c.uub.last().map_or(c.rho, |u| u.1),
            None,
        ),
    ]
}
/// The world's `--suprema` override.
fn apply_suprema(experiment: &mut cl1::spec::Experiment, suprema: Option<&str>) -> Result<()> {
    match suprema {
        None => {}
        Some("rigorous") => experiment.certificate.suprema = Suprema::Rigorous,
        Some("sampled") => experiment.certificate.suprema = Suprema::Sampled,
        Some(other) => {
            return Err(Error::setting(
                "--suprema",
                format!("expected `rigorous` or `sampled`, got `{other}`"),
            ));
        }
    }
    Ok(())
}

/// Runs `cl1 certify --design`: the search of `cl1::certify::search_design` on the world's
/// prior-only constants, a table of every candidate, what limits the best and its
/// world-file lines. Exit 0 with a feasible candidate, 2 without (bad settings).
pub fn design(
    world: &Path,
    suprema: Option<&str>,
    rates: Vec<f64>,
    omega_ts: Vec<f64>,
) -> Result<ExitCode> {
    let mut experiment = super::trust::load_world(world)?;
    experiment.require(cl1::spec::Command::Certify)?;
    apply_suprema(&mut experiment, suprema)?;
    let (rates, omega_ts) = with_world_setting(&experiment, rates, omega_ts);
    let space = space_for(&experiment, rates, omega_ts)?;
    let source = experiment
        .metric
        .as_ref()
        .ok_or_else(|| Error::setting("metric", "certification needs a [metric] section"))?;
    let (metric, _) = metric_for_world(experiment.system.as_ref(), source)?;
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let plan = plan_input_bound(&experiment, &nominal)?;
    let frozen = FrozenHyperparameters::for_experiment(&experiment)?;
    let r0 = experiment.monte_carlo.initial_error.norm();
    let started = std::time::Instant::now();
    let search = with_prior_constants(&experiment, &metric, &frozen, plan, |constants| {
        search_design(&space, r0, constants)
    })??;
    println!(
        "{}: prior-only design search, piecewise-constant law (a_s = {}), r₀ = {r0:.4}, {} candidates in {:.1} s",
        experiment.name,
        space.a_s,
        search.candidates.len(),
        started.elapsed().as_secs_f64()
    );
    print_candidates(&search);
    println!("\nwhat limits ρ:");
    for line in search.limits(&space) {
        println!("  {line}");
    }
    let text = std::fs::read_to_string(world).unwrap_or_default();
    let Some(lines) = search.world_lines(&text) else {
        return Err(Error::Infeasible {
            what: "design search".into(),
            details: format!(
                "{}: no candidate of --rates and --omega-ts is feasible (see the table above)",
                world.display()
            ),
        });
    };
    let (_, best) = search.best().expect("world lines imply a best candidate");
    println!(
        "\nsmallest certified prior ρ = {:.4} (mode cl1; the design's target ρ = {:.4}). The \
         targets ε and ρ_a below are a check on the design with at least 20 % of headroom, not \
         the certified ρ, which depends only on the rate and ω. Set these keys in {} (the \
         filter's `type` and other keys as they are):\n",
        best.prior.rho,
        best.design.rho,
        world.display()
    );
    print!("{lines}");
    Ok(ExitCode::SUCCESS)
}

/// The searched rates and `ωT_s` values with the world's own setting added, so the best is
/// never worse than it (each list sorted).
fn with_world_setting(
    experiment: &cl1::spec::Experiment,
    mut rates: Vec<f64>,
    mut omega_ts: Vec<f64>,
) -> (Vec<f64>, Vec<f64>) {
    if let Some(c) = &experiment.controller {
        let k = c.filter.bandwidth() * c.control_period;
        if !rates
            .iter()
            .any(|r| (r - c.rate_hz).abs() <= 1e-9 * c.rate_hz)
        {
            rates.push(c.rate_hz);
            rates.sort_by(f64::total_cmp);
        }
        if !omega_ts.iter().any(|w| (w - k).abs() <= 1e-9 * k) {
            omega_ts.push(k);
            omega_ts.sort_by(f64::total_cmp);
        }
    }
    (rates, omega_ts)
}

/// The table of every candidate of the design search, the best marked.
fn print_candidates(search: &DesignSearch) {
    println!(
        "{:>9} {:>8} {:>11} {:>11} {:>10} {:>10} {:>10}  outcome",
        "rate (Hz)", "ωT_s", "ω (rad/s)", "plant_step", "ρ", "ζ_ω", "ζ_Ts"
    );
    for (i, c) in search.candidates.iter().enumerate() {
        let mark = if search.best == Some(i) {
            "  <- best"
        } else {
            ""
        };
        match &c.outcome {
            Ok(f) => println!(
                "{:>9} {:>8.3} {:>11.1} {:>11.3e} {:>10.4} {:>10.4} {:>10.4}  feasible{mark}",
                c.rate_hz,
                c.omega * c.sample_period,
                c.omega,
                c.plant_step,
                f.prior.rho,
                f.prior.zeta_omega,
                f.prior.zeta_adaptation
            ),
            Err(why) => println!(
                "{:>9} {:>8.3} {:>11.1} {:>11.3e} {:>10} {:>10} {:>10}  infeasible: {why}",
                c.rate_hz,
                c.omega * c.sample_period,
                c.omega,
                c.plant_step,
                "—",
                "—",
                "—"
            ),
        }
    }
}

/// The tubes of every mode side by side (`position_unit` as in [`print`]).
fn summary(certs: &ExperimentCertificates, position_unit: &str) {
    println!(
        "\n{:<16} {:>10} {:>14}",
        "mode",
        "ρ",
        coordinate_label("ρ_position", position_unit)
    );
    println!(
        "{:<16} {:>10.4} {:>14.4}",
        "ccm (nominal)", certs.nominal_rho, certs.nominal_rho_position
    );
    println!(
        "{:<16} {:>10.4} {:>14.4}",
        "cl1", certs.prior.rho, certs.prior.rho_position
    );
    for (n, c) in &certs.batches {
        println!(
            "{:<16} {:>10.4} {:>14.4}",
            format!("cl1_gp N = {n}"),
            c.rho,
            c.rho_position
        );
    }
}

/// Runs `cl1 certify`.
pub fn run(
    world: &Path,
    out: Option<PathBuf>,
    epsilon: Option<f64>,
    rho_a: Option<f64>,
    suprema: Option<&str>,
) -> Result<ExitCode> {
    let mut experiment = super::trust::load_world(world)?;
    experiment.require(cl1::spec::Command::Certify)?;
    CertifyOverrides {
        epsilon,
        rho_a,
        suprema: suprema.map(str::to_string),
    }
    .apply(&mut experiment, ["--epsilon", "--rho-a", "--suprema"])?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&experiment.name));
    // Before any work: the directory must be absent, empty or cl1's, and writable.
    cl1::report::output_dir::check_destination(&dir)?;
    let certs = certify_world(&experiment)?;
    let h = certs.hyperparameters.clone();
    println!(
        "hyperparameters: {}{}",
        h.source,
        match (h.fit_size, h.fit_seed) {
            (Some(n), Some(s)) =>
                format!(" on {n} separate samples (seed {s}), frozen for every batch"),
            _ => " (the world file's values), frozen for every batch".into(),
        }
    );
    println!(
        "design: ε = {:.4}, ρ_a = {:.4} at ω = {:.1} rad/s (target ρ = {:.4}); every mode below is the minimal ρ with that design",
        certs.design.epsilon, certs.design.rho_a, certs.design.omega, certs.design.rho
    );
    let unit = PositionLabels::of(experiment.system.as_ref())
        .unit()
        .to_string();
    print(
        &format!("{} — prior-only bound (mode cl1)", experiment.name),
        &certs.prior,
        &unit,
    );
    for (n, c) in &certs.batches {
        print(
            &format!(
                "\n{} — GP bound with N = {n} (mode cl1_gp; ω and the law unchanged)",
                experiment.name
            ),
            c,
            &unit,
        );
    }
    println!(
        "\nmode ccm: nominal tube √(ᾱ/α̲)·r₀ = {:.4}, position {:.4} (no uncertainty assumed)",
        certs.nominal_rho, certs.nominal_rho_position
    );
    summary(&certs, &unit);
    println!("{}", rigour_line(certs.all()));
    let doc = certificate_json(&experiment, &certs);
    cl1::report::output_dir::prepare_in_place(&dir)?;
    let path = dir.join("certificate.json");
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::setting("certificate", e.to_string()))?;
    write_file_atomically(&path, format!("{text}\n").as_bytes())?;
    println!("wrote {}", path.display());
    Ok(ExitCode::SUCCESS)
}
