//! Numeric CSV tables (header row, one record per line), read with the `csv` crate.
//!
//! Every malformed input is an [`Error::Data`] naming the file, the line (the header is
//! line one) and the column: ragged rows, non-numbers, NaN or infinite values, an empty
//! table. Writing goes through a temporary file renamed into place.

use std::path::Path;

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::input_error::elide;
use crate::report::write_file_atomically;

/// A numeric table: column names and a `rows × columns` matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names from the header.
    pub header: Vec<String>,
    /// One row per record.
    pub values: DMatrix<f64>,
}

impl Table {
    /// Index of the column named `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Number of records.
    pub fn rows(&self) -> usize {
        self.values.nrows()
    }
}

fn data_error(
    path: &Path,
    row: Option<usize>,
    column: Option<String>,
    message: impl Into<String>,
) -> Error {
    Error::Data {
        path: path.to_path_buf(),
        row,
        column,
        message: message.into(),
    }
}

/// The finite number in `field` (row `line`, column `column` of the file at `path`); a
/// refusal quotes the field and the column name elided beyond 80 characters.
fn finite_field(path: &Path, line: usize, column: &str, field: &str) -> Result<f64> {
    let refuse = |what: &str| {
        data_error(
            path,
            Some(line),
            Some(elide(column)),
            format!("expected {what}, got `{}`", elide(field)),
        )
    };
    let v: f64 = field.parse().map_err(|_| refuse("a number"))?;
    if !v.is_finite() {
        return Err(refuse("a finite number"));
    }
    Ok(v)
}

/// Reads a numeric CSV table with a header row.
pub fn read_table(path: &Path) -> Result<Table> {
    let file = super::text::open_regular(path)
        .map_err(|e| data_error(path, None, None, format!("cannot open: {e}")))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(file);
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| data_error(path, Some(1), None, format!("unreadable header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    if header.is_empty() || header.iter().all(|h| h.is_empty()) {
        return Err(data_error(
            path,
            Some(1),
            None,
            "expected a header row naming the columns",
        ));
    }
    if let Some(i) = header.iter().position(|h| h.is_empty()) {
        return Err(data_error(
            path,
            Some(1),
            Some(format!("{}", i + 1)),
            "empty column name in the header",
        ));
    }
    let cols = header.len();
    let mut values = Vec::new();
    let mut rows = 0;
    for (r, record) in reader.records().enumerate() {
        let line = r + 2;
        let record = record
            .map_err(|e| data_error(path, Some(line), None, format!("unreadable record: {e}")))?;
        if record.len() != cols {
            return Err(data_error(
                path,
                Some(line),
                None,
                format!(
                    "expected {cols} fields (as in the header), got {}",
                    record.len()
                ),
            ));
        }
        for (c, field) in record.iter().enumerate() {
            values.push(finite_field(path, line, &header[c], field)?);
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(data_error(
            path,
            None,
            None,
            "the table has a header but no data rows",
        ));
    }
    Ok(Table {
        header,
        values: DMatrix::from_row_slice(rows, cols, &values),
    })
}

/// Writes a table (header plus rows, full precision) atomically.
pub fn write_table(path: &Path, header: &[String], values: &DMatrix<f64>) -> Result<()> {
    let io = |e: csv::Error| Error::io(path, std::io::Error::other(e));
    // The csv writer quotes a header name holding a comma, a quote or a newline.
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(io)?;
    let mut row = Vec::with_capacity(values.ncols());
    for r in 0..values.nrows() {
        row.clear();
        row.extend(values.row(r).iter().map(|v| format!("{v:e}")));
        w.write_record(&row).map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))?;
    write_file_atomically(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("cl1-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn reads_and_round_trips() {
        let p = file("ok.csv", "a, b\n1, 2.5\n-3e-2,4\n");
        let t = read_table(&p).unwrap();
        assert_eq!(t.header, ["a", "b"]);
        assert_eq!(
            t.values,
            DMatrix::from_row_slice(2, 2, &[1.0, 2.5, -0.03, 4.0])
        );
        let q = p.with_file_name("out.csv");
        write_table(&q, &t.header, &t.values).unwrap();
        assert_eq!(read_table(&q).unwrap(), t);
    }

    #[test]
    fn header_names_with_commas_are_quoted_and_read_back() {
        let p = file("names.csv", "a\n1\n");
        let header = vec!["x, [m]".to_string(), "say \"hi\"".to_string()];
        let values = DMatrix::from_row_slice(1, 2, &[1.0, 2.0]);
        write_table(&p, &header, &values).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.starts_with("\"x, [m]\",\"say \"\"hi\"\"\"\n"),
            "{text}"
        );
        let t = read_table(&p).unwrap();
        assert_eq!(t.header, header);
        assert_eq!(t.values, values);
    }

    #[test]
    fn malformed_tables_name_the_line_and_column() {
        let cases = [
            (
                "ragged.csv",
                "a,b\n1,2\n3\n",
                "ragged.csv:3: expected 2 fields",
            ),
            (
                "word.csv",
                "a,b\n1,x\n",
                "word.csv:2: column `b`: expected a number, got `x`",
            ),
            (
                "nan.csv",
                "a,b\n1,NaN\n",
                "nan.csv:2: column `b`: expected a finite number",
            ),
            ("empty.csv", "a,b\n", "no data rows"),
        ];
        let long = format!("a,b\n1,{}\n", "7".repeat(1_000_000));
        let err = read_table(&file("long.csv", &long))
            .unwrap_err()
            .to_string();
        assert!(err.len() < 300, "{} bytes", err.len());
        assert!(
            err.contains("long.csv:2: column `b`: expected a finite number"),
            "{err}"
        );
        for (name, text, needle) in cases {
            let err = read_table(&file(name, text)).unwrap_err().to_string();
            assert!(err.contains(needle), "{err}");
        }
    }
}
