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
    /// Not a regular file (a FIFO, a device, a directory, a socket): refused before it is
    /// opened for reading, which could block forever or never end.
    NotAFile {
        /// What it is instead.
        kind: &'static str,
    },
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
            TextError::NotAFile { kind } => {
                write!(f, "{kind}, not a regular file; expected a text document")
            }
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

/// What a file that is not regular is, in words.
fn kind_of(file_type: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if file_type.is_socket() {
            return "a socket";
        }
        if file_type.is_char_device() || file_type.is_block_device() {
            return "a device";
        }
    }
    if file_type.is_dir() {
        "a directory"
    } else {
        "a special file"
    }
}

/// Opens `path` for reading if it is a regular file (following symbolic links), without
/// blocking on a FIFO: the type is checked before opening, and again on the open file (a FIFO
/// put in its place meanwhile is opened non-blocking, and refused).
pub fn open_regular(path: &Path) -> Result<std::fs::File, TextError> {
    let meta = std::fs::metadata(path).map_err(TextError::Io)?;
    if !meta.is_file() {
        return Err(TextError::NotAFile {
            kind: kind_of(meta.file_type()),
        });
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Reading a regular file ignores O_NONBLOCK.
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(TextError::Io)?;
    let meta = file.metadata().map_err(TextError::Io)?;
    if !meta.is_file() {
        return Err(TextError::NotAFile {
            kind: kind_of(meta.file_type()),
        });
    }
    Ok(file)
}

/// Reads the UTF-8 text at `path`, refusing anything but a regular file, and files beyond
/// `limit` bytes before reading them whole.
pub fn read_text(path: &Path, limit: u64) -> Result<String, TextError> {
    let file = open_regular(path)?;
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
        assert!(matches!(
            read_text(dir.path(), 7),
            Err(TextError::NotAFile {
                kind: "a directory"
            })
        ));
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("w.toml");
        let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let err = read_text(&p, 100).unwrap_err();
        assert!(err.to_string().contains("FIFO"), "{err}");
    }
}
