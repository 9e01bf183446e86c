//! `cl1 run [WORLD] [--out DIR] [--runs N] [--seed S] [--jobs J] [--modes ..] [--quiet]
//! [--json] [--write-plan PLAN | --shard K/N [--plan PLAN]]`: the paper's experiments end to end
//! (learn → certify → plan → track → report); the sharded forms are in `shard.rs`.
//! Without WORLD it runs the embedded copy of `worlds/dubins_forest.toml`.
//!
//! Outputs go to DIR (default `out/<world name>/`), written into a temporary directory and
//! renamed into place only when complete, so an interrupted run leaves no partial output.
//! Exit status: 0 when every certified (`cl1`, `cl1_gp`) run stayed in its tube and hit
//! nothing, 1 when one did not (the results are still written), 2 on bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use cl1::experiment::{
    ExperimentOutcome, OverrideNames, Progress, RunOptions, RunOverrides, Silent, TraceSelection,
    results_json, run_experiment, write_outputs,
};
use cl1::report::{PositionLabels, coordinate_label, write_dir_atomically};
use cl1::spec::{Command, Experiment};
use cl1::{Error, Result};
use indicatif::{ProgressBar, ProgressStyle};

/// The embedded default experiment.
const FOREST: &str = include_str!("../../worlds/dubins_forest.toml");

/// The command's arguments.
#[derive(Debug, Default, clap::Args)]
pub struct RunArgs {
    /// The world file (TOML); default: the embedded Dubins-car forest.
    pub world: Option<PathBuf>,
    /// Output directory (default out/<world name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Monte Carlo runs per mode (default: the world file's, 10).
    #[arg(long)]
    pub runs: Option<usize>,
    /// Master seed (default: the world file's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads for the runs (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Comma-separated modes: ccm,ccm_own_plan,cl1,cl1_gp (default: the world file's).
    #[arg(long, value_delimiter = ',')]
    pub modes: Option<Vec<String>>,
    /// Which runs keep their full trace (runs/<label>_<k>.csv, the figures): none, failed,
    /// sample (default: the first 10 runs of every mode and every failed run) or all. Every
    /// run's summary is in results.json and runs.csv whatever this says.
    #[arg(long, value_parser = parse_traces)]
    pub traces: Option<TraceSelection>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Print results.json to stdout (implies no progress bars and no table).
    #[arg(long)]
    pub json: bool,
    /// Learn, certify and plan only, and write the plan file (plan.json) that shards read;
    /// nothing is tracked.
    #[arg(long, value_name = "PLAN_JSON", conflicts_with_all = ["shard", "plan"])]
    pub write_plan: Option<PathBuf>,
    /// Track only the runs of shard K of N (run k when k mod N = K − 1; seeds depend on the
    /// run index only) and write DIR/partial.json and DIR/plan.json for `cl1 merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<cl1::experiment::Shard>,
    /// The plan file to track (from --write-plan): the certify and plan stages are not
    /// recomputed, so every shard tracks the same plans. Without it a shard certifies and
    /// plans itself (deterministically; `cl1 merge` checks that all shards agree).
    #[arg(long, value_name = "PLAN_JSON", requires = "shard")]
    pub plan: Option<PathBuf>,
}

/// indicatif bars, one per stage, on stderr.
pub(super) struct Bars {
    current: Mutex<Option<ProgressBar>>,
}

impl Bars {
    /// No bar yet.
    pub(super) fn new() -> Self {
        Self {
            current: Mutex::new(None),
        }
    }
}

impl Progress for Bars {
    fn begin(&self, stage: &str, total: u64) {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{prefix:>15} [{bar:30}] {pos}/{len} {elapsed_precise}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(stage.to_string());
        bar.enable_steady_tick(Duration::from_millis(200));
        *self.current.lock().expect("progress lock") = Some(bar);
    }
    fn advance(&self) {
        if let Some(b) = &*self.current.lock().expect("progress lock") {
            b.inc(1);
        }
    }
    fn end(&self) {
        if let Some(b) = self.current.lock().expect("progress lock").take() {
            b.finish();
        }
    }
}

fn parse_traces(name: &str) -> std::result::Result<TraceSelection, String> {
    TraceSelection::from_name(name)
        .ok_or_else(|| format!("expected none, failed, sample or all, got `{name}`"))
}

pub(super) fn load(world: Option<&Path>) -> Result<Experiment> {
    match world {
        Some(p) => super::trust::load_world(p),
        None => Experiment::parse(FOREST, Path::new("worlds/dubins_forest.toml (embedded)")),
    }
}

