//! `cl1 metric synth|verify|eval`: contraction-metric synthesis (theory.md §4.3), verification
//! on a denser grid, and evaluation of `W` and `∂W/∂x` at given states.
//!
//! Options left out come from the system's preset (`cl1::ccm::SynthesisPreset`: car trig
//! basis for `dubins_car`, a degree-4 polynomial in `(φ, v_x)` for `planar_quadrotor`, boxes
//! larger than the planners').

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use cl1::ccm::{
    Basis, Metric, Synthesis, SynthesisPreset, SynthesisSettings, VerifySettings, search_lambda,
    synthesize, verify,
};
use cl1::numerics::Bounds;
use cl1::report::write_file_atomically;
use cl1::spec::{system_by_name, system_of_metric};
use cl1::{ControlAffineSystem, Error, Result};
use nalgebra::DVector;

/// Options of `cl1 metric synth`.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    /// Registered system name.
    pub system: String,
    /// Contraction rate (preset if absent).
    pub lambda: Option<f64>,
    /// Search λ in this range instead (bisection).
    pub search: Option<String>,
    /// Basis string.
    pub basis: Option<String>,
    /// Box string `LO:HI,..`.
    pub domain: Option<String>,
    /// C1 margin.
    pub epsilon: Option<f64>,
    /// Samples per basis coordinate.
    pub samples: Option<usize>,
    /// Condition-number cap.
    pub condition_cap: Option<f64>,
}

/// Parses `constant`, `car_trig[:H,V]`, `polynomial[:DEGREE][@I,J,..]`.
fn parse_basis(text: &str, default: &Basis) -> Result<Basis> {
    let bad = |why: &str| {
        Error::setting(
            "--basis",
            format!(
                "{why} in `{text}`; expected constant, car_trig[:H,V] or polynomial[:DEGREE][@I,J,..]"
            ),
        )
    };
    let index_list = |s: &str| -> Result<Vec<usize>> {
        s.split(',')
            .map(|v| {
                v.trim()
                    .parse::<usize>()
                    .map_err(|_| bad("bad coordinate index"))
            })
            .collect()
    };
    let (head, tail) = text
        .split_once(':')
        .map_or((text, None), |(h, t)| (h, Some(t)));
    match head {
        "constant" if tail.is_none() => Ok(Basis::Constant),
        "car_trig" => match tail {
            None => Ok(Basis::CarTrig {
                heading: 2,
                speed: 3,
            }),
            Some(t) => match index_list(t)?.as_slice() {
                [h, v] => Ok(Basis::CarTrig {
                    heading: *h,
                    speed: *v,
                }),
                _ => Err(bad("car_trig needs two indices")),
            },
        },
        "polynomial" | "polynomial@" => {
            let default_coords = match default {
                Basis::Polynomial { coordinates, .. } => coordinates.clone(),
                other => other.coordinates(),
            };
            let (deg, coords) = match tail {
                None => (4, default_coords),
                Some(t) => {
                    let (d, c) = t.split_once('@').map_or((t, None), |(d, c)| (d, Some(c)));
                    let d = d.trim().parse::<u32>().map_err(|_| bad("bad degree"))?;
                    (
                        d,
                        match c {
                            Some(c) => index_list(c)?,
                            None => default_coords,
                        },
                    )
                }
            };
            Ok(Basis::Polynomial {
                coordinates: coords,
                degree: deg,
            })
        }
        _ => Err(bad("unknown basis")),
    }
}

/// Parses `LO:HI,..` (one per state; an empty side or `inf` is unbounded).
fn parse_box(text: &str, n: usize) -> Result<Bounds> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != n {
        return Err(Error::setting(
            "--box",
            format!(
                "expected {n} comma-separated LO:HI intervals, got {} in `{text}`",
                parts.len()
            ),
        ));
    }
    let side = |s: &str, inf: f64| -> Result<f64> {
        let s = s.trim();
        match s {
            "" => Ok(inf),
            "inf" | "+inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            _ => s
                .parse::<f64>()
                .map_err(|_| Error::setting("--box", format!("`{s}` is not a number in `{text}`"))),
        }
    };
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for p in parts {
        let (a, b) = p
            .split_once(':')
            .ok_or_else(|| Error::setting("--box", format!("`{p}` is not LO:HI")))?;
        lo.push(side(a, f64::NEG_INFINITY)?);
        hi.push(side(b, f64::INFINITY)?);
    }
    Bounds::from_slices(&lo, &hi).map_err(|e| Error::setting("--box", e.to_string()))
}

