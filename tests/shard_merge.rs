//! Sharded Monte Carlo (issue #19): `cl1 run --shard K/N` and `cl1 merge` give the outputs of
//! a single `cl1 run` byte for byte — results.json, runs.csv, every kept trace and every
//! figure — for several N, with the plan shipped or recomputed by each shard; and a split that
//! is incomplete, repeated or of another plan is refused (issue #28: as is a shard count above
//! the runs, a shard field out of range and a partial edited after its shard wrote it, each
//! with one line and exit 2 — never a panic or an allocation sized by the count).

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::cl1;

const WORLD: &str = "worlds/dubins_forest.toml";
const RUNS: &str = "4";
const SEED: &str = "11";

fn ok(args: &[&str]) {
    let out = cl1(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "cl1 {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every file under `dir`, by relative path, with its bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn merged_shards_are_byte_identical_to_one_run_for_several_splits() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let single = t.join("single");
    let base = ["run", WORLD, "--runs", RUNS, "--seed", SEED, "--quiet"];
    ok(&[&base[..], &["--out", s(&single)]].concat());
    let want = tree(&single);
    assert!(want.contains_key("results.json") && want.contains_key("runs.csv"));
    assert!(
        want.keys().any(|k| k.ends_with(".png")),
        "figures: {:?}",
        want.keys()
    );

    let plan = t.join("plan.json");
    ok(&[&base[..], &["--write-plan", s(&plan)]].concat());
    for n in [1usize, 2, 3] {
        let dirs: Vec<_> = (1..=n).map(|k| t.join(format!("n{n}_s{k}"))).collect();
        for (k, d) in dirs.iter().enumerate() {
            let shard = format!("{}/{n}", k + 1);
            ok(&[
                &base[..],
                &["--shard", &shard, "--plan", s(&plan), "--out", s(d)],
            ]
            .concat());
        }
        let merged = t.join(format!("merged_{n}"));
        // The shards in any order.
        let mut args = vec!["merge", "--out", s(&merged)];
        args.extend(dirs.iter().rev().map(|d| s(d)));
        ok(&args);
        let got = tree(&merged);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "N = {n}: the same files"
        );
        for (name, bytes) in &want {
            assert!(got[name] == *bytes, "N = {n}: {name} differs");
        }
    }
}

#[test]
fn shards_that_plan_themselves_merge_to_the_same_result() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let base = ["run", WORLD, "--runs", "3", "--seed", SEED, "--quiet"];
    let single = t.join("single");
    ok(&[&base[..], &["--out", s(&single)]].concat());
    let (a, b) = (t.join("a"), t.join("b"));
    ok(&[&base[..], &["--shard", "1/2", "--out", s(&a)]].concat());
    ok(&[&base[..], &["--shard", "2/2", "--out", s(&b)]].concat());
    let merged = t.join("merged");
    ok(&["merge", s(&a), s(&b), "--out", s(&merged)]);
    assert_eq!(
        std::fs::read(single.join("results.json")).unwrap(),
        std::fs::read(merged.join("results.json")).unwrap()
    );
}

