//! Mutation fuzzing of the inputs `cl1` reads: world files (numbers, strings, arrays, lines,
//! bytes) and the CSV data of `cl1 learn`. Each mutant is run through the real binary, so an
//! abort (a failed allocation, a stack overflow) is caught as a signal, not hidden in the test
//! process. The properties, for every mutant:
//!
//! - no panic, no abort, no hang of `check` (30 s), an exit status in {0, 1, 2};
//! - bad input is one line on stderr;
//! - `check` and `run` agree: a file `check` refuses, `run` refuses with the same message; a
//!   file `check` accepts, `run` never refuses with a located world-file error (one `check`
//!   should have given). A run that needs longer than its allowance is stopped and counted,
//!   not failed: within the work limits a long run is legitimate;
//! - nothing lost (`tests/fuzz/destinations.rs`): with a hostile world `name` or `--out`, no
//!   file that existed before is changed or removed except in a directory cl1 wrote, and no
//!   temporary is left;
//! - merge refuses an edited shard (`tests/fuzz/shards.rs`): a `partial.json` whose content
//!   changed is refused, an unchanged one merges.
//!
//! `fuzz_inputs` is `#[ignore]`d and run by `.ci/run` for `CL1_FUZZ_SECONDS` (default 60).
//! A failing input is shrunk line by line and written to `target/fuzz-failures/`; the inputs
//! it found are kept in `tests/fuzz/regressions/` and replayed by `regressions_stay_fixed`.

mod common;
#[path = "fuzz/destinations.rs"]
mod destinations;
#[path = "fuzz/semantic.rs"]
mod semantic;
#[path = "fuzz/shards.rs"]
mod shards;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// What one invocation of the binary did.
#[derive(Debug, Clone)]
struct Outcome {
    /// Exit status; `None` when killed by a signal (an abort) or stopped at the allowance.
    code: Option<i32>,
    timed_out: bool,
    stderr: String,
}

impl Outcome {
    fn label(&self) -> String {
        match (self.timed_out, self.code) {
            (true, _) => "timeout".into(),
            (false, Some(c)) => format!("exit {c}"),
            (false, None) => "signal".into(),
        }
    }
}

/// Runs `cl1 ARGS` in `dir`, stopping it after `allowance`.
fn cl1_in(dir: &Path, args: &[&str], allowance: Duration) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the cl1 binary runs");
    let started = Instant::now();
    let mut stderr_pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::Read;
        let mut s = String::new();
        let _ = stderr_pipe.read_to_string(&mut s);
        s
    });
    let (code, timed_out) = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break (status.code(), false);
        }
        if started.elapsed() > allowance {
            let _ = child.kill();
            let _ = child.wait();
            break (None, true);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code,
        timed_out,
        stderr: reader.join().unwrap_or_default(),
    }
}

/// The message of a one-line error after its location (`…: field `x`: …`), for comparing
/// the same refusal from two commands.
fn message_tail(stderr: &str) -> Option<&str> {
    stderr.trim().rsplit_once(": field").map(|p| p.1)
}

/// What `check` (and `run`) did on a world file: the check's outcome, and what is wrong, if
/// anything (`expect`: what a semantic mutant's check must say, [`semantic::Expect`]).
fn world_violation(
    dir: &Path,
    file: &str,
    run_too: bool,
    expect: &semantic::Expect,
) -> (Outcome, Option<Outcome>, Option<String>) {
    let check = cl1_in(dir, &["check", file], Duration::from_secs(30));
    if let Some(v) = basic_violation("check", &check) {
        return (check, None, Some(v));
    }
    if let Some(v) = expect.violation(check.code, &check.stderr) {
        return (check, None, Some(v));
    }
    if !run_too && check.code != Some(2) {
        return (check, None, None);
    }
    let allowance = if check.code == Some(2) { 30 } else { 20 };
    let run = cl1_in(
        dir,
        &[
            "run", file, "--runs", "1", "--traces", "none", "--quiet", "--out", "out",
        ],
        Duration::from_secs(allowance),
    );
    let why = run_verdict(file, &check, &run);
    (check, Some(run), why)
}

