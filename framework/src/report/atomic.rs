//! Atomic outputs: everything is written to a temporary path next to its destination and
//! renamed into place, so an interrupted or failed write never leaves half a result.
//!
//! Temporary names are `.NAME.PID.RANDOM.tmp` (with the destination's extension appended for
//! files, since backends pick formats by it), made by the `tempfile` crate so that two
//! writers never share one. The process id in the name lets the next writer into the same
//! place recognise a leftover of a process that no longer exists (killed by SIGKILL, or a
//! crash) and remove it; a temporary of a live process is never touched.
//!
//! A stop request ([`crate::interrupt`]) seen after the content is written but before the
//! rename discards the temporary and returns [`Error::Interrupted`], so a stopped command
//! never publishes its output. Live temporaries are also recorded so that a forced exit
//! ([`remove_live_temporaries`]) can remove them.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// Temporary paths currently being written by this process.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Records `path` as live until the guard drops.
struct LiveGuard(PathBuf);

impl LiveGuard {
    fn new(path: &Path) -> Self {
        if let Ok(mut live) = LIVE.lock() {
            live.push(path.to_path_buf());
        }
        Self(path.to_path_buf())
    }
}

impl Drop for LiveGuard {
    fn drop(&mut self) {
        if let Ok(mut live) = LIVE.lock()
            && let Some(i) = live.iter().position(|p| *p == self.0)
        {
            live.swap_remove(i);
        }
    }
}

/// Removes every temporary this process is writing (files and directories): for a process
/// about to exit without unwinding (a forced stop after a second signal).
pub fn remove_live_temporaries() {
    let live = match LIVE.lock() {
        Ok(l) => l.clone(),
        Err(poisoned) => poisoned.into_inner().clone(),
    };
    for p in live {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(&p);
        } else {
            let _ = std::fs::remove_file(&p);
        }
    }
}

/// The `NAME` of a destination's temporaries (its file stem).
fn stem_of(path: &Path) -> String {
    path.file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .unwrap_or("output")
        .to_string()
}

/// The directory a destination lives in (`.` for a bare name).
pub(super) fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Whether process `pid` exists (a signal-0 probe; `EPERM` means it exists but is not ours).
#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill with signal 0 sends nothing; it only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

#[cfg(not(unix))]
fn process_alive(_pid: u32) -> bool {
    // Without a way to ask, every temporary is presumed live and left alone.
    true
}

/// The process id in a temporary's name `.NAME.PID.…` (or the `.NAME.PID.old` of a replaced
/// directory), if `file_name` is one of `stem`'s.
fn temporary_pid(file_name: &str, stem: &str) -> Option<u32> {
    let rest = file_name
        .strip_prefix('.')?
        .strip_prefix(stem)?
        .strip_prefix('.')?;
    let (pid, tail) = rest.split_once('.')?;
    let kind_ok = tail == "old" || tail.ends_with(".tmp") || tail.contains(".tmp.");
    if !kind_ok {
        return None;
    }
    pid.parse().ok()
}

/// Removes the temporaries of `dest` left by processes that no longer exist. Returns the
/// paths removed.
pub fn remove_stale_temporaries(dest: &Path) -> Vec<PathBuf> {
    let stem = stem_of(dest);
    let Ok(entries) = std::fs::read_dir(parent_of(dest)) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(|n| temporary_pid(n, &stem)) else {
            continue;
        };
        if pid == std::process::id() || process_alive(pid) {
            continue;
        }
        let p = entry.path();
        let gone = match std::fs::symlink_metadata(&p) {
            // A directory goes only when it is cl1's (marked, or empty: a temporary whose
            // writer died before its marker); a user's look-alike stays.
            Ok(m) if m.is_dir() => remove_if_ours(&p),
            Ok(m) if m.is_file() => std::fs::remove_file(&p),
            _ => continue,
        };
        if gone.is_ok() {
            removed.push(p);
        }
    }
    removed
}

/// A builder of `dest`'s temporaries: `.NAME.PID.RANDOM.tmp[.ext]`.
fn builder_for(dest: &Path, with_extension: bool) -> (String, String) {
    let prefix = format!(".{}.{}.", stem_of(dest), std::process::id());
    let suffix = match dest.extension().and_then(|e| e.to_str()) {
        Some(ext) if with_extension => format!(".tmp.{ext}"),
        _ => ".tmp".to_string(),
    };
    (prefix, suffix)
}

