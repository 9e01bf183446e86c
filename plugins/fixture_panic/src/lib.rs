//! Test fixture: a library with the right declaration whose registration panics after
//! writing the file named by `CL1_FIXTURE_MARKER` (proof that it did run). The panic is
//! caught inside the library by `export_plugin!`; the host reports an error and goes on.
#![warn(missing_docs)]

use cl1::plugin::Registrar;

/// Registers one system, writes the marker, then panics.
pub fn register(registrar: &mut Registrar) {
    if let Ok(path) = std::env::var("CL1_FIXTURE_MARKER") {
        let _ = std::fs::write(path, "panicking registration ran");
    }
    registrar.system("never_used", |_| {
        Err(cl1::Error::setting(
            "name",
            "the panicking fixture provides nothing",
        ))
    });
    panic!("the fixture's registration panics on purpose");
}

cl1::export_plugin!("cl1_fixture_panic", register);
