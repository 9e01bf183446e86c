//! docs/world_files.md's planner tables against the code: every option of `AltroSettings`
//! and `BitStarSettings` has a row, and the row's default is the code's (issue #31.3: the
//! settings documented with their meaning and defaults, not only by a path to the source).

mod common;

use cl1::plan::{AltroSettings, BitStarSettings};
use common::repo_root;
use serde_json::Value;

/// The rows `| `key` | default | meaning |` of the table under `heading`.
fn table(doc: &str, heading: &str) -> Vec<(String, String)> {
    let start = doc
        .find(heading)
        .unwrap_or_else(|| panic!("no heading {heading}"));
    doc[start..]
        .lines()
        .skip(1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let key = cells.get(1)?.strip_prefix('`')?.strip_suffix('`')?;
            Some((key.to_string(), cells.get(2)?.to_string()))
        })
        .collect()
}

/// A default as the table writes it.
fn written(v: &Value) -> String {
    match v {
        Value::Array(items) => format!(
            "[{}]",
            items.iter().map(written).collect::<Vec<_>>().join(", ")
        ),
        Value::Number(n) => {
            let x = n.as_f64().unwrap();
            if x != 0.0 && x.abs() < 1e-3 {
                format!("{x:e}")
            } else {
                format!("{x}")
            }
        }
        other => other.to_string(),
    }
}

fn check(doc: &str, heading: &str, defaults: Value, skip: &[&str]) {
    let rows = table(doc, heading);
    let Value::Object(fields) = defaults else {
        panic!("settings are a table")
    };
    for (key, value) in &fields {
        if skip.contains(&key.as_str()) {
            assert!(
                rows.iter().any(|(k, _)| k == key),
                "{heading}: no row `{key}`"
            );
            continue;
        }
        let row = rows
            .iter()
            .find(|(k, _)| k == key)
            .unwrap_or_else(|| panic!("{heading}: no row for `{key}`"));
        assert_eq!(row.1, written(value), "{heading}: default of `{key}`");
    }
    for (key, _) in &rows {
        assert!(
            fields.contains_key(key),
            "{heading}: `{key}` is not an option"
        );
    }
}

#[test]
fn the_planner_tables_match_the_code() {
    let doc = std::fs::read_to_string(repo_root().join("docs/world_files.md")).unwrap();
    check(
        &doc,
        "## ALTRO: `solver = { … }`",
        serde_json::to_value(AltroSettings::default()).unwrap(),
        &[],
    );
    check(
        &doc,
        "## BIT*: `search = { … }`",
        serde_json::to_value(BitStarSettings::default()).unwrap(),
        &["steering"],
    );
}
