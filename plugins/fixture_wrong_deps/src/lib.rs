//! Test fixture: a library whose declaration has the host's ABI, `cl1` and compiler versions
//! but another nalgebra version (as a plugin built against a `cl1` with another nalgebra pin
//! would declare). The host must refuse it, naming nalgebra and both versions, without calling
//! its registration, which would otherwise write the file named by `CL1_FIXTURE_MARKER`.
#![warn(missing_docs)]

use cl1::plugin::{ABI_VERSION, FRAMEWORK_VERSION, PluginDeclaration, RUSTC_VERSION, Registrar};

/// The nalgebra version this fixture declares: never the host's (`0.35.0`, pinned exactly).
pub const WRONG_NALGEBRA: &str = "0.34.1";

/// Writes the marker file (proof that registration ran), then fails.
extern "C" fn register(registrar: &mut Registrar) -> bool {
    if let Ok(path) = std::env::var("CL1_FIXTURE_MARKER") {
        let _ = std::fs::write(path, "wrong-dependency registration ran");
    }
    registrar.fail("the wrong-dependency fixture's registration must never run");
    false
}

/// The declaration, written by hand (export_plugin! would write the host's versions).
#[unsafe(no_mangle)]
pub static CL1_PLUGIN_DECLARATION: PluginDeclaration = PluginDeclaration {
    abi_version: ABI_VERSION,
    framework_version: FRAMEWORK_VERSION.as_ptr().cast(),
    rustc_version: RUSTC_VERSION.as_ptr().cast(),
    name: c"cl1_fixture_wrong_deps".as_ptr(),
    register,
    dependency_versions: c"nalgebra 0.34.1".as_ptr(),
};
