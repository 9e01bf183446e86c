//! The trust this `cl1` process grants to the plugin libraries world files name (issue #20):
//! set once from the command line before any command runs (`--plugin PATH` trusts that
//! library, `--trust-world-plugins` every one), used by every command that reads a world file.
//! Without either, only libraries pinned with a matching `sha256` are opened.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use cl1::plugin::LoadedPlugin;
use cl1::plugin::trust::PluginTrust;
use cl1::spec::Experiment;

static TRUST: OnceLock<PluginTrust> = OnceLock::new();

/// Sets the process's trust from the command line: every world-file library with
/// `--trust-world-plugins` (`every`), else the pinned ones, and in any case the `libraries`
/// loaded with `--plugin` (the first call wins; `cli::run` makes the only one).
pub fn grant(every: bool, libraries: &[Arc<LoadedPlugin>]) -> cl1::Result<()> {
    let mut trust = if every {
        PluginTrust::every_world_plugin()
    } else {
        PluginTrust::pinned_only()
    };
    for library in libraries {
        let path = &library.info().path;
        trust
            .trust_library(path)
            .map_err(|failure| cl1::Error::Plugin {
                plugin: path.display().to_string(),
                failure,
            })?;
    }
    let _ = TRUST.set(trust);
    Ok(())
}

/// The process's trust: what [`grant`] set, else pinned libraries only.
pub fn policy() -> &'static PluginTrust {
    TRUST.get_or_init(PluginTrust::pinned_only)
}

/// Reads and validates a world file under the process's trust.
pub fn load_world(path: &Path) -> cl1::Result<Experiment> {
    Experiment::load_trusting(path, policy())
}
