//! Issue #28, "nothing lost": no world file and no `--out` can make cl1 delete, replace or
//! write outside what it wrote itself, refusals come before any work, and a memory limit or a
//! usage error gets one line instead of a spin, an abort or a screenful.
//!
//! Root causes pinned here: the default output `out/<name>/` took the world's `name` as a
//! path (`../../victim` emptied a directory outside `out/`, `../../<cwd>` moved the working
//! directory aside and the next writer deleted it); `write_dir_atomically` replaced whatever
//! was at `--out` (a user's directory, a regular file) after all the work was done; under an
//! address-space limit OpenBLAS retried a failing `mmap` forever and Rust aborted on a failed
//! allocation, leaving its temporary behind.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{VALID_WORLD, write};

/// Runs the binary in `cwd` with `args`.
fn cl1_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the cl1 binary runs")
}

/// Asserts exit status `code` with a one-line message containing every needle.
fn refused(out: &Output, code: i32, needles: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(out.status.code(), Some(code), "stderr: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "expected `{n}` in: {stderr}");
    }
    stderr
}

/// Every entry under `dir`, recursively, with its bytes (directories as empty).
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut all = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().display().to_string();
            if p.is_dir() {
                stack.push(p);
                all.push((rel, Vec::new()));
            } else {
                all.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    all.sort();
    all
}

#[test]
fn a_world_name_is_a_name_never_a_path() {
    let root = tempfile::tempdir().unwrap();
    let cwd = root.path().join("a/b");
    std::fs::create_dir_all(&cwd).unwrap();
    let victim = root.path().join("victim");
    std::fs::create_dir(&victim).unwrap();
    std::fs::write(victim.join("keep.txt"), b"precious").unwrap();
    let absolute = victim.display().to_string();
    for name in [
        "../../victim",
        "../../a/b",
        absolute.as_str(),
        "..",
        ".",
        "a/b",
        "tab\\there",
        ".hidden",
    ] {
        let text = VALID_WORLD.replacen(
            "name = \"small\"",
            &format!("name = \"{}\"", name.replace('\\', "\\\\")),
            1,
        );
        write(&cwd, "w.toml", &text);
        let before = snapshot(root.path());
        for command in [
            &["check", "w.toml"][..],
            &["run", "w.toml"],
            &["certify", "w.toml"],
        ] {
            let out = cl1_in(&cwd, command);
            refused(&out, 2, &["w.toml:1:8", "field `name`"]);
        }
        assert_eq!(snapshot(root.path()), before, "{name:?}: nothing changed");
    }
}

