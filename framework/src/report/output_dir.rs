//! Which directories cl1 may write, replace and remove: only its own.
//!
//! Every output directory cl1 writes holds a marker file, [`MARKER`]. A destination is
//! accepted ([`check_destination`]) when it does not exist yet (its nearest existing ancestor
//! must be a writable directory), when it is an empty directory, or when it is a directory that
//! holds the marker; anything else — a regular file, a symbolic link, a directory of the
//! user's — is refused with one line naming it, before any work starts, and again just before
//! the finished output is renamed into place. So neither a world file's `name` nor `--out`
//! can make cl1 delete or replace what it did not write.
//!
//! A world's `name` becomes the default output directory `out/<name>/`; [`check_name`] keeps
//! it a single plain file name (no separator, no `..`, no leading dot, no control character).

use std::path::Path;

use super::atomic::parent_of;
use crate::input_error::elide;

use crate::error::{Error, Result};

/// The file that marks a directory as cl1's output (and so one cl1 may replace).
pub const MARKER: &str = ".cl1-output";

/// What the marker says to someone who finds it.
const MARKER_TEXT: &str = "This directory was written by cl1. cl1 replaces a directory only \
when it holds this file; remove the file to keep cl1 from ever replacing the directory.\n";

/// The longest world name (bytes): a file name on every common file system, with room for
/// the temporaries' `.NAME.PID.RANDOM.tmp`.
pub const MAX_NAME_BYTES: usize = 100;

/// Why `name` cannot be a world's name (and so the default output directory's), if it cannot:
/// a name is 1 to [`MAX_NAME_BYTES`] bytes of ASCII letters, digits, `_`, `-` and `.`, and
/// does not start with `.` (which also excludes `.` and `..`).
pub fn check_name(name: &str) -> std::result::Result<(), String> {
    if name.is_empty() {
        return Err("expected a non-empty experiment name".into());
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(format!(
            "expected a name of at most {MAX_NAME_BYTES} bytes (it names the output directory out/<name>/), got {} bytes",
            name.len()
        ));
    }
    if name.starts_with('.') {
        return Err(format!(
            "expected a name that does not start with `.` (it names the output directory out/<name>/), got `{}`",
            elide(name)
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(format!(
            "expected letters, digits, `_`, `-` and `.` only (the name is the output directory out/<name>/, never a path), got {} in `{}`",
            describe_char(c),
            elide(name)
        ));
    }
    Ok(())
}

/// A character for a message: itself when printable, its code point otherwise.
fn describe_char(c: char) -> String {
    match c {
        '/' | '\\' => format!("the path separator `{c}`"),
        c if c.is_control() => format!("the control character U+{:04X}", u32::from(c)),
        c => format!("`{c}`"),
    }
}

/// A refusal of `dir` as an output destination (bad input: exit status 2).
fn refuse(dir: &Path, why: &str) -> Error {
    Error::setting(
        "output directory",
        format!("{}: {why}", elide(&dir.display().to_string())),
    )
}

/// Whether `dir` is a directory cl1 wrote (it holds [`MARKER`] as a regular file).
pub fn is_cl1_output(dir: &Path) -> bool {
    std::fs::symlink_metadata(dir.join(MARKER)).is_ok_and(|m| m.is_file())
}

/// Checks that `dir` may receive cl1's output: absent (under a writable directory), an empty
/// directory, or a directory cl1 wrote. Run before any work and again before publishing.
pub fn check_destination(dir: &Path) -> Result<()> {
    if dir.file_name().is_none() {
        return Err(refuse(
            dir,
            "expected a path ending in a directory name (not `.`, `..` or `/`)",
        ));
    }
    match std::fs::symlink_metadata(dir) {
        Ok(meta) if meta.file_type().is_symlink() => Err(refuse(
            dir,
            "is a symbolic link; cl1 writes only to a directory it can replace (give the directory itself)",
        )),
        Ok(meta) if !meta.is_dir() => Err(refuse(
            dir,
            "exists and is not a directory; cl1 never replaces a file with its output (choose another path or remove the file yourself)",
        )),
        Ok(_) => {
            let empty = std::fs::read_dir(dir)
                .map_err(|e| Error::io(dir, e))?
                .next()
                .is_none();
            if empty || is_cl1_output(dir) {
                writable(parent_of(dir))
            } else {
                Err(refuse(
                    dir,
                    &format!(
                        "exists and was not written by cl1 (it has no {MARKER} file); cl1 replaces only its own output directories (choose another path or empty it yourself)"
                    ),
                ))
            }
        }
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            writable(nearest_existing_ancestor(dir))
        }
        Err(e) => Err(Error::io(dir, e)),
    }
}

/// Checks that a file output may be written at `path`: its directory exists and is writable,
/// and `path` is not a directory (a regular file there is replaced, as `cp` replaces one).
pub fn check_file_destination(path: &Path) -> Result<()> {
    if path.file_name().is_none() {
        return Err(refuse(path, "expected a file name"));
    }
    match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.is_dir() => {
            return Err(refuse(path, "is a directory; expected the path of a file"));
        }
        Ok(meta) if !meta.is_file() && !meta.file_type().is_symlink() => {
            return Err(refuse(path, "exists and is not a regular file"));
        }
        _ => {}
    }
    let dir = parent_of(path);
    if std::fs::symlink_metadata(dir).is_err() {
        return Err(refuse(
            dir,
            "does not exist (a file output's directory must exist already)",
        ));
    }
    writable(dir)
}

