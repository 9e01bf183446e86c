//! Reading a text document (a world file, a metric file): bounded in size, and UTF-8 checked
//! with the line and column of the first bad byte.

use std::io::Read;
use std::path::Path;

/// Why a text document could not be read.
#[derive(Debug)]
#[non_exhaustive]
pub enum TextError {
    /// The operating system refused (missing file, permissions, a directory).
    Io(std::io::Error),
    /// Larger than the limit (bytes).
    TooLarge {
        /// The limit.
        limit: u64,
    },
    /// Not UTF-8: the 1-based line and column of the first bad byte, and the byte.
    NotUtf8 {
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
        /// The first byte that is not valid UTF-8.
        byte: u8,
    },
}

impl std::fmt::Display for TextError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TextError::Io(e) => write!(f, "{e}"),
            TextError::TooLarge { limit } => {
                write!(
                    f,
                    "larger than {} MB; expected a text document",
                    limit / 1_000_000
                )
            }
            TextError::NotUtf8 { byte, .. } => {
                write!(
                    f,
                    "byte 0x{byte:02X} is not valid UTF-8; expected UTF-8 text"
                )
            }
        }
    }
}

/// Reads the UTF-8 text at `path`, refusing files beyond `limit` bytes before reading them
/// whole.
pub fn read_text(path: &Path, limit: u64) -> Result<String, TextError> {
    let file = std::fs::File::open(path).map_err(TextError::Io)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(TextError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(TextError::TooLarge { limit });
    }
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        // Everything before `good` is valid, so it can be counted as text.
        let before = std::str::from_utf8(&bytes[..good]).unwrap_or_default();
        let (line, column) = line_column(before, good);
        TextError::NotUtf8 {
            line,
            column,
            byte: bytes[good],
        }
    })
}

/// 1-based line and column of byte offset `offset` in `src`.
pub fn line_column(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_byte_is_located_by_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.toml");
        std::fs::write(&p, b"name = \"x\"\n# caf\xc3\xa9 \xff\n").unwrap();
        match read_text(&p, 1000) {
            Err(TextError::NotUtf8 { line, column, byte }) => {
                assert_eq!((line, column, byte), (2, 8, 0xFF));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            read_text(&p, 5),
            Err(TextError::TooLarge { limit: 5 })
        ));
        std::fs::write(&p, "ok = 1\n").unwrap();
        assert_eq!(read_text(&p, 7).unwrap(), "ok = 1\n");
    }
}