fn print_verification(report: &cl1::ccm::Verification) {
    use cl1::ccm::BoundStatus;
    println!("verification on {} states:", report.states);
    println!(
        "  worst C1 margin λ_max(B⊥ᵀFB⊥) = {:.6e} at {:?}",
        report.worst_c1, report.worst_c1_state
    );
    println!("  Killing residual {:.3e}", report.killing_residual);
    println!(
        "  CCM conditions {} at {} samples (sampled, not proven)",
        if report.conditions_passed {
            "verified"
        } else {
            "FAIL"
        },
        report.states
    );
    let (lo, hi) = report.stored_bounds;
    println!(
        "  sampled eigenvalues of W in [{:.6e}, {:.6e}] (stored bounds [{lo:.6e}, {hi:.6e}])",
        report.w_min, report.w_max
    );
    if let Some(r) = &report.rigorous {
        println!(
            "  rigorous bounds of W (branch and bound): [{:.6e}, {:.6e}] (stored bounds \
             [{lo:.6e}, {hi:.6e}]; rel_tol {}, {}{})",
            r.w_lower,
            r.w_upper,
            r.rel_tol.0,
            r.rel_tol.1,
            if r.converged { "" } else { ", budget spent" }
        );
        if r.verified() {
            println!("  bounds verified (rigorous)");
        }
        for (name, status, stored, rigorous, found) in [
            ("w_lower", r.lower_status, lo, r.w_lower, r.found_min),
            ("w_upper", r.upper_status, hi, r.w_upper, r.found_max),
        ] {
            match status {
                BoundStatus::Proven => {}
                BoundStatus::NotProven => println!(
                    "  stored {name} = {stored:.6e} is not rigorous (rigorous bound \
                     {rigorous:.6e}; no violation found, extreme found {found:.6e})"
                ),
                BoundStatus::Violated => println!(
                    "  stored {name} = {stored:.6e} is violated (eigenvalue {found:.6e} found)"
                ),
                other => println!("  stored {name} = {stored:.6e}: {other:?}"),
            }
        }
    }
    for n in &report.notes {
        if report.rigorous.is_none() {
            println!("  note: {n}");
        }
    }
    for f in &report.failures {
        println!("  FAIL: {f}");
    }
    println!("{}", if report.passed { "pass" } else { "fail" });
}

