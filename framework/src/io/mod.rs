//! Data files: numeric CSV tables with a header row, and content hashes.

mod csv_table;
mod digest;
mod text;

pub use csv_table::{Table, read_table, write_table};
pub use digest::sha256_hex;
pub use text::{TextError, line_column, read_text};
