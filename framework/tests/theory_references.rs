//! Every `theory.md §N.M` reference in the repository names a section of `docs/theory.md`,
//! and nothing cites the design note that used to live outside the repository.
//!
//! A line's references are every `§` number after its first mention of `theory.md` (so
//! "theory.md §2.1, §2.3" checks both, and the end of a range "§3.1–3.5" too), except a `§`
//! right after another document's name (`seed §3`). In `docs/theory.md` itself every `§` is
//! an internal reference. `tools/theory_refs.py` runs the same check from the shell and
//! rewrites old references with `--fix`. Standard library only.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// The old note's name, spelled in two pieces so that this file does not mention it.
fn old_name() -> String {
    ["math", ".md"].concat()
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The section numbers of `## N ` and `### N.M ` headings.
fn headings(theory: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    for line in theory.lines() {
        let rest = if let Some(r) = line.strip_prefix("### ") {
            r
        } else if let Some(r) = line.strip_prefix("## ") {
            r
        } else {
            continue;
        };
        let number: String = rest
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.')
            .collect();
        let number = number.trim_end_matches('.');
        if !number.is_empty() && rest[number.len()..].starts_with(' ') {
            found.insert(number.to_string());
        }
    }
    found
}

/// A section number `12`, `4.6` or `3.1.2` at the start of `s`, with its length in bytes.
fn section_number(s: &str) -> Option<(String, usize)> {
    let b = s.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut end = digits(0);
    if end == 0 {
        return None;
    }
    while end + 1 < b.len() && b[end] == b'.' && b[end + 1].is_ascii_digit() {
        end = digits(end + 1);
    }
    Some((s[..end].to_string(), end))
}

/// Every section number cited by `§` in `text` from byte `from` on, with range ends
/// (`§3.1–3.5` gives 3.1 and 3.5). `skip_after_other_doc` drops a `§` right after another
/// document's name or the seed paper.
fn section_refs(text: &str, from: usize, skip_after_other_doc: bool) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = from;
    while let Some(pos) = text[i..].find('§') {
        let at = i + pos;
        let after = at + '§'.len_utf8();
        i = after;
        if skip_after_other_doc {
            let lo = text[..at]
                .char_indices()
                .rev()
                .nth(13)
                .map_or(0, |(k, _)| k)
                .max(from);
            let before = text[lo..at].trim_end();
            let other_doc = before.ends_with(".md") && !before.ends_with("theory.md");
            if before.contains("seed") || other_doc {
                continue;
            }
        }
        let Some((number, len)) = section_number(&text[after..]) else {
            continue;
        };
        out.push(number);
        // A range: `–` or `-`, optional spaces, then a number.
        let rest = &text[after + len..];
        let trimmed = rest.trim_start();
        let dash = trimmed
            .strip_prefix('–')
            .or_else(|| trimmed.strip_prefix('-'));
        if let Some(tail) = dash
            && let Some((end, _)) = section_number(tail.trim_start())
        {
            out.push(end);
        }
    }
    out
}

/// The references of one line of a file other than `docs/theory.md`.
fn line_refs(line: &str) -> Vec<String> {
    match line.find("theory.md") {
        Some(start) => section_refs(line, start, true),
        None => Vec::new(),
    }
}

/// The problems in one file's text: cited sections that are not headings, and mentions of
/// the old note.
fn problems(name: &str, text: &str, have: &BTreeSet<String>, is_theory: bool) -> Vec<String> {
    let old = old_name();
    let mut bad = Vec::new();
    for (no, line) in text.lines().enumerate() {
        if line.contains(&old) {
            bad.push(format!("{name}:{}: mentions {old}", no + 1));
        }
        let refs = if is_theory {
            section_refs(line, 0, false)
        } else {
            line_refs(line)
        };
        for s in refs {
            if !have.contains(&s) {
                bad.push(format!(
                    "{name}:{}: §{s} is not a heading of docs/theory.md",
                    no + 1
                ));
            }
        }
    }
    bad
}

fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            // `/out/` is the default output directory (git-ignored), not the repository's.
            let default_outputs = name == "out" && dir.join("Cargo.lock").exists();
            if name != ".git" && name != "target" && !default_outputs {
                text_files(&path, out);
            }
        } else if kind.is_file() {
            out.push(path);
        }
    }
}

fn theory_headings() -> BTreeSet<String> {
    let theory = fs::read_to_string(repo_root().join("docs/theory.md")).unwrap();
    headings(&theory)
}

#[test]
fn every_theory_reference_names_a_section() {
    let root = repo_root();
    let have = theory_headings();
    assert!(
        have.contains("1") && have.contains("4.6"),
        "headings: {have:?}"
    );
    let mut files = Vec::new();
    text_files(&root, &mut files);
    files.sort();
    let mut bad = Vec::new();
    let mut checked = 0;
    for path in &files {
        let Ok(bytes) = fs::read(path) else { continue };
        if bytes.contains(&0) {
            continue; // binary
        }
        let text = String::from_utf8_lossy(&bytes);
        let rel = path.strip_prefix(&root).unwrap_or(path);
        let is_theory = rel == Path::new("docs/theory.md");
        checked += text.matches("theory.md").count();
        bad.extend(problems(
            &rel.display().to_string(),
            &text,
            &have,
            is_theory,
        ));
    }
    assert!(checked > 100, "only {checked} mentions of theory.md found");
    assert!(
        bad.is_empty(),
        "{} bad references:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn the_check_can_fail() {
    let have = theory_headings();
    // Built at run time, so that this file's own text cites no missing section.
    let doc = "theory.md";
    let bogus = problems("x.rs", &format!("// see {doc} §99.9"), &have, false);
    assert_eq!(bogus.len(), 1, "{bogus:?}");
    assert!(bogus[0].contains("§99.9"));
    let continued = problems("x.rs", &format!("({doc} §4.6, §{}.1)", 77), &have, false);
    assert_eq!(continued.len(), 1, "{continued:?}");
    let range = problems("x.rs", &format!("{doc} §3.1–3.{}", 99), &have, false);
    assert_eq!(range.len(), 1, "{range:?}");
    let old = problems("x.rs", &format!("see {}", old_name()), &have, false);
    assert_eq!(old.len(), 1, "{old:?}");
    assert!(problems("x.rs", "theory.md §4.6, §5 and §6.3", &have, false).is_empty());
    assert!(problems("x.rs", "(seed §99; theory.md §4.7)", &have, false).is_empty());
    assert!(problems("x.rs", "theory.md §4.7; seed §99", &have, false).is_empty());
}

#[test]
fn section_numbers_parse() {
    assert_eq!(line_refs("theory.md §4.6–4.7."), ["4.6", "4.7"]);
    assert_eq!(line_refs("(theory.md §2.1, §2.3)"), ["2.1", "2.3"]);
    assert_eq!(line_refs("theory.md §9 (\"Planner\")"), ["9"]);
    assert_eq!(line_refs("§5 before theory.md §6"), ["6"]);
    assert_eq!(line_refs("theory.md §3.4-3.5 [DER]"), ["3.4", "3.5"]);
    assert!(line_refs("no reference §4").is_empty());
    let h = headings("## 1 A\n### 1.2 B\n## Notes\n### 10.3 C\n");
    assert_eq!(h.into_iter().collect::<Vec<_>>(), ["1", "1.2", "10.3"]);
}
