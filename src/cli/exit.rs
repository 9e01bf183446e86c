//! Ending the process without waiting for anyone.
//!
//! `std::process::exit` (and returning from `main`) runs the C library's exit handlers, and
//! OpenBLAS's handler joins its threads. A thread of OpenBLAS that is stuck — retrying a failed
//! `mmap` forever under an address-space limit — then keeps the process alive after its last
//! line was printed, whatever signal arrives (issue #28). cl1 has nothing to do at exit that
//! those handlers do for it: every output is renamed into place or removed before this is
//! called, so the process ends with `_exit(2)` after flushing its own streams.

use std::io::Write;

/// Flushes stdout and stderr and ends the process at once with `status`.
pub fn now(status: u8) -> ! {
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    // SAFETY: `_exit` ends the process; it is async-signal-safe and runs no handlers.
    unsafe { libc::_exit(i32::from(status)) }
}
