//! Pinning a world file's plugin libraries (`cl1 plugins pin WORLD [--write]`, issue #20):
//! the SHA-256 of each library its `[[plugins]]` entries name, written into the entries'
//! `sha256` keys with every other byte of the file kept (comments, layout, key order:
//! `toml_edit`), atomically (a temporary file renamed over the world file).
//!
//! Nothing of a library runs: each file is read once, and its size, hash and declaration
//! ([`LibraryFile`]) come from those bytes. Only the `[[plugins]]` entries are read, so a
//! world file can be pinned before the rest of it validates.

use std::path::{Path, PathBuf};

use toml_edit::{DocumentMut, Item, TableLike, Value};

use super::experiment::read_source;
use super::locate::{Locator, error_at, line_column};
use crate::error::{Error, Result};
use crate::input_error::SpecError;
use crate::plugin::library_file::LibraryFile;
use crate::plugin::resolve_library_path;

/// One `[[plugins]]` entry and the pin it gets.
#[derive(Debug, Clone, PartialEq)]
pub struct PinEntry {
    /// Its index in `[[plugins]]`.
    pub index: usize,
    /// Its `name`.
    pub name: String,
    /// The library file, read (not opened): path, size, SHA-256, declaration.
    pub library: LibraryFile,
    /// Its `sha256` before pinning, as written.
    pub previous: Option<String>,
}

impl PinEntry {
    /// Whether the entry already carries this pin (any case).
    pub fn unchanged(&self) -> bool {
        self.previous
            .as_deref()
            .is_some_and(|p| p.trim().eq_ignore_ascii_case(&self.library.sha256))
    }
}

/// The pins of one world file, computed but not yet written.
#[derive(Debug, Clone)]
pub struct PinPlan {
    /// The world file.
    pub world: PathBuf,
    /// Every `[[plugins]]` entry, in order.
    pub entries: Vec<PinEntry>,
    original: String,
    pinned: String,
}

impl PinPlan {
    /// The world file's text with every pin written.
    pub fn pinned_text(&self) -> &str {
        &self.pinned
    }

    /// Whether writing would change the file.
    pub fn changes_file(&self) -> bool {
        self.pinned != self.original
    }

    /// Writes the pinned text over the world file (through a symlink, onto its target),
    /// atomically and keeping the file's permissions; nothing is written when nothing
    /// changes.
    pub fn write(&self) -> Result<()> {
        if !self.changes_file() {
            return Ok(());
        }
        let target = std::fs::canonicalize(&self.world).map_err(|e| Error::io(&self.world, e))?;
        let permissions = std::fs::metadata(&target)
            .map_err(|e| Error::io(&target, e))?
            .permissions();
        crate::report::write_atomically(&target, |tmp| {
            std::fs::write(tmp, &self.pinned).map_err(|e| Error::io(tmp, e))?;
            std::fs::set_permissions(tmp, permissions).map_err(|e| Error::io(tmp, e))
        })
    }
}

/// A string key of a `[[plugins]]` entry.
fn string<'t>(
    table: &'t dyn TableLike,
    key: &str,
    field: &str,
    ctx: (&Path, &Locator<'_>),
) -> Result<Option<&'t str>> {
    match table.get(key) {
        None => Ok(None),
        Some(item) => item.as_str().map(Some).ok_or_else(|| {
            error_at(
                ctx.0,
                ctx.1,
                field,
                format!("expected a string for `{key}`"),
            )
        }),
    }
}

/// Sets `sha256 = "<hex>"` in an entry: in place (keeping the key, its spacing and any
/// comment after the value) when the key exists, else as a new key after the last one.
fn set_pin(table: &mut dyn TableLike, sha256: &str, inline: bool) {
    if let Some(value) = table.get_mut("sha256").and_then(Item::as_value_mut) {
        let decor = value.decor().clone();
        *value = Value::from(sha256);
        *value.decor_mut() = decor;
        return;
    }
    let mut value = Value::from(sha256);
    if inline {
        // The space before `}` belongs to the last value: move it behind the new one.
        let last = table
            .iter_mut()
            .last()
            .and_then(|(_, item)| item.as_value_mut().map(|v| v.decor_mut()));
        if let Some(decor) = last {
            let suffix = decor.suffix().cloned();
            decor.set_suffix("");
            value.decor_mut().set_prefix(" ");
            if let Some(suffix) = suffix {
                value.decor_mut().set_suffix(suffix);
            }
        }
    }
    table.insert("sha256", Item::Value(value));
}