/// The summary table: `ρ` and the position tube side by side, runs that left any uniform
/// tube (`ρ`, `ρ_position` or a coordinate margin) and any decaying one (`ρ(t)`,
/// `ρ_position(t)` or a `ρ_i(t)`), saturated runs and whether that voids a certified
/// guarantee.
fn table(outcome: &ExperimentOutcome, position_unit: &str) {
    println!(
        "\n{:<14} {:>7} {:>9} {:>9} {:>9} {:>10} {:>10} {:>11} {:>10} {:>15} {:>10}",
        "mode",
        "ρ",
        coordinate_label("ρ_pos", position_unit),
        "success",
        "collided",
        "left tube",
        "left ρ(t)",
        "max ‖e‖/ρ",
        "saturated",
        "guarantee",
        "plan cost"
    );
    for (m, p) in outcome.results.modes.iter().zip(&outcome.results.plans) {
        let s = &m.summary;
        let left = s
            .runs_with_tube_violations
            .max(s.runs_with_position_violations)
            .max(s.runs_with_coordinate_violations);
        let guarantee = match (m.certified, p.solved, s.guarantee_void) {
            (false, _, _) => "not certified".to_string(),
            (true, false, _) => "no plan".to_string(),
            (true, true, 0) => "holds".to_string(),
            (true, true, v) => format!("VOID ({v} runs)"),
        };
        println!(
            "{:<14} {:>7.3} {:>9.3} {:>5}/{:<3} {:>9} {:>10} {:>10} {:>11.3} {:>10} {:>15} {:>10}",
            m.label,
            m.rho,
            m.rho_position,
            s.reached_goal,
            s.runs,
            s.collisions,
            left,
            s.runs_outside_a_decaying_tube,
            s.max_error_over_rho,
            s.saturated_runs,
            guarantee,
            p.cost
                .map_or_else(|| p.status.clone(), |c| format!("{c:.3}")),
        );
    }
    for m in outcome
        .results
        .modes
        .iter()
        .filter(|m| m.plan_of != m.label)
    {
        println!(
            "{} tracks the plan of {} (the same path; ρ above is the tube it is monitored against)",
            m.label, m.plan_of
        );
    }
    // The empirical violation rate of the certified modes, against the certificate's δ.
    let delta = outcome.certificates.prior.delta;
    for m in outcome.results.modes.iter().filter(|m| m.certified) {
        let s = &m.summary;
        if let Some(u) = s.violation_rate_upper_95 {
            println!(
                "{:<14} {}/{} runs left a tube; violation probability ≤ {:.4} (95 % Clopper–Pearson) vs δ = {delta}",
                m.label, s.runs_outside_a_tube, s.runs, u
            );
        }
        if let Some(u) = s.decaying_violation_rate_upper_95 {
            println!(
                "{:<14} {}/{} runs left a decaying tube ρ(t), ρ_position(t) or ρ_i(t); violation probability ≤ {:.4} (95 % Clopper–Pearson) vs δ = {delta}",
                m.label, s.runs_outside_a_decaying_tube, s.runs, u
            );
        }
    }
}

/// The last line's verdict: a certified mode that could not be planned is said so, apart
/// from certified runs that broke their guarantee.
fn verdict(r: &cl1::experiment::ExperimentResults) -> String {
    if r.certified_runs_safe {
        return "every certified mode planned, and every certified run stayed in its tubes without saturating".to_string();
    }
    let unplanned: Vec<&str> = r
        .certified_failures
        .iter()
        .filter(|f| {
            r.unplanned_modes
                .iter()
                .any(|m| f.starts_with(&format!("{m}: ")))
        })
        .map(String::as_str)
        .collect();
    let broken: Vec<&str> = r
        .certified_failures
        .iter()
        .map(String::as_str)
        .filter(|f| !unplanned.contains(f))
        .collect();
    let mut parts = Vec::new();
    if !unplanned.is_empty() {
        parts.push(format!("NOT PLANNED, so not run: {}", unplanned.join("; ")));
    }
    if !broken.is_empty() {
        parts.push(format!(
            "CERTIFIED GUARANTEE NOT MET: {}",
            broken.join("; ")
        ));
    }
    parts.join(". ")
}

/// The command line's `--seed`, `--runs` and `--modes` applied to the world file's
/// experiment, refused beyond its limits (naming the flag) before any work is spent.
pub(super) fn apply_overrides(experiment: &mut Experiment, args: &RunArgs) -> Result<()> {
    experiment.require(Command::Run)?;
    RunOverrides {
        seed: args.seed,
        runs: args.runs,
        modes: args.modes.clone(),
    }
    .apply(experiment, OverrideNames::CLI)
}

/// Runs `cl1 run`.
pub fn run(args: &RunArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let mut experiment = load(args.world.as_deref())?;
    if args.jobs == Some(0) {
        return Err(Error::setting("--jobs", "expected at least one thread"));
    }
    apply_overrides(&mut experiment, args)?;
    if args.write_plan.is_some() || args.shard.is_some() {
        return super::shard::run(&experiment, args);
    }
    let options = RunOptions {
        jobs: args.jobs,
        traces: args.traces.unwrap_or_default(),
        ..RunOptions::default()
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&experiment.name));
    // Before any work: the directory must be absent, empty or cl1's, and writable.
    cl1::report::output_dir::check_destination(&out)?;
    let quiet = args.quiet || args.json;
    let bars = Bars {
        current: Mutex::new(None),
    };
    let progress: &dyn Progress = if quiet { &Silent } else { &bars };
    let outcome = run_experiment(&experiment, &options, progress)?;
    let write_start = Instant::now();
    write_dir_atomically(&out, |dir| write_outputs(dir, &experiment, &outcome))?;
    let write_time = write_start.elapsed().as_secs_f64();
    if args.json {
        print!("{}", results_json(&outcome));
    } else {
        table(
            &outcome,
            PositionLabels::of(experiment.system.as_ref()).unit(),
        );
        let stages: Vec<String> = outcome
            .timings
            .iter()
            .map(|s| format!("{} {:.2} s", s.name, s.seconds))
            .chain(std::iter::once(format!("outputs {write_time:.2} s")))
            .collect();
        println!(
            "\n{}",
            cl1::certify::rigour_line(outcome.certificates.all())
        );
        if !outcome.convergence.converged() {
            println!("{}", outcome.convergence.describe());
        }
        println!(
            "\n{}: {} in {:.2} s ({}); wrote {}",
            experiment.name,
            verdict(&outcome.results),
            start.elapsed().as_secs_f64(),
            stages.join(", "),
            out.display()
        );
    }
    Ok(if outcome.results.certified_runs_safe {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
