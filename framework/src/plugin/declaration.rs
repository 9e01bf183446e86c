//! The one symbol a plugin library exports: a `#[repr(C)]` [`PluginDeclaration`] of plain C
//! data (an integer and C strings) that the host can read and check *before* it trusts any
//! Rust type across the boundary, plus the registration function it calls only after the
//! check. [`export_plugin!`](crate::export_plugin) writes the declaration.
//!
//! Bump [`ABI_VERSION`] whenever a type that crosses the boundary changes shape: the
//! [`Registrar`], a factory signature, or an extension trait ([`crate::ControlAffineSystem`],
//! [`crate::Uncertainty`], [`crate::Kernel`], [`crate::Planner`], [`crate::Filter`]). The
//! framework and compiler versions are checked as well, because Rust layouts are only equal
//! for the same compiler and the same source, and so are the versions of the other crates
//! whose types cross the boundary ([`DEPENDENCY_VERSIONS`]: nalgebra's `DVector`, `DMatrix`,
//! `Point2`).

use std::cell::{Cell, RefCell};
use std::ffi::c_char;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Once;

use super::error::PluginFailure;
use super::registrar::Registrar;

/// The plugin ABI version of this framework (bumped on any change of a boundary type).
/// 2: the declaration carries [`DEPENDENCY_VERSIONS`] (after `register`).
/// 3: [`crate::ControlAffineSystem`] gained `state_units` and `parameters`.
pub const ABI_VERSION: u32 = 3;

/// The framework's version (`CARGO_PKG_VERSION` of `cl1`) and the fingerprint of the sources
/// it was built from (`build.rs`), `0.1.0+src.<16 hex digits>`, NUL-terminated: a plugin
/// built against other sources of the same version is refused.
pub const FRAMEWORK_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    "+src.",
    env!("CL1_SOURCE_FINGERPRINT"),
    "\0"
);

/// `rustc --version` of the compiler that built the framework (captured by `build.rs`),
/// NUL-terminated.
pub const RUSTC_VERSION: &str = concat!(env!("CL1_RUSTC_VERSION"), "\0");

/// The versions of the crates whose types cross the plugin boundary, as this build of `cl1`
/// compiled against them: `name version` pairs joined by `, ` (`nalgebra 0.35.0`),
/// NUL-terminated. `build.rs` reads them from the exact requirements (`=X.Y.Z`) of the
/// framework's manifest, which no workspace can resolve to another version; the constant is
/// compiled into the plugin's own copy of `cl1`, so a library declares what *it* was built
/// against.
pub const DEPENDENCY_VERSIONS: &str = concat!(env!("CL1_DEPENDENCY_VERSIONS"), "\0");

/// The name of the exported declaration symbol.
pub const DECLARATION_SYMBOL: &str = "CL1_PLUGIN_DECLARATION";

/// What a plugin library exports as [`DECLARATION_SYMBOL`].
///
/// The layout of the fields before `register` never changes, so that a host can read the
/// versions of a library built for any ABI version and refuse it without calling anything.
#[repr(C)]
pub struct PluginDeclaration {
    /// [`ABI_VERSION`] of the framework the library was built against.
    pub abi_version: u32,
    /// [`FRAMEWORK_VERSION`] of that framework (a NUL-terminated string).
    pub framework_version: *const c_char,
    /// [`RUSTC_VERSION`] of the compiler that built it (a NUL-terminated string).
    pub rustc_version: *const c_char,
    /// The plugin's own name (a NUL-terminated string).
    pub name: *const c_char,
    /// Fills the registrar; returns `false` when registration failed (the reason is in the
    /// registrar). Called only after every version matched.
    pub register: extern "C" fn(&mut Registrar) -> bool,
    /// [`DEPENDENCY_VERSIONS`] of that framework (a NUL-terminated string; since ABI 2, so it
    /// is read only once the ABI version matched).
    pub dependency_versions: *const c_char,
}

// SAFETY: the declaration is immutable static data; its pointers point to `'static`
// NUL-terminated string literals of the library, which is never unloaded.
unsafe impl Sync for PluginDeclaration {}

/// The `(crate, version)` pairs of a [`DEPENDENCY_VERSIONS`]-shaped string.
pub fn parse_dependency_versions(text: &str) -> Vec<(&str, &str)> {
    text.split(',')
        .filter_map(|pair| {
            let pair = pair.trim();
            (!pair.is_empty()).then(|| pair.split_once(' ').unwrap_or((pair, "")))
        })
        .map(|(name, version)| (name.trim(), version.trim()))
        .collect()
}

/// The first crate of the host's [`DEPENDENCY_VERSIONS`] that `declared` (the library's)
/// gives another version of, or omits.
fn dependency_mismatch(declared: &str) -> Option<PluginFailure> {
    let plugin = parse_dependency_versions(declared);
    parse_dependency_versions(DEPENDENCY_VERSIONS.trim_end_matches('\0'))
        .into_iter()
        .find_map(|(name, host)| {
            let theirs = plugin
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| *v)
                .unwrap_or("(not declared)");
            (theirs != host).then(|| PluginFailure::DependencyMismatch {
                dependency: name.to_string(),
                plugin: theirs.to_string(),
                host: host.to_string(),
            })
        })
}