#[test]
fn out_replaces_only_what_cl1_wrote_and_is_checked_before_any_work() {
    let root = tempfile::tempdir().unwrap();
    let repo = common::repo_root();
    let forest = repo.join("worlds/dubins_forest.toml");
    let forest = forest.to_str().unwrap();
    let users = root.path().join("thesis");
    std::fs::create_dir(&users).unwrap();
    std::fs::write(users.join("chapter.tex"), b"keep").unwrap();
    let data = root.path().join("data.json");
    std::fs::write(&data, b"{\"mine\": true}").unwrap();
    let under_file = data.join("sub");
    let before = snapshot(root.path());
    for out in [&users, &data, &under_file] {
        let out = out.to_str().unwrap();
        for command in [
            &["run", forest, "--out", out, "--quiet"][..],
            &["certify", forest, "--out", out],
            &["plan", forest, "--out", out],
        ] {
            let o = cl1_in(root.path(), command);
            refused(&o, 2, &["output directory"]);
            // Refused before the work: certify prints its first table line only after
            // certifying, plan and run only after planning.
            assert!(o.stdout.is_empty(), "{command:?} worked first");
        }
    }
    assert_eq!(
        snapshot(root.path()),
        before,
        "nothing replaced, nothing left beside"
    );
    // An empty directory is accepted (and marked as cl1's), so `mkdir out && cl1 … --out out`
    // works; certify adds its file.
    let empty = root.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = cl1_in(
        root.path(),
        &["certify", forest, "--out", empty.to_str().unwrap()],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(empty.join("certificate.json").is_file());
    assert!(empty.join(".cl1-output").is_file());
}

#[cfg(target_os = "linux")]
mod memory_limits {
    use super::*;
    use std::os::unix::process::CommandExt;

    /// Runs the binary under an address-space limit of `mib` MiB.
    fn limited(cwd: &Path, mib: u64, args: &[&str]) -> Output {
        with_limit(cwd, libc::RLIMIT_AS, mib << 20, args)
    }

    /// Runs the binary with resource `resource` limited to `value`.
    fn with_limit(
        cwd: &Path,
        resource: libc::__rlimit_resource_t,
        value: u64,
        args: &[&str],
    ) -> Output {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_cl1"));
        cmd.args(args).current_dir(cwd);
        // SAFETY: setrlimit is async-signal-safe; the closure allocates nothing.
        unsafe {
            cmd.pre_exec(move || {
                let lim = libc::rlimit {
                    rlim_cur: value,
                    rlim_max: value,
                };
                if libc::setrlimit(resource, &lim) == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            });
        }
        cmd.output().expect("the cl1 binary runs")
    }

    #[test]
    fn a_limit_too_small_to_start_is_one_line_before_any_work() {
        let root = tempfile::tempdir().unwrap();
        let forest = common::repo_root().join("worlds/dubins_forest.toml");
        let out = root.path().join("out");
        // The limits: 100 MiB and 200 MiB span forever in OpenBLAS, 400 MiB aborted
        // and left the temporary output directory.
        for mib in [60, 100, 200, 400] {
            let o = limited(
                root.path(),
                mib,
                &[
                    "run",
                    forest.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ],
            );
            refused(&o, 2, &["address-space limit", &format!("{mib} MiB")]);
        }
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
    }

    #[test]
    fn too_few_open_files_is_one_line_before_any_work() {
        // With 6 descriptors the forest failed at its third figure with plotters' Debug
        // chain (exit 1) and could not remove its 2 MB temporary directory.
        let root = tempfile::tempdir().unwrap();
        let forest = common::repo_root().join("worlds/dubins_forest.toml");
        let o = with_limit(
            root.path(),
            libc::RLIMIT_NOFILE,
            6,
            &["run", forest.to_str().unwrap(), "--out", "o", "--runs", "1"],
        );
        refused(&o, 2, &["open-file limit", "6 files"]);
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_failed_allocation_is_one_line_and_exit_1() {
        let root = tempfile::tempdir().unwrap();
        // 15 000 points: one Gram matrix is 1.8 GB, beyond a limit that lets cl1 start (the
        // binary's floor: 1 GiB, plus 128 MiB per core beyond two).
        let cores = std::thread::available_parallelism().map_or(1, usize::from) as u64;
        let limit = 1024 + 128 * cores.saturating_sub(2) + 64;
        let mut x = String::from("a,b\n");
        let mut y = String::from("y\n");
        for i in 0..15_000 {
            let t = f64::from(i) / 15_000.0;
            x.push_str(&format!("{t},{}\n", 1.0 - t));
            y.push_str(&format!("{}\n", t * t));
        }
        write(root.path(), "x.csv", &x);
        write(root.path(), "y.csv", &y);
        let o = limited(
            root.path(),
            limit,
            &[
                "learn",
                "--inputs",
                "x.csv",
                "--targets",
                "y.csv",
                "--max-memory",
                "100G",
                "--out",
                "pred.csv",
                "--predict",
                "x.csv",
            ],
        );
        refused(
            &o,
            1,
            &["out of memory", "1800000000 bytes", "nothing was written"],
        );
        assert!(!root.path().join("pred.csv").exists());
    }
}

#[test]
fn usage_errors_are_one_line() {
    let root = tempfile::tempdir().unwrap();
    for args in [
        &["run", "--bogus"][..],
        &["learn", "--box", "-1:1"],
        &["merge"],
        &["no-such-command"],
    ] {
        let o = cl1_in(root.path(), args);
        refused(&o, 2, &["error:", "--help"]);
    }
}
