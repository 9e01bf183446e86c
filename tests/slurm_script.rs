//! `examples/slurm/submit.sh` and `run_array.sbatch` (issue #19) run as written under a
//! stand-in `sbatch` that executes array tasks one after another (and `--wrap` jobs after
//! them), and the merged outputs equal a single `cl1 run` of the same runs.

mod common;

use std::os::unix::fs::PermissionsExt;
use std::process::Command;

use common::{cl1, repo_root};

/// An `sbatch` that runs `--array=0-M` tasks in order with the array variables set, prints
/// a job id for `--parsable`, and runs `--wrap=CMD` jobs at once (their dependency has run).
const FAKE_SBATCH: &str = r#"#!/bin/bash
set -euo pipefail
array=""; wrap=""; script=""; exports=""
for a in "$@"; do
  case "$a" in
    --array=*) array="${a#--array=}" ;;
    --wrap=*) wrap="${a#--wrap=}" ;;
    --export=*) exports="${a#--export=ALL,}" ;;
    --*) ;;
    *) script="$a" ;;
  esac
done
if [ -n "$wrap" ]; then bash -c "$wrap"; exit 0; fi
IFS=',' read -ra kv <<< "$exports"
for e in "${kv[@]}"; do export "$e"; done
last="${array#*-}"
for i in $(seq 0 "$last"); do
  SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_TASK_COUNT=$(( last + 1 )) SLURM_CPUS_PER_TASK=1 bash "$script"
done
echo 4242
"#;

#[test]
fn the_slurm_scripts_split_and_merge_to_the_single_run() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = tmp.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, FAKE_SBATCH).unwrap();
    std::fs::set_permissions(&sbatch, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = tmp.path().join("slurm");
    let status = Command::new("bash")
        .arg(repo_root().join("examples/slurm/submit.sh"))
        .args(["worlds/dubins_forest.toml", "3", "2", "9"])
        .arg(&out)
        .current_dir(repo_root())
        .env("CL1", env!("CARGO_BIN_EXE_cl1"))
        .env(
            "PATH",
            format!("{}:{}", bin.display(), std::env::var("PATH").unwrap()),
        )
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}{}",
        String::from_utf8_lossy(&status.stdout),
        String::from_utf8_lossy(&status.stderr)
    );
    let single = tmp.path().join("single");
    let r = cl1(&[
        "run",
        "worlds/dubins_forest.toml",
        "--runs",
        "3",
        "--seed",
        "9",
        "--quiet",
        "--out",
        single.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(0));
    for f in ["results.json", "runs.csv"] {
        assert_eq!(
            std::fs::read(single.join(f)).unwrap(),
            std::fs::read(out.join("merged").join(f)).unwrap(),
            "{f}"
        );
    }
}
