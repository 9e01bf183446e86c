//! `cl1 learn`: fit one GP per output on CSV data, predict, and report Theorem 3's bounds.
//!
//! ```text
//! cl1 learn --inputs X.csv --targets Y.csv [hyperparameters | --fit ..] [--predict ..] [--bound ..]
//! cl1 learn --system NAME --log LOG.csv [same options]   # y = B†(ẋ − f(x)) − u from the log
//! ```
//! Every output file is computed first and then written atomically.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cl1::gp::{
    BoundReport, BoundSettings, Dataset, FitReport, FitSettings, GpOutput, MultiOutputGp,
    SupremumMethod, UniformErrorBound, default_memory_limit, fit_hyperparameters, format_bytes,
    gram_bytes, parse_memory_size, required_bytes,
};
use cl1::io::{Table, read_table, write_table};
use cl1::kernel::lengthscales_for;
use cl1::report::write_file_atomically;
use cl1::spec::{kernel_by_name, system_by_name};
use cl1::{Bounds, Error, Kernel, Result};
use clap::{Args, ValueEnum};
use nalgebra::DMatrix;
use serde_json::json;

use super::learn_report::{bound_json, check_bound, check_outputs, finite, hyper_json, print_fit};

/// Arguments of `cl1 learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// GP inputs: one column per input, a header row.
    #[arg(long, requires = "targets", conflicts_with_all = ["system", "log"])]
    inputs: Option<PathBuf>,
    /// GP targets: one column per output, a header row, as many rows as the inputs.
    #[arg(long)]
    targets: Option<PathBuf>,
    /// A registered system; with `--log` the targets are computed by the paper's data model.
    #[arg(long, requires = "log")]
    system: Option<String>,
    /// A log with columns x_0..x_{n-1}, u_0..u_{m-1}, xdot_0..xdot_{n-1}.
    #[arg(long)]
    log: Option<PathBuf>,
    /// With `--log`: the state coordinates the GP sees (default: all).
    #[arg(long, value_delimiter = ',')]
    gp_inputs: Option<Vec<usize>>,
    /// The kernel: a built-in (`squared_exponential`) or a kernel of a `--plugin` library
    /// (e.g. `matern52` from libcl1_matern).
    #[arg(long, default_value = "squared_exponential")]
    kernel: String,
    /// Signal standard deviation σ_f (fixed, or the fit's start; default: the kernel's, 1).
    #[arg(long)]
    signal_std: Option<f64>,
    /// Lengthscales ℓ_1,..,ℓ_d (one, or one per input; default: the kernel's, 1).
    #[arg(long, value_delimiter = ',')]
    lengthscales: Option<Vec<f64>>,
    /// Noise standard deviation σ (default 0.01).
    #[arg(long)]
    noise_std: Option<f64>,
    /// Fit the hyperparameters by maximising the log marginal likelihood.
    #[arg(long)]
    fit: bool,
    /// L-BFGS starts of the fit.
    #[arg(long, default_value_t = 5, requires = "fit")]
    restarts: usize,
    /// Seed of the fit's random starts.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Points to predict at (one column per input).
    #[arg(long, requires = "out")]
    predict: Option<PathBuf>,
    /// Where the predictions go.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where the hyperparameters go (JSON).
    #[arg(long)]
    hyper_out: Option<PathBuf>,
    /// Compute Theorem 3's uniform error bounds (with `--fit`, on hyperparameters fitted on
    /// the same data, which Theorem 3 does not cover: the output says so).
    #[arg(long, requires_all = ["bound_box", "delta"])]
    bound: bool,
    /// The box of the bound, LO:HI per input, comma-separated.
    #[arg(long = "box", value_delimiter = ',')]
    bound_box: Option<Vec<String>>,
    /// Failure probability δ of the bound.
    #[arg(long)]
    delta: Option<f64>,
    /// A known Lipschitz constant of h (otherwise Thm 3.2's probabilistic one).
    #[arg(long)]
    lipschitz: Option<f64>,
    /// Supremum method of the bound.
    #[arg(long, value_enum, default_value_t = MethodArg::Grid)]
    method: MethodArg,
    /// Grid nodes per axis (default: about 20 000 nodes in all) or samples (default 10 000).
    #[arg(long)]
    points: Option<usize>,
    /// Where the bound's suprema and constants go (JSON).
    #[arg(long)]
    bound_out: Option<PathBuf>,
    /// Memory the exact GP may use (e.g. 8G, 512M: powers of 1024; 500MB: powers of 1000;
    /// default: half the physical memory). The
    /// Gram matrix is N² doubles; inputs needing more are refused before any allocation.
    #[arg(long, value_name = "SIZE")]
    max_memory: Option<String>,
}

