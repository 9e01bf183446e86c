//! Which plugin libraries a world file may make the host open (issue #20).
//!
//! A world file is data, but opening a library runs its code (its ELF initialisers, then its
//! registration). So a library that a world file's `[[plugins]]` entry names is opened only
//! when one of these holds, decided for every entry *before any library is opened*:
//!
//! 1. **pinned**: the entry carries a `sha256` and the file's bytes hash to it;
//! 2. **named**: the user named the same file on the command line (`--plugin PATH`; paths are
//!    compared after resolving the `lib` prefix and extension and canonicalising, so a
//!    symlink or a relative spelling of the same file counts);
//! 3. **everything**: the user trusts every library world files name
//!    (`--trust-world-plugins`).
//!
//! A pin that is present must match, whatever else is trusted: a wrong pin is always
//! refused. Anything else is refused with an [`UntrustedPlugin`] error naming the world
//! file, the entry and the command that pins it. The loader then hashes again the very bytes
//! it maps (see [`super::loader`]), so a pinned library cannot be swapped between the check
//! and the load.

use std::fmt;
use std::path::{Path, PathBuf};

use super::error::PluginFailure;
use super::loader::{normalize_pin, resolve_library_path};

/// Why a world file's library may be opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grant {
    /// Its entry's `sha256` pin matched the file.
    Pinned,
    /// The user named the same file (`--plugin PATH`).
    Named,
    /// The user trusts every world-file plugin (`--trust-world-plugins`).
    Everything,
}

impl fmt::Display for Grant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Grant::Pinned => "pinned (sha256 matches)",
            Grant::Named => "named with --plugin",
            Grant::Everything => "--trust-world-plugins",
        })
    }
}

/// The user's trust in plugin libraries named by world files. The default trusts only
/// pinned libraries whose pin matches.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PluginTrust {
    every_world_plugin: bool,
    libraries: Vec<PathBuf>,
}

impl PluginTrust {
    /// Only pinned libraries whose file matches the pin (the default).
    pub fn pinned_only() -> Self {
        Self::default()
    }

    /// Every library a world file names, pinned or not (`--trust-world-plugins`). A pin
    /// that is present must still match.
    pub fn every_world_plugin() -> Self {
        Self {
            every_world_plugin: true,
            libraries: Vec::new(),
        }
    }

    /// Also trusts the library at `path` (`--plugin PATH`), resolved as world-file plugin
    /// paths are; a missing file is an error.
    pub fn trust_library(&mut self, path: &Path) -> Result<(), PluginFailure> {
        let file = resolve_library_path(path)?;
        if !self.libraries.contains(&file) {
            self.libraries.push(file);
        }
        Ok(())
    }

    /// [`PluginTrust::trust_library`], by value.
    pub fn with_library(mut self, path: &Path) -> Result<Self, PluginFailure> {
        self.trust_library(path)?;
        Ok(self)
    }

    /// Whether every world-file plugin is trusted.
    pub fn trusts_every_world_plugin(&self) -> bool {
        self.every_world_plugin
    }

    /// The libraries trusted by name (resolved, canonical).
    pub fn libraries(&self) -> &[PathBuf] {
        &self.libraries
    }

    /// The grant for the resolved library `file` whose entry has no pin: named, or every
    /// world-file plugin trusted; `None`: not trusted.
    pub fn grant_unpinned(&self, file: &Path) -> Option<Grant> {
        if self.libraries.iter().any(|l| l == file) {
            Some(Grant::Named)
        } else if self.every_world_plugin {
            Some(Grant::Everything)
        } else {
            None
        }
    }
}

/// The grant of a pinned entry: `pin` (64 hex digits, any case) must be the file's
/// `actual_sha256`, whatever else is trusted.
pub fn check_pin(pin: &str, actual_sha256: &str) -> Result<Grant, PluginFailure> {
    let expected = normalize_pin(pin)?;
    if expected == actual_sha256 {
        Ok(Grant::Pinned)
    } else {
        Err(PluginFailure::HashMismatch {
            expected,
            actual: actual_sha256.to_string(),
        })
    }
}

/// One `[[plugins]]` entry that is not trusted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UntrustedEntry {
    /// Its index in `[[plugins]]`.
    pub index: usize,
    /// Its `name`.
    pub name: String,
    /// The library file it names (resolved).
    pub library: PathBuf,
}

/// A world file names plugin libraries that are not trusted; none was opened. Displayed as
/// one line naming the file, the line and column of the first entry, the entry, and the
/// commands that grant the trust.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct UntrustedPlugin {
    /// The world file.
    pub world: PathBuf,
    /// 1-based line of the first untrusted entry, when known.
    pub line: Option<usize>,
    /// 1-based column of the first untrusted entry, when known.
    pub column: Option<usize>,
    /// Every untrusted entry, in order (at least one).
    pub entries: Vec<UntrustedEntry>,
}

