//! What the host can know of a plugin library file without running any of it: where it is,
//! its size, its SHA-256 and the declaration read from its bytes ([`super::elf`]). This is
//! what `cl1 plugins pin` shows before pinning and `cl1 check` shows of an untrusted library
//! (issue #20).

use std::fmt;
use std::path::{Path, PathBuf};

use super::declaration::version_mismatch;
use super::elf::{ElfError, StaticDeclaration, read_declaration};
use super::error::PluginFailure;

/// A library file, read but not opened.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryFile {
    /// The file (resolved, canonical).
    pub path: PathBuf,
    /// Its size in bytes.
    pub size: u64,
    /// SHA-256 of its bytes (hex), the value a `sha256` pin must have.
    pub sha256: String,
    /// What its declaration says, read from the same bytes.
    pub declaration: Result<StaticDeclaration, ElfError>,
}

impl LibraryFile {
    /// Reads the resolved library file `path` once: size, hash and declaration all come from
    /// the same bytes.
    pub fn read(path: &Path) -> std::io::Result<Self> {
        let bytes = std::fs::read(path)?;
        Ok(Self::from_bytes(path, &bytes))
    }

    /// The facts of `bytes`, the contents of `path`.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Self {
        Self {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            sha256: crate::io::sha256_hex(bytes),
            declaration: read_declaration(bytes),
        }
    }

    /// Why this host would refuse the library once it is trusted and opened (another ABI,
    /// dependency version, `cl1` or compiler), if its declaration could be read and says so.
    pub fn incompatibility(&self) -> Option<PluginFailure> {
        let d = self.declaration.as_ref().ok()?;
        version_mismatch(
            d.abi_version,
            &d.framework_version,
            &d.rustc_version,
            d.dependency_versions.as_deref(),
        )
    }

    /// The declaration as one line, with what this host makes of it.
    pub fn declaration_line(&self) -> DeclarationLine<'_> {
        DeclarationLine(self)
    }
}

/// [`LibraryFile::declaration_line`]: `plugin NAME, ABI N, cl1 V, RUSTC, DEPS (read from the file
/// without running it): matches this cl1`, or why it cannot be read.
pub struct DeclarationLine<'a>(&'a LibraryFile);

impl fmt::Display for DeclarationLine<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.0.declaration {
            Ok(d) => {
                write!(
                    f,
                    "plugin {}, ABI {}, cl1 {}, {}, {} (read from the file without running it): ",
                    d.name,
                    d.abi_version,
                    d.framework_version,
                    d.rustc_version,
                    d.dependency_versions
                        .as_deref()
                        .unwrap_or("no dependency versions")
                )?;
                match self.0.incompatibility() {
                    None => write!(f, "matches this cl1"),
                    Some(why) => write!(f, "would be refused by this cl1: {why}"),
                }
            }
            Err(e) => write!(
                f,
                "not readable without running the library ({e}); it is read, and checked, \
                 only when the library is trusted and opened"
            ),
        }
    }
}