#[test]
fn an_incomplete_repeated_or_foreign_split_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let base = ["run", WORLD, "--runs", "2", "--quiet"];
    let plan = t.join("plan.json");
    ok(&[&base[..], &["--seed", "1", "--write-plan", s(&plan)]].concat());
    let (a, b, other) = (t.join("a"), t.join("b"), t.join("other"));
    let shard = |k: &str, d: &Path, seed: &str| {
        ok(&[
            &base[..],
            &[
                "--seed",
                seed,
                "--shard",
                k,
                "--plan",
                s(&plan),
                "--out",
                s(d),
            ],
        ]
        .concat())
    };
    shard("1/2", &a, "1");
    shard("2/2", &b, "1");
    // A plan made for another seed is refused by the shard itself.
    let wrong = cl1(&[
        &base[..],
        &[
            "--seed",
            "2",
            "--shard",
            "1/2",
            "--plan",
            s(&plan),
            "--out",
            s(&other),
        ],
    ]
    .concat());
    assert_eq!(wrong.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("seed"));
    let out = t.join("merged");
    for (dirs, needle) in [
        (vec![&a], "shard 2/2 is missing"),
        (vec![&a, &a, &b], "given twice"),
    ] {
        let mut args = vec!["merge", "--out", s(&out)];
        args.extend(dirs.iter().map(|d| s(d)));
        let r = cl1(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!out.exists(), "nothing is written");
    }
    let bad = cl1(&["run", WORLD, "--shard", "3/2", "--quiet"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--shard"));

    // Issue #28: a shard count above the runs per mode is refused before any work (it was
    // accepted, and merge then panicked or aborted allocating `count` flags).
    for shard in ["1/18446744073709551615", "1/1000000000000", "3/3"] {
        let other = t.join("too_many");
        let r = cl1(&[&base[..], &["--shard", shard, "--out", s(&other)]].concat());
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{shard}: {err}");
        assert!(
            err.contains("--shard") && err.contains("at most 2"),
            "{err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!other.exists());
    }

    // Issue #28: partials edited after their shard wrote them. Each edit is merged with the
    // untouched other shard and refused with one line naming the file.
    let text = std::fs::read_to_string(a.join("partial.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let edit = |name: &str, f: &dyn Fn(&mut serde_json::Value)| {
        let dir = t.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(a.join("plan.json"), dir.join("plan.json")).unwrap();
        let mut v = json.clone();
        f(&mut v);
        std::fs::write(dir.join("partial.json"), v.to_string()).unwrap();
        dir
    };
    let set = |field: &'static str, key: &'static str, value: serde_json::Value| {
        move |v: &mut serde_json::Value| v[field][key] = value.clone()
    };
    let cases: Vec<(std::path::PathBuf, &str)> = vec![
        (
            edit("index0", &set("shard", "index", 0.into())),
            "shard.index",
        ),
        (
            edit("index3", &set("shard", "index", 3.into())),
            "shard.index",
        ),
        (
            edit(
                "count_huge",
                &set("shard", "count", 1_000_000_000_000_000_000u64.into()),
            ),
            "shard.count",
        ),
        (
            edit("count_float", &set("shard", "count", 1e18.into())),
            "partial.json",
        ),
        (
            edit("seed", &|v| {
                let seed = v["runs"][0]["result"]["seed"].as_u64().unwrap();
                v["runs"][0]["result"]["seed"] = (seed + 1).into();
            }),
            "digest",
        ),
        (
            edit("collided", &|v| {
                let c = v["runs"][0]["result"]["collided"].as_bool().unwrap();
                v["runs"][0]["result"]["collided"] = (!c).into();
            }),
            "digest",
        ),
    ];
    // A partial forged with a consistent digest: nothing is sized by its count or runs.
    let forge = |name: &str, count: usize, runs: usize, index: usize| {
        let dir = t.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(a.join("plan.json"), dir.join("plan.json")).unwrap();
        let mut p = cl1::experiment::PartialRuns::from_json(&text, "a").unwrap();
        (p.shard.index, p.shard.count, p.runs_per_mode) = (index, count, runs);
        std::fs::write(dir.join("partial.json"), p.to_json()).unwrap();
        dir
    };
    let forged = [
        (
            vec![forge("forged_count", 1 << 40, 1 << 40, 1)],
            "shard 2/1099511627776 is missing",
        ),
        (
            vec![
                forge("forged_max", usize::MAX, usize::MAX, 1),
                forge("forged_max2", usize::MAX, usize::MAX, usize::MAX),
            ],
            "is missing",
        ),
        (
            vec![
                forge("forged_runs1", 2, 1 << 50, 1),
                forge("forged_runs2", 2, 1 << 50, 2),
            ],
            "runs_per_mode",
        ),
    ];
    let mut all: Vec<(Vec<std::path::PathBuf>, &str)> = cases
        .into_iter()
        .map(|(d, needle)| (vec![d, b.clone()], needle))
        .collect();
    all.extend(forged);
    for (dirs, needle) in all {
        let mut args = vec!["merge", "--out", s(&out)];
        args.extend(dirs.iter().map(|d| s(d)));
        let r = cl1(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{dirs:?}: {err}");
        assert!(err.contains(needle), "{dirs:?}: {needle}: {err}");
        if !needle.contains("missing") {
            assert!(err.contains(s(&dirs[0].join("partial.json"))), "{err}");
        }
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!out.exists(), "nothing is written");
    }
}