/// Why a library declaring these versions would be refused by this host: another ABI
/// version, another version of a crate whose types cross the boundary, another `cl1`
/// (version or sources) or another compiler; `None` if it matches. `dependency_versions`
/// is the library's [`DEPENDENCY_VERSIONS`] (`None` only when its ABI version is not this
/// one's, which is refused first).
pub fn version_mismatch(
    abi_version: u32,
    framework_version: &str,
    rustc_version: &str,
    dependency_versions: Option<&str>,
) -> Option<PluginFailure> {
    let host_framework = FRAMEWORK_VERSION.trim_end_matches('\0');
    let host_rustc = RUSTC_VERSION.trim_end_matches('\0');
    if abi_version != ABI_VERSION {
        Some(PluginFailure::AbiMismatch {
            plugin: abi_version,
            host: ABI_VERSION,
        })
    } else if let Some(mismatch) = dependency_mismatch(dependency_versions.unwrap_or("")) {
        // Before the framework check: another nalgebra pin also changes the framework's
        // fingerprint (the manifest is in it), and this message names the crate.
        Some(mismatch)
    } else if framework_version != host_framework {
        Some(PluginFailure::FrameworkMismatch {
            plugin: framework_version.to_string(),
            host: host_framework.to_string(),
        })
    } else if rustc_version != host_rustc {
        Some(PluginFailure::CompilerMismatch {
            plugin: rustc_version.to_string(),
            host: host_rustc.to_string(),
        })
    } else {
        None
    }
}

/// Runs a plugin's registration function, catching a panic (this function is compiled into
/// the plugin, so the plugin's own `std` catches its own panic) and recording it in the
/// registrar. Returns whether registration succeeded. Used by
/// [`export_plugin!`](crate::export_plugin).
pub fn run_registration(registrar: &mut Registrar, register: fn(&mut Registrar)) -> bool {
    match catch_panic(|| register(registrar)) {
        Ok(()) => true,
        Err(message) => {
            registrar.fail(format!("panicked: {message}"));
            false
        }
    }
}

thread_local! {
    /// Whether [`catch_panic`] is running on this thread (the panic hook then stays quiet).
    static CATCHING: Cell<bool> = const { Cell::new(false) };
    /// Where the last panic caught by [`catch_panic`] on this thread happened.
    static CAUGHT_AT: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Installs (once per copy of `std`: the host's, each plugin's) the panic hook that keeps
/// quiet about a panic [`catch_panic`] catches.
static QUIET_HOOK: Once = Once::new();

/// Whether the user asked for backtraces (`RUST_BACKTRACE` set, and not `0`).
fn backtrace_requested() -> bool {
    std::env::var_os("RUST_BACKTRACE").is_some_and(|v| v != "0")
}

/// Runs `f`, catching a panic as `Err` of one line: the panic's message and where it
/// happened (`… (at src/lib.rs:19:5)`). The caller reports it as an error, so the panic hook
/// prints nothing of a panic caught here, unless `RUST_BACKTRACE` asks for a backtrace (then
/// the hook's usual message and backtrace come first). Panics elsewhere, and on other
/// threads, reach the previous hook as before.
///
/// Generic, so compiled into (and catching with the `std` of) the crate that calls it.
pub(crate) fn catch_panic<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    QUIET_HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if CATCHING.try_with(Cell::get).unwrap_or(false) {
                let at = info.location().map(ToString::to_string);
                let _ = CAUGHT_AT.try_with(|c| c.replace(at));
                if !backtrace_requested() {
                    return;
                }
            }
            previous(info);
        }));
    });
    CAUGHT_AT.with(|c| c.take());
    let was = CATCHING.replace(true);
    let result = catch_unwind(AssertUnwindSafe(f));
    CATCHING.set(was);
    result.map_err(|payload| {
        let message = one_line(&panic_message(payload.as_ref()));
        match CAUGHT_AT.with(|c| c.take()) {
            Some(at) => format!("{message} (at {at})"),
            None => message,
        }
    })
}

/// `text` on one line: line breaks and other control characters become spaces.
fn one_line(text: &str) -> String {
    text.split(|c: char| c.is_control())
        .filter(|part| !part.trim().is_empty())
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The text of a panic payload.
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic with a non-string payload".to_string()
    }
}

/// Exports a plugin: `export_plugin!("my_plugin", register)` with
/// `fn register(r: &mut cl1::plugin::Registrar)` writes the [`PluginDeclaration`] symbol with
/// this framework's ABI, framework, compiler and dependency versions, and wraps `register` in
/// `catch_unwind` (a panic becomes a registration error; the host goes on).
///
/// Use it once per library, in a crate with `crate-type = ["cdylib", "rlib"]`. The symbol is
/// only emitted by the library that invokes the macro; the same crate can also be linked
/// statically and its `register` called on a [`Registrar`] directly.
#[macro_export]
macro_rules! export_plugin {
    ($name:literal, $register:path) => {
        #[doc(hidden)]
        extern "C" fn __cl1_plugin_register(registrar: &mut $crate::plugin::Registrar) -> bool {
            $crate::plugin::run_registration(registrar, $register)
        }

        /// The cl1 plugin declaration of this library (read by the host before anything else).
        #[unsafe(no_mangle)]
        pub static CL1_PLUGIN_DECLARATION: $crate::plugin::PluginDeclaration =
            $crate::plugin::PluginDeclaration {
                abi_version: $crate::plugin::ABI_VERSION,
                framework_version: $crate::plugin::FRAMEWORK_VERSION.as_ptr().cast(),
                rustc_version: $crate::plugin::RUSTC_VERSION.as_ptr().cast(),
                name: concat!($name, "\0").as_ptr().cast(),
                register: __cl1_plugin_register,
                dependency_versions: $crate::plugin::DEPENDENCY_VERSIONS.as_ptr().cast(),
            };
    };
}
