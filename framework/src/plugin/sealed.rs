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
//! The bytes are written in bounded chunks as they are read and hashed (the loader never
//! holds the whole file in its own memory), and before the dynamic loader opens the copy the
//! loader checks its headers through a read-only mapping of it ([`SealedCopy::with_bytes`]):
//! sealed, the copy can neither change nor shrink, so the mapping cannot fault.
//!
//! Elsewhere there is no sealed copy ([`sealed_file`] fails) and the loader opens the file
//! by its path after hashing it: a file replaced in between is not detected there.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An anonymous file being filled with a library's bytes; [`SealedWriter::seal`] makes it
/// immutable.
#[derive(Debug)]
pub(crate) struct SealedWriter {
    file: File,
}

impl Write for SealedWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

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

/// A new anonymous file labelled `cl1-plugin:<label>`, to be filled and sealed.
#[cfg(target_os = "linux")]
pub(crate) fn sealed_file(label: &str) -> std::io::Result<SealedWriter> {
    use std::os::fd::FromRawFd;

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
    let file = unsafe { File::from_raw_fd(fd) };
    Ok(SealedWriter { file })
}

/// No sealed copies on this platform.
#[cfg(not(target_os = "linux"))]
pub(crate) fn sealed_file(_label: &str) -> std::io::Result<SealedWriter> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "sealed in-memory files are Linux-only",
    ))
}

#[cfg(target_os = "linux")]
impl SealedWriter {
    /// Seals the file against any further change (`F_SEAL_WRITE | F_SEAL_GROW |
    /// F_SEAL_SHRINK | F_SEAL_SEAL`).
    pub(crate) fn seal(self) -> std::io::Result<SealedCopy> {
        use std::os::fd::AsRawFd;

        let file = self.file;
        let seals =
            libc::F_SEAL_SHRINK | libc::F_SEAL_GROW | libc::F_SEAL_WRITE | libc::F_SEAL_SEAL;
        // SAFETY: fcntl on a descriptor this value owns, with an integer argument.
        if unsafe { libc::fcntl(file.as_raw_fd(), libc::F_ADD_SEALS, seals) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let path = PathBuf::from(format!("/proc/self/fd/{}", file.as_raw_fd()));
        Ok(SealedCopy { file, path })
    }
}

#[cfg(target_os = "linux")]
impl SealedCopy {
    /// Calls `f` with the copy's bytes, through a private read-only mapping of it that is
    /// removed afterwards (the pages are the copy's own: nothing is read into the heap).
    pub(crate) fn with_bytes<R>(&self, f: impl FnOnce(&[u8]) -> R) -> std::io::Result<R> {
        use std::os::fd::AsRawFd;

        let len = usize::try_from(self.file.metadata()?.len()).map_err(std::io::Error::other)?;
        if len == 0 {
            return Ok(f(&[]));
        }
        // SAFETY: a new private, read-only mapping of `len` bytes of a descriptor this value
        // owns; no address is requested.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ,
                libc::MAP_PRIVATE,
                self.file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            return Err(std::io::Error::last_os_error());
        }
        /// Unmaps on drop, also if `f` panics.
        struct Mapping(*mut libc::c_void, usize);
        impl Drop for Mapping {
            fn drop(&mut self) {
                // SAFETY: the mapping made above, unmapped once; no slice of it outlives
                // `with_bytes`.
                unsafe { libc::munmap(self.0, self.1) };
            }
        }
        let mapping = Mapping(ptr, len);
        // SAFETY: the mapping holds `len` readable bytes. The file is sealed (F_SEAL_WRITE,
        // F_SEAL_SHRINK): its bytes never change and it never shrinks, so no access faults
        // and the slice is immutable while it lives; it does not outlive `mapping`.
        let bytes = unsafe { std::slice::from_raw_parts(mapping.0.cast::<u8>(), len) };
        Ok(f(bytes))
    }
}

#[cfg(not(target_os = "linux"))]
impl SealedWriter {
    /// No sealed copies on this platform (no [`SealedWriter`] is ever made).
    pub(crate) fn seal(self) -> std::io::Result<SealedCopy> {
        Err(std::io::Error::new(
            std::io::ErrorKind::Unsupported,
            "sealed in-memory files are Linux-only",
        ))
    }
}

#[cfg(not(target_os = "linux"))]
impl SealedCopy {
    /// No sealed copies on this platform (no [`SealedCopy`] is ever made).
    pub(crate) fn with_bytes<R>(&self, _f: impl FnOnce(&[u8]) -> R) -> std::io::Result<R> {
        Err(std::io::Error::new(
            std::io::ErrorKind::Unsupported,
            "sealed in-memory files are Linux-only",
        ))
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    fn sealed_copy(label: &str, bytes: &[u8]) -> SealedCopy {
        let mut writer = sealed_file(label).unwrap();
        writer.write_all(bytes).unwrap();
        writer.seal().unwrap()
    }

    #[test]
    fn the_copy_holds_the_bytes_and_cannot_change() {
        let copy = sealed_copy("test/na\0me", b"exact bytes");
        assert_eq!(std::fs::read(copy.path()).unwrap(), b"exact bytes");
        assert_eq!(copy.with_bytes(<[u8]>::to_vec).unwrap(), b"exact bytes");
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
        assert_eq!(
            sealed_copy("empty", b"").with_bytes(<[u8]>::len).unwrap(),
            0
        );
    }
}
