//! Reports: figures (plotters, PNG and SVG) and atomic output files.

mod atomic;
mod coordinates;
mod figure;
mod font;
mod legend;
pub mod output_dir;
mod series_figure;
mod world_figure;

pub use atomic::{
    remove_live_temporaries, remove_stale_temporaries, write_atomically, write_dir_atomically,
    write_file_atomically, write_new_dir_atomically,
};
pub use coordinates::{PositionLabels, coordinate_label, state_tube};
pub use figure::FigureFormat;
pub use series_figure::{Panel, Series, save_series_panels};
pub use world_figure::WorldFigure;