/// The world file's text as an editable TOML document (a syntax error names its line).
fn parse_document(world: &Path, original: &str) -> Result<DocumentMut> {
    original.parse().map_err(|e: toml_edit::TomlError| {
        let mut err = SpecError::file(world, e.message().trim().to_string());
        if let Some(span) = e.span() {
            let (line, column) = line_column(original, span.start);
            err.line = Some(line);
            err.column = Some(column);
        }
        Error::from(err)
    })
}

/// The `[[plugins]]` tables of `doc` (or the inline tables of `plugins = [...]`, then
/// `true`), each editable in place.
fn plugin_tables<'d>(
    doc: &'d mut DocumentMut,
    world: &Path,
    locator: &Locator,
) -> Result<(Vec<&'d mut dyn TableLike>, bool)> {
    Ok(match doc.get_mut("plugins") {
        None => (Vec::new(), false),
        Some(Item::ArrayOfTables(a)) => (
            a.iter_mut().map(|t| t as &mut dyn TableLike).collect(),
            false,
        ),
        Some(Item::Value(Value::Array(a))) => {
            let mut tables = Vec::new();
            for (i, v) in a.iter_mut().enumerate() {
                match v.as_inline_table_mut() {
                    Some(t) => tables.push(t as &mut dyn TableLike),
                    None => {
                        return Err(error_at(
                            world,
                            locator,
                            &format!("plugins[{i}]"),
                            "expected a table with `name` and `path`",
                        ));
                    }
                }
            }
            (tables, true)
        }
        Some(_) => {
            return Err(error_at(
                world,
                locator,
                "plugins",
                "expected [[plugins]] tables with `name` and `path`",
            ));
        }
    })
}

/// The world's `[limits] max_plugin_bytes` (the default when absent), read from the document
/// being pinned: a positive whole number of bytes.
fn max_plugin_bytes(doc: &DocumentMut, world: &Path, locator: &Locator<'_>) -> Result<u64> {
    let Some(item) = doc.get("limits").and_then(|l| l.get("max_plugin_bytes")) else {
        return Ok(crate::limits::MAX_PLUGIN_BYTES);
    };
    let value = item
        .as_integer()
        .and_then(|i| u64::try_from(i).ok())
        .or_else(|| {
            item.as_float()
                .filter(|f| f.is_finite() && *f >= 1.0 && f.fract() == 0.0 && *f < 1.8e19)
                .map(|f| f as u64)
        })
        .filter(|&v| v > 0);
    value.ok_or_else(|| {
        error_at(
            world,
            locator,
            "limits.max_plugin_bytes",
            "expected a positive number of bytes",
        )
    })
}

