//! SIGINT and SIGTERM: the first asks the work to stop ([`cl1::interrupt`]), so the command
//! returns, its atomic writers remove their temporaries and `main` exits with 128 + the
//! signal (130, 143). Work that does not check the request (one long solve) is given a grace
//! period; after it, or at a second signal, the temporaries this process is writing are
//! removed and the process exits at once with the same status.

use std::time::Duration;

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// How long a stop request waits for the work to return by itself.
pub const GRACE: Duration = Duration::from_secs(2);

/// Installs the handler on a thread of its own. A failure to install (no signal support)
/// leaves the default disposition, which still stops the process.
pub fn install() {
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    let spawned = std::thread::Builder::new()
        .name("cl1-signals".into())
        .spawn(move || {
            let mut pending = signals.forever();
            let Some(first) = pending.next() else {
                return;
            };
            cl1::interrupt::request(first);
            std::thread::spawn(move || {
                std::thread::sleep(GRACE);
                stop_now(first);
            });
            // A second signal stops at once, as the grace period's end does.
            if pending.next().is_some() {
                stop_now(first);
            }
        });
    drop(spawned);
}

/// Removes this process's temporaries and exits with the signal's status, without waiting for
/// any other thread (one stuck in a library would otherwise keep the process alive).
fn stop_now(signal: i32) -> ! {
    cl1::report::remove_live_temporaries();
    eprintln!("error: interrupted by signal {signal}; nothing was written");
    super::exit::now(cl1::interrupt::exit_status(signal))
}
