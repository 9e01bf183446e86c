//! What the host can know of a plugin library file without running any of it: where it is,
//! its size, its SHA-256 and the declaration read from its bytes ([`super::elf`]). This is
//! what `cl1 plugins pin` shows before pinning and `cl1 check` shows of an untrusted library
//! (issue #20).

use std::fmt;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::declaration::version_mismatch;
use super::elf::{ElfError, StaticDeclaration, check_loadable, read_declaration};
use super::error::PluginFailure;
use crate::limits::MAX_PLUGIN_BYTES;

/// The chunk in which library files are read and hashed.
const CHUNK: usize = 1 << 20;

/// The refusal of a library file of `size` bytes, over `limit`, as an I/O error (its text is
/// the [`PluginFailure::TooLarge`] message).
pub(crate) fn too_large(size: u64, limit: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::FileTooLarge,
        PluginFailure::TooLarge { size, limit },
    )
}

/// Copies `source` into `sink` in chunks of at most 1 MiB, hashing what passes: the number of
/// bytes and their SHA-256 (hex). Refused ([`too_large`]) as soon as more than `limit` bytes
/// arrive (a file that grew after its size was checked).
pub(crate) fn copy_hashed(
    source: &mut impl Read,
    sink: &mut impl Write,
    limit: u64,
) -> std::io::Result<(u64, String)> {
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; CHUNK];
    let mut total = 0u64;
    loop {
        let n = match source.read(&mut buffer) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        total += n as u64;
        if total > limit {
            return Err(too_large(total, limit));
        }
        hasher.update(&buffer[..n]);
        sink.write_all(&buffer[..n])?;
    }
    let hex = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok((total, hex))
}

/// Opens the library file `path` and checks its size from its metadata against `limit`
/// before anything is read: the open file and its size.
pub(crate) fn open_capped(path: &Path, limit: u64) -> std::io::Result<(std::fs::File, u64)> {
    let file = std::fs::File::open(path)?;
    let size = file.metadata()?.len();
    if size > limit {
        return Err(too_large(size, limit));
    }
    Ok((file, size))
}

/// The SHA-256 (hex) of the library file `path`, read in bounded chunks; a file larger than
/// `limit` bytes (`[limits] max_plugin_bytes`) is refused from its metadata, unread. What a
/// `sha256` pin is compared with.
pub fn file_sha256(path: &Path, limit: u64) -> std::io::Result<String> {
    let (mut file, _) = open_capped(path, limit)?;
    Ok(copy_hashed(&mut file, &mut std::io::sink(), limit)?.1)
}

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
    /// Whether the dynamic loader could map it as it is ([`check_loadable`]: a truncated
    /// copy is refused before it is opened).
    pub loadable: Result<(), ElfError>,
}

impl LibraryFile {
    /// Reads the resolved library file `path` once: size, hash and declaration all come from
    /// the same bytes. A file larger than [`MAX_PLUGIN_BYTES`] is refused unread (an error
    /// of kind `FileTooLarge` whose text names its size and the limit).
    pub fn read(path: &Path) -> std::io::Result<Self> {
        Self::read_limited(path, MAX_PLUGIN_BYTES)
    }

    /// [`LibraryFile::read`] with the limit `max_bytes` (a world file's
    /// `[limits] max_plugin_bytes`), checked from the file's metadata before it is read; the
    /// file is then read and hashed in chunks.
    pub fn read_limited(path: &Path, max_bytes: u64) -> std::io::Result<Self> {
        let (mut file, size) = open_capped(path, max_bytes)?;
        let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
        let (_, sha256) = copy_hashed(&mut file, &mut bytes, max_bytes)?;
        Ok(Self::facts(path, &bytes, sha256))
    }

    /// The facts of `bytes`, the contents of `path`.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Self {
        Self::facts(path, bytes, crate::io::sha256_hex(bytes))
    }

    fn facts(path: &Path, bytes: &[u8], sha256: String) -> Self {
        Self {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            sha256,
            declaration: read_declaration(bytes),
            loadable: check_loadable(bytes),
        }
    }

    /// Why this host would refuse the library once it is trusted and opened (a file the
    /// dynamic loader cannot map as it is, another ABI, dependency version, `cl1` or
    /// compiler), if its headers or its declaration say so.
    pub fn incompatibility(&self) -> Option<PluginFailure> {
        if let Err(reason) = &self.loadable {
            return Some(PluginFailure::Unloadable {
                reason: reason.clone(),
            });
        }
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
            Err(e) if self.0.loadable.is_err() => {
                write!(
                    f,
                    "nothing readable ({e}): this cl1 would refuse to open it"
                )
            }
            Err(e) => write!(
                f,
                "not readable without running the library ({e}); it is read, and checked, \
                 only when the library is trusted and opened"
            ),
        }
    }
}
