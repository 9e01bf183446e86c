//! `cl1 plugins new NAME`: the scaffold written into a temporary workspace (the files, the
//! member added with every other byte of the manifest kept, the refusals with exit status 2
//! and nothing written), and — in one `#[ignore]`d heavy test that `.ci/run` runs — the
//! sequence of docs/writing_plugins.md followed command by command to a certified run.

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
    // The commands it prints next are the guide's (docs/writing_plugins.md, which the heavy
    // test below runs), for this name.
    let stdout = String::from_utf8_lossy(&out.stdout);
    let printed: Vec<Vec<String>> = stdout
        .lines()
        .skip_while(|l| !l.starts_with("next, from "))
        .skip(1)
        .map(|l| {
            let command = l.split(" #").next().unwrap_or(l);
            command.split_whitespace().map(str::to_string).collect()
        })
        .collect();
    assert_eq!(
        printed,
        documented_commands("cart-robot")[1..],
        "printed:\n{stdout}"
    );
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
    // The metric is the file `cl1 metric synth` writes beside the world.
    assert_eq!(w["metric"]["file"].as_str(), Some("metric.json"));
    assert!(
        world.contains("--out plugins/cart-robot/metric.json"),
        "{world}"
    );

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

/// The commands of docs/writing_plugins.md, "From the scaffold to a certified run": the first
/// `sh` block after that heading, one command per line (comments after `#` dropped), with the
/// guide's `my-robot` / `my_robot` renamed `name`.
fn documented_commands(name: &str) -> Vec<Vec<String>> {
    let guide = std::fs::read_to_string(repo_root().join("docs/writing_plugins.md")).unwrap();
    let heading = "## From the scaffold to a certified run";
    let after = &guide[guide
        .find(heading)
        .expect("the guide's quick start heading")..];
    let block = after
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("an sh block under the heading");
    let lib = name.replace('-', "_");
    block
        .lines()
        .map(|l| l.split(" #").next().unwrap_or(l).trim())
        .filter(|l| !l.is_empty())
        .map(|l| {
            l.replace("my-robot", name)
                .replace("my_robot", &lib)
                .split_whitespace()
                .map(str::to_string)
                .collect()
        })
        .collect()
}

/// Follows docs/writing_plugins.md from the scaffold to a certified run, command by command
/// as the guide writes them ([`documented_commands`]), in a temporary workspace whose `cl1` is
/// this one's framework and whose target directory is this one's (so only the plugin and, at
/// most, cl1 compile: 80 s from a test build on the 2-core CI machine, too long for every test
/// run):
/// `cl1 plugins new`, `cargo test`, `cargo build`, `cl1 plugins list`, `cl1 metric synth`,
/// `cl1 check`, `cl1 run`. The run must end certified: every certified mode's runs reached the
/// goal inside their tubes without saturating or colliding. Prints the time each step and the
/// whole sequence took. `.ci/run` runs it.
#[test]
#[ignore = "builds a crate (80 s on the 2-core CI machine); run with --ignored (.ci/run does)"]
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
    // The guide's paths name target/release/: make that this target directory.
    let profile = PathBuf::from(env!("CARGO_BIN_EXE_cl1"))
        .parent()
        .unwrap()
        .to_path_buf();
    let target = profile.parent().unwrap().to_path_buf();
    std::os::unix::fs::symlink(&target, ws.path().join("target")).unwrap();

    let commands = documented_commands("demo");
    let programs: Vec<&str> = commands.iter().map(|c| c[0].as_str()).collect();
    assert_eq!(
        programs,
        ["cl1", "cargo", "cargo", "cl1", "cl1", "cl1", "cl1"],
        "the guide's sequence: {commands:?}"
    );
    assert_eq!(commands[0][1..], ["plugins", "new", "demo"]);
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let started = std::time::Instant::now();
    let mut outputs = Vec::new();
    for command in &commands {
        let step = std::time::Instant::now();
        let out = match command[0].as_str() {
            "cargo" => Command::new(&cargo)
                .args(&command[1..])
                .env("CARGO_TARGET_DIR", &target)
                .current_dir(ws.path())
                .output()
                .unwrap(),
            _ => {
                let args: Vec<&str> = command[1..].iter().map(String::as_str).collect();
                cl1_in(ws.path(), &args)
            }
        };
        eprintln!(
            "{}: {:.1} s",
            command.join(" "),
            step.elapsed().as_secs_f64()
        );
        assert_eq!(
            out.status.code(),
            Some(0),
            "`{}` failed:\n{}{}",
            command.join(" "),
            String::from_utf8_lossy(&out.stdout),
            stderr(&out)
        );
        outputs.push(String::from_utf8_lossy(&out.stdout).into_owned());
    }
    eprintln!(
        "from `cl1 plugins new` to a certified run: {:.0} s",
        started.elapsed().as_secs_f64()
    );
    let list = &outputs[3];
    assert!(list.contains("system demo (demo)"), "{list}");
    assert!(list.contains("uncertainty demo_drag (demo)"), "{list}");
    assert!(list.contains("nalgebra 0.35.0"), "{list}");
    let run = outputs.last().unwrap();
    assert!(
        run.contains("every certified run stayed in its tubes without saturating"),
        "{run}"
    );

    // The run's results: every certified mode (the prior and the GP batch) certified, its run
    // at the goal inside every tube, unsaturated, collision-free.
    let results: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(ws.path().join("out/demo/results.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(results["certified_runs_safe"], true, "{results}");
    assert_eq!(results["certified_failures"], serde_json::json!([]));
    let certified: Vec<&serde_json::Value> = results["modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["certified"] == true)
        .collect();
    let labels: Vec<&str> = certified
        .iter()
        .map(|m| m["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["cl1", "cl1_gp_n25"], "the prior and the GP batch");
    for m in certified {
        let (label, s) = (&m["label"], &m["summary"]);
        assert_eq!(s["runs"], 1, "{label}");
        assert_eq!(s["reached_goal"], 1, "{label}: {s}");
        for key in [
            "collisions",
            "runs_outside_a_tube",
            "runs_with_uub_violations",
            "saturated_steps",
            "guarantee_void",
        ] {
            assert_eq!(s[key], 0, "{label}: {key} in {s}");
        }
    }
    // Without trust the world's library is not opened.
    let out = cl1_in(
        ws.path(),
        &["run", "plugins/demo/world.toml", "--runs", "1"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("is not trusted"), "{}", stderr(&out));
}
