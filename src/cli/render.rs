//! `cl1 render WORLD --out FILE.svg|FILE.png`: draw the world.

use std::path::Path;
use std::process::ExitCode;

use cl1::report::{FigureFormat, WorldFigure};

/// Draws the world of a validated world file to `out`.
pub fn run(world: &Path, out: &Path) -> cl1::Result<ExitCode> {
    FigureFormat::from_path(out)?;
    let experiment = super::trust::load_world(world)?;
    let title = format!("{} ({})", experiment.name, experiment.system.name());
    let names = experiment.system.state_names();
    let [i, j] = experiment.system.position_coordinates();
    let axis = |k: usize| format!("{} [m]", names[k].strip_prefix("p_").unwrap_or(&names[k]));
    WorldFigure::new(
        &experiment.world,
        experiment.start_position(),
        experiment.goal,
        title,
    )
    .axis_labels(axis(i), axis(j))
    .save(out)?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
