//! The error of an input file (a world file, a metric file): where (file, line, column), which
//! field, what was expected.

use std::fmt;
use std::path::PathBuf;

/// One clear message about a malformed or inconsistent world file.
///
/// Displayed as `FILE:LINE:COLUMN: field `FIELD`: MESSAGE`, omitting what is unknown.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    /// The world file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
    /// Dotted path of the offending field (`world.obstacles[2].radius`), when known.
    pub field: Option<String>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl SpecError {
    /// An error about the whole file (no position, no field).
    pub fn file(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            line: None,
            column: None,
            field: None,
            message: message.into(),
        }
    }
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        write!(f, ":")?;
        if let Some(field) = &self.field {
            write!(f, " field `{field}`:")?;
        }
        write!(f, " {}", self.message)
    }
}

impl std::error::Error for SpecError {}
