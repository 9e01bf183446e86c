//! The trust this `cl1` process grants to the plugin libraries world files name (issue #20):
//! set once from the command line before any command runs (`--plugin PATH` trusts that
//! library, `--trust-world-plugins` every one), used by every command that reads a world file.
//! Without either, only libraries pinned with a matching `sha256` are opened.

use std::path::Path;
use std::sync::OnceLock;

use cl1::plugin::trust::PluginTrust;
use cl1::spec::Experiment;

static TRUST: OnceLock<PluginTrust> = OnceLock::new();

/// Sets the process's trust (the first call wins; `cli::run` makes the only one).
pub fn grant(trust: PluginTrust) {
    let _ = TRUST.set(trust);
}

/// The process's trust: what [`grant`] set, else pinned libraries only.
pub fn policy() -> &'static PluginTrust {
    TRUST.get_or_init(PluginTrust::pinned_only)
}

/// Reads and validates a world file under the process's trust.
pub fn load_world(path: &Path) -> cl1::Result<Experiment> {
    Experiment::load_trusting(path, policy())
}
