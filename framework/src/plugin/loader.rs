//! Finding, pinning, opening and checking one plugin library. This file and `sealed.rs`
//! hold every `unsafe` block of the plugin system.
//!
//! Order matters: the file's size is checked against the plugin-file limit from its metadata
//! (`[limits] max_plugin_bytes`), then the file is read once, in bounded chunks, and its
//! bytes hashed (and refused on a pin mismatch) *before* the dynamic loader opens anything;
//! on Linux the chunks go straight into a sealed in-memory copy (`sealed.rs`), whose headers
//! are checked ([`super::elf::check_loadable`]: a truncated file would be mapped past its end
//! and fault) and which the dynamic loader then opens, so what runs is what was hashed.
//! The declaration's ABI, dependency, framework and compiler versions are compared before anything of
//! the library is called; only then does its registration run. Opening a library runs its
//! ELF initialisers, which is why a library a world file names is opened only when trusted
//! ([`super::trust`]; [`super::elf`] reads the declaration from the file without opening
//! it); a library is never closed, refused or not, because closing is practically never safe.

use std::ffi::{CStr, c_char};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::declaration::{ABI_VERSION, DECLARATION_SYMBOL, PluginDeclaration, version_mismatch};
use super::elf::check_loadable;
use super::error::PluginFailure;
use super::library_file::{copy_hashed, open_capped};
use super::registrar::Registrar;
use super::sealed::{SealedCopy, sealed_file};
use crate::error::{Error, Result};

/// What a loaded library declared, and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryInfo {
    /// The file that was opened (canonical).
    pub path: PathBuf,
    /// SHA-256 of the file's bytes (hex).
    pub sha256: String,
    /// The plugin's declared name.
    pub name: String,
    /// Its ABI version.
    pub abi_version: u32,
    /// The `cl1` version it was built against.
    pub framework_version: String,
    /// The compiler that built it.
    pub rustc_version: String,
    /// The versions of the crates whose types cross the boundary it was built against
    /// (`nalgebra 0.35.0`).
    pub dependency_versions: String,
    /// Wall time of hashing, opening, checking and registering.
    pub load_time: Duration,
}

/// The file a plugin path names: the path itself if it is a file, else with the platform's
/// library extension (`.so`, `.dylib`, `.dll`) added, else also with its `lib` prefix added
/// to the file name. A missing file lists every candidate tried.
pub fn resolve_library_path(path: &Path) -> std::result::Result<PathBuf, PluginFailure> {
    let mut candidates = vec![path.to_path_buf()];
    let suffix = std::env::consts::DLL_SUFFIX;
    let prefix = std::env::consts::DLL_PREFIX;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if !name.is_empty() && !name.ends_with(suffix) {
        candidates.push(path.with_file_name(format!("{name}{suffix}")));
        if !prefix.is_empty() && !name.starts_with(prefix) {
            candidates.push(path.with_file_name(format!("{prefix}{name}{suffix}")));
        }
    }
    candidates
        .iter()
        .find(|c| c.is_file())
        .map(|c| c.canonicalize().unwrap_or_else(|_| c.clone()))
        .ok_or_else(|| PluginFailure::Missing {
            tried: candidates.iter().map(|c| c.display().to_string()).collect(),
        })
}

/// Checks that a pin is 64 hex digits and returns it in lower case.
pub(crate) fn normalize_pin(pin: &str) -> std::result::Result<String, PluginFailure> {
    let p = pin.trim().to_ascii_lowercase();
    if p.len() == 64 && p.bytes().all(|b| b.is_ascii_hexdigit()) {
        Ok(p)
    } else {
        Err(PluginFailure::BadHash {
            given: pin.to_string(),
        })
    }
}

/// The text of a declaration string.
///
/// # Safety
/// `ptr` is null or points to a NUL-terminated string that lives as long as the library.
unsafe fn declared_string(
    ptr: *const c_char,
    field: &'static str,
) -> std::result::Result<String, PluginFailure> {
    if ptr.is_null() {
        return Err(PluginFailure::BadDeclaration { field });
    }
    // SAFETY: non-null, and NUL-terminated static data of the open library (caller's contract).
    let text = unsafe { CStr::from_ptr(ptr) };
    text.to_str()
        .map(str::to_string)
        .map_err(|_| PluginFailure::BadDeclaration { field })
}

