//! `cl1 run WORLD --write-plan PLAN_JSON` and `cl1 run WORLD --shard K/N [--plan PLAN_JSON]
//! --out DIR`: the Monte Carlo split over machines. The first certifies and plans once and
//! writes the plan file; each shard learns (deterministically), reads the plan file (or
//! certifies and plans itself), tracks only its runs and writes `DIR/partial.json` and
//! `DIR/plan.json`; `cl1 merge` assembles the shards into the outputs of a single run
//! (`cl1::experiment::{prepare_plan, run_shard, merge_shards}`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cl1::experiment::{
    Experiment, PlanFile, Progress, RunOptions, Silent, prepare_plan, run_shard,
};
use cl1::report::{write_dir_atomically, write_file_atomically};
use cl1::{Error, Result};

use super::run::{Bars, RunArgs};

/// The file name of a shard's runs.
pub const PARTIAL: &str = "partial.json";
/// The file name of the plan a shard tracked.
pub const PLAN: &str = "plan.json";

/// Runs the sharded forms of `cl1 run`.
pub fn run(experiment: &Experiment, args: &RunArgs) -> Result<ExitCode> {
    let bars = Bars::new();
    let progress: &dyn Progress = if args.quiet || args.json {
        &Silent
    } else {
        &bars
    };
    if let Some(path) = &args.write_plan {
        cl1::report::output_dir::check_file_destination(path)?;
        let plan = prepare_plan(experiment, progress)?;
        write_file_atomically(path, plan.to_json().as_bytes())?;
        if !args.quiet {
            println!(
                "{}: certified and planned {} mode entries ({}); wrote {}",
                experiment.name,
                plan.entries.len(),
                plan.convergence.describe(),
                path.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let shard = args
        .shard
        .ok_or_else(|| Error::setting("--shard", "expected K/N"))?;
    // Before any work: N ≤ runs per mode (after --runs), so nothing is sized by a huge N.
    shard.check_runs(experiment.monte_carlo.runs, "--shard")?;
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(format!(
            "{}_shard_{}_of_{}",
            experiment.name, shard.index, shard.count
        ))
    });
    // Before any work: the directory must be absent, empty or cl1's, and writable.
    cl1::report::output_dir::check_destination(&out)?;
    let plan = args.plan.as_deref().map(read_plan).transpose()?;
    let options = RunOptions {
        jobs: args.jobs,
        traces: args.traces.unwrap_or_default(),
        shard: Some(shard),
        ..RunOptions::default()
    };
    let (plan, mut partial) = run_shard(experiment, plan, &options, progress)?;
    partial.world_file = args
        .world
        .as_deref()
        .map(|p| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()));
    write_dir_atomically(&out, |dir| {
        std::fs::write(dir.join(PLAN), plan.to_json()).map_err(|e| Error::io(dir, e))?;
        std::fs::write(dir.join(PARTIAL), partial.to_json()).map_err(|e| Error::io(dir, e))
    })?;
    if !args.quiet {
        println!(
            "{}: shard {shard} tracked {} runs; wrote {}",
            experiment.name,
            partial.runs.len(),
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// A plan file from disk.
pub fn read_plan(path: &Path) -> Result<PlanFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    PlanFile::from_json(&text, &path.display().to_string())
}