fn missing_dir(dir: &Path) -> Error {
    Error::io(
        dir,
        std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "the output directory does not exist",
        ),
    )
}

/// Calls `write(tmp)` to produce the file at a temporary path, then renames it to `path`.
/// On failure (or a stop request) the temporary file is removed and `path` is untouched.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = parent_of(path);
    if !dir.is_dir() {
        return Err(missing_dir(dir));
    }
    remove_stale_temporaries(path);
    let (prefix, suffix) = builder_for(path, true);
    let tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(&suffix)
        .tempfile_in(dir)
        .map_err(|e| Error::io(dir, e))?;
    let _live = LiveGuard::new(tmp.path());
    write(tmp.path())?;
    crate::interrupt::check()?;
    // Dropping `tmp` on any error above removes the file.
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| Error::io(tmp, e))
    })
}

/// Calls `write(tmp)` to fill a temporary sibling directory of `dir`, then renames it to
/// `dir`. The directory is marked as cl1's ([`MARKER`](super::output_dir::MARKER)); an
/// existing `dir` is replaced only when it is empty or cl1's own
/// ([`check_destination`](super::output_dir::check_destination), checked before the work and
/// again before the rename): it is moved aside first and removed after. On failure (or a stop
/// request) the temporary directory is removed and `dir` is untouched. Missing parents of
/// `dir` are created.
pub fn write_dir_atomically(dir: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    publish_dir(dir, Publish::ReplaceOwn, write)
}

/// Like [`write_dir_atomically`] for a directory that must not exist yet (a scaffolded crate):
/// nothing is ever replaced, and no marker is written.
pub fn write_new_dir_atomically(dir: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    publish_dir(dir, Publish::CreateOnly, write)
}

/// What publishing may do to an existing destination.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Publish {
    /// Replace an empty or cl1-marked directory; the result is marked.
    ReplaceOwn,
    /// Refuse any existing path; the result is not marked.
    CreateOnly,
}

fn check_publishable(dir: &Path, mode: Publish) -> Result<()> {
    match mode {
        Publish::ReplaceOwn => super::output_dir::check_destination(dir),
        Publish::CreateOnly if std::fs::symlink_metadata(dir).is_ok() => Err(Error::setting(
            "output directory",
            format!("{} exists already; nothing was written", dir.display()),
        )),
        Publish::CreateOnly => Ok(()),
    }
}

fn publish_dir(dir: &Path, mode: Publish, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    check_publishable(dir, mode)?;
    let parent = parent_of(dir);
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    remove_stale_temporaries(dir);
    let (prefix, suffix) = builder_for(dir, false);
    let tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(&suffix)
        .tempdir_in(parent)
        .map_err(|e| Error::io(parent, e))?;
    let _live = LiveGuard::new(tmp.path());
    if mode == Publish::ReplaceOwn {
        // First, so that even a leftover of a killed process is recognisably cl1's.
        super::output_dir::write_marker(tmp.path())?;
    }
    write(tmp.path())?;
    crate::interrupt::check()?;
    // The destination may have changed during the work: checked again.
    check_publishable(dir, mode)?;
    // From here the directory is ours to rename; on failure it is removed by hand.
    let tmp = tmp.keep();
    let published = if std::fs::symlink_metadata(dir).is_ok() {
        let old = dir.with_file_name(format!(".{}.{}.old", stem_of(dir), std::process::id()));
        let _ = remove_if_ours(&old);
        std::fs::rename(dir, &old)
            .map_err(|e| Error::io(dir, e))
            .and_then(|()| std::fs::rename(&tmp, dir).map_err(|e| Error::io(dir, e)))
            .map(|()| {
                let _ = remove_if_ours(&old);
            })
    } else {
        std::fs::rename(&tmp, dir).map_err(|e| Error::io(dir, e))
    };
    if published.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    published
}

