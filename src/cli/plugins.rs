//! `cl1 plugins list [--plugin PATH]…`: the built-in components (kind and name per line)
//! and, for each library named with `--plugin`, its declared versions and what it provides.

use std::process::ExitCode;
use std::sync::Arc;

use cl1::Result;
use cl1::plugin::{LoadedPlugin, builtin_components};

/// Prints the listing; `libraries` are the ones loaded from the command line.
pub fn list(libraries: &[Arc<LoadedPlugin>]) -> Result<ExitCode> {
    for (kind, name) in builtin_components() {
        println!("{kind} {name} (built-in)");
    }
    for lib in libraries {
        let info = lib.info();
        println!(
            "library {}: plugin {}, ABI {}, cl1 {}, {}, sha256 {}, loaded in {:.1} ms",
            info.path.display(),
            info.name,
            info.abi_version,
            info.framework_version,
            info.rustc_version,
            info.sha256,
            info.load_time.as_secs_f64() * 1e3
        );
        for (kind, name) in lib.registrar().provides() {
            println!("{kind} {name} ({})", info.name);
        }
    }
    Ok(ExitCode::SUCCESS)
}
