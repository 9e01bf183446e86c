//! A sealed in-memory copy of a library's bytes, so that the dynamic loader maps exactly the
//! bytes the host hashed and compared with the pin (issue #20: no window between checking a
//! file and opening it, in which the file could be replaced or rewritten).
//!
//! On Linux the bytes are written into an anonymous `memfd_create(2)` file, sealed against
//! any further change (`F_SEAL_WRITE | F_SEAL_GROW | F_SEAL_SHRINK | F_SEAL_SEAL`), and the
//! loader opens `/proc/self/fd/N`. The descriptor is kept open for the life of the process
//! (libraries are never unloaded, and a backtrace reads the file again by that path). In
//! `/proc/self/maps` the library then shows as `/memfd:cl1-plugin:<file name> (deleted)`.
//! One consequence: `$ORIGIN` in the library's run path resolves to `/proc/self/fd`, so a
//! plugin should not rely on libraries found next to it.
//!
//! Elsewhere there is no sealed copy ([`sealed_copy`] fails) and the loader opens the file
//! by its path after hashing it: a file replaced in between is not detected there.

use std::fs::File;
use std::path::{Path, PathBuf};

/// An immutable anonymous file holding a library's bytes.
#[derive(Debug)]
pub(crate) struct SealedCopy {
    file: File,
    path: PathBuf,
}

impl SealedCopy {
    /// The path the dynamic loader opens (`/proc/self/fd/N`).
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Keeps the descriptor open for the rest of the process (the library stays mapped).
    pub(crate) fn keep(self) {
        std::mem::forget(self.file);
    }
}

/// Copies `bytes` into a sealed anonymous file labelled `cl1-plugin:<label>`.
#[cfg(target_os = "linux")]
pub(crate) fn sealed_copy(label: &str, bytes: &[u8]) -> std::io::Result<SealedCopy> {
    use std::io::Write;
    use std::os::fd::{AsRawFd, FromRawFd};

    let name: String = format!("cl1-plugin:{label}")
        .chars()
        .filter(|&c| c != '\0' && c != '/')
        .take(200)
        .collect();
    let name = std::ffi::CString::new(name).map_err(std::io::Error::other)?;
    let flags = libc::MFD_CLOEXEC | libc::MFD_ALLOW_SEALING;
    // MFD_EXEC (Linux ≥ 6.3) keeps the copy executable where `vm.memfd_noexec` would
    // otherwise forbid it; older kernels reject the flag with EINVAL and need none.
    // SAFETY: `name` is a valid NUL-terminated string; the call has no other inputs.
    let mut fd = unsafe { libc::memfd_create(name.as_ptr(), flags | libc::MFD_EXEC) };
    if fd < 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::EINVAL) {
        // SAFETY: as above.
        fd = unsafe { libc::memfd_create(name.as_ptr(), flags) };
    }
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `fd` was just returned by memfd_create and is owned by nothing else.
    let mut file = unsafe { File::from_raw_fd(fd) };
    file.write_all(bytes)?;
    let seals = libc::F_SEAL_SHRINK | libc::F_SEAL_GROW | libc::F_SEAL_WRITE | libc::F_SEAL_SEAL;
    // SAFETY: fcntl on a descriptor this function owns, with an integer argument.
    if unsafe { libc::fcntl(file.as_raw_fd(), libc::F_ADD_SEALS, seals) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    let path = PathBuf::from(format!("/proc/self/fd/{}", file.as_raw_fd()));
    Ok(SealedCopy { file, path })
}

/// No sealed copies on this platform.
#[cfg(not(target_os = "linux"))]
pub(crate) fn sealed_copy(_label: &str, _bytes: &[u8]) -> std::io::Result<SealedCopy> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "sealed in-memory files are Linux-only",
    ))
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    #[test]
    fn the_copy_holds_the_bytes_and_cannot_change() {
        let copy = sealed_copy("test/na\0me", b"exact bytes").unwrap();
        assert_eq!(std::fs::read(copy.path()).unwrap(), b"exact bytes");
        // Sealed: neither writable through a new descriptor nor resizable.
        let writable = std::fs::OpenOptions::new()
            .write(true)
            .open(copy.path())
            .and_then(|mut f| std::io::Write::write_all(&mut f, b"other"));
        assert!(writable.is_err(), "a sealed copy accepted a write");
        assert!(copy.file.set_len(3).is_err());
        assert_eq!(std::fs::read(copy.path()).unwrap(), b"exact bytes");
        let target = std::fs::read_link(copy.path()).unwrap();
        assert!(
            target
                .to_string_lossy()
                .starts_with("/memfd:cl1-plugin:testname"),
            "{}",
            target.display()
        );
    }
}
