//! `cl1 merge DIR... [--world WORLD] [--out DIR]`: the shards of one split (each DIR written
//! by `cl1 run --shard K/N`) assembled into results.json, runs.csv, the run traces and the
//! figures — byte-identical to what a single `cl1 run` of the same runs writes.
//!
//! The world file is reopened (from the path the shards recorded, or `--world`) and must
//! have the hash the shards ran; the learn stage is recomputed from it (deterministic); the
//! plans and certificates are the shards' `plan.json`, which must be one and the same.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cl1::experiment::{PartialRuns, merge_shards, write_outputs};
use cl1::report::write_dir_atomically;
use cl1::{Error, Result};

use super::shard::{PARTIAL, PLAN, read_plan};

/// Runs `cl1 merge`.
pub fn run(dirs: &[PathBuf], world: Option<&Path>, out: Option<PathBuf>) -> Result<ExitCode> {
    if dirs.is_empty() {
        return Err(Error::setting(
            "DIR",
            "expected the shards' output directories",
        ));
    }
    let partials = dirs
        .iter()
        .map(|d| {
            let path = d.join(PARTIAL);
            let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
            PartialRuns::from_json(&text, &path.display().to_string())
        })
        .collect::<Result<Vec<_>>>()?;
    let plan = read_plan(&dirs[0].join(PLAN))?;
    for d in &dirs[1..] {
        if read_plan(&d.join(PLAN))?.digest() != plan.digest() {
            return Err(Error::setting(
                "merge",
                format!(
                    "{} holds another plan than {}: the shards did not track the same plans",
                    d.join(PLAN).display(),
                    dirs[0].join(PLAN).display()
                ),
            ));
        }
    }
    let world = world
        .map(Path::to_path_buf)
        .or_else(|| partials[0].world_file.clone());
    let mut experiment = super::run::load(world.as_deref())?;
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(&experiment.name));
    // Before any work: the directory must be absent, empty or cl1's, and writable.
    cl1::report::output_dir::check_destination(&out)?;
    let outcome = merge_shards(&mut experiment, plan, partials)?;
    write_dir_atomically(&out, |dir| write_outputs(dir, &experiment, &outcome))?;
    println!(
        "{}: merged {} shards, {} runs per mode; wrote {}",
        experiment.name,
        dirs.len(),
        experiment.monte_carlo.runs,
        out.display()
    );
    Ok(if outcome.results.certified_runs_safe {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
