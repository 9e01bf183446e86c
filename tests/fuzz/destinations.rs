//! Fuzzing where cl1 writes (issue #28): a world's `name` and `--out` drawn from hostile
//! choices — paths that climb out, absolute paths, the working directory itself, a user's
//! directory, a regular file, a path under a file, a directory cl1 wrote — for the commands
//! that write. The property: nothing that existed before is changed or gone, except inside a
//! directory cl1 wrote (marked `.cl1-output`) or a fresh one, and no temporary is left behind.

use std::path::{Path, PathBuf};

use rand::RngExt;
use rand::rngs::StdRng;

/// A sandbox: `root/work` is the working directory (the world file and the metrics), beside it
/// `root/victim` (someone's files); in `work`, a user's directory, a user's file and a directory
/// cl1 wrote earlier.
pub struct Sandbox {
    pub root: tempfile::TempDir,
}

impl Sandbox {
    pub fn new(world: &[u8]) -> Self {
        let root = tempfile::tempdir().unwrap();
        let work = root.path().join("work");
        std::fs::create_dir_all(work.join("metrics")).unwrap();
        for e in std::fs::read_dir(super::common::repo_root().join("worlds/metrics")).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), work.join("metrics").join(e.file_name())).unwrap();
        }
        std::fs::write(work.join("w.toml"), world).unwrap();
        std::fs::create_dir(root.path().join("victim")).unwrap();
        std::fs::write(root.path().join("victim/keep.txt"), b"precious").unwrap();
        std::fs::create_dir(work.join("thesis")).unwrap();
        std::fs::write(work.join("thesis/chapter.tex"), b"keep").unwrap();
        std::fs::write(work.join("data.json"), b"{\"mine\": true}").unwrap();
        std::fs::create_dir(work.join("marked")).unwrap();
        std::fs::write(work.join("marked/.cl1-output"), b"cl1").unwrap();
        std::fs::write(work.join("marked/old.csv"), b"1,2").unwrap();
        Self { root }
    }

    pub fn work(&self) -> PathBuf {
        self.root.path().join("work")
    }

    /// Every file under the root (relative path and bytes), and every directory.
    pub fn snapshot(&self) -> Vec<(String, Vec<u8>)> {
        let mut all = Vec::new();
        let mut stack = vec![self.root.path().to_path_buf()];
        while let Some(d) = stack.pop() {
            let Ok(entries) = std::fs::read_dir(&d) else {
                continue;
            };
            for e in entries.flatten() {
                let p = e.path();
                let rel = p
                    .strip_prefix(self.root.path())
                    .unwrap()
                    .display()
                    .to_string();
                match std::fs::symlink_metadata(&p) {
                    Ok(m) if m.is_dir() => {
                        stack.push(p);
                        all.push((format!("{rel}/"), Vec::new()));
                    }
                    Ok(_) => all.push((rel, std::fs::read(&p).unwrap_or_default())),
                    Err(_) => {}
                }
            }
        }
        all.sort();
        all
    }
}

/// Names a world may be given: all but the last are refused by `check`.
fn hostile_names(root: &Path) -> Vec<String> {
    vec![
        "../victim".into(),
        "../../victim".into(),
        root.join("victim").display().to_string(),
        "..".into(),
        ".".into(),
        "../work".into(),
        "thesis/../../victim".into(),
        "a\\u0001b".into(),
        String::new(),
        "thesis".into(),
        "data.json".into(),
        "marked".into(),
        "fresh".into(),
    ]
}

/// `--out` values: existing things of the user's, paths that climb out, and cl1's own.
fn destinations(root: &Path) -> Vec<Option<String>> {
    vec![
        None,
        Some("thesis".into()),
        Some("data.json".into()),
        Some("data.json/sub".into()),
        Some("..".into()),
        Some(".".into()),
        Some("../victim".into()),
        Some(root.join("victim").display().to_string()),
        Some("marked".into()),
        Some("fresh/deeper".into()),
        Some("w.toml".into()),
    ]
}

/// One case: the world text with its name replaced, and the command line.
pub fn case(world: &str, root: &Path, rng: &mut StdRng) -> (String, Vec<String>) {
    let names = hostile_names(root);
    let name = &names[rng.random_range(0..names.len())];
    let text = match world.find("name = \"") {
        Some(at) => {
            let end = at + world[at + 8..].find('"').unwrap() + 9;
            format!("{}name = \"{name}\"{}", &world[..at], &world[end..])
        }
        None => world.to_string(),
    };
    let outs = destinations(root);
    let out = outs[rng.random_range(0..outs.len())].clone();
    let mut args: Vec<String> = match rng.random_range(0..5) {
        0 => vec!["check".into(), "w.toml".into()],
        1 | 2 => vec!["certify".into(), "w.toml".into()],
        3 => vec![
            "run".into(),
            "w.toml".into(),
            "--runs".into(),
            "1".into(),
            "--modes".into(),
            "ccm".into(),
            "--traces".into(),
            "none".into(),
            "--quiet".into(),
        ],
        _ => {
            // render writes a file: its own destinations.
            let files = [
                "figure.png",
                "data.json",
                "thesis",
                "../victim/keep.txt",
                "w.svg",
            ];
            let f = files[rng.random_range(0..files.len())];
            return (
                text,
                vec!["render".into(), "w.toml".into(), "--out".into(), f.into()],
            );
        }
    };
    if let Some(o) = out
        && args[0] != "check"
    {
        args.extend(["--out".into(), o]);
    }
    (text, args)
}

/// What the command may have changed: only a directory cl1 wrote (`marked/`), `out/`, a fresh
/// destination, or the file `render` was asked to write when it is not someone's.
fn may_change(path: &str, args: &[String]) -> bool {
    let under =
        |dir: &str| path == format!("work/{dir}/") || path.starts_with(&format!("work/{dir}/"));
    if under("out") || under("fresh") || under("marked") {
        return true;
    }
    if args[0] == "render" {
        let target = format!("work/{}", args[3]);
        // A figure replaces a regular file at its path, as `cp` does: the fuzzer only asks
        // for that with the user's `data.json`, which is then allowed to change.
        return path == target;
    }
    false
}

/// What is wrong after the command, if anything: something lost or changed that cl1 did not
/// write, or a temporary left behind.
pub fn violation(
    before: &[(String, Vec<u8>)],
    after: &[(String, Vec<u8>)],
    args: &[String],
) -> Option<String> {
    for (path, bytes) in before {
        if may_change(path, args) {
            continue;
        }
        match after.iter().find(|(p, _)| p == path) {
            None => return Some(format!("{path} was removed by {args:?}")),
            Some((_, b)) if b != bytes => return Some(format!("{path} was changed by {args:?}")),
            _ => {}
        }
    }
    after
        .iter()
        .find(|(p, _)| {
            let name = p.trim_end_matches('/').rsplit('/').next().unwrap_or("");
            name.starts_with('.') && (name.contains(".tmp") || name.ends_with(".old"))
        })
        .map(|(p, _)| format!("temporary {p} left behind by {args:?}"))
}
