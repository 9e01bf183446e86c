//! `cl1 plugins list [--plugin PATH]…`: the built-in components (kind and name per line)
//! and, for each library named with `--plugin`, its declared versions and what it provides.
//!
//! `cl1 plugins pin WORLD [--write]`: for each library the world file's `[[plugins]]` names,
//! its path, size, declaration (read from the file; nothing of it runs) and SHA-256; with
//! `--write` the pins go into the file, every other byte of it kept (issue #20).

use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

use cl1::Result;
use cl1::plugin::LoadedPlugin;
use cl1::spec::builtin_components;
use cl1::spec::plan_pins;

/// Prints the listing; `libraries` are the ones loaded from the command line.
pub fn list(libraries: &[Arc<LoadedPlugin>]) -> Result<ExitCode> {
    for (kind, name) in builtin_components() {
        println!("{kind} {name} (built-in)");
    }
    for lib in libraries {
        let info = lib.info();
        println!(
            "library {}: plugin {}, ABI {}, cl1 {}, {}, {}, sha256 {}, loaded in {:.1} ms",
            info.path.display(),
            info.name,
            info.abi_version,
            info.framework_version,
            info.rustc_version,
            info.dependency_versions,
            info.sha256,
            info.load_time.as_secs_f64() * 1e3
        );
        for (kind, name) in lib.registrar().provides() {
            println!("{kind} {name} ({})", info.name);
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Shows (and with `write`, writes) the pins of the world file's plugin libraries.
pub fn pin(world: &Path, write: bool) -> Result<ExitCode> {
    let plan = plan_pins(world)?;
    if plan.entries.is_empty() {
        println!(
            "{}: no [[plugins]] entries, nothing to pin",
            world.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    for e in &plan.entries {
        let lib = &e.library;
        println!("plugins[{}] `{}`", e.index, e.name);
        println!("  library      {} ({} bytes)", lib.path.display(), lib.size);
        println!("  declaration  {}", lib.declaration_line());
        let status = match e.previous.as_deref() {
            _ if e.unchanged() => "already pinned".to_string(),
            Some(old) => format!("replaces the pin {old}"),
            None => "new pin".to_string(),
        };
        println!("  sha256 = \"{}\"   # {status}", lib.sha256);
    }
    let changed = plan.entries.iter().filter(|e| !e.unchanged()).count();
    // A pin vouches for these exact bytes: never for a file the loader cannot map (a partial
    // copy), whose hash would then admit it.
    if write
        && let Some((e, failure)) =
            plan.entries
                .iter()
                .find_map(|e| match e.library.incompatibility() {
                    Some(f @ cl1::plugin::PluginFailure::Unloadable { .. }) => Some((e, f)),
                    _ => None,
                })
    {
        return Err(cl1::Error::Plugin {
            plugin: e.library.path.display().to_string(),
            failure,
        });
    }
    match (write, changed) {
        (_, 0) => println!("{}: every library is pinned already", world.display()),
        (true, n) => {
            plan.write()?;
            println!(
                "pinned {n} of {} in {}",
                plan.entries.len(),
                world.display()
            );
        }
        (false, n) => println!(
            "{n} pin(s) not written: `cl1 plugins pin {} --write` writes them",
            world.display()
        ),
    }
    Ok(ExitCode::SUCCESS)
}
