//! Reading a world file into an [`Experiment`]: the file parsed, every component built, every
//! field validated, before anything runs. Bad input is one [`SpecError`] naming the file, line,
//! column and field.

use std::path::Path;

use super::locate::{Locator, line_column};
use super::schema::WorldFile;
use super::{relocate, trust, validate};
use crate::error::{Error, Result};
pub use crate::experiment::Experiment;
use crate::input_error::SpecError;
use crate::plugin::trust::PluginTrust;

/// Reading and checking world files.
impl Experiment {
    /// Reads and validates the world file at `path`, opening only the plugin libraries that
    /// are pinned with a matching `sha256` (see [`Experiment::load_trusting`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_trusting(path, &PluginTrust::pinned_only())
    }

    /// Reads and validates the world file at `path`. Its plugin libraries are opened only
    /// when `trust` allows every one of them (issue #20, [`crate::plugin::trust`]); otherwise
    /// the file is refused with [`Error::Untrusted`] before any library is opened.
    pub fn load_trusting(path: impl AsRef<Path>, trust: &PluginTrust) -> Result<Self> {
        let path = path.as_ref();
        let src = read_source(path)?;
        Self::parse_trusting(&src, path, trust)
    }

    /// Validates world-file text `src`; `path` names it in messages and anchors relative
    /// paths inside it. Opens only pinned plugin libraries (see [`Experiment::load`]).
    pub fn parse(src: &str, path: &Path) -> Result<Self> {
        Self::parse_trusting(src, path, &PluginTrust::pinned_only())
    }

    /// [`Experiment::parse`] under `trust` (see [`Experiment::load_trusting`]).
    pub fn parse_trusting(src: &str, path: &Path, trust: &PluginTrust) -> Result<Self> {
        let locator = Locator::new(src);
        let file: WorldFile =
            toml::from_str(src).map_err(|e| from_toml(&e, src, path, &locator))?;
        let admitted = trust::admit(
            path,
            &locator,
            &file.plugins,
            trust,
            file.limits.max_plugin_bytes,
        )?;
        if let Some(refusal) = trust::refusal(path, &locator, &admitted) {
            return Err(refusal.into());
        }
        validate_admitted(src, path, &locator, file, &admitted)
    }
}

/// Binds the admitted (all trusted) plugin libraries of the parsed `file` and validates it:
/// the rest of [`Experiment::parse_trusting`], shared with [`Experiment::inspect`] so that a
/// file is parsed once.
pub(super) fn validate_admitted(
    src: &str,
    path: &Path,
    locator: &Locator<'_>,
    file: WorldFile,
    admitted: &[trust::AdmittedEntry],
) -> Result<Experiment> {
    let plugins = trust::bind(path, locator, admitted)?;
    let ctx = validate::Context {
        path,
        locator,
        plugins: &plugins,
    };
    let file_hash = crate::io::sha256_hex(src.as_bytes());
    validate::check(file, &ctx, file_hash)
}

/// The text of the world file at `path`.
pub(super) fn read_source(path: &Path) -> Result<String> {
    crate::io::read_text(path, crate::limits::MAX_DOCUMENT_BYTES).map_err(|e| {
        let mut err = SpecError::file(path, format!("cannot read the world file: {e}"));
        if let crate::io::TextError::NotUtf8 { line, column, .. } = e {
            (err.line, err.column) = (Some(line), Some(column));
        }
        err.into()
    })
}

/// A serde/TOML error as a [`SpecError`] with line, column and the field at that position,
/// on one line (toml's `in `key`` context folded into the field), long values elided.
pub(super) fn from_toml(
    e: &toml::de::Error,
    src: &str,
    path: &Path,
    locator: &Locator<'_>,
) -> Error {
    let raw = e.message();
    let message = relocate::normalize(raw);
    let mut err = SpecError::file(path, crate::input_error::one_line(&message));
    if let Some(span) = e.span() {
        let mut field = locator.path_at(span.start);
        let mut position = line_column(src, span.start);
        // typetag reports an unknown `type` at the start of its table: point at the key.
        if message.contains("unknown variant")
            && let Some(f) = &field
        {
            let type_path = format!("{f}.type");
            if let Some(p) = locator.position_of(&type_path)
                && locator.span_of(&type_path) != locator.span_of(f)
            {
                position = p;
                field = Some(type_path);
            }
        }
        // Inside a table chosen by `type` or `shape` the span is the table's (or the obstacle
        // list's): find the obstacle and the key serde refused.
        if let Some(f) = &field
            && let Some(deeper) = relocate::relocate(src, locator, f, raw)
            && deeper != *f
            && let Some(p) = locator.position_of(&deeper)
        {
            position = p;
            field = Some(deeper);
        }
        // The key of an unknown field, or of toml's own context, below the table.
        let below = unknown_field_name(&message).or_else(|| relocate::context_keys(raw));
        if let (Some(f), Some(name)) = (&field, below) {
            let key_path = format!("{f}.{name}");
            if let Some(p) = locator.position_of(&key_path)
                && locator.span_of(&key_path) != locator.span_of(f)
            {
                position = p;
                field = Some(key_path);
            }
        }
        err.line = Some(position.0);
        err.column = Some(position.1);
        err.field = field;
    }
    err.into()
}

/// `X` in serde's "unknown field `X`, expected ..." message.
fn unknown_field_name(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split('`').next()
}
