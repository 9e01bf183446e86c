//! SIGINT and SIGTERM stop a run cleanly (exit 130 / 143) and leave nothing behind; the
//! temporary output a SIGKILL leaves is removed by the next run into the same place.

#![cfg(unix)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn spawn_run(out: &Path, runs: &str, traces: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args([
            "run",
            "worlds/dubins_forest.toml",
            "--modes",
            "cl1",
            "--runs",
            runs,
            "--traces",
            traces,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(common::repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the cl1 binary runs")
}

fn signal(child: &Child, sig: i32) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: sends a signal to our own child process.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
}

/// Entries of `dir` other than `keep`.
fn entries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect()
}

/// Waits until the run's temporary output directory `.out.PID.*.tmp` appears (the outputs
/// are being written), returning it, or `None` if the process ended first.
fn wait_for_temporary(child: &mut Child, parent: &Path) -> Option<PathBuf> {
    let prefix = format!(".out.{}.", child.id());
    let deadline = Instant::now() + Duration::from_secs(600);
    while Instant::now() < deadline {
        if let Some(p) = entries(parent).into_iter().find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&prefix) && n.ends_with(".tmp"))
        }) {
            return Some(p);
        }
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    None
}

fn finish(mut child: Child) -> (Option<i32>, String) {
    let status = child.wait().unwrap();
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code(), err)
}

#[test]
fn sigint_while_tracking_exits_130_and_writes_nothing() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    let child = spawn_run(&out, "100000", "sample");
    // Learning and certification take about 2 s; by 4 s the runs are being tracked.
    std::thread::sleep(Duration::from_secs(4));
    let asked = Instant::now();
    signal(&child, libc::SIGINT);
    let (code, err) = finish(child);
    assert_eq!(code, Some(130), "{err}");
    assert!(err.contains("interrupted by signal 2"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        asked.elapsed() < Duration::from_secs(10),
        "stopped promptly: {:?}",
        asked.elapsed()
    );
    assert!(
        entries(root.path()).is_empty(),
        "{:?}",
        entries(root.path())
    );
}

#[test]
fn sigterm_while_writing_exits_143_and_removes_the_temporary() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    // Every trace kept: hundreds of CSV files, so the outputs take a while to write.
    let mut child = spawn_run(&out, "300", "all");
    let tmp = wait_for_temporary(&mut child, root.path()).expect("the outputs were being written");
    signal(&child, libc::SIGTERM);
    let (code, err) = finish(child);
    assert_eq!(code, Some(143), "{err}");
    assert!(!tmp.exists(), "the temporary output is removed");
    assert!(
        entries(root.path()).is_empty(),
        "{:?}",
        entries(root.path())
    );
}

#[test]
fn a_killed_runs_leftover_is_removed_by_the_next_run() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    let mut child = spawn_run(&out, "300", "all");
    let tmp = wait_for_temporary(&mut child, root.path()).expect("the outputs were being written");
    signal(&child, libc::SIGKILL);
    let (code, _) = finish(child);
    assert_eq!(code, None, "killed");
    assert!(tmp.exists(), "SIGKILL leaves the temporary behind");
    let o = common::cl1(&[
        "run",
        "worlds/dubins_forest.toml",
        "--modes",
        "cl1",
        "--runs",
        "2",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!tmp.exists(), "the next run removed the leftover");
    assert_eq!(entries(root.path()), vec![out.clone()]);
    assert!(out.join("results.json").exists());
}
