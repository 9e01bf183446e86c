//! Runtime plugins: a registry of named component factories, filled by libraries loaded at
//! run time (libloading) behind an ABI guard.
//!
//! Rust has no stable ABI, and typetag's registry does not cross a dynamically loaded
//! library. So built-in components stay typetag (`type = "dubins_car"`), and a plugin
//! library registers explicit factories through one exported, `#[repr(C)]`
//! [`PluginDeclaration`]. A world file uses them with `type = "plugin"`:
//!
//! ```toml
//! [[plugins]]
//! name = "pendulum"
//! path = "../target/release/libcl1_pendulum"   # relative to the world file; extension added
//! sha256 = "…"                                  # the pin that lets it open (`cl1 plugins pin`)
//!
//! [system]
//! type = "plugin"
//! plugin = "pendulum"
//! name = "inverted_pendulum"
//! params = { mass = 1.0 }
//! ```
//!
//! A world file is data: the libraries it names are opened only when trusted, that is,
//! pinned with a matching `sha256`, named by the user (`--plugin PATH`), or all trusted
//! (`--trust-world-plugins`), decided for every entry before any library is opened
//! ([`trust`], issue #20).
//!
//! The pieces, one per file:
//!
//! * [`declaration`]: the exported declaration, the versions it carries and
//!   [`export_plugin!`](crate::export_plugin), which writes it and wraps registration in
//!   `catch_unwind`;
//! * [`registrar`]: what a plugin's registration function fills (factories by kind and name)
//!   and the host logger it can keep;
//! * [`trust`]: which libraries a world file may make the host open, and the refusal;
//! * [`elf`]: the declaration read from an ELF file's bytes without loading it;
//! * [`library_file`]: what the host knows of a library file without running it (path, size,
//!   SHA-256, declaration), shown by `cl1 plugins pin` and `cl1 check`; library files are
//!   refused above a size limit (`[limits] max_plugin_bytes`, 256 MB by default) from their
//!   metadata, before any of them is read, and are read and hashed in bounded chunks;
//! * [`loader`]: finding, hashing, checking and opening a library (with `sealed`, the only
//!   `unsafe` code);
//! * `sealed`: the sealed in-memory copy of the hashed bytes that the loader checks
//!   ([`elf::check_loadable`]: a truncated file is refused, not mapped) and opens (Linux);
//! * [`registry`]: the process-wide set of loaded libraries (never unloaded), the plugins a
//!   world file names, and the built-in component names;
//! * [`component`]: the `type = "plugin"` world-file component of every extension trait;
//! * [`standin`]: the components of an unopened (untrusted) library while `cl1 check`
//!   validates the rest of the world file;
//! * [`error`]: the typed failures ([`PluginFailure`]), all bad input (exit status 2).
//!
//! Rules (docs/writing_plugins.md): the host checks the ABI version, the versions of the
//! crates whose types cross the boundary (nalgebra), the framework version and the compiler
//! version before calling anything; factories take their
//! parameters as a JSON string and parse them themselves; libraries are never unloaded, so
//! every object, vtable and function pointer a plugin made stays valid; host and plugin free
//! each other's allocations, so both allocate with the system allocator: a plugin declares no
//! `#[global_allocator]`, and the host's, where it has one, forwards every call to `System`
//! unchanged (the `cl1` binary's `Guarded` adds only what happens when `malloc` returns null;
//! `framework/tests/no_alloc_step.rs` counts calls and loads no plugin); a panic in a registration function or a factory is caught
//! on the plugin's side and reported as an error of one line (its message and location; the
//! panic hook's own message and backtrace are printed only when `RUST_BACKTRACE` asks for a
//! backtrace). A panic inside a method of a plugin object is not caught (it crosses two
//! copies of `std` and aborts the process): plugin objects report failures through their
//! return values.

pub mod component;
pub mod declaration;
pub mod elf;
pub mod error;
pub mod library_file;
pub mod loader;
pub mod registrar;
pub mod registry;
mod sealed;
pub mod standin;
pub mod trust;

pub use component::PluginComponent;
pub use declaration::{
    ABI_VERSION, DECLARATION_SYMBOL, DEPENDENCY_VERSIONS, FRAMEWORK_VERSION, PluginDeclaration,
    RUSTC_VERSION, parse_dependency_versions, run_registration,
};
pub use error::PluginFailure;
pub use loader::{LibraryInfo, resolve_library_path};
pub use registrar::{ComponentKind, LogLevel, Logger, Registrar, parse_params, set_log_sink};
pub use registry::{
    LoadedPlugin, PluginSet, kernel_factory, load, load_limited, load_pinned, loaded_plugins,
    system_factory,
};
