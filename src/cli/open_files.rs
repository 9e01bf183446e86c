//! The open-file limit, checked before any work.
//!
//! A command that runs out of file descriptors fails at whatever it opens next — a figure
//! half-way through the outputs — and then cannot even remove its temporary directory
//! (`remove_dir_all` opens every directory it empties), so it leaves one behind (issue #28,
//! `prlimit --nofile=6`). The shipped forest needs 7 descriptors at its peak (stdin, stdout,
//! stderr, the signal thread's pipe, a file being written and one it reads); a world with
//! plugins adds a sealed copy and a mapping per library. Every command therefore refuses to
//! start under [`MIN_OPEN_FILES`], four times the forest's need, far below any system's
//! default (1024 on Linux).

/// The open-file limit (`ulimit -n`, RLIMIT_NOFILE) below which no command starts.
pub const MIN_OPEN_FILES: u64 = 32;

/// Refuses to start under [`MIN_OPEN_FILES`] open files.
pub fn check() -> cl1::Result<()> {
    let Some(limit) = super::memory::soft_limit(libc::RLIMIT_NOFILE) else {
        return Ok(());
    };
    if limit >= MIN_OPEN_FILES {
        return Ok(());
    }
    Err(cl1::Error::setting(
        "open-file limit",
        format!(
            "this process may open {} files (ulimit -n / RLIMIT_NOFILE) and cl1 needs {MIN_OPEN_FILES}; raise the limit",
            limit
        ),
    ))
}
