//! The typed failures of loading and using a plugin library. Each names the library; every
//! one is bad input (exit status 2), since the library is something the user named.

/// Why a plugin library was refused or a plugin component could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PluginFailure {
    /// No file at the path (nor with the platform's library prefix and extension added).
    #[error("no plugin library found (tried {})", tried.join(", "))]
    Missing {
        /// Every candidate path tried.
        tried: Vec<String>,
    },
    /// The file's SHA-256 is not the pinned one.
    #[error("sha256 mismatch: the world file pins {expected}, the file has {actual}; not loaded")]
    HashMismatch {
        /// The pinned hash.
        expected: String,
        /// The file's hash.
        actual: String,
    },
    /// The pinned hash is not 64 hexadecimal digits.
    #[error("sha256 `{given}` is not 64 hexadecimal digits")]
    BadHash {
        /// The pin as written.
        given: String,
    },
    /// The file is larger than the plugin-file limit (checked from its metadata before any
    /// of it is read).
    #[error(
        "the file has {size} bytes, more than the limit of {limit} bytes for a plugin library ({}); not read",
        crate::limits::Limits::raise_hint("max_plugin_bytes")
    )]
    TooLarge {
        /// The file's size.
        size: u64,
        /// The limit (`[limits] max_plugin_bytes`).
        limit: u64,
    },
    /// The file cannot be mapped as it is (a truncated copy: a segment past its end), found
    /// from its headers before the dynamic loader opens it ([`super::elf::check_loadable`]).
    #[error("{reason}; not loaded")]
    Unloadable {
        /// What is wrong.
        reason: super::elf::ElfError,
    },
    /// The dynamic loader could not open the file.
    #[error("cannot open the library: {reason}")]
    Open {
        /// The dynamic loader's message (dlerror).
        reason: String,
    },
    /// The library exports no plugin declaration.
    #[error("not a cl1 plugin: no `{symbol}` symbol ({reason})")]
    NoDeclaration {
        /// The symbol looked for.
        symbol: String,
        /// The dynamic loader's message.
        reason: String,
    },
    /// The declaration's ABI version is not the host's.
    #[error("plugin ABI version {plugin} != host ABI version {host}; not registered")]
    AbiMismatch {
        /// The library's ABI version.
        plugin: u32,
        /// The host's ABI version.
        host: u32,
    },
    /// The library was built against another version of a crate whose types cross the
    /// boundary (nalgebra).
    #[error(
        "plugin built against {dependency} {plugin}, host uses {dependency} {host} (its types cross the plugin boundary); rebuild the plugin in the host's workspace; not registered"
    )]
    DependencyMismatch {
        /// The crate.
        dependency: String,
        /// The library's version of it.
        plugin: String,
        /// The host's version of it.
        host: String,
    },
    /// The library was built against another version of the `cl1` crate.
    #[error(
        "plugin built against cl1 {plugin}, host is cl1 {host} (other sources); rebuild the plugin against this cl1; not registered"
    )]
    FrameworkMismatch {
        /// The library's framework version.
        plugin: String,
        /// The host's framework version.
        host: String,
    },
    /// The library was built by another compiler (there is no stable Rust ABI).
    #[error(
        "plugin built by `{plugin}`, host built by `{host}`; rebuild it with the host's toolchain"
    )]
    CompilerMismatch {
        /// The library's compiler version.
        plugin: String,
        /// The host's compiler version.
        host: String,
    },
    /// A version string of the declaration is not valid UTF-8 text.
    #[error("the declaration's {field} is not a valid C string")]
    BadDeclaration {
        /// Which field.
        field: &'static str,
    },
    /// The registration function failed or panicked (a panic is caught inside the library);
    /// nothing of the library is used.
    #[error("registration failed: {message}")]
    RegistrationFailed {
        /// The reason (`panicked: …` for a panic).
        message: String,
    },
    /// A factory panicked (caught inside the library).
    #[error("{kind} factory `{name}` panicked: {message}")]
    FactoryPanicked {
        /// The component kind.
        kind: String,
        /// The factory's name.
        name: String,
        /// The panic message.
        message: String,
    },
    /// The library provides no factory of this kind and name.
    #[error("provides no {kind} `{name}`; it provides: {}", if available.is_empty() { "none of this kind".to_string() } else { available.join(", ") })]
    UnknownFactory {
        /// The component kind.
        kind: String,
        /// The name asked for.
        name: String,
        /// The names of that kind it does provide.
        available: Vec<String>,
    },
}