impl fmt::Display for UntrustedPlugin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let world = self.world.display();
        write!(f, "{world}")?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        let Some(first) = self.entries.first() else {
            return write!(f, ": names plugin libraries that are not trusted");
        };
        write!(
            f,
            ": plugins[{}] `{}` ({}) is not trusted, so it was not opened (no sha256 pin, not \
             named with --plugin): pin it with `cl1 plugins pin {world} --write`, or pass \
             --plugin {} or --trust-world-plugins",
            first.index,
            first.name,
            first.library.display(),
            first.library.display()
        )?;
        if self.entries.len() > 1 {
            let rest: Vec<String> = self.entries[1..]
                .iter()
                .map(|e| format!("plugins[{}] `{}`", e.index, e.name))
                .collect();
            write!(f, "; also not trusted: {}", rest.join(", "))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The decision as a word: the grant, `untrusted`, `mismatch` or `bad pin`.
    fn grant(trust: &PluginTrust, file: &Path, pin: Option<&str>, actual: &str) -> String {
        let result = match pin {
            Some(pin) => check_pin(pin, actual).map(Some),
            None => Ok(trust.grant_unpinned(file)),
        };
        match result {
            Ok(Some(g)) => format!("{g:?}"),
            Ok(None) => "untrusted".into(),
            Err(PluginFailure::HashMismatch { .. }) => "mismatch".into(),
            Err(PluginFailure::BadHash { .. }) => "bad pin".into(),
            Err(other) => format!("{other}"),
        }
    }

    #[test]
    fn the_trust_rule() {
        let a = "a".repeat(64);
        let b = "b".repeat(64);
        let this = std::env::current_exe().unwrap().canonicalize().unwrap();
        let other = Path::new("/some/other/libx.so");
        let pinned = PluginTrust::pinned_only();
        let named = PluginTrust::pinned_only().with_library(&this).unwrap();
        let all = PluginTrust::every_world_plugin();
        // No pin: only a named file or --trust-world-plugins.
        assert_eq!(grant(&pinned, &this, None, &a), "untrusted");
        assert_eq!(grant(&named, &this, None, &a), "Named");
        assert_eq!(grant(&named, other, None, &a), "untrusted");
        assert_eq!(grant(&all, other, None, &a), "Everything");
        // A pin decides alone: it must match, whatever else is trusted.
        for trust in [&pinned, &named, &all] {
            assert_eq!(grant(trust, &this, Some(&a), &a), "Pinned");
            assert_eq!(grant(trust, &this, Some(&a.to_uppercase()), &a), "Pinned");
            assert_eq!(grant(trust, &this, Some(&b), &a), "mismatch");
            assert_eq!(grant(trust, &this, Some("abc"), &a), "bad pin");
        }
    }

    #[test]
    fn a_named_library_is_compared_by_its_resolved_canonical_path() {
        let dir = std::env::temp_dir().join(format!("cl1-trust-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let lib = dir.join(format!(
            "{}thing{}",
            std::env::consts::DLL_PREFIX,
            std::env::consts::DLL_SUFFIX
        ));
        std::fs::write(&lib, b"not really a library").unwrap();
        // Named without prefix and extension, through `sub/..`.
        let trust = PluginTrust::pinned_only()
            .with_library(&dir.join("sub/../thing"))
            .unwrap();
        let resolved = resolve_library_path(&lib).unwrap();
        assert_eq!(trust.libraries(), std::slice::from_ref(&resolved));
        assert_eq!(grant(&trust, &resolved, None, ""), "Named");
        assert!(matches!(
            PluginTrust::pinned_only().with_library(&dir.join("missing")),
            Err(PluginFailure::Missing { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_refusal_is_one_line_naming_the_entry_and_the_pin_command() {
        let e = UntrustedPlugin {
            world: "worlds/x.toml".into(),
            line: Some(15),
            column: Some(1),
            entries: vec![
                UntrustedEntry {
                    index: 0,
                    name: "pendulum".into(),
                    library: "/t/libp.so".into(),
                },
                UntrustedEntry {
                    index: 1,
                    name: "matern".into(),
                    library: "/t/libm.so".into(),
                },
            ],
        };
        let text = e.to_string();
        assert!(!text.contains('\n'), "{text}");
        assert!(
            text.starts_with(
                "worlds/x.toml:15:1: plugins[0] `pendulum` (/t/libp.so) is not trusted, so it was not opened"
            ),
            "{text}"
        );
        assert!(
            text.contains("`cl1 plugins pin worlds/x.toml --write`"),
            "{text}"
        );
        assert!(
            text.contains("--plugin /t/libp.so or --trust-world-plugins"),
            "{text}"
        );
        assert!(
            text.ends_with("also not trusted: plugins[1] `matern`"),
            "{text}"
        );
    }
}