/// `cl1 metric synth`.
pub fn synth(opts: &SynthOptions, out: &Path) -> Result<ExitCode> {
    let system = system_by_name(&opts.system)?;
    cl1::report::output_dir::check_file_destination(out)?;
    if let Some(note) = cl1::input_matrix::finite_difference_note(&*system) {
        println!("note: {note}");
    }
    let (p, settings) = chosen_synthesis(opts, &*system)?;
    let (basis, domain) = (&p.basis, &p.domain);
    let result = match (&opts.search, opts.lambda) {
        (Some(range), None) => match searched(&*system, &p, &settings, range)? {
            Some(best) => best,
            None => return Ok(ExitCode::from(1)),
        },
        (Some(_), Some(_)) => {
            return Err(Error::setting(
                "--search-lambda",
                "give either --lambda or --search-lambda",
            ));
        }
        _ => synthesize(&*system, basis, domain, &settings)?,
    };
    println!(
        "{}: SDP {:?} ({}) with {} samples, {} variables, {} iterations, {:.2} s",
        system.name(),
        result.status,
        result.solver_status,
        result.samples,
        result.variables,
        result.iterations,
        result.seconds
    );
    let Some(metric) = &result.metric else {
        println!("no metric (status {:?}); nothing written", result.status);
        return Ok(ExitCode::from(1));
    };
    let (lo, hi) = metric.w_bounds();
    println!(
        "λ = {}, w ∈ [{lo:.6e}, {hi:.6e}], α_lower = {:.6e}, α_upper = {:.6e}, condition {:.2}",
        metric.lambda(),
        metric.alpha_lower(),
        metric.alpha_upper(),
        hi / lo
    );
    metric.save(out, Some(result.record()))?;
    println!("wrote {}", out.display());
    let report = verify(
        &*system,
        metric,
        &VerifySettings::denser_than(&result.settings.points, 4, 1000),
    )?;
    print_verification(&report);
    Ok(if report.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The system's preset with the options applied (basis, box, samples, λ, ε, condition cap),
/// printed with what was overridden.
fn chosen_synthesis(
    opts: &SynthOptions,
    system: &dyn ControlAffineSystem,
) -> Result<(SynthesisPreset, SynthesisSettings)> {
    let mut p = SynthesisPreset::for_system(system)?;
    println!("defaults: {}", p.describe(system));
    if let Some(b) = &opts.basis {
        let basis = parse_basis(b, &p.basis)?;
        p = p.with_basis(basis);
    }
    if let Some(b) = &opts.domain {
        p = p.with_domain(parse_box(b, system.state_dim())?);
    }
    if let Some(n) = opts.samples {
        p = p.with_samples(n);
    }
    let settings = SynthesisSettings {
        lambda: opts.lambda.unwrap_or(p.settings.lambda),
        epsilon: opts.epsilon.unwrap_or(p.settings.epsilon),
        condition_cap: opts.condition_cap,
        ..p.settings.clone()
    };
    // The preset chosen and what the synthesis below actually uses (after the options).
    let overridden: Vec<&str> = [
        ("--basis", opts.basis.is_some()),
        ("--box", opts.domain.is_some()),
        ("--samples", opts.samples.is_some()),
        ("--lambda", opts.lambda.is_some()),
        ("--search-lambda", opts.search.is_some()),
        ("--epsilon", opts.epsilon.is_some()),
        ("--condition-cap", opts.condition_cap.is_some()),
    ]
    .into_iter()
    .filter_map(|(name, set)| set.then_some(name))
    .collect();
    let domain = &p.domain;
    let sides: Vec<String> = (0..domain.dim())
        .map(|i| format!("{}:{}", domain.lower[i], domain.upper[i]))
        .collect();
    println!(
        "preset: {}; synthesising with basis {:?}, box [{}], λ = {}, ε = {}, condition cap {}, grid points per coordinate {:?}{}",
        p.describe(system),
        p.basis,
        sides.join(", "),
        settings.lambda,
        settings.epsilon,
        settings
            .condition_cap
            .map_or_else(|| "none".to_string(), |c| c.to_string()),
        settings.points,
        if overridden.is_empty() {
            String::new()
        } else {
            format!(" (overridden: {})", overridden.join(", "))
        }
    );
    Ok((p, settings))
}

/// `--search-lambda LO:HI`: the largest feasible λ of six trials in the range (each
/// printed), or `None` (said) when none is feasible.
fn searched(
    system: &dyn ControlAffineSystem,
    p: &SynthesisPreset,
    settings: &SynthesisSettings,
    range: &str,
) -> Result<Option<Synthesis>> {
    let (lo, hi) = range
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)))
        .filter(|(a, b)| *a > 0.0 && b > a)
        .ok_or_else(|| {
            Error::setting(
                "--search-lambda",
                format!("expected LO:HI with 0 < LO < HI, got `{range}`"),
            )
        })?;
    if settings.condition_cap.is_none() {
        return Err(Error::setting(
            "--search-lambda",
            "needs --condition-cap (without a cap the largest λ is unbounded for the car)",
        ));
    }
    let (best, trials) = search_lambda(system, &p.basis, &p.domain, settings, (lo, hi), 6)?;
    for t in &trials {
        println!(
            "  λ = {:.4}: {:?}{}",
            t.lambda,
            t.status,
            t.condition
                .map(|c| format!(", condition {c:.1}"))
                .unwrap_or_default()
        );
    }
    if best.is_none() {
        println!("no feasible λ in [{lo}, {hi}]; nothing written");
    }
    Ok(best)
}

/// `cl1 metric verify`.
/// Largest grid `metric verify` evaluates (the product of the points per axis).
const MAX_VERIFY_POINTS: f64 = 1e7;