/// Removes the directory `p` only when it is cl1's (marked) or empty; anything else stays.
fn remove_if_ours(p: &Path) -> std::io::Result<()> {
    let meta = std::fs::symlink_metadata(p)?;
    if !meta.is_dir() {
        return Err(std::io::Error::other("not a directory cl1 wrote"));
    }
    if super::output_dir::is_cl1_output(p) {
        std::fs::remove_dir_all(p)
    } else {
        std::fs::remove_dir(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("x.txt");
        let err = write_atomically(&target, |tmp| {
            std::fs::write(tmp, b"half").unwrap();
            Err(Error::setting("test", "fail on purpose"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        write_file_atomically(&target, b"whole").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_directory_write_leaves_the_old_one() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("results");
        write_dir_atomically(&out, |d| {
            std::fs::write(d.join("a"), b"1").map_err(|e| Error::io(d, e))
        })
        .unwrap();
        let err = write_dir_atomically(&out, |d| {
            std::fs::write(d.join("a"), b"2").unwrap();
            Err(Error::setting("test", "fail on purpose"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(out.join("a")).unwrap(), b"1");
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
    }

    #[test]
    fn only_cl1s_own_directories_are_replaced() {
        let root = tempfile::tempdir().unwrap();
        let users = root.path().join("thesis");
        std::fs::create_dir(&users).unwrap();
        std::fs::write(users.join("chapter.tex"), b"keep").unwrap();
        let write = |d: &Path| std::fs::write(d.join("a"), b"1").map_err(|e| Error::io(d, e));
        let refused = write_dir_atomically(&users, write).unwrap_err();
        assert!(refused.is_bad_input(), "{refused}");
        assert_eq!(std::fs::read(users.join("chapter.tex")).unwrap(), b"keep");
        assert!(!users.join("a").exists());
        // Nothing is left beside it either (no temporary, no `.old`).
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
        let file = root.path().join("data.json");
        std::fs::write(&file, b"{}").unwrap();
        assert!(write_dir_atomically(&file, write).is_err());
        assert_eq!(std::fs::read(&file).unwrap(), b"{}");
        // A directory cl1 wrote is replaced, and carries the marker.
        let out = root.path().join("results");
        write_dir_atomically(&out, write).unwrap();
        assert!(crate::report::output_dir::is_cl1_output(&out));
        write_dir_atomically(&out, |d| {
            std::fs::write(d.join("b"), b"2").map_err(|e| Error::io(d, e))
        })
        .unwrap();
        assert!(out.join("b").exists() && !out.join("a").exists());
        // A scaffold never replaces anything and is not marked.
        let new = root.path().join("crate");
        write_new_dir_atomically(&new, write).unwrap();
        assert!(!crate::report::output_dir::is_cl1_output(&new));
        assert!(write_new_dir_atomically(&new, write).is_err());
    }

    #[test]
    fn temporary_names_are_recognised_with_their_pid() {
        assert_eq!(
            temporary_pid(".results.123.AbC9x.tmp", "results"),
            Some(123)
        );
        assert_eq!(temporary_pid(".fig.77.q1w2e3.tmp.png", "fig"), Some(77));
        assert_eq!(temporary_pid(".results.9.old", "results"), Some(9));
        assert_eq!(temporary_pid(".results.x.tmp", "results"), None);
        assert_eq!(temporary_pid(".other.123.abc.tmp", "results"), None);
        assert_eq!(temporary_pid("results.123.abc.tmp", "results"), None);
        assert_eq!(temporary_pid(".results.123.notes", "results"), None);
    }

    #[cfg(unix)]
    #[test]
    fn leftovers_of_dead_processes_are_removed_and_live_ones_kept() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("results");
        // A process that has exited: its pid is free (it may be reused, but not within the
        // test; a reused pid only keeps the leftover, never removes a live one).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = root.path().join(format!(".results.{dead}.Zx81kq.tmp"));
        std::fs::create_dir(&stale).unwrap();
        crate::report::output_dir::write_marker(&stale).unwrap();
        std::fs::write(stale.join("half.csv"), b"1,2").unwrap();
        // A directory of the user's that only looks like a leftover (no marker) stays.
        let look_alike = root.path().join(format!(".results.{dead}.Qw12er.tmp"));
        std::fs::create_dir(&look_alike).unwrap();
        std::fs::write(look_alike.join("thesis.tex"), b"keep").unwrap();
        let live = root
            .path()
            .join(format!(".results.{}.Ab12cd.tmp", std::process::id()));
        std::fs::create_dir(&live).unwrap();
        let unrelated = root.path().join(".results.notes");
        std::fs::write(&unrelated, b"keep").unwrap();
        write_dir_atomically(&out, |d| {
            std::fs::write(d.join("a"), b"1").map_err(|e| Error::io(d, e))
        })
        .unwrap();
        assert!(!stale.exists(), "the dead process's temporary is removed");
        assert!(live.exists(), "a live process's temporary is kept");
        assert!(
            look_alike.join("thesis.tex").exists(),
            "an unmarked directory is kept"
        );
        assert!(unrelated.exists());
        assert!(out.join("a").exists());
    }
}
