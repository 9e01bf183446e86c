//! A world file's `[[plugins]]` under the trust rule (issue #20, [`crate::plugin::trust`]):
//! every entry is resolved and decided first ([`admit`]), *before any library is opened*;
//! an untrusted entry refuses the whole file ([`refusal`]); only then are the trusted
//! libraries loaded and their names bound ([`bind`]).
//!
//! Errors name the entry's key: `plugins[i].name` (empty, declared twice), `plugins[i].path`
//! (no such library, or it failed to load), `plugins[i].sha256` (malformed or wrong pin).

use std::path::{Path, PathBuf};

use super::locate::{Locator, error_at};
use super::schema::PluginEntry;
use crate::error::{Error, Result};
use crate::plugin::trust::{Grant, PluginTrust, UntrustedEntry, UntrustedPlugin, check_pin};
use crate::plugin::{self, PluginFailure, PluginSet, resolve_library_path};

/// One `[[plugins]]` entry, resolved and decided (nothing opened).
#[derive(Debug, Clone, PartialEq)]
pub struct AdmittedEntry {
    /// Its index in `[[plugins]]`.
    pub index: usize,
    /// Its `name`.
    pub name: String,
    /// The library file (resolved, canonical).
    pub library: PathBuf,
    /// Its `sha256` pin, as written.
    pub pin: Option<String>,
    /// Why it may be opened; `None`: it is not trusted.
    pub grant: Option<Grant>,
    /// The largest library file that may be read (`[limits] max_plugin_bytes`).
    pub max_bytes: u64,
}

/// The library an entry names: its path relative to the world file, resolved.
fn library_of(path: &Path, entry: &PluginEntry) -> std::result::Result<PathBuf, PluginFailure> {
    resolve_library_path(&path.parent().unwrap_or(Path::new(".")).join(&entry.path))
}

/// Resolves every entry of the world file `path` and decides its trust. Reads (and hashes,
/// in bounded chunks) pinned files of at most `max_bytes` bytes; opens nothing.
pub(super) fn admit(
    path: &Path,
    locator: &Locator<'_>,
    entries: &[PluginEntry],
    trust: &PluginTrust,
    max_bytes: u64,
) -> Result<Vec<AdmittedEntry>> {
    let mut admitted: Vec<AdmittedEntry> = Vec::with_capacity(entries.len());
    for (index, entry) in entries.iter().enumerate() {
        let field = |key: &str| format!("plugins[{index}].{key}");
        if entry.name.trim().is_empty() {
            return Err(error_at(
                path,
                locator,
                &field("name"),
                "expected a non-empty plugin name",
            ));
        }
        if admitted.iter().any(|a| a.name == entry.name) {
            return Err(error_at(
                path,
                locator,
                &field("name"),
                format!("the plugin name `{}` is declared twice", entry.name),
            ));
        }
        let library = library_of(path, entry).map_err(|failure| {
            let plugin = path
                .parent()
                .unwrap_or(Path::new("."))
                .join(&entry.path)
                .display()
                .to_string();
            error_at(
                path,
                locator,
                &field("path"),
                Error::Plugin { plugin, failure }.to_string(),
            )
        })?;
        let grant = match &entry.sha256 {
            Some(pin) => {
                let actual = crate::plugin::library_file::file_sha256(&library, max_bytes)
                    .map_err(|e| {
                        error_at(
                            path,
                            locator,
                            &field("path"),
                            format!("cannot read {}: {e}", library.display()),
                        )
                    })?;
                let granted = check_pin(pin, &actual).map_err(|failure| {
                    let plugin = library.display().to_string();
                    error_at(
                        path,
                        locator,
                        &field("sha256"),
                        Error::Plugin { plugin, failure }.to_string(),
                    )
                })?;
                Some(granted)
            }
            None => trust.grant_unpinned(&library),
        };
        admitted.push(AdmittedEntry {
            index,
            name: entry.name.clone(),
            library,
            pin: entry.sha256.clone(),
            grant,
            max_bytes,
        });
    }
    Ok(admitted)
}

/// The refusal of the untrusted entries, positioned at the first one, if there are any.
pub(super) fn refusal(
    path: &Path,
    locator: &Locator<'_>,
    admitted: &[AdmittedEntry],
) -> Option<UntrustedPlugin> {
    let entries: Vec<UntrustedEntry> = admitted
        .iter()
        .filter(|a| a.grant.is_none())
        .map(|a| UntrustedEntry {
            index: a.index,
            name: a.name.clone(),
            library: a.library.clone(),
        })
        .collect();
    let first = entries.first()?;
    let pos = locator.position_of(&format!("plugins[{}]", first.index));
    Some(UntrustedPlugin {
        world: path.to_path_buf(),
        line: pos.map(|p| p.0),
        column: pos.map(|p| p.1),
        entries,
    })
}

/// Loads the trusted entries (a pin is checked again against the very bytes that are
/// mapped) and binds every name; an untrusted entry is bound *unopened* (only `cl1 check`
/// gets here with one: every other caller refuses it first).
pub(super) fn bind(
    path: &Path,
    locator: &Locator<'_>,
    admitted: &[AdmittedEntry],
) -> Result<PluginSet> {
    let mut set = PluginSet::new();
    for entry in admitted {
        let field = |key: &str| format!("plugins[{}].{key}", entry.index);
        if entry.grant.is_none() {
            set.insert_unopened(&entry.name, entry.library.clone());
            continue;
        }
        let loaded = plugin::load_limited(&entry.library, entry.pin.as_deref(), entry.max_bytes)
            .map_err(|e| {
                let key = match &e {
                    Error::Plugin {
                        failure: PluginFailure::HashMismatch { .. } | PluginFailure::BadHash { .. },
                        ..
                    } => "sha256",
                    _ => "path",
                };
                error_at(path, locator, &field(key), e.to_string())
            })?;
        set.insert(&entry.name, loaded);
    }
    Ok(set)
}
