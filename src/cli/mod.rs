//! Command-line arguments and dispatch (design.md §6).

mod check;
mod learn;
mod render;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Safe simultaneous learning and control: contraction-theory L1-adaptive control with
/// Gaussian-process learning (CL1-GP).
#[derive(Debug, Parser)]
#[command(name = "cl1", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a world file and summarise it (system, dimensions, obstacles, modes).
    Check {
        /// The world file (TOML).
        world: PathBuf,
    },
    /// Fit one GP per output on CSV data, predict, and report the uniform error bounds.
    Learn(Box<learn::LearnArgs>),
    /// Draw a world file's obstacles, bounds, start and goal.
    Render {
        /// The world file (TOML).
        world: PathBuf,
        /// Output figure; the extension picks the format (.png or .svg).
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs one command.
pub fn run(cli: Cli) -> cl1::Result<ExitCode> {
    match cli.command {
        Command::Check { world } => check::run(&world),
        Command::Learn(args) => learn::run(&args),
        Command::Render { world, out } => render::run(&world, &out),
    }
}
