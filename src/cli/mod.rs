//! Command-line arguments and dispatch (README.md, "Set up and run").

mod bench;
mod bench_paced;
mod certify;
mod check;
pub mod exit;
mod learn;
mod learn_report;
mod machine_gaps;
pub mod memory;
mod merge;
mod metric;
mod open_files;
mod plan;
mod plugin_new;
mod plugins;
mod quantiles;
mod render;
mod run;
mod shard;
pub mod signals;
mod trust;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Safe simultaneous learning and control: contraction-theory L1-adaptive control with
/// Gaussian-process learning (CL1-GP).
#[derive(Debug, Parser)]
#[command(name = "cl1", version, about, long_about = None)]
pub struct Cli {
    /// Without a command, `cl1` runs the embedded Dubins-car forest (`cl1 run`).
    #[command(subcommand)]
    command: Option<Command>,
    /// Load this plugin library first (repeatable): its components become known (`--system`,
    /// `--kernel`), and a world file naming the same file may open it (explicit trust).
    #[arg(long = "plugin", value_name = "PATH", global = true)]
    plugins: Vec<PathBuf>,
    /// Trust every plugin library a world file names, pinned or not (a pin that is present
    /// must still match). Without it, a world file's library is opened only when its entry
    /// pins it with a matching `sha256` or `--plugin` names it.
    #[arg(long, global = true)]
    trust_world_plugins: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The real-time budget: latency of each part of a CL1-GP control step.
    Bench {
        /// Print the measurements as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Certify the tube ρ (prior bound, then each GP batch with ω and Γ/T_s fixed).
    Certify {
        /// The world file (TOML).
        world: PathBuf,
        /// Output directory (default out/<world name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Target ε of the filter condition (a share of ρ, the bound on ‖x − x_d‖); overrides
        /// `[certificate].epsilon`.
        #[arg(long)]
        epsilon: Option<f64>,
        /// Target ρ_a of the adaptation condition (a share of ρ, the bound on ‖x − x_d‖);
        /// overrides `[certificate].rho_a`.
        #[arg(long)]
        rho_a: Option<f64>,
        /// How suprema are taken, `rigorous` or `sampled`; overrides `[certificate].suprema`.
        #[arg(long)]
        suprema: Option<String>,
        /// Search the control rate, the filter bandwidth and the targets ε, ρ_a for the
        /// smallest certified prior ρ, say what limits it and print the world-file lines
        /// (writes nothing).
        #[arg(long)]
        design: bool,
        /// With --design: the control rates (Hz) to try (the world's is always added).
        #[arg(long, value_delimiter = ',', default_value = "250,500,1000,2000")]
        rates: Vec<f64>,
        /// With --design: the products ω·T_s of filter bandwidth and control period to try
        /// (the world's is always added).
        #[arg(
            long = "omega-ts",
            value_delimiter = ',',
            default_value = "0.05,0.1,0.2,0.3"
        )]
        omega_ts: Vec<f64>,
    },
    /// Validate a world file and summarise it (system, dimensions, obstacles, modes).
    Check {
        /// The world file (TOML).
        world: PathBuf,
    },
    /// Fit one GP per output on CSV data, predict, and report the uniform error bounds.
    Learn(Box<learn::LearnArgs>),
    /// Contraction metrics: synthesis (SDP), verification, evaluation.
    Metric {
        #[command(subcommand)]
        command: MetricCommand,
    },
    /// Plan with the world file's [planner] (ALTRO or BIT*) around the tube-inflated
    /// obstacles; writes DIR/plan.csv, DIR/plan.json and DIR/plan.svg.
    Plan {
        /// The world file (TOML).
        world: PathBuf,
        /// Tube radius the obstacles are inflated by, in the world's position units; default:
        /// the planner section's `tube_radius`.
        #[arg(long, allow_negative_numbers = true)]
        rho: Option<f64>,
        /// Plan on the learned mean of this many samples of the world's truth.
        #[arg(long)]
        data_size: Option<usize>,
        /// Output directory (written to a temporary directory, then renamed into place).
        #[arg(long)]
        out: PathBuf,
    },
    /// Merge the shards of a split Monte Carlo (`cl1 run --shard K/N`) into the outputs a
    /// single `cl1 run` of the same runs writes.
    Merge {
        /// The shards' output directories (each holding partial.json and plan.json).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The world file (default: the path the shards recorded).
        #[arg(long)]
        world: Option<PathBuf>,
        /// Output directory (default out/<world name>/).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Plugin libraries: what is built in and what a library (`--plugin PATH`) provides,
    /// pinning a world's libraries, scaffolding a new plugin crate.
    Plugins {
        #[command(subcommand)]
        command: PluginsCommand,
    },
    /// Run a world's experiment end to end: learn, certify, plan, track a Monte Carlo in
    /// every mode, and write results.json, the runs and the figures.
    Run(Box<run::RunArgs>),
    /// Draw a world file's obstacles, bounds, start and goal.
    Render {
        /// The world file (TOML).
        world: PathBuf,
        /// Output figure; the extension picks the format (.png or .svg).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Debug, Subcommand)]
enum PluginsCommand {
    /// The built-in components and, per `--plugin` library, its versions and components.
    List,
    /// Scaffold a plugin crate (a double integrator with analytic Jacobians and their tests,
    /// its drag truth, an example world), add it to the workspace's members and print the
    /// commands from there to a certified run (docs/writing_plugins.md).
    New {
        /// The package name (a crate name: ASCII letters, digits, `_`, `-`).
        name: String,
        /// Its directory (default plugins/NAME under the workspace root).
        #[arg(long)]
        path: Option<PathBuf>,
    },
    /// Show each library a world file's `[[plugins]]` names (path, size, the declaration
    /// read from the file without running it) and its sha256; `--write` pins them into the
    /// file, changing nothing else in it.
    Pin {
        /// The world file (TOML).
        world: PathBuf,
        /// Write the `sha256` pins into the world file (atomically).
        #[arg(long)]
        write: bool,
    },
}

#[derive(Debug, Subcommand)]
enum MetricCommand {
    /// Synthesise a dual metric W(x) by a sampled-state SDP (Clarabel) and verify it.
    Synth {
        /// The system's registered name (e.g. dubins_car, planar_quadrotor, cart_pole, or a
        /// `--plugin` library's).
        #[arg(long)]
        system: String,
        /// Contraction rate λ (default: the system's preset).
        #[arg(long)]
        lambda: Option<f64>,
        /// Search the largest feasible λ in LO:HI by bisection (needs --condition-cap).
        #[arg(long)]
        search_lambda: Option<String>,
        /// constant | car_trig[:H,V] | polynomial[:DEGREE][@I,J,..].
        #[arg(long)]
        basis: Option<String>,
        /// Synthesis box, one LO:HI per state (empty side = unbounded), e.g. `:,:,-3.15:3.15,0.5:3`.
        #[arg(long = "box", allow_hyphen_values = true)]
        domain: Option<String>,
        /// Margin ε of the contraction condition C1.
        #[arg(long)]
        epsilon: Option<f64>,
        /// Samples per coordinate the metric depends on.
        #[arg(long)]
        samples: Option<usize>,
        /// Cap on the condition number w̄/w̲.
        #[arg(long)]
        condition_cap: Option<f64>,
        /// Output metric JSON.
        #[arg(long)]
        out: PathBuf,
    },
    /// Verify a metric on a denser grid plus random states: exit 0 pass, 1 fail.
    Verify {
        /// The metric JSON.
        #[arg(long)]
        metric: PathBuf,
        /// Grid points per bounded coordinate (default: 4× denser than the synthesis).
        #[arg(long)]
        samples: Option<usize>,
        /// Random states checked in addition to the grid.
        #[arg(long, default_value_t = 2000)]
        random: usize,
        /// Wall-clock budget (s): the check stops at it and fails (exit 1), saying how far it
        /// got.
        #[arg(long, default_value_t = 600.0)]
        time_budget: f64,
    },
    /// Evaluate W and ∂W/∂x at the states of a CSV (header row, one column per state).
    Eval {
        /// The metric JSON.
        #[arg(long)]
        metric: PathBuf,
        /// Input CSV of states.
        #[arg(long)]
        states: PathBuf,
        /// Output CSV: W_r_c then dW_r_c_dx_k (0-based).
        #[arg(long)]
        out: PathBuf,
    },
}

/// A command-line usage error printed as one line (help and version are printed whole);
/// returns the exit status (2 for an error, 0 for help and version).
pub fn usage_error(e: &clap::Error) -> u8 {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return u8::try_from(e.exit_code()).unwrap_or(2);
    }
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines.next().unwrap_or("error: bad arguments").to_string();
    let mut line = first;
    let rest: Vec<&str> = lines.collect();
    for tip in rest.iter().filter(|l| l.starts_with("tip:")) {
        line.push_str(&format!(" ({tip})"));
    }
    // `Usage: cl1 learn [OPTIONS]` → `cl1 learn --help`.
    let command: Vec<&str> = rest
        .iter()
        .find_map(|l| l.strip_prefix("Usage: "))
        .map(|u| {
            u.split_whitespace()
                .take_while(|w| !w.starts_with(['[', '<', '-']))
                .collect()
        })
        .unwrap_or_else(|| vec!["cl1"]);
    line.push_str(&format!("; see `{} --help`", command.join(" ")));
    eprintln!("{}", cl1::input_error::one_line(&line));
    u8::try_from(e.exit_code()).unwrap_or(2)
}

/// The status of an [`ExitCode`] (std keeps the number private; the commands use only
/// `ExitCode::SUCCESS` and `ExitCode::from(n)`, which compare equal to themselves).
fn status_of(code: ExitCode) -> u8 {
    (0..=u8::MAX)
        .find(|&n| ExitCode::from(n) == code)
        .unwrap_or(1)
}

/// Runs one command; returns its exit status.
pub fn run(cli: Cli) -> cl1::Result<u8> {
    command(cli).map(status_of)
}

/// The worker threads of a command that computes (and so maps OpenBLAS's buffers and a malloc
/// arena per thread), `None` for one that only reads and draws.
fn computing_threads(command: Option<&Command>) -> Option<usize> {
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    match command {
        None => Some(cores),
        Some(Command::Run(args)) => Some(args.jobs.unwrap_or(cores)),
        Some(
            Command::Bench { .. }
            | Command::Certify { .. }
            | Command::Learn(_)
            | Command::Merge { .. }
            | Command::Plan { .. },
        ) => Some(cores),
        Some(Command::Metric { command }) => {
            (!matches!(command, MetricCommand::Eval { .. })).then_some(cores)
        }
        Some(Command::Check { .. } | Command::Plugins { .. } | Command::Render { .. }) => None,
    }
}

/// Dispatches one command.
fn command(cli: Cli) -> cl1::Result<ExitCode> {
    open_files::check()?;
    if let Some(threads) = computing_threads(cli.command.as_ref()) {
        memory::check_address_space(threads)?;
    }
    let libraries = cli
        .plugins
        .iter()
        .map(|p| cl1::plugin::load(p))
        .collect::<cl1::Result<Vec<_>>>()?;
    trust::grant(cli.trust_world_plugins, &libraries)?;
    let Some(command) = cli.command else {
        return run::run(&run::RunArgs::default());
    };
    match command {
        Command::Run(args) => run::run(&args),
        Command::Merge { dirs, world, out } => merge::run(&dirs, world.as_deref(), out),
        Command::Plugins {
            command: PluginsCommand::List,
        } => plugins::list(&libraries),
        Command::Plugins {
            command: PluginsCommand::Pin { world, write },
        } => plugins::pin(&world, write),
        Command::Plugins {
            command: PluginsCommand::New { name, path },
        } => plugin_new::run(&name, path.as_deref()),
        Command::Bench { json } => bench::run(json),
        Command::Certify {
            world,
            out,
            epsilon,
            rho_a,
            suprema,
            design,
            rates,
            omega_ts,
        } => {
            if design {
                certify::design(&world, suprema.as_deref(), rates, omega_ts)
            } else {
                certify::run(&world, out, epsilon, rho_a, suprema.as_deref())
            }
        }
        Command::Check { world } => check::run(&world),
        Command::Learn(args) => learn::run(&args),
        Command::Render { world, out } => render::run(&world, &out),
        Command::Metric { command } => run_metric(command),
        Command::Plan {
            world,
            rho,
            data_size,
            out,
        } => plan::run(&world, rho, data_size, &out),
    }
}

/// Runs one `cl1 metric` command.
fn run_metric(command: MetricCommand) -> cl1::Result<ExitCode> {
    match command {
        MetricCommand::Synth {
            system,
            lambda,
            search_lambda,
            basis,
            domain,
            epsilon,
            samples,
            condition_cap,
            out,
        } => {
            let opts = metric::SynthOptions {
                system,
                lambda,
                search: search_lambda,
                basis,
                domain,
                epsilon,
                samples,
                condition_cap,
            };
            metric::synth(&opts, &out)
        }
        MetricCommand::Verify {
            metric: path,
            samples,
            random,
            time_budget,
        } => metric::verify_file(&path, samples, random, time_budget),
        MetricCommand::Eval {
            metric: path,
            states,
            out,
        } => metric::eval(&path, &states, &out),
    }
}
