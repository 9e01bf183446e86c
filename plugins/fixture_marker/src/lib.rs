//! Test fixture: a working plugin library that proves when it was opened and when it was
//! registered, for the trust tests (issue #20: a library a world file names is opened only
//! when trusted).
//!
//! * Opening the library runs its ELF initialisers before anything else: this one writes the
//!   file named by `CL1_MARKER_OPENED` (if set). That is code of the library running merely
//!   because the dynamic loader opened it, which is what an untrusted world file must never
//!   cause.
//! * Its registration writes the file named by `CL1_MARKER_REGISTERED` (if set) and
//!   registers one filter, `marker_first_order` (the host's first-order low-pass, params
//!   `{ bandwidth }`), so a world file can use the library as `[controller].l1.filter`.
#![warn(missing_docs)]

use cl1::plugin::{Registrar, parse_params};

/// The environment variable naming the file the ELF initialiser writes.
pub const OPENED_MARKER_VAR: &str = "CL1_MARKER_OPENED";
/// The environment variable naming the file the registration writes.
pub const REGISTERED_MARKER_VAR: &str = "CL1_MARKER_REGISTERED";

fn leave_marker(var: &str, text: &str) {
    if let Some(path) = std::env::var_os(var) {
        let _ = std::fs::write(path, text);
    }
}

/// Runs when the dynamic loader opens the library (an entry of `.init_array`), before the
/// host can look up any symbol.
#[cfg(target_os = "linux")]
extern "C" fn on_open() {
    leave_marker(OPENED_MARKER_VAR, "cl1_fixture_marker was opened");
}

#[cfg(target_os = "linux")]
#[used]
#[unsafe(link_section = ".init_array")]
static ON_OPEN: extern "C" fn() = on_open;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    bandwidth: f64,
}

/// Writes the registration marker, then registers `marker_first_order`.
pub fn register(registrar: &mut Registrar) {
    leave_marker(REGISTERED_MARKER_VAR, "cl1_fixture_marker registered");
    registrar.filter("marker_first_order", |params| {
        let p: Params = parse_params(params)?;
        Ok(Box::new(cl1::FirstOrderLowPass::new(p.bandwidth)?))
    });
}

cl1::export_plugin!("cl1_fixture_marker", register);
