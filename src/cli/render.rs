//! `cl1 render WORLD --out FILE.svg|FILE.png`: draw the world.

use std::path::Path;
use std::process::ExitCode;

use cl1::report::{FigureFormat, PositionLabels, WorldFigure};

/// Draws the world of a validated world file to `out`.
pub fn run(world: &Path, out: &Path) -> cl1::Result<ExitCode> {
    FigureFormat::from_path(out)?;
    cl1::report::output_dir::check_file_destination(out)?;
    let experiment = super::trust::load_world(world)?;
    let title = format!("{} ({})", experiment.name, experiment.system.name());
    WorldFigure::new(
        &experiment.world,
        experiment.start_position(),
        experiment.goal,
        title,
    )
    .coordinates(PositionLabels::of(experiment.system.as_ref()))
    .save(out)?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
