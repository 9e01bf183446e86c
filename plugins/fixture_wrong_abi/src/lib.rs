//! Test fixture: a library whose declaration carries the wrong ABI version. The host must
//! refuse it without calling its registration, which would otherwise write the file named
//! by `CL1_FIXTURE_MARKER` (the tests check that the file never appears).
#![warn(missing_docs)]

use cl1::plugin::{
    ABI_VERSION, DEPENDENCY_VERSIONS, FRAMEWORK_VERSION, PluginDeclaration, RUSTC_VERSION,
    Registrar,
};

/// The ABI version this fixture declares: never the host's.
pub const WRONG_ABI_VERSION: u32 = ABI_VERSION + 1000;

/// Writes the marker file (proof that registration ran), then registers a system name.
fn register(registrar: &mut Registrar) -> bool {
    if let Ok(path) = std::env::var("CL1_FIXTURE_MARKER") {
        let _ = std::fs::write(path, "wrong-ABI registration ran");
    }
    registrar.fail("the wrong-ABI fixture's registration must never run");
    false
}

extern "C" fn register_c(registrar: &mut Registrar) -> bool {
    register(registrar)
}

/// The declaration, written by hand (export_plugin! would write the right ABI version).
#[unsafe(no_mangle)]
pub static CL1_PLUGIN_DECLARATION: PluginDeclaration = PluginDeclaration {
    abi_version: WRONG_ABI_VERSION,
    framework_version: FRAMEWORK_VERSION.as_ptr().cast(),
    rustc_version: RUSTC_VERSION.as_ptr().cast(),
    name: c"cl1_fixture_wrong_abi".as_ptr(),
    register: register_c,
    dependency_versions: DEPENDENCY_VERSIONS.as_ptr().cast(),
};
