//! `cl1 plugins new NAME`: the scaffold written into a temporary workspace (the files, the
//! member added with every other byte of the manifest kept, the refusals with exit status 2
//! and nothing written), and — in one `#[ignore]`d heavy test — the generated crate built,
//! tested, listed, checked and run as generated.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::repo_root;

fn cl1_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the cl1 binary runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A temporary directory holding a copy of this workspace's root manifest (not its crates).
fn workspace_copy() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let manifest = std::fs::read_to_string(repo_root().join("Cargo.toml")).unwrap();
    std::fs::write(dir.path().join("Cargo.toml"), &manifest).unwrap();
    (dir, manifest)
}

/// Every file under `dir` (relative paths, sorted).
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

#[test]
fn the_scaffold_is_written_and_added_as_a_member_keeping_the_manifest() {
    let (ws, before) = workspace_copy();
    let out = cl1_in(ws.path(), &["plugins", "new", "cart-robot"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let dir = ws.path().join("plugins/cart-robot");
    let expected: Vec<PathBuf> = [
        "Cargo.toml",
        "src/lib.rs",
        "src/system.rs",
        "src/truth.rs",
        "world.toml",
    ]
    .iter()
    .map(PathBuf::from)
    .collect();
    assert_eq!(files(&dir), expected);
    // Only the new crate (no temporary left beside it).
    let siblings: Vec<_> = std::fs::read_dir(ws.path().join("plugins"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(siblings, ["cart-robot"]);

    // Every placeholder is filled; the names follow the package name.
    for f in &expected {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(!text.contains("{{"), "{}: {text}", f.display());
    }
    let cargo = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let doc: toml_edit::DocumentMut = cargo.parse().unwrap();
    assert_eq!(doc["package"]["name"].as_str(), Some("cart-robot"));
    assert_eq!(doc["lib"]["name"].as_str(), Some("cart_robot"));
    let deps: Vec<&str> = doc["dependencies"]
        .as_table()
        .unwrap()
        .iter()
        .map(|(k, _)| k)
        .collect();
    assert_eq!(deps, ["cl1"], "nalgebra and serde come through cl1");
    let lib = std::fs::read_to_string(dir.join("src/lib.rs")).unwrap();
    assert!(lib.contains("cl1::export_plugin!(\"cart_robot\", register);"));
    assert!(lib.contains("registrar.system(\"cart_robot\""));
    let system = std::fs::read_to_string(dir.join("src/system.rs")).unwrap();
    assert!(system.contains("use cl1::nalgebra::"));
    assert!(
        system.contains("central_jacobian"),
        "finite-difference tests"
    );
    let world = std::fs::read_to_string(dir.join("world.toml")).unwrap();
    let w: toml_edit::DocumentMut = world.parse().unwrap();
    assert_eq!(
        w["plugins"][0]["path"].as_str(),
        Some("../../target/release/cart_robot")
    );
    assert_eq!(w["system"]["name"].as_str(), Some("cart_robot"));

    // The manifest: the member appended, every other line as it was.
    let after = std::fs::read_to_string(ws.path().join("Cargo.toml")).unwrap();
    let added: Vec<&str> = after
        .lines()
        .filter(|l| !before.lines().any(|b| b == *l))
        .collect();
    assert_eq!(added, ["    \"plugins/cart-robot\","]);
    assert_eq!(after.lines().count(), before.lines().count() + 1);
    let members: Vec<String> =
        after.parse::<toml_edit::DocumentMut>().unwrap()["workspace"]["members"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|v| v.as_str().map(str::to_string))
            .collect();
    assert_eq!(
        members.last().map(String::as_str),
        Some("plugins/cart-robot")
    );

    // A second time: the directory exists, exit 2, nothing changes.
    let out = cl1_in(ws.path(), &["plugins", "new", "cart-robot"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("exists already"), "{}", stderr(&out));
    assert_eq!(
        std::fs::read_to_string(ws.path().join("Cargo.toml")).unwrap(),
        after
    );
}

#[test]
fn bad_names_paths_and_places_are_refused_with_exit_2_writing_nothing() {
    let (ws, before) = workspace_copy();
    let outside = tempfile::tempdir().unwrap();
    let outside_path = outside.path().join("x");
    for (args, says) in [
        (
            vec!["plugins", "new", "2fast"],
            "must start with an ASCII letter",
        ),
        (vec!["plugins", "new", "my robot"], "found ` `"),
        (vec!["plugins", "new", "fn"], "Rust keyword"),
        (
            vec!["plugins", "new", "cl1"],
            "a package of the workspace already",
        ),
        (
            vec![
                "plugins",
                "new",
                "ok",
                "--path",
                outside_path.to_str().unwrap(),
            ],
            "outside the workspace",
        ),
    ] {
        let out = cl1_in(ws.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains(says), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    }
    assert_eq!(
        std::fs::read_to_string(ws.path().join("Cargo.toml")).unwrap(),
        before
    );
    assert_eq!(files(ws.path()), [PathBuf::from("Cargo.toml")]);
    assert!(!outside_path.exists());
    // No workspace above the current directory.
    let out = cl1_in(outside.path(), &["plugins", "new", "robot"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no cl1 workspace found"),
        "{}",
        stderr(&out)
    );
    assert!(files(outside.path()).is_empty());

    // --path inside the workspace: the member is that path.
    let out = cl1_in(
        ws.path(),
        &["plugins", "new", "robot", "--path", "robots/r1"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let world = std::fs::read_to_string(ws.path().join("robots/r1/world.toml")).unwrap();
    assert!(world.contains("path = \"../../target/release/robot\""));
    let after = std::fs::read_to_string(ws.path().join("Cargo.toml")).unwrap();
    assert!(after.contains("    \"robots/r1\","), "{after}");
}

/// Builds the generated crate as a user would (`cargo build --release -p NAME`) in a
/// temporary workspace whose `cl1` is this one's framework, sharing this target directory
/// (so only the plugin and, at most, cl1 compile: about 2 min on the 2-core CI machine, too
/// long for every run), then tests, lists, checks and runs it as generated.
#[test]
#[ignore = "builds a crate: about 2-4 min; run with --ignored"]
fn the_generated_crate_builds_tests_and_runs_as_generated() {
    let root = repo_root();
    let ws = tempfile::tempdir().unwrap();
    let manifest = format!(
        "[workspace]\nresolver = \"3\"\nmembers = [\n]\n\n[workspace.package]\nversion = \"0.1.0\"\n\
         edition = \"2024\"\nrust-version = \"1.89\"\nlicense = \"MIT OR Apache-2.0\"\n\n\
         [workspace.dependencies]\ncl1 = {{ path = {:?} }}\n\n[profile.release]\n\
         debug = \"line-tables-only\"\n",
        root.join("framework").display().to_string()
    );
    std::fs::write(ws.path().join("Cargo.toml"), manifest).unwrap();
    std::fs::copy(root.join("Cargo.lock"), ws.path().join("Cargo.lock")).unwrap();
    // The world file names ../../target/release/demo: make that this target directory.
    let profile = PathBuf::from(env!("CARGO_BIN_EXE_cl1"))
        .parent()
        .unwrap()
        .to_path_buf();
    let target = profile.parent().unwrap().to_path_buf();
    std::os::unix::fs::symlink(&target, ws.path().join("target")).unwrap();

    let out = cl1_in(ws.path(), &["plugins", "new", "demo"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    for what in ["build", "test"] {
        let started = std::time::Instant::now();
        let status = Command::new(&cargo)
            .args([what, "--release", "-p", "demo"])
            .env("CARGO_TARGET_DIR", &target)
            .current_dir(ws.path())
            .status()
            .unwrap();
        assert!(status.success(), "cargo {what} -p demo failed");
        eprintln!(
            "cargo {what} -p demo: {:.0} s",
            started.elapsed().as_secs_f64()
        );
    }
    let lib = profile.join(format!(
        "{}demo{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    let lib = lib.to_str().unwrap();
    let out = cl1_in(ws.path(), &["plugins", "list", "--plugin", lib]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("system demo (demo)"), "{text}");
    assert!(text.contains("uncertainty demo_drag (demo)"), "{text}");
    assert!(text.contains("nalgebra 0.35.0"), "{text}");
    let world = "plugins/demo/world.toml";
    let out = cl1_in(ws.path(), &["check", world, "--plugin", lib]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let run_out = ws.path().join("out");
    let out = cl1_in(
        ws.path(),
        &[
            "run",
            world,
            "--plugin",
            lib,
            "--runs",
            "1",
            "--out",
            run_out.to_str().unwrap(),
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        stderr(&out)
    );
    // Without trust the world's library is not opened.
    let out = cl1_in(ws.path(), &["run", world, "--runs", "1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("is not trusted"), "{}", stderr(&out));
}
