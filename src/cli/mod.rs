//! Command-line arguments and dispatch (design.md §6).

mod check;
mod plan;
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
    /// Plan with the world file's [planner] (ALTRO or BIT*) around the tube-inflated
    /// obstacles; writes DIR/plan.csv, DIR/plan.json and DIR/plan.svg.
    Plan {
        /// The world file (TOML).
        world: PathBuf,
        /// Tube radius ρ (m); default: the planner section's `tube_radius`.
        #[arg(long, allow_negative_numbers = true)]
        rho: Option<f64>,
        /// Output directory (written to a temporary directory, then renamed into place).
        #[arg(long)]
        out: PathBuf,
    },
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
        Command::Render { world, out } => render::run(&world, &out),
        Command::Plan { world, rho, out } => plan::run(&world, rho, &out),
    }
}
