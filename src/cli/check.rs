//! `cl1 check WORLD`: validate and summarise.

use std::path::Path;
use std::process::ExitCode;

use cl1::spec::Experiment;

/// Loads and validates the world file and prints its summary.
pub fn run(world: &Path) -> cl1::Result<ExitCode> {
    let experiment = Experiment::load(world)?;
    print!("{}", experiment.summary());
    println!("ok: {} is a valid world file", world.display());
    Ok(ExitCode::SUCCESS)
}
