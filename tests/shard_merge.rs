//! Sharded Monte Carlo (issue #19): `cl1 run --shard K/N` and `cl1 merge` give the outputs of
//! a single `cl1 run` byte for byte — results.json, runs.csv, every kept trace and every
//! figure — for several N, with the plan shipped or recomputed by each shard; and a split that
//! is incomplete, repeated or of another plan is refused.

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
}