pub fn verify_file(
    path: &Path,
    samples: Option<usize>,
    random: usize,
    time_budget: f64,
) -> Result<ExitCode> {
    if !(time_budget.is_finite()
        && time_budget > 0.0
        && time_budget <= cl1::limits::MAX_TIME_BUDGET)
    {
        return Err(Error::setting(
            "--time-budget",
            format!(
                "expected seconds in (0, {}], got {}",
                cl1::limits::num(cl1::limits::MAX_TIME_BUDGET),
                cl1::limits::num(time_budget)
            ),
        ));
    }
    let (metric, file) = Metric::load(path)?;
    let system = system_of_metric(&metric, path)?;
    if let Some(note) = cl1::input_matrix::finite_difference_note(&*system) {
        println!("note: {note}");
    }
    let settings = VerifySettings::for_metric(&metric, file.synthesis.as_ref(), samples, random)
        .with_time_budget(time_budget);
    let grid: f64 = settings.points.iter().map(|&p| p as f64).product();
    if !cl1::limits::within(grid, MAX_VERIFY_POINTS) {
        return Err(Error::setting(
            "--samples",
            format!(
                "{} grid points ({:?} per axis); the limit is {}",
                cl1::limits::num(grid),
                settings.points,
                cl1::limits::num(MAX_VERIFY_POINTS)
            ),
        ));
    }
    let report = verify(&*system, &metric, &settings)?;
    println!(
        "{} metric for `{}`, λ = {}",
        path.display(),
        metric.system_name(),
        metric.lambda()
    );
    print_verification(&report);
    Ok(if report.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Reads a CSV of states with a header row and `n` columns.
fn read_states(path: &Path, n: usize) -> Result<Vec<DVector<f64>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| Error::bad_file(path, "empty file: expected a header row"))?;
    let columns = header.split(',').count();
    if columns != n {
        return Err(Error::bad_file(
            path,
            format!("line 1: expected {n} columns (one per state), got {columns}"),
        ));
    }
    let mut states = Vec::new();
    for (i, line) in lines {
        let values: Vec<&str> = line.split(',').collect();
        if values.len() != n {
            return Err(Error::bad_file(
                path,
                format!("line {}: expected {n} values, got {}", i + 1, values.len()),
            ));
        }
        let mut x = DVector::zeros(n);
        for (j, v) in values.iter().enumerate() {
            x[j] = v
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::bad_file(
                        path,
                        format!(
                            "line {}, column {}: `{}` is not a finite number",
                            i + 1,
                            j + 1,
                            v.trim()
                        ),
                    )
                })?;
        }
        states.push(x);
    }
    Ok(states)
}

/// `cl1 metric eval`.
pub fn eval(metric_path: &Path, states_path: &Path, out: &Path) -> Result<ExitCode> {
    let (metric, _) = Metric::load(metric_path)?;
    let n = metric.state_dim();
    let states = read_states(states_path, n)?;
    cl1::report::output_dir::check_file_destination(out)?;
    let mut csv = String::new();
    let mut header: Vec<String> = Vec::new();
    for r in 0..n {
        for c in 0..n {
            header.push(format!("W_{r}_{c}"));
        }
    }
    for k in 0..n {
        for r in 0..n {
            for c in 0..n {
                header.push(format!("dW_{r}_{c}_dx_{k}"));
            }
        }
    }
    csv.push_str(&header.join(","));
    csv.push('\n');
    for x in &states {
        let w = metric.w(x);
        let dw = metric.dw_dx(x);
        let mut row: Vec<String> = Vec::with_capacity(header.len());
        for r in 0..n {
            for c in 0..n {
                row.push(format!("{:e}", w[(r, c)]));
            }
        }
        for d in &dw {
            for r in 0..n {
                for c in 0..n {
                    row.push(format!("{:e}", d[(r, c)]));
                }
            }
        }
        let _ = writeln!(csv, "{}", row.join(","));
    }
    write_file_atomically(out, csv.as_bytes())?;
    println!("wrote {} ({} states)", out.display(), states.len());
    Ok(ExitCode::SUCCESS)
}