/// Hashes, opens and checks the library at `file` (already resolved), then runs its
/// registration into a fresh [`Registrar`]. A file larger than `max_bytes` is refused before
/// it is read. Any failure is an [`Error::Plugin`] naming `file`.
pub(crate) fn open(
    file: &Path,
    pin: Option<&str>,
    max_bytes: u64,
) -> Result<(LibraryInfo, Registrar)> {
    let fail = |failure: PluginFailure| Error::Plugin {
        plugin: file.display().to_string(),
        failure,
    };
    let started = Instant::now();
    // The bytes that are hashed are the bytes that are mapped (a sealed copy on Linux).
    let (sha256, sealed) = snapshot(file, max_bytes)?;
    if let Some(pin) = pin {
        let expected = normalize_pin(pin).map_err(fail)?;
        if expected != sha256 {
            return Err(fail(PluginFailure::HashMismatch {
                expected,
                actual: sha256,
            }));
        }
    }
    if let Some(copy) = &sealed {
        copy.with_bytes(check_loadable)
            .map_err(|e| Error::io(file, e))?
            .map_err(|reason| fail(PluginFailure::Unloadable { reason }))?;
    }
    let library = map_library(file, sealed).map_err(fail)?;
    let declaration = checked_declaration(library).map_err(fail)?;
    let versions = declared_versions(declaration).map_err(fail)?;
    let registrar = register(file, declaration).map_err(fail)?;
    let info = LibraryInfo {
        path: file.to_path_buf(),
        sha256,
        name: versions.name,
        abi_version: declaration.abi_version,
        framework_version: versions.framework,
        rustc_version: versions.rustc,
        dependency_versions: versions.dependencies,
        load_time: started.elapsed(),
    };
    Ok((info, registrar))
}

/// Reads the library file once, in bounded chunks, after checking its size from its
/// metadata: its SHA-256 and, on Linux, the sealed in-memory copy of the bytes hashed (see
/// sealed.rs; elsewhere `None`, the file is opened by path).
fn snapshot(file: &Path, max_bytes: u64) -> Result<(String, Option<SealedCopy>)> {
    let fail = |failure: PluginFailure| Error::Plugin {
        plugin: file.display().to_string(),
        failure,
    };
    // A refusal of the size is the typed failure inside the I/O error (`too_large`).
    let read_error = |e: std::io::Error| match e
        .get_ref()
        .and_then(|inner| inner.downcast_ref::<PluginFailure>())
    {
        Some(failure) => fail(failure.clone()),
        None => Error::io(file, e),
    };
    let (mut source, _) = open_capped(file, max_bytes).map_err(read_error)?;
    let label = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match sealed_file(&label) {
        Ok(mut writer) => {
            let (_, sha256) =
                copy_hashed(&mut source, &mut writer, max_bytes).map_err(read_error)?;
            let copy = writer.seal().map_err(|e| {
                fail(PluginFailure::Open {
                    reason: format!("cannot seal the in-memory copy to load from: {e}"),
                })
            })?;
            Ok((sha256, Some(copy)))
        }
        Err(e) if cfg!(target_os = "linux") => Err(fail(PluginFailure::Open {
            reason: format!("cannot make a sealed in-memory copy to load from: {e}"),
        })),
        // No sealed copies on this platform: the file is hashed here and opened by path.
        Err(_) => {
            let (_, sha256) =
                copy_hashed(&mut source, &mut std::io::sink(), max_bytes).map_err(read_error)?;
            Ok((sha256, None))
        }
    }
}

/// The reason of a `libloading` error (its source when it has one).
fn loader_reason(e: &libloading::Error) -> String {
    std::error::Error::source(e)
        .map(|s| s.to_string())
        .unwrap_or_else(|| format!("{e:?}"))
}

