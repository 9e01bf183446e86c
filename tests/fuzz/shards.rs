//! Fuzzing `cl1 merge` (issue #28): one shard's `partial.json` mutated (numbers, strings,
//! arrays, bytes), merged with the other shard. The properties, beyond the basic ones: a
//! partial whose content changed (as JSON, not only as text) is refused (exit 2), and an
//! unchanged one merges (exit 0).

use std::path::{Path, PathBuf};
use std::time::Duration;

/// Two shards of the forest (2 runs per mode, shards 1/2 and 2/2), tracked once per session.
pub struct Shards {
    pub dir: tempfile::TempDir,
    pub partial: Vec<u8>,
}

impl Shards {
    /// Tracks the two shards (about 5 s), or `None` if a shard failed.
    pub fn track() -> Option<Self> {
        let dir = tempfile::tempdir().unwrap();
        let forest = super::common::repo_root().join("worlds/dubins_forest.toml");
        for k in [1, 2] {
            let o = super::cl1_in(
                dir.path(),
                &[
                    "run",
                    forest.to_str().unwrap(),
                    "--runs",
                    "2",
                    "--shard",
                    &format!("{k}/2"),
                    "--traces",
                    "none",
                    "--quiet",
                    "--out",
                    &format!("s{k}"),
                ],
                Duration::from_secs(120),
            );
            if o.code != Some(0) {
                eprintln!("fuzz: shard {k} failed: {}", o.stderr);
                return None;
            }
        }
        let partial = std::fs::read(dir.path().join("s1/partial.json")).ok()?;
        Some(Self { dir, partial })
    }

    /// A copy of shard 1 with `partial` as its partial.json, as `dir/m1`.
    fn mutant_dir(&self, partial: &[u8]) -> PathBuf {
        let m = self.dir.path().join("m1");
        let _ = std::fs::remove_dir_all(&m);
        std::fs::create_dir(&m).unwrap();
        std::fs::copy(self.dir.path().join("s1/plan.json"), m.join("plan.json")).unwrap();
        std::fs::write(m.join("partial.json"), partial).unwrap();
        m
    }

    /// Merges the mutated shard 1 with shard 2; what is wrong, if anything.
    pub fn violation(&self, partial: &[u8]) -> (super::Outcome, Option<String>) {
        let m = self.mutant_dir(partial);
        let out = self.dir.path().join("merged");
        let _ = std::fs::remove_dir_all(&out);
        let o = super::cl1_in(
            self.dir.path(),
            &[
                "merge",
                m.to_str().unwrap(),
                self.dir.path().join("s2").to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            Duration::from_secs(60),
        );
        if let Some(v) = super::basic_violation("merge", &o) {
            return (o, Some(v));
        }
        let same = |a: &[u8], b: &[u8]| match (
            serde_json::from_slice::<serde_json::Value>(a),
            serde_json::from_slice::<serde_json::Value>(b),
        ) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        };
        let why = match (same(partial, &self.partial), o.code) {
            (false, Some(0)) => Some(format!(
                "merge accepted an edited partial.json: {}",
                first_difference(partial, &self.partial)
            )),
            (true, Some(c)) if c != 0 => Some(format!(
                "merge refused an unchanged partial.json: {}",
                o.stderr
            )),
            _ => None,
        };
        (o, why)
    }

    /// Where a failing mutant is kept.
    pub fn keep(&self, partial: &[u8], at: &Path) {
        std::fs::write(at, partial).unwrap();
    }
}

/// The first differing region of two texts, for a message.
fn first_difference(a: &[u8], b: &[u8]) -> String {
    let i = a.iter().zip(b).take_while(|(x, y)| x == y).count();
    let lo = i.saturating_sub(20);
    String::from_utf8_lossy(&a[lo..(i + 40).min(a.len())]).into_owned()
}