/// `--method`: how the suprema of the bound are taken. "Rigorous" is about the suprema, given
/// the hyperparameters; with `--fit` these came from the same data, which Theorem 3 does not
/// cover (B.json: `hyperparameters_from_same_data`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Rigorous suprema, within 1 % (branch and bound on the box).
    #[value(name = "branch_and_bound")]
    BranchAndBound,
    /// Rigorous suprema: a grid with a Lipschitz margin.
    Grid,
    /// Practical, not rigorous: random samples.
    Sampled,
    /// Rigorous suprema, data-free: the prior's constants.
    Prior,
}

fn positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::setting(
            name,
            format!("expected a positive number, got {v}"),
        ))
    }
}

fn parse_box(spec: &[String], d: usize) -> Result<Bounds> {
    if spec.len() != d {
        return Err(Error::setting(
            "--box",
            format!(
                "expected {d} intervals LO:HI (one per GP input), got {}",
                spec.len()
            ),
        ));
    }
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for (i, s) in spec.iter().enumerate() {
        let parts: Vec<&str> = s.split(':').collect();
        let parsed: Option<(f64, f64)> = match parts.as_slice() {
            [a, b] => a.trim().parse().ok().zip(b.trim().parse().ok()),
            _ => None,
        };
        let Some((a, b)) = parsed else {
            return Err(Error::setting(
                "--box",
                format!("interval {} `{s}`: expected LO:HI with numbers", i + 1),
            ));
        };
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(Error::setting(
                "--box",
                format!("interval {} `{s}`: expected finite LO < HI", i + 1),
            ));
        }
        lo.push(a);
        hi.push(b);
    }
    Bounds::from_slices(&lo, &hi)
}