/// What is wrong with `run`'s outcome given `check`'s.
fn run_verdict(file: &str, check: &Outcome, run: &Outcome) -> Option<String> {
    if run.timed_out {
        return (check.code == Some(2))
            .then(|| format!("check refused but run did not stop: {}", check.stderr));
    }
    if let Some(v) = basic_violation("run", run) {
        return Some(v);
    }
    match (check.code, run.code) {
        (Some(2), Some(2)) if message_tail(&check.stderr) != message_tail(&run.stderr) => {
            Some(format!(
                "check and run refuse differently:\n{}{}",
                check.stderr, run.stderr
            ))
        }
        (Some(2), c) if c != Some(2) => {
            Some(format!("check refused, run gave {c:?}: {}", check.stderr))
        }
        (Some(0), Some(2)) if run.stderr.starts_with(&format!("error: {file}:")) => Some(format!(
            "check accepted a file run refuses with a location: {}",
            run.stderr
        )),
        _ => None,
    }
}

/// A panic, an abort, an unexpected status, or a bad input that is not one line.
fn basic_violation(command: &str, o: &Outcome) -> Option<String> {
    if o.timed_out {
        return Some(format!("{command} hung: {}", o.stderr));
    }
    if o.stderr.contains("panicked") {
        return Some(format!("{command} panicked: {}", o.stderr));
    }
    match o.code {
        None => Some(format!("{command} was killed by a signal: {}", o.stderr)),
        Some(c) if !(0..=2).contains(&c) => Some(format!("{command} exited {c}: {}", o.stderr)),
        Some(2) if o.stderr.trim().lines().count() != 1 => Some(format!(
            "{command}: bad input is not one line: {}",
            o.stderr
        )),
        _ => None,
    }
}

/// Byte spans of the numeric literals in `text` (not parts of identifiers).
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        let prev_ident = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        let starts =
            c.is_ascii_digit() || (c == b'-' && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && !prev_ident {
            let mut j = i + 1;
            while j < text.len()
                && (text[j].is_ascii_digit()
                    || matches!(text[j], b'.' | b'e' | b'E' | b'_')
                    || (matches!(text[j], b'-' | b'+') && matches!(text[j - 1], b'e' | b'E')))
            {
                j += 1;
            }
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

/// Byte spans of the contents of double-quoted strings.
fn string_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut open = None;
    for (i, &c) in text.iter().enumerate() {
        if c == b'\n' {
            open = None;
        } else if c == b'"' {
            match open {
                None => open = Some(i + 1),
                Some(s) => {
                    spans.push((s, i));
                    open = None;
                }
            }
        }
    }
    spans
}

/// Byte spans of one-line arrays `[ … ]` (brackets included).
fn array_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut stack = Vec::new();
    for (i, &c) in text.iter().enumerate() {
        match c {
            b'[' => stack.push(i),
            b']' => {
                if let Some(s) = stack.pop()
                    && !text[s..i].contains(&b'\n')
                    && !(s == 0 || text[s - 1] == b'\n')
                {
                    spans.push((s, i + 1));
                }
            }
            b'\n' => stack.clear(),
            _ => {}
        }
    }
    spans
}

const NASTY_NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1",
    "1e308",
    "-1e308",
    "1e-320",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "1e12",
    "1e13",
    "1e-12",
    "9223372036854775807",
    "18446744073709551616",
    "0.5",
    "2",
    "100000000000",
    "1e9",
    "3",
    "-1e-9",
];

const NASTY_STRINGS: &[&str] = &[
    "",
    "nonexistent",
    "plugin",
    "squared_exponential",
    "../../../../etc/passwd",
    "worlds/metrics/dubins_car.json",
    "café ☃",
    "\\u0000",
    "circle",
    "polygon",
    "cl1",
    "fixed",
];

fn splice(text: &[u8], (a, b): (usize, usize), with: &[u8]) -> Vec<u8> {
    let mut out = text[..a].to_vec();
    out.extend_from_slice(with);
    out.extend_from_slice(&text[b..]);
    out
}

