//! Locating a serde error inside a table chosen by `type =` (typetag: `[system]`, `[truth]`,
//! `[planner]`, `learning.kernel`, `controller.l1.filter`) or `shape =` (an obstacle).
//!
//! Such a table is read into a buffer before its variant is known and then deserialised from
//! the buffer, which has no positions: serde's error carries the span of the whole table (or
//! of the whole `obstacles` array), not of the key. The key is found here by deserialising the
//! table alone, again, as its own type: the obstacle is the first one whose deserialisation
//! fails; inside a table, the key is the first whose removal changes the table's message (serde stops at the first bad entry, so removing any other key leaves the message
//! as it was); inside an array, the element is found by bisection on its prefixes (the message
//! stays the same exactly when the prefix still holds the bad element). Only the error path
//! pays for this, in time linear in the table's size (times the logarithm of an array's).

use serde::de::DeserializeOwned;
use toml::Value;

use super::components::{FilterSpec, KernelSpec, PlannerSpec, SystemSpec, UncertaintySpec};
use super::locate::Locator;
use crate::world::Shape;

/// Tables with more keys than this are not searched key by key.
const MAX_KEYS: usize = 1000;
/// How deep the search descends into nested tables and arrays.
const MAX_DEPTH: usize = 16;

/// serde's message without toml's `in `key`` context lines (which the buffered table's inner
/// error carries relative to the table), on one line.
pub(super) fn normalize(message: &str) -> String {
    let flat = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !is_context(l))
        .collect::<Vec<_>>()
        .join(" ");
    // toml hands a date to serde as a table with one private key: given where a table is
    // expected, serde calls that key unknown.
    match flat.strip_prefix(DATETIME_AS_FIELD) {
        Some(rest) => format!(
            "invalid type: date-time, expected a table{}",
            rest.split_once(", expected")
                .map_or(String::new(), |(_, e)| format!(" with{e}"))
        ),
        None => flat,
    }
}

/// How serde refuses a date given for a table (the key toml hands it a date under).
const DATETIME_AS_FIELD: &str = "unknown field `$__toml_private_datetime`";

/// Whether `line` is toml's `in `a.b`` context line.
fn is_context(line: &str) -> bool {
    line.starts_with("in `") && line.ends_with('`')
}

/// The keys of toml's `in `a.b`` context line, if the message has one.
pub(super) fn context_keys(message: &str) -> Option<&str> {
    message
        .lines()
        .map(str::trim)
        .filter_map(|l| l.strip_prefix("in `")?.strip_suffix('`'))
        .next_back()
}

/// What deserialising a table as its type says: its error message (normalised), or `None`.
type Trial<'a> = dyn Fn(Value) -> Option<String> + 'a;

fn trial<T: DeserializeOwned>(v: Value) -> Option<String> {
    T::deserialize(v).err().map(|e| normalize(e.message()))
}

/// Whether serde's `message` is about one entry of a table, which removing that entry changes:
/// a value of the wrong type, an invalid value or length, an unknown field or variant, a
/// component's own refusal. A missing field is about the table itself (removing another
/// required key changes the message too, to that key's absence).
fn about_an_entry(message: &str) -> bool {
    !message.starts_with("missing field")
}

/// The deserialiser of the tagged table at `path`, and the tag key to leave alone.
fn tagged(path: &str) -> Option<(&'static Trial<'static>, &'static str)> {
    let t: (&'static Trial<'static>, &'static str) = match path {
        "system" => (&trial::<Box<dyn SystemSpec>>, "type"),
        "truth" => (&trial::<Box<dyn UncertaintySpec>>, "type"),
        "planner" => (&trial::<Box<dyn PlannerSpec>>, "type"),
        "learning.kernel" => (&trial::<Box<dyn KernelSpec>>, "type"),
        "controller.l1.filter" => (&trial::<Box<dyn FilterSpec>>, "type"),
        _ => return None,
    };
    Some(t)
}

/// The value at a dotted path (`a.b`, `a[2]`) of the document.
fn at<'v>(root: &'v Value, path: &str) -> Option<&'v Value> {
    let mut v = root;
    for part in path.split('.') {
        let (key, rest) = part.split_once('[').map_or((part, ""), |(k, r)| (k, r));
        if !key.is_empty() {
            v = v.get(key)?;
        }
        for idx in rest.split('[').filter(|s| !s.is_empty()) {
            v = v.get(idx.trim_end_matches(']').parse::<usize>().ok()?)?;
        }
    }
    Some(v)
}

