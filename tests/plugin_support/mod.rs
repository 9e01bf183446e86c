//! Finding (and, if missing, building) the plugin cdylibs of the workspace for the plugin
//! integration tests, and writing world files that point at them.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

/// Serialises fallback builds between the tests of one binary.
static BUILD: Mutex<()> = Mutex::new(());

/// The profile directory of this test binary (`target/release` in CI).
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary has a path");
    // target/<profile>/deps/<test binary>
    exe.parent()
        .and_then(Path::parent)
        .expect("the test binary lives in target/<profile>/deps")
        .to_path_buf()
}

fn file_name(lib: &str) -> String {
    format!(
        "{}{lib}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// The cdylib of workspace crate `package` (library name `lib`): `target/<profile>/deps/`
/// first (the root package's dev-dependencies put it there, built with the same `cl1` as the
/// tested binary), then `target/<profile>/`; built with `cargo build -p package` into the same
/// target directory when neither exists (the build lock is free while tests run).
pub fn library(package: &str, lib: &str) -> PathBuf {
    let dir = profile_dir();
    let name = file_name(lib);
    let _guard = BUILD.lock().unwrap_or_else(|e| e.into_inner());
    for candidate in [dir.join("deps").join(&name), dir.join(&name)] {
        if candidate.is_file() {
            return candidate;
        }
    }
    let target = dir.parent().expect("target/<profile> has a parent");
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.args(["build", "-p", package])
        .env("CARGO_TARGET_DIR", target)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    if dir.file_name().is_some_and(|p| p == "release") {
        cmd.arg("--release");
    }
    let status = cmd.status().expect("cargo runs");
    assert!(status.success(), "cargo build -p {package} failed");
    let built = dir.join(&name);
    assert!(built.is_file(), "{} was not built", built.display());
    built
}

/// The example system plugin.
pub fn pendulum() -> PathBuf {
    library("cl1-pendulum", "cl1_pendulum")
}

/// The example kernel plugin.
pub fn matern() -> PathBuf {
    library("cl1-matern", "cl1_matern")
}

/// The fixture that declares a wrong ABI version.
pub fn wrong_abi() -> PathBuf {
    library("cl1-fixture-wrong-abi", "cl1_fixture_wrong_abi")
}

/// The fixture that declares another nalgebra version than the host's.
pub fn wrong_deps() -> PathBuf {
    library("cl1-fixture-wrong-deps", "cl1_fixture_wrong_deps")
}

/// The fixture whose registration panics.
pub fn panicking() -> PathBuf {
    library("cl1-fixture-panic", "cl1_fixture_panic")
}

/// The fixture that leaves a file behind when it is opened and when it registers.
pub fn marker() -> PathBuf {
    library("cl1-fixture-marker", "cl1_fixture_marker")
}

/// The pendulum world with a third library, the marker fixture, as `plugins[2]` (named
/// `marker`) providing the L1 filter; `edit` may change the text further.
pub fn marker_world(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    pendulum_world(dir, |t| {
        let filter = "filter = { type = \"first_order\", bandwidth = 150.0 }";
        assert!(t.contains(filter), "the world's filter changed");
        let t = t
            .replacen(
                "[system]",
                &format!(
                    "[[plugins]]\nname = \"marker\"\npath = {:?}\n\n[system]",
                    marker().display().to_string()
                ),
                1,
            )
            .replacen(
                filter,
                "filter = { type = \"plugin\", plugin = \"marker\", name = \"marker_first_order\", params = { bandwidth = 150.0 } }",
                1,
            );
        edit(t)
    })
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `worlds/pendulum_upright.toml` rewritten into `dir` with absolute paths to the libraries
/// found above and to the shipped metric, so it works whatever the target directory is;
/// `edit` may change the text further.
pub fn pendulum_world(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let src = std::fs::read_to_string(repo_root().join("worlds/pendulum_upright.toml"))
        .expect("the plugin world exists");
    let metric = repo_root().join("worlds/metrics/inverted_pendulum.json");
    let text = src
        .replace(
            "path = \"../target/release/cl1_pendulum\"",
            &format!("path = {:?}", pendulum().display().to_string()),
        )
        .replace(
            "path = \"../target/release/cl1_matern\"",
            &format!("path = {:?}", matern().display().to_string()),
        )
        .replace(
            "file = \"metrics/inverted_pendulum.json\"",
            &format!("file = {:?}", metric.display().to_string()),
        );
    assert!(
        !text.contains("../target"),
        "the world file's plugin paths changed"
    );
    let path = dir.join("pendulum_upright.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}
