//! Data files: numeric CSV tables with a header row.

mod csv_table;

pub use csv_table::{Table, read_table, write_table};
