//! A request to stop, raised by a signal handler (the CLI installs one for SIGINT and
//! SIGTERM) and honoured by long work between its steps: Monte Carlo runs check it before each
//! run and the output writers before each file, so a stopped command returns
//! [`Error::Interrupted`] and its temporary output is removed by the writer that made it
//! ([`crate::report::write_dir_atomically`]).
//!
//! The flag is a process-wide atomic: raising it is async-signal-safe, checking it costs one
//! relaxed load.

use std::sync::atomic::{AtomicI32, Ordering};

use crate::error::{Error, Result};

/// The signal number that asked the process to stop, 0 while none has.
static REQUESTED: AtomicI32 = AtomicI32::new(0);

/// Asks the work in progress to stop; `signal` is the number reported back in
/// [`Error::Interrupted`] (SIGINT = 2, SIGTERM = 15). The first request wins.
pub fn request(signal: i32) {
    let _ = REQUESTED.compare_exchange(0, signal.max(1), Ordering::SeqCst, Ordering::SeqCst);
}

/// The signal that asked the process to stop, if one has.
pub fn requested() -> Option<i32> {
    match REQUESTED.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// `Err(Error::Interrupted)` once a stop has been requested, `Ok(())` before.
pub fn check() -> Result<()> {
    match requested() {
        None => Ok(()),
        Some(signal) => Err(Error::Interrupted { signal }),
    }
}

/// The conventional exit status of a process stopped by `signal`: `128 + signal` (130 for
/// SIGINT, 143 for SIGTERM).
pub fn exit_status(signal: i32) -> u8 {
    u8::try_from(128 + signal.clamp(1, 127)).unwrap_or(255)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_statuses_follow_the_shell_convention() {
        assert_eq!(exit_status(2), 130);
        assert_eq!(exit_status(15), 143);
        assert_eq!(exit_status(1000), 255);
    }
}