/// Reads the world file at `world`, and each library its `[[plugins]]` entries name, and
/// computes the pinned text. Writes nothing.
pub fn plan_pins(world: &Path) -> Result<PinPlan> {
    let original = read_source(world)?;
    let locator = Locator::new(&original);
    let ctx = (world, &locator);
    let mut doc = parse_document(world, &original)?;
    let max_bytes = max_plugin_bytes(&doc, world, &locator)?;
    let (tables, inline) = plugin_tables(&mut doc, world, &locator)?;
    let dir = world.parent().unwrap_or(Path::new("."));
    let mut entries = Vec::with_capacity(tables.len());
    for (index, table) in tables.into_iter().enumerate() {
        let field = |key: &str| format!("plugins[{index}].{key}");
        let name = string(&*table, "name", &field("name"), ctx)?.unwrap_or_default();
        let path = string(&*table, "path", &field("path"), ctx)?.ok_or_else(|| {
            error_at(
                world,
                &locator,
                &field("path"),
                "expected the library's path",
            )
        })?;
        let previous = string(&*table, "sha256", &field("sha256"), ctx)?.map(str::to_string);
        let joined = dir.join(path);
        let file = resolve_library_path(&joined).map_err(|failure| {
            let plugin = joined.display().to_string();
            error_at(
                world,
                &locator,
                &field("path"),
                Error::Plugin { plugin, failure }.to_string(),
            )
        })?;
        let library =
            LibraryFile::read_limited(&file, max_bytes).map_err(|e| Error::io(&file, e))?;
        let entry = PinEntry {
            index,
            name: name.to_string(),
            library,
            previous,
        };
        if !entry.unchanged() {
            set_pin(table, &entry.library.sha256, inline);
        }
        entries.push(entry);
    }
    Ok(PinPlan {
        world: world.to_path_buf(),
        entries,
        pinned: doc.to_string(),
        original,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const WORLD: &str = "\
# A comment that stays.
name = \"w\"   # trailing comment

[[plugins]]
name = \"a\"
path = \"liba.so\"     # aligned

  # indented comment between entries
[[plugins]]
name = 'b'
path = 'libb.so'
sha256 = \"0000000000000000000000000000000000000000000000000000000000000000\"  # stale

[system]
type = \"plugin\"
plugin = \"a\"
name = \"x\"
";

    struct Dir(PathBuf);
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn setup(tag: &str, world: &str) -> (Dir, PathBuf) {
        let dir = std::env::temp_dir().join(format!("cl1-pin-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("liba.so"), b"library a").unwrap();
        std::fs::write(dir.join("libb.so"), b"library b").unwrap();
        let path = dir.join("world.toml");
        std::fs::write(&path, world).unwrap();
        (Dir(dir), path)
    }

    #[test]
    fn pins_change_only_the_hash_lines() {
        let (_dir, path) = setup("lines", WORLD);
        let plan = plan_pins(&path).unwrap();
        let (a, b) = (
            crate::io::sha256_hex(b"library a"),
            crate::io::sha256_hex(b"library b"),
        );
        assert_eq!(plan.entries.len(), 2);
        assert_eq!(plan.entries[0].library.sha256, a);
        assert_eq!(plan.entries[0].library.size, 9);
        assert_eq!(plan.entries[1].previous.as_deref(), Some(&*"0".repeat(64)));
        // Nothing written yet.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), WORLD);
        plan.write().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let expected = WORLD
            .replace(
                "path = \"liba.so\"     # aligned\n",
                &format!("path = \"liba.so\"     # aligned\nsha256 = \"{a}\"\n"),
            )
            .replace(&"0".repeat(64), &b);
        assert_eq!(text, expected);
        // Pinning again changes nothing.
        let again = plan_pins(&path).unwrap();
        assert!(!again.changes_file());
        assert!(again.entries.iter().all(PinEntry::unchanged));
    }

    #[test]
    fn inline_entries_are_pinned_inside_their_braces() {
        let world = "name = \"w\"\nplugins = [ { name = \"a\", path = \"liba.so\" } ]  # one\n";
        let (_dir, path) = setup("inline", world);
        let plan = plan_pins(&path).unwrap();
        let a = crate::io::sha256_hex(b"library a");
        assert_eq!(
            plan.pinned_text(),
            format!(
                "name = \"w\"\nplugins = [ {{ name = \"a\", path = \"liba.so\", sha256 = \"{a}\" }} ]  # one\n"
            )
        );
    }

    #[test]
    fn a_bad_entry_is_an_error_at_its_key_and_nothing_is_written() {
        let world = WORLD.replace("path = 'libb.so'", "path = 'libmissing'");
        let (_dir, path) = setup("missing", &world);
        let e = plan_pins(&path).unwrap_err().to_string();
        assert!(e.contains(":11:8: field `plugins[1].path`"), "{e}");
        assert!(e.contains("no plugin library found"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), world);
        let world = WORLD.replace("path = 'libb.so'", "path = 3");
        let (_dir, path) = setup("type", &world);
        let e = plan_pins(&path).unwrap_err().to_string();
        assert!(
            e.contains("field `plugins[1].path`: expected a string"),
            "{e}"
        );
        let (_dir, path) = setup("syntax", "name = \n");
        let e = plan_pins(&path).unwrap_err().to_string();
        assert!(e.contains("world.toml:1:"), "{e}");
    }

    #[test]
    fn a_world_without_plugins_has_nothing_to_pin() {
        let (_dir, path) = setup("none", "name = \"w\"\n");
        let plan = plan_pins(&path).unwrap();
        assert!(plan.entries.is_empty() && !plan.changes_file());
    }
}
