//! World files: the TOML schema, its components, and validation into a checked
//! [`Experiment`] before anything runs (design.md §5).

mod error;

pub use error::SpecError;