/// One random mutation of `text`.
fn mutate(text: &[u8], rng: &mut StdRng) -> Vec<u8> {
    let pick = |rng: &mut StdRng, spans: &[(usize, usize)]| spans[rng.random_range(0..spans.len())];
    match rng.random_range(0..10) {
        0..=3 => {
            let spans = number_spans(text);
            if spans.is_empty() {
                return text.to_vec();
            }
            let span = pick(rng, &spans);
            let with = if rng.random_bool(0.7) {
                NASTY_NUMBERS[rng.random_range(0..NASTY_NUMBERS.len())].to_string()
            } else {
                // The same number scaled by a power of ten.
                let v: f64 = std::str::from_utf8(&text[span.0..span.1])
                    .ok()
                    .and_then(|s| s.replace('_', "").parse().ok())
                    .unwrap_or(1.0);
                format!("{:e}", v * 10f64.powi(rng.random_range(-12..13)))
            };
            splice(text, span, with.as_bytes())
        }
        4 => {
            let spans = string_spans(text);
            if spans.is_empty() {
                return text.to_vec();
            }
            let with = NASTY_STRINGS[rng.random_range(0..NASTY_STRINGS.len())];
            splice(text, pick(rng, &spans), with.as_bytes())
        }
        5 => {
            let spans = array_spans(text);
            if spans.is_empty() {
                return text.to_vec();
            }
            let (a, b) = pick(rng, &spans);
            let inner = &text[a + 1..b - 1];
            let with = match rng.random_range(0..3) {
                0 => b"[]".to_vec(),
                1 => [b"[".as_slice(), inner, b", ", inner, b"]"].concat(),
                _ => {
                    // Drop the last element.
                    let cut = inner.iter().rposition(|&c| c == b',').unwrap_or(0);
                    [b"[".as_slice(), &inner[..cut], b"]"].concat()
                }
            };
            splice(text, (a, b), &with)
        }
        6 | 7 => {
            let lines: Vec<&[u8]> = text.split(|&c| c == b'\n').collect();
            let k = rng.random_range(0..lines.len());
            let mut out: Vec<&[u8]> = lines.clone();
            match rng.random_range(0..3) {
                0 => {
                    out.remove(k);
                }
                1 => out.insert(k, lines[k]),
                _ => out.swap(k, rng.random_range(0..lines.len())),
            }
            out.join(&b'\n')
        }
        _ => {
            let mut out = text.to_vec();
            if out.is_empty() {
                return out;
            }
            let k = rng.random_range(0..out.len());
            match rng.random_range(0..3) {
                0 => out[k] = rng.random(),
                1 => out.insert(k, rng.random()),
                _ => out.truncate(k),
            }
            out
        }
    }
}

/// Removes lines from `input` while `fails` still holds: the smallest failing input this
/// greedy pass finds.
fn shrink(input: &[u8], fails: &dyn Fn(&[u8]) -> bool) -> Vec<u8> {
    let mut lines: Vec<Vec<u8>> = input.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
    let mut i = 0;
    while i < lines.len() {
        let mut trial = lines.clone();
        trial.remove(i);
        if fails(&trial.join(&b'\n')) {
            lines = trial;
        } else {
            i += 1;
        }
    }
    lines.join(&b'\n')
}

fn failures_dir() -> PathBuf {
    common::repo_root().join("target/fuzz-failures")
}

/// A world seed: its name, its text, and whether mutants are also run (fast worlds only).
fn world_seeds() -> Vec<(&'static str, Vec<u8>, bool)> {
    let read = |p: &str| std::fs::read(common::repo_root().join(p)).unwrap();
    vec![
        ("fixture", common::VALID_WORLD.as_bytes().to_vec(), true),
        ("forest", read("worlds/dubins_forest.toml"), true),
        // The bug trap's run takes ~15 s: its mutants are checked, and run when refused.
        ("bugtrap", read("worlds/quadrotor_bugtrap.toml"), false),
    ]
}

/// Sets up a directory in which a mutated world resolves its relative paths as the shipped
/// one does (`metrics/…` next to it).
fn world_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("metrics");
    std::fs::create_dir(&metrics).unwrap();
    for e in std::fs::read_dir(common::repo_root().join("worlds/metrics")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), metrics.join(e.file_name())).unwrap();
    }
    dir
}

const LEARN_ARGS: &[&str] = &[
    "learn",
    "--inputs",
    "X.csv",
    "--targets",
    "Y.csv",
    "--signal-std",
    "1",
    "--lengthscales",
    "1",
    "--noise-std",
    "0.1",
    "--out",
    "learned",
];