/// The path, below the tagged table or obstacle at `field`, of the entry serde's `message`
/// is about; `None` when `field` is not such a table or the entry is not found.
pub(super) fn relocate(
    src: &str,
    locator: &Locator<'_>,
    field: &str,
    message: &str,
) -> Option<String> {
    // The obstacle list, or one obstacle (a span inside it already names its key).
    let is_obstacles = field == "world.obstacles"
        || field
            .strip_prefix("world.obstacles[")
            .is_some_and(|rest| rest.ends_with(']') && !rest.contains('.'));
    if !is_obstacles && tagged(field).is_none() {
        return None;
    }
    let root = Value::Table(toml::from_str::<toml::Table>(src).ok()?);
    let original = normalize(message);
    let (path, value, fails, tag): (String, &Value, &Trial<'_>, &str) = if is_obstacles {
        let list = at(&root, "world.obstacles")?.as_array()?;
        let refused = |i: &usize| {
            list.get(*i)
                .is_some_and(|o| trial::<Shape>(o.clone()).is_some())
        };
        // The obstacle the span names, if it is refused (the span of `[[world.obstacles]]`
        // tables starts at the first), else the first refused: serde stops there.
        let index = match field
            .strip_prefix("world.obstacles[")
            .and_then(|rest| rest.split(']').next()?.parse::<usize>().ok())
            .filter(refused)
        {
            Some(i) => i,
            None => (0..list.len()).find(refused)?,
        };
        (
            format!("world.obstacles[{index}]"),
            list.get(index)?,
            &trial::<Shape>,
            "shape",
        )
    } else {
        let (fails, tag) = tagged(field)?;
        (field.to_string(), at(&root, field)?, fails, tag)
    };
    if !about_an_entry(&original) {
        return Some(path);
    }
    // The table alone, as a value, is refused in the same place but not always in the same
    // words (a date is a string there, a map in the document): compare with its own message.
    let reference = fails(value.clone())?;
    let suffix = descend(locator, &path, value, fails, &reference, Some(tag), 0);
    Some(format!("{path}{suffix}"))
}

/// The path below `value` (at `path`) of the entry that `fails` blames for `original`.
fn descend(
    locator: &Locator<'_>,
    path: &str,
    value: &Value,
    fails: &Trial<'_>,
    original: &str,
    tag: Option<&str>,
    depth: usize,
) -> String {
    if depth >= MAX_DEPTH {
        return String::new();
    }
    let same = |v: Value| fails(v).as_deref() == Some(original);
    match value {
        Value::Table(t) if t.len() <= MAX_KEYS => {
            // In document order: the first entry serde met is the one it refused.
            let mut keys: Vec<&String> = t.keys().filter(|k| Some(k.as_str()) != tag).collect();
            keys.sort_by_key(|k| {
                locator
                    .span_of(&format!("{path}.{k}"))
                    .map_or(usize::MAX, |s| s.start)
            });
            for k in keys {
                let mut without = t.clone();
                without.remove(k.as_str());
                if same(Value::Table(without)) {
                    continue;
                }
                let Some(sub) = t.get(k.as_str()) else {
                    continue;
                };
                let inner = |s: Value| {
                    let mut with = t.clone();
                    with.insert(k.clone(), s);
                    fails(Value::Table(with))
                };
                let here = format!("{path}.{k}");
                let deeper = descend(locator, &here, sub, &inner, original, None, depth + 1);
                return format!(".{k}{deeper}");
            }
            String::new()
        }
        Value::Array(a) if !a.is_empty() => {
            let prefix = |m: usize| same(Value::Array(a[..m].to_vec()));
            if prefix(0) || !prefix(a.len()) {
                return String::new();
            }
            // The smallest prefix that still fails as the whole does ends at the bad element.
            let (mut lo, mut hi) = (0, a.len());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if prefix(mid) { hi = mid } else { lo = mid }
            }
            let j = hi - 1;
            let inner = |s: Value| {
                let mut with = a.clone();
                with[j] = s;
                fails(Value::Array(with))
            };
            let here = format!("{path}[{j}]");
            let deeper = descend(locator, &here, &a[j], &inner, original, None, depth + 1);
            format!("[{j}]{deeper}")
        }
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "[planner]\ntype = \"altro\"\nhorizon = \"8\"\ntime_step = 0.08\n\n[world]\nobstacles = [\n  { shape = \"circle\", center = [0.0, 0.0], radius = 1.0 },\n  { shape = \"wall\", points = [[0.0, 1.0], [1.0, \"x\"]], thickness = 0.1 },\n  { shape = \"circle\", center = [0.0, 0.0] },\n]\n";

    #[test]
    fn the_refused_key_of_a_tagged_table_is_found() {
        let loc = Locator::new(DOC);
        let at = |field: &str, message: &str| relocate(DOC, &loc, field, message);
        let typed = "invalid type: string \"8\", expected f64";
        assert_eq!(at("planner", typed).as_deref(), Some("planner.horizon"));
        assert_eq!(
            at(
                "world.obstacles",
                "invalid type: string \"x\", expected f64"
            )
            .as_deref(),
            Some("world.obstacles[1].points[1][1]")
        );
        // A missing field is about the obstacle, not one of its keys.
        assert_eq!(
            at("world.obstacles[2]", "missing field `radius`").as_deref(),
            Some("world.obstacles[2]")
        );
        // A plain table has positions of its own; a key inside an obstacle already names it.
        assert_eq!(at("world", typed), None);
        assert_eq!(at("world.obstacles[1].points", typed), None);
    }

    #[test]
    fn toml_context_lines_are_folded() {
        let m = "invalid type: string \"3\", expected f64\nin `v_max`\n";
        assert_eq!(normalize(m), "invalid type: string \"3\", expected f64");
        assert_eq!(context_keys(m), Some("v_max"));
        assert_eq!(context_keys("no context"), None);
        assert_eq!(
            normalize("unknown field `$__toml_private_datetime`, expected one of `a`, `b`"),
            "invalid type: date-time, expected a table with one of `a`, `b`"
        );
    }
}
