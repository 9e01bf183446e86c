//! Captures what the plugin ABI guard compares (`cl1::plugin`): the compiler version
//! (`RUSTC_VERSION`: a plugin library must be built by the same `rustc` as the host, because
//! Rust types cross the library boundary with the Rust layout — there is no stable Rust ABI)
//! and a fingerprint of this crate's sources (`FRAMEWORK_VERSION` = version + fingerprint:
//! a plugin built against other sources of the same version — a stale build, a modified
//! checkout — may disagree on any layout and is refused rather than loaded), and the versions
//! of the crates whose types cross the boundary (`DEPENDENCY_VERSIONS`: nalgebra).
//!
//! A dependency's version is taken from this crate's own manifest, where it must be an
//! *exact* requirement (`version = "=0.35.0"`). Cargo passes a build script no resolved
//! versions of its dependencies (only of `links` crates), and `Cargo.lock` belongs to
//! whichever workspace is building (a plugin's own, outside this one): reading a lock file
//! would guess which one. An exact requirement cannot resolve to anything else in any
//! workspace, so the version written here is the one this build of cl1 compiles against
//! (`[patch]`, which can substitute other sources of the same version, is the exception).

use std::path::{Path, PathBuf};
use std::process::Command;

/// 64-bit FNV-1a, enough to tell source trees apart (not a security measure: a plugin is
/// trusted code by the time it is opened).
fn fnv1a(hash: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Directories a linker searches for `-lopenblas` here: `LIBRARY_PATH`, the directories
/// `ldconfig` knows, and the usual system ones.
fn library_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os("LIBRARY_PATH")
        .map(|p| std::env::split_paths(&p).collect())
        .unwrap_or_default();
    if let Ok(out) = Command::new("ldconfig").arg("-p").output() {
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            if let Some(parent) = line
                .rsplit_once("=> ")
                .and_then(|(_, p)| Path::new(p.trim()).parent())
            {
                dirs.push(parent.to_path_buf());
            }
        }
    }
    for d in [
        "/usr/lib",
        "/usr/lib64",
        "/usr/local/lib",
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib/aarch64-linux-gnu",
        "/opt/homebrew/opt/openblas/lib",
        "/usr/local/opt/openblas/lib",
    ] {
        dirs.push(PathBuf::from(d));
    }
    dirs
}

/// Stops the build with a message that says what to install when the linker would not find
/// OpenBLAS (otherwise it says only "unable to find library -lopenblas"). The check is
/// skipped with `CL1_SKIP_OPENBLAS_CHECK=1` (a library in a place this does not look).
fn check_openblas() {
    println!("cargo:rerun-if-env-changed=CL1_SKIP_OPENBLAS_CHECK");
    println!("cargo:rerun-if-env-changed=LIBRARY_PATH");
    if std::env::var_os("CL1_SKIP_OPENBLAS_CHECK").is_some_and(|v| v == "1") {
        return;
    }
    let names = ["libopenblas.so", "libopenblas.a", "libopenblas.dylib"];
    let found = library_dirs()
        .iter()
        .any(|d| names.iter().any(|n| d.join(n).exists()));
    if !found {
        panic!(
            "\n\ncl1 links OpenBLAS (BLAS and LAPACK for Clarabel's SDP cones and the GP), and no \
             libopenblas was found in LIBRARY_PATH, ldconfig's directories or the system ones.\n\
             Install it:  sudo apt-get install libopenblas-dev   (Debian, Ubuntu)\n\
             \x20           sudo dnf install openblas-devel     (Fedora)\n\
             \x20           brew install openblas                (macOS; then export \
             LIBRARY_PATH=$(brew --prefix openblas)/lib)\n\
             If it is installed somewhere else, add that directory to LIBRARY_PATH, or set \
             CL1_SKIP_OPENBLAS_CHECK=1 to skip this check.\n"
        );
    }
}

/// Crates whose types cross the plugin boundary (`DVector`, `DMatrix`, `Point2` in the
/// extension traits' signatures). serde and typetag do not: factories take their parameters
/// as JSON text and the host never deserialises a plugin type.
const BOUNDARY_CRATES: [&str; 1] = ["nalgebra"];

/// The exact version `name` is required at in `[dependencies]` of `manifest` (a line
/// `name = { version = "=X", … }` or `name = "=X"`); a build error otherwise, because the
/// plugin guard would state a version cargo does not guarantee.
fn pinned_version(manifest: &str, name: &str) -> String {
    let mut in_dependencies = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_dependencies = line == "[dependencies]";
            continue;
        }
        if !in_dependencies {
            continue;
        }
        let Some(rest) = line.strip_prefix(name) else {
            continue;
        };
        let Some(value) = rest.trim_start().strip_prefix('=') else {
            continue;
        };
        let value = value.trim();
        let requirement = if let Some(table) = value.strip_prefix('{') {
            table.split(',').find_map(|kv| {
                let (k, v) = kv.split_once('=')?;
                (k.trim() == "version").then(|| v.trim().trim_matches('"').to_string())
            })
        } else {
            Some(value.trim_matches('"').to_string())
        };
        if let Some(version) = requirement.as_deref().and_then(|r| r.strip_prefix('=')) {
            return version.trim().to_string();
        }
        panic!(
            "framework/Cargo.toml: `{name}` must be required at an exact version \
             (`version = \"=X.Y.Z\"`): its types cross the plugin boundary and the plugin \
             declaration states that version; got {requirement:?}"
        );
    }
    panic!("framework/Cargo.toml: no `{name} = …` line in [dependencies]");
}

fn main() {
    check_openblas();
    let manifest_dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let manifest = std::fs::read_to_string(manifest_dir.join("Cargo.toml"))
        .expect("the framework's manifest is readable");
    let dependencies: Vec<String> = BOUNDARY_CRATES
        .iter()
        .map(|name| format!("{name} {}", pinned_version(&manifest, name)))
        .collect();
    println!(
        "cargo:rustc-env=CL1_DEPENDENCY_VERSIONS={}",
        dependencies.join(", ")
    );
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_string());
    let version = Command::new(&rustc)
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| format!("unknown ({rustc} --version failed)"));
    println!("cargo:rustc-env=CL1_RUSTC_VERSION={version}");
    // The fingerprint: every source file (path relative to the crate, then contents, in path
    // order) and the manifest.
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let mut files = Vec::new();
    sources(&root.join("src"), &mut files);
    files.sort();
    files.push(root.join("Cargo.toml"));
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for f in &files {
        fnv1a(
            &mut hash,
            f.strip_prefix(&root)
                .unwrap_or(f)
                .to_string_lossy()
                .as_bytes(),
        );
        fnv1a(&mut hash, &std::fs::read(f).unwrap_or_default());
    }
    println!("cargo:rustc-env=CL1_SOURCE_FINGERPRINT={hash:016x}");
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-env-changed=RUSTC");
    println!("cargo:rerun-if-changed=build.rs");
}
