//! Every file and directory of the repository that README.md cites exists (issue #21: the
//! README once cited documents that were not in the repository). A citation is any token of
//! the README — in prose, inline code, links or code blocks — that is a relative path whose
//! first component is a top-level entry of the repository (`docs/theory.md`, `worlds/`,
//! `framework/src/limits.rs`); placeholders (`plugins/NAME`) and the one example file of an
//! error message are named below. `§` references into docs/theory.md are checked by
//! framework/tests/theory_references.rs.

mod common;

use std::collections::BTreeSet;

use common::repo_root;

/// Paths the README writes that are not meant to exist, and why.
const NOT_FILES: [(&str, &str); 1] = [("worlds/bad.toml", "the file of the example error message")];

/// Whether `token` looks like a relative path (letters, digits, `_`, `.`, `-`, `*` in
/// components joined by `/`, with at least one `/`).
fn is_path(token: &str) -> bool {
    token.contains('/')
        && !token.starts_with('/')
        && token.split('/').all(|c| {
            c.chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "_.-*".contains(ch))
        })
}

/// A component written in capitals (`NAME`) is a placeholder for the reader's own name.
fn is_placeholder(path: &str) -> bool {
    path.split('/').any(|c| {
        c.len() > 1
            && c.chars()
                .all(|ch| ch.is_ascii_uppercase() || ch == '_' || ch == '-')
    })
}

#[test]
fn every_repository_path_the_readme_cites_exists() {
    let root = repo_root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let top: BTreeSet<String> = std::fs::read_dir(&root)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name != "target")
        .collect();
    let cited: BTreeSet<&str> = readme
        .split(|c: char| c.is_whitespace() || "`()[]<>\"',;:=|".contains(c))
        .map(|t| t.trim_end_matches('.'))
        .filter(|t| is_path(t))
        .filter(|t| t.split('/').next().is_some_and(|first| top.contains(first)))
        .collect();
    assert!(
        cited.contains("docs/theory.md") && cited.contains("docs/writing_plugins.md"),
        "the scan finds the README's documents: {cited:?}"
    );
    let missing: Vec<&str> = cited
        .iter()
        .copied()
        .filter(|p| !is_placeholder(p))
        .filter(|p| !NOT_FILES.iter().any(|(n, _)| n == p))
        .filter(|p| {
            let path = p.trim_end_matches('/');
            if path.contains('*') {
                // A glob: its directory exists.
                let dir = path.rsplit_once('/').map_or(".", |(d, _)| d);
                !root.join(dir).is_dir()
            } else {
                !root.join(path).exists()
            }
        })
        .collect();
    assert!(
        missing.is_empty(),
        "README.md cites paths that are not in the repository: {missing:?}"
    );
    // The exceptions are still cited (otherwise they should go).
    for (path, why) in NOT_FILES {
        assert!(cited.contains(path), "{path} ({why}) is no longer cited");
    }
}
