//! `cl1 check WORLD`: validate and summarise. A world file naming plugin libraries that are
//! not trusted is validated without them (they are never opened): what could not be
//! validated is listed, and the exit status is 2, since the file cannot run as it is.

use std::path::Path;
use std::process::ExitCode;

use cl1::spec::{Experiment, WorldCheck};

/// Loads and validates the world file and prints its summary.
pub fn run(world: &Path) -> cl1::Result<ExitCode> {
    match Experiment::inspect(world, super::trust::policy())? {
        WorldCheck::Complete(experiment) => {
            print!("{}", experiment.summary());
            println!("ok: {} is a valid world file", world.display());
            Ok(ExitCode::SUCCESS)
        }
        WorldCheck::Partial(partial) => {
            print!("{}", partial.report());
            Err(partial.refusal.into())
        }
    }
}