#[test]
#[ignore = "a bounded fuzzing session: `.ci/run` runs it with CL1_FUZZ_SECONDS"]
fn fuzz_inputs() {
    let seconds: u64 = std::env::var("CL1_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let seed: u64 = std::env::var("CL1_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut rng = StdRng::seed_from_u64(seed);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let seeds = world_seeds();
    let csv_x = std::fs::read(
        common::repo_root().join("framework/tests/gp_reference/offset_2d_n80.inputs.csv"),
    )
    .unwrap();
    let csv_y = std::fs::read(
        common::repo_root().join("framework/tests/gp_reference/offset_2d_n80.targets.csv"),
    )
    .unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut found: Vec<(PathBuf, String)> = Vec::new();
    let mut mutants = 0;
    // Tracked the first time the shard class is drawn (two forest shards, ~5 s).
    let mut tracked: Option<Option<shards::Shards>> = None;
    let forest = String::from_utf8(seeds[1].1.clone()).unwrap();
    while Instant::now() < deadline {
        mutants += 1;
        let class = rng.random_range(0..100);
        if (75..85).contains(&class) {
            let sandbox = destinations::Sandbox::new(b"");
            let (text, args) = destinations::case(&forest, sandbox.root.path(), &mut rng);
            std::fs::write(sandbox.work().join("w.toml"), &text).unwrap();
            let before = sandbox.snapshot();
            let argv: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = cl1_in(&sandbox.work(), &argv, Duration::from_secs(60));
            *counts
                .entry(format!("out {} {}", args[0], o.label()))
                .or_default() += 1;
            let why = basic_violation(&args[0], &o)
                .or_else(|| destinations::violation(&before, &sandbox.snapshot(), &args));
            if let Some(why) = why {
                std::fs::create_dir_all(failures_dir()).unwrap();
                let path = failures_dir().join(format!("out_{seed}_{mutants}.toml"));
                std::fs::write(&path, format!("# {args:?}\n{text}")).unwrap();
                found.push((path, why));
            }
            continue;
        }
        if (85..90).contains(&class) {
            let Some(sh) = tracked.get_or_insert_with(shards::Shards::track) else {
                continue;
            };
            let mut partial = sh.partial.clone();
            for _ in 0..rng.random_range(1..3) {
                partial = mutate(&partial, &mut rng);
            }
            let (o, why) = sh.violation(&partial);
            *counts
                .entry(format!("shard merge {}", o.label()))
                .or_default() += 1;
            if let Some(why) = why {
                std::fs::create_dir_all(failures_dir()).unwrap();
                let path = failures_dir().join(format!("partial_{seed}_{mutants}.json"));
                sh.keep(&partial, &path);
                found.push((path, why));
            }
            continue;
        }
        if class < 75 {
            let (name, text, runnable) = &seeds[rng.random_range(0..seeds.len())];
            // One mutant in four is semantic (tests/fuzz/semantic.rs), alone so that what
            // `check` must say is known.
            let semantic = if rng.random_bool(0.25) {
                semantic::mutate(text, &mut rng)
            } else {
                None
            };
            let class = if semantic.is_some() { " semantic" } else { "" };
            let (bytes, expect) = match semantic {
                Some(m) => m,
                None => {
                    let mut bytes = text.clone();
                    for _ in 0..rng.random_range(1..4) {
                        bytes = mutate(&bytes, &mut rng);
                    }
                    (bytes, semantic::Expect::Anything)
                }
            };
            let name = format!("{name}{class}");
            // Runs are the slow part: one mutant in four that `check` accepts is also run.
            let run_too = *runnable && rng.random_bool(0.25);
            let dir = world_dir();
            std::fs::write(dir.path().join("w.toml"), &bytes).unwrap();
            let (check, run, verdict) = world_violation(dir.path(), "w.toml", run_too, &expect);
            *counts
                .entry(format!("{name} check {}", check.label()))
                .or_default() += 1;
            if let Some(run) = run {
                *counts
                    .entry(format!(
                        "{name} run {} after check {}",
                        run.label(),
                        check.label()
                    ))
                    .or_default() += 1;
            }
            if let Some(why) = verdict {
                let fails = |b: &[u8]| {
                    std::fs::write(dir.path().join("w.toml"), b).unwrap();
                    world_violation(dir.path(), "w.toml", run_too, &expect)
                        .2
                        .is_some()
                };
                // A semantic mutant is kept whole: dropping its one changed line would
                // "fail" its expectation trivially.
                let small = if expect == semantic::Expect::Anything {
                    shrink(&bytes, &fails)
                } else {
                    bytes.clone()
                };
                std::fs::create_dir_all(failures_dir()).unwrap();
                let stem = name.replace(' ', "_");
                let path = failures_dir().join(format!("{stem}_{seed}_{mutants}.toml"));
                std::fs::write(&path, &small).unwrap();
                found.push((path, why));
            }
        } else {
            let dir = tempfile::tempdir().unwrap();
            let (mut x, mut y) = (csv_x.clone(), csv_y.clone());
            let target = if rng.random_bool(0.5) { &mut x } else { &mut y };
            for _ in 0..rng.random_range(1..3) {
                *target = mutate(target, &mut rng);
            }
            std::fs::write(dir.path().join("X.csv"), &x).unwrap();
            std::fs::write(dir.path().join("Y.csv"), &y).unwrap();
            let fit = rng.random_bool(0.2);
            let o = cl1_in(
                dir.path(),
                &if fit {
                    [LEARN_ARGS, &["--fit", "--restarts", "1"]].concat()
                } else {
                    LEARN_ARGS.to_vec()
                },
                Duration::from_secs(60),
            );
            *counts
                .entry(format!("csv learn {}", o.label()))
                .or_default() += 1;
            if let Some(why) = basic_violation("learn", &o) {
                std::fs::create_dir_all(failures_dir()).unwrap();
                let stem = failures_dir().join(format!("csv_{seed}_{mutants}"));
                std::fs::write(stem.with_extension("inputs.csv"), &x).unwrap();
                std::fs::write(stem.with_extension("targets.csv"), &y).unwrap();
                found.push((stem, why));
            }
        }
    }
    eprintln!("fuzz: {mutants} mutants in {seconds} s (seed {seed})");
    for (k, v) in &counts {
        eprintln!("  {k:<28} {v}");
    }
    for (path, why) in &found {
        eprintln!("FOUND {}: {why}", path.display());
    }
    assert!(
        found.is_empty(),
        "{} failing inputs, shrunk into {}",
        found.len(),
        failures_dir().display()
    );
}

#[test]
fn regressions_stay_fixed() {
    let dir = common::repo_root().join("tests/fuzz/regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(
        !files.is_empty(),
        "the kept inputs are in {}",
        dir.display()
    );
    for file in files {
        let work = world_dir();
        std::fs::copy(&file, work.path().join("w.toml")).unwrap();
        // A kept semantic mutant states what `check` must say (`# fuzz-expect: …`).
        let expect = semantic::Expect::stated_in(&std::fs::read(&file).unwrap());
        if let (_, _, Some(why)) = world_violation(work.path(), "w.toml", true, &expect) {
            panic!("{}: {why}", file.display());
        }
    }
}

#[test]
fn the_mutators_find_what_they_mutate() {
    let text = b"a = 1.5e-3\nb = [1, -2, 3]\nname = \"x\"\nx2 = 4_000\n";
    let nums: Vec<&[u8]> = number_spans(text)
        .iter()
        .map(|&(a, b)| &text[a..b])
        .collect();
    assert_eq!(nums, [&b"1.5e-3"[..], b"1", b"-2", b"3", b"4_000"]);
    let strs: Vec<&[u8]> = string_spans(text)
        .iter()
        .map(|&(a, b)| &text[a..b])
        .collect();
    assert_eq!(strs, [&b"x"[..]]);
    let arrays: Vec<&[u8]> = array_spans(text)
        .iter()
        .map(|&(a, b)| &text[a..b])
        .collect();
    assert_eq!(arrays, [&b"[1, -2, 3]"[..]]);
    // The shrinker keeps exactly the lines the predicate needs.
    let small = shrink(b"a\nb\nkeep\nc", &|b: &[u8]| {
        b.windows(4).any(|w| w == b"keep")
    });
    assert_eq!(small, b"keep");
}