/// Opens the library from its sealed in-memory copy (on Linux; elsewhere, `None`, from
/// `file` by path, see sealed.rs) and leaks it: it is never closed.
fn map_library(
    file: &Path,
    sealed: Option<SealedCopy>,
) -> std::result::Result<&'static libloading::Library, PluginFailure> {
    let open_path = sealed.as_ref().map_or(file, |c| c.path());
    // SAFETY: opening a library runs its initialisers. The caller decided it is trusted (the
    // user named it, or its pin matched the bytes being opened), and its headers were checked
    // (every segment lies within the sealed copy, which can no longer change); nothing else
    // of it runs before the declaration is checked (`checked_declaration`). The library is
    // leaked, never closed.
    let library =
        unsafe { libloading::Library::new(open_path) }.map_err(|e| PluginFailure::Open {
            reason: loader_reason(&e),
        })?;
    if let Some(copy) = sealed {
        copy.keep();
    }
    Ok(Box::leak(Box::new(library)))
}

/// The library's [`PluginDeclaration`], present, non-null and of this ABI version.
fn checked_declaration(
    library: &'static libloading::Library,
) -> std::result::Result<&'static PluginDeclaration, PluginFailure> {
    // SAFETY: the symbol is read as a pointer to a `PluginDeclaration`; every cl1 plugin
    // exports it with this type through `export_plugin!` (or by hand with the same
    // `#[repr(C)]` layout, whose fields before `register` never change across ABI versions).
    let symbol = unsafe { library.get::<*const PluginDeclaration>(DECLARATION_SYMBOL.as_bytes()) }
        .map_err(|e| PluginFailure::NoDeclaration {
            symbol: DECLARATION_SYMBOL.to_string(),
            reason: loader_reason(&e),
        })?;
    let pointer: *const PluginDeclaration = *symbol;
    if pointer.is_null() {
        return Err(PluginFailure::BadDeclaration {
            field: "declaration",
        });
    }
    // SAFETY: the symbol's address is the static declaration inside the library, which stays
    // mapped forever (leaked by `map_library`); only its C fields are read before the ABI
    // check.
    let declaration: &'static PluginDeclaration = unsafe { &*pointer };
    if declaration.abi_version != ABI_VERSION {
        return Err(PluginFailure::AbiMismatch {
            plugin: declaration.abi_version,
            host: ABI_VERSION,
        });
    }
    Ok(declaration)
}

/// The strings a declaration carries.
struct DeclaredVersions {
    framework: String,
    rustc: String,
    name: String,
    dependencies: String,
}

/// The declaration's versions and name, refused when the framework, compiler or a crate
/// whose types cross the boundary differs from the host's ([`version_mismatch`]).
fn declared_versions(
    declaration: &'static PluginDeclaration,
) -> std::result::Result<DeclaredVersions, PluginFailure> {
    // SAFETY: with a matching ABI version (checked by `checked_declaration`) the four
    // pointers are NUL-terminated static strings of the library (export_plugin! writes them
    // from string literals).
    let versions = unsafe {
        DeclaredVersions {
            framework: declared_string(declaration.framework_version, "framework version")?,
            rustc: declared_string(declaration.rustc_version, "compiler version")?,
            name: declared_string(declaration.name, "name")?,
            dependencies: declared_string(declaration.dependency_versions, "dependency versions")?,
        }
    };
    if let Some(mismatch) = version_mismatch(
        declaration.abi_version,
        &versions.framework,
        &versions.rustc,
        Some(&versions.dependencies),
    ) {
        return Err(mismatch);
    }
    Ok(versions)
}

/// Runs the declaration's registration into a fresh [`Registrar`] for `file`.
fn register(
    file: &Path,
    declaration: &'static PluginDeclaration,
) -> std::result::Result<Registrar, PluginFailure> {
    let mut registrar = Registrar::new(&file.display().to_string());
    // Same ABI, framework and compiler: `Registrar` has the same layout on both sides, and the
    // registration function catches its own panics (export_plugin!).
    let ok = (declaration.register)(&mut registrar);
    if let Some(reason) = registrar.failure() {
        return Err(PluginFailure::RegistrationFailed {
            message: reason.to_string(),
        });
    }
    if !ok {
        return Err(PluginFailure::RegistrationFailed {
            message: "the registration function reported failure".to_string(),
        });
    }
    Ok(registrar)
}