/// Creates `dir` (and its missing parents) as a cl1 output directory, or checks that an
/// existing one may receive cl1's files ([`check_destination`]), and marks it: for commands
/// that add files to a directory instead of replacing it (`cl1 certify`).
pub fn prepare_in_place(dir: &Path) -> Result<()> {
    check_destination(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_marker(dir)
}

/// Writes [`MARKER`] into `dir`.
pub fn write_marker(dir: &Path) -> Result<()> {
    let path = dir.join(MARKER);
    if is_cl1_output(dir) {
        return Ok(());
    }
    std::fs::write(&path, MARKER_TEXT).map_err(|e| Error::io(&path, e))
}

/// The nearest ancestor of `path` that exists (`.` at worst, for a relative path).
fn nearest_existing_ancestor(path: &Path) -> &Path {
    let mut p = parent_of(path);
    while std::fs::symlink_metadata(p).is_err() {
        match p.parent().filter(|d| !d.as_os_str().is_empty()) {
            Some(up) => p = up,
            None => return Path::new("."),
        }
    }
    p
}

/// Checks that files can be created in directory `dir` (a read-only mount, a directory without
/// write permission, a file where a directory is needed all fail here, before any work).
fn writable(dir: &Path) -> Result<()> {
    let meta = std::fs::metadata(dir).map_err(|e| Error::io(dir, e))?;
    if !meta.is_dir() {
        return Err(refuse(
            dir,
            "is not a directory, so the output cannot be created under it",
        ));
    }
    // A real probe: what the writers will do (create a temporary sibling), undone at once.
    tempfile::Builder::new()
        .prefix(".cl1-probe.")
        .tempfile_in(dir)
        .map(drop)
        .map_err(|e| Error::io(dir, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_plain_file_names() {
        for good in ["dubins_forest", "run-2.b", "A1", "x..y"] {
            assert!(check_name(good).is_ok(), "{good}");
        }
        for bad in [
            "",
            ".",
            "..",
            "../../victim",
            "/abs",
            "a/b",
            "a\\b",
            ".hidden",
            "tab\there",
            "nul\0",
            "é",
            "a b",
        ] {
            assert!(check_name(bad).is_err(), "{bad:?}");
        }
        assert!(check_name(&"x".repeat(MAX_NAME_BYTES)).is_ok());
        assert!(check_name(&"x".repeat(MAX_NAME_BYTES + 1)).is_err());
    }

    #[test]
    fn only_absent_empty_or_marked_directories_are_accepted() {
        let root = tempfile::tempdir().unwrap();
        let absent = root.path().join("new/deeper");
        assert!(check_destination(&absent).is_ok());
        assert!(
            !root.path().join("new").exists(),
            "the check creates nothing"
        );
        let empty = root.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        assert!(check_destination(&empty).is_ok());
        let users = root.path().join("users");
        std::fs::create_dir(&users).unwrap();
        std::fs::write(users.join("thesis.tex"), b"keep").unwrap();
        let e = check_destination(&users).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains(MARKER), "{e}");
        let file = root.path().join("data.json");
        std::fs::write(&file, b"{}").unwrap();
        assert!(check_destination(&file).is_err());
        assert!(check_destination(&file.join("under")).is_err());
        assert!(
            check_file_destination(&file).is_ok(),
            "a file output replaces a file"
        );
        assert!(check_file_destination(&users).is_err(), "never a directory");
        assert!(check_file_destination(&root.path().join("no/such/f.png")).is_err());
        prepare_in_place(&users.join("sub")).unwrap();
        assert!(is_cl1_output(&users.join("sub")));
        assert!(check_destination(&users.join("sub")).is_ok());
        #[cfg(unix)]
        {
            let link = root.path().join("link");
            std::os::unix::fs::symlink(users.join("sub"), &link).unwrap();
            assert!(check_destination(&link).is_err());
        }
    }
}
