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

/// The longest value a message quotes whole (characters); longer ones are elided.
pub const MAX_QUOTED_CHARS: usize = 80;

/// `text` whole when it has at most [`MAX_QUOTED_CHARS`] characters, otherwise its first 60
/// and last 15 characters around `…` and the number left out, so that no message carries a
/// megabyte of someone's file.
pub fn elide(text: &str) -> String {
    let count = text.chars().count();
    if count <= MAX_QUOTED_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(60).collect();
    let tail: String = text.chars().skip(count - 15).collect();
    format!("{head}…({} characters)…{tail}", count - 75)
}

/// `message` as one line: line breaks and tabs become spaces, control characters `?`, and
/// every whitespace-separated word longer than [`MAX_QUOTED_CHARS`] characters is elided
/// ([`elide`]). Every error the command line prints goes through it.
pub fn one_line(message: &str) -> String {
    let flat: String = message
        .trim()
        .chars()
        .map(|c| match c {
            '\n' | '\r' | '\t' => ' ',
            c if c.is_control() => '?',
            c => c,
        })
        .collect();
    if flat.chars().count() <= MAX_QUOTED_CHARS {
        return flat;
    }
    flat.split(' ').map(elide).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_values_are_elided_and_messages_are_one_line() {
        let digits = "9".repeat(1_000_000);
        let m = one_line(&format!(
            "data.csv:2: column `x`: expected a number, got `{digits}`"
        ));
        assert!(m.len() < 200, "{} bytes", m.len());
        assert!(m.starts_with("data.csv:2: column `x`: expected a number, got `999"));
        // The word is the million digits between two backticks: 1 000 002 characters.
        assert!(m.contains("…(999927 characters)…"), "{m}");
        assert_eq!(one_line("a\nb\tc\u{7}"), "a b c?");
        let short = "x".repeat(MAX_QUOTED_CHARS);
        assert_eq!(elide(&short), short);
        // Multi-byte characters are counted as characters, never split.
        let wide = "é".repeat(100);
        assert_eq!(elide(&wide).chars().filter(|&c| c == 'é').count(), 75);
    }
}