/// Reads the data: (GP inputs `d × N`, targets `N × m`, input names).
fn load_data(args: &LearnArgs) -> Result<(DMatrix<f64>, DMatrix<f64>, Vec<String>)> {
    match (&args.inputs, &args.targets, &args.system, &args.log) {
        (Some(xp), Some(yp), None, None) => {
            let x = read_table(xp)?;
            let y = read_table(yp)?;
            if x.rows() != y.rows() {
                return Err(Error::Data {
                    path: yp.clone(),
                    row: None,
                    column: None,
                    message: format!(
                        "{} data rows, but {} has {}",
                        y.rows(),
                        xp.display(),
                        x.rows()
                    ),
                });
            }
            Ok((x.values.transpose(), y.values, x.header))
        }
        (None, None, Some(name), Some(log)) => {
            let system = system_by_name(name)?;
            let t = read_table(log)?;
            let (n, m) = (system.state_dim(), system.input_dim());
            let cols = |prefix: &str, count: usize| -> Result<DMatrix<f64>> {
                let idx = (0..count)
                    .map(|i| {
                        let name = format!("{prefix}_{i}");
                        t.column_index(&name).ok_or_else(|| Error::Data {
                            path: log.clone(),
                            row: Some(1),
                            column: Some(name.clone()),
                            message: format!("missing column `{name}` (a `{}` log needs x_0..x_{}, u_0..u_{}, xdot_0..xdot_{})", system.name(), n - 1, m - 1, n - 1),
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(DMatrix::from_fn(count, t.rows(), |r, c| {
                    t.values[(c, idx[r])]
                }))
            };
            let data = Dataset::from_log(
                system.as_ref(),
                cols("x", n)?,
                &cols("u", m)?,
                &cols("xdot", n)?,
            )?;
            let gp_inputs = args.gp_inputs.clone().unwrap_or_else(|| (0..n).collect());
            if let Some(&bad) = gp_inputs.iter().find(|&&i| i >= n) {
                return Err(Error::setting(
                    "--gp-inputs",
                    format!(
                        "state index {bad} out of range for `{}` (n = {n})",
                        system.name()
                    ),
                ));
            }
            let names = system.state_names();
            let x = DMatrix::from_fn(gp_inputs.len(), data.len(), |r, c| {
                data.states[(gp_inputs[r], c)]
            });
            Ok((
                x,
                data.targets,
                gp_inputs.iter().map(|&i| names[i].clone()).collect(),
            ))
        }
        _ => Err(Error::setting(
            "learn",
            "give either --inputs and --targets, or --system and --log",
        )),
    }
}

/// The CLI's name of a kernel setting.
fn flag_name(name: &str) -> String {
    match name {
        "signal_std" => "--signal-std".into(),
        "lengthscales" => "--lengthscales".into(),
        "noise_std" => "--noise-std".into(),
        other => other.into(),
    }
}

fn with_flag_names(e: Error) -> Error {
    match e {
        Error::InvalidSetting { name, reason } => Error::setting(flag_name(&name), reason),
        other => other,
    }
}

/// The `--kernel` on `d` inputs, with the given hyperparameters (the kernel's defaults for
/// those not given).
fn initial_kernel(args: &LearnArgs, d: usize) -> Result<Box<dyn Kernel>> {
    let mut params = serde_json::Map::new();
    if let Some(sf) = args.signal_std {
        params.insert("signal_std".into(), json!(positive("--signal-std", sf)?));
    }
    if let Some(l) = &args.lengthscales {
        for v in l {
            positive("--lengthscales", *v)?;
        }
        let ls = lengthscales_for(Some(l), d).map_err(with_flag_names)?;
        params.insert("lengthscales".into(), json!(ls));
    }
    kernel_by_name(&args.kernel, &serde_json::Value::Object(params), d).map_err(with_flag_names)
}

/// Refuses data whose exact GP would need more memory than the limit (bad input, before any
/// allocation); `source` names the data file.
fn check_memory(args: &LearnArgs, points: usize, outputs: usize, source: &Path) -> Result<()> {
    let (limit, origin) = match &args.max_memory {
        Some(text) => (parse_memory_size(text)?, "--max-memory"),
        None => default_memory_limit(),
    };
    let need = required_bytes(points, outputs, args.fit);
    if need > limit {
        return Err(Error::Data {
            path: source.to_path_buf(),
            row: None,
            column: None,
            message: format!(
                "{points} rows need {} for the exact GP ({points}×{points} Gram matrices of {} each, {} at once for {outputs} output(s){}), more than the limit of {} ({origin}); use fewer rows or raise --max-memory",
                format_bytes(need),
                format_bytes(gram_bytes(points)),
                need / gram_bytes(points).max(1),
                if args.fit { " while fitting" } else { "" },
                format_bytes(limit)
            ),
        });
    }
    Ok(())
}

/// Runs `cl1 learn`.
pub fn run(args: &LearnArgs) -> Result<ExitCode> {
    let (x, y, input_names) = load_data(args)?;
    let (d, m) = (x.nrows(), y.ncols());
    let source = args
        .inputs
        .as_ref()
        .or(args.log.as_ref())
        .cloned()
        .unwrap_or_default();
    check_memory(args, x.ncols(), m, &source)?;
    let noise = positive("--noise-std", args.noise_std.unwrap_or(0.01))?;
    let kernel = initial_kernel(args, d)?;
    // Validate every bound argument before any work.
    let bound_setup = if args.bound {
        Some(bound_setup(args, d)?)
    } else {
        None
    };
    let predict_at = prediction_inputs(args, d)?;
    for path in [&args.out, &args.hyper_out, &args.bound_out]
        .into_iter()
        .flatten()
    {
        cl1::report::output_dir::check_file_destination(path)?;
    }
    let fitted = (0..m)
        .map(|i| {
            let yi = y.column(i).into_owned();
            if args.fit {
                let settings = FitSettings {
                    restarts: args.restarts,
                    seed: args.seed.wrapping_add(i as u64),
                    ..FitSettings::default()
                };
                fit_hyperparameters(kernel.as_ref(), noise, &x, &yi, &settings)
                    .map(|(gp, report)| (gp, Some(report)))
            } else {
                GpOutput::fit(kernel.box_clone(), noise, x.clone(), yi).map(|gp| (gp, None))
            }
            .map_err(with_flag_names)
        })
        .collect::<Result<Vec<_>>>()?;
    let (outputs, reports): (Vec<GpOutput>, Vec<Option<FitReport>>) = fitted.into_iter().unzip();
    let gp = MultiOutputGp::from_outputs(outputs, (0..d).collect(), d)?;
    check_outputs(gp.outputs(), &reports)?;
    print_outputs(&gp, &reports);
    let bound = match &bound_setup {
        Some((domain, settings, method)) => {
            Some(uniform_bound(&gp, domain, settings, method, args.fit)?)
        }
        None => None,
    };

    // Everything computed and checked finite; now write.
    let predictions = match &predict_at {
        Some(t) => {
            let path = args.predict.as_deref().unwrap_or(Path::new(""));
            Some(predict(&gp, bound.as_ref().map(|(b, _)| b), t, path)?)
        }
        None => None,
    };
    if let (Some((header, values)), Some(out)) = (&predictions, &args.out) {
        write_table(out, header, values)?;
    }
    if let Some(path) = &args.hyper_out {
        let mut h = hyper_json(gp.outputs(), &reports);
        h["inputs"] = json!(input_names);
        write_json(path, &h)?;
    }
    if let (Some((_, report)), Some(path)) = (&bound, &args.bound_out) {
        write_json(path, &bound_json(report, args.fit))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The box, the settings and the supremum method of `--bound`, checked before any work
/// (`d` inputs; a grid of about 20 000 nodes by default).
fn bound_setup(args: &LearnArgs, d: usize) -> Result<(Bounds, BoundSettings, SupremumMethod)> {
    let domain = parse_box(args.bound_box.as_deref().unwrap_or(&[]), d)?;
    let mut settings = BoundSettings::with_delta(args.delta.unwrap_or(f64::NAN));
    settings.lipschitz = args.lipschitz;
    settings.validate().map_err(|e| match e {
        Error::InvalidSetting { name, reason } => Error::setting(format!("--{name}"), reason),
        other => other,
    })?;
    let method = match args.method {
        MethodArg::Grid => SupremumMethod::Grid {
            points_per_axis: args
                .points
                .unwrap_or_else(|| (20_000f64.powf(1.0 / d as f64).floor() as usize).max(2)),
        },
        MethodArg::Sampled => SupremumMethod::Sampled {
            samples: args.points.unwrap_or(10_000),
            seed: args.seed,
        },
        MethodArg::Prior => SupremumMethod::Prior,
        MethodArg::BranchAndBound => SupremumMethod::BranchAndBound {
            rel_tol: 0.01,
            max_cells: args.points.unwrap_or(200_000),
        },
    };
    Ok((domain, settings, method))
}

/// The `--predict` table, with one column per GP input (`d`).
fn prediction_inputs(args: &LearnArgs, d: usize) -> Result<Option<Table>> {
    let Some(p) = &args.predict else {
        return Ok(None);
    };
    let t = read_table(p)?;
    if t.values.ncols() != d {
        return Err(Error::Data {
            path: p.clone(),
            row: Some(1),
            column: None,
            message: format!(
                "expected {d} columns (one per GP input), got {}",
                t.values.ncols()
            ),
        });
    }
    Ok(Some(t))
}

/// One line per output: kernel, data size, hyperparameters, evidence and jitter (and the
/// fit's report when there was one).
fn print_outputs(gp: &MultiOutputGp, reports: &[Option<FitReport>]) {
    for (i, o) in gp.outputs().iter().enumerate() {
        let th = o.kernel().log_hyperparameters();
        println!(
            "output {i}: {} kernel, N = {}, σ_f = {:.6}, ℓ = [{}], σ = {:.6}, log p(y) = {:.4}, jitter {:e}",
            o.kernel().name(),
            o.len(),
            th[0].exp(),
            th.iter()
                .skip(1)
                .map(|t| format!("{:.6}", t.exp()))
                .collect::<Vec<_>>()
                .join(", "),
            o.noise_std(),
            o.log_marginal_likelihood(),
            o.status().jitter
        );
        if let Some(report) = &reports[i] {
            print_fit(report);
        }
    }
}

/// Theorem 3's bound of `gp` on `domain` by `method`, checked finite and printed; `fitted`:
/// the hyperparameters were fitted on the same data (`--fit`), which the label says.
fn uniform_bound<'g>(
    gp: &'g MultiOutputGp,
    domain: &Bounds,
    settings: &BoundSettings,
    method: &SupremumMethod,
    fitted: bool,
) -> Result<(UniformErrorBound<'g>, BoundReport)> {
    let b = UniformErrorBound::new(gp, domain.clone(), settings.clone())?;
    let report = b.supremum(method)?;
    check_bound(&report)?;
    println!(
        "bound ({}, {}): Δ_(h−ν) = {:.6}, Δ_∂(h−ν) = {:.6}, δ = {}, τ = {:e}",
        report.method,
        report.label(fitted),
        report.value,
        report.gradient,
        report.delta,
        report.tau
    );
    Ok((b, report))
}

/// The prediction table at the rows of `t` (read from `path`): per output the mean, the
/// std, the gradient and (with a bound) the bound; every entry checked finite.
fn predict(
    gp: &MultiOutputGp,
    bound: Option<&UniformErrorBound<'_>>,
    t: &Table,
    path: &Path,
) -> Result<(Vec<String>, DMatrix<f64>)> {
    let (m, d) = (gp.outputs().len(), t.values.ncols());
    let mut header = Vec::new();
    for i in 0..m {
        header.push(format!("mean_{i}"));
        header.push(format!("std_{i}"));
        header.extend((0..d).map(|j| format!("grad_{i}_{j}")));
        if bound.is_some() {
            header.push(format!("bound_{i}"));
        }
    }
    let mut values = DMatrix::zeros(t.rows(), header.len());
    for r in 0..t.rows() {
        let z: Vec<f64> = t.values.row(r).iter().copied().collect();
        let point = bound.map(|b| b.at(&z));
        let mut row = Vec::with_capacity(header.len());
        for (i, o) in gp.outputs().iter().enumerate() {
            let p = o.predict(&z);
            row.push(p.mean);
            row.push(p.variance.sqrt());
            row.extend(p.gradient.iter().copied());
            if let Some(pb) = &point {
                row.push(pb.outputs[i]);
            }
        }
        for (c, v) in row.into_iter().enumerate() {
            let at = || format!("at {}:{} (x = {z:?})", path.display(), r + 2);
            values[(r, c)] = finite(v, || format!("prediction `{}`", header[c]), at)?;
        }
    }
    Ok((header, values))
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let text =
        serde_json::to_string_pretty(value).map_err(|e| Error::setting("json", e.to_string()))?;
    write_file_atomically(path, format!("{text}\n").as_bytes())
}
