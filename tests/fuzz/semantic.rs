//! Semantic mutators of world files for `tests/fuzz.rs` (issue #28): changes that keep the
//! file well-formed TOML but break one rule that a byte or number mutator rarely reaches, each
//! with what `cl1 check` must then say.
//!
//! - the start or the goal moved onto an obstacle (a disc's or box's centre, a polygon's
//!   centroid, a wall's first point), where a projection has no direction;
//! - a value of the wrong type (a string, a date, an array, a table, a boolean) for a key of a
//!   table chosen by `type =` or `shape =`, whose refusal must name that key (and the
//!   obstacle's index);
//! - a wall of a drawn number of points, from one (refused) to beyond `[limits]
//!   max_obstacle_points` (refused naming the limit), through sizes that must be checked in
//!   time linear in the file.
//!
//! Each mutant keeps the properties of every mutant (no panic, one line, `check` and `run`
//! agree); [`Expect`] adds what `check` must refuse it with.

use rand::RngExt;
use rand::rngs::StdRng;

/// What `cl1 check` must do with a semantic mutant.
#[derive(Debug, Clone, PartialEq)]
pub enum Expect {
    /// Nothing beyond the common properties.
    Anything,
    /// Refuse it (exit 2) with a message containing this.
    Refusal(String),
}

impl Expect {
    /// Why `check`'s exit status and stderr break the expectation, if they do.
    pub fn violation(&self, code: Option<i32>, stderr: &str) -> Option<String> {
        match self {
            Expect::Anything => None,
            Expect::Refusal(needle) if code == Some(2) && stderr.contains(needle.as_str()) => None,
            Expect::Refusal(needle) => Some(format!(
                "check should refuse naming `{needle}`, gave {code:?}: {}",
                stderr.trim()
            )),
        }
    }

    /// The expectation a kept regression input states in a `# fuzz-expect: NEEDLE` line.
    pub fn stated_in(text: &[u8]) -> Expect {
        String::from_utf8_lossy(text)
            .lines()
            .find_map(|l| l.strip_prefix("# fuzz-expect: "))
            .map_or(Expect::Anything, |n| Expect::Refusal(n.trim().to_string()))
    }
}

/// The line of `text` that starts (after indentation) with `key = `, as (start, end) bytes.
fn line_of(text: &str, key: &str) -> Option<(usize, usize)> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if line.trim_start().starts_with(&format!("{key} = ")) {
            return Some((offset, offset + line.trim_end_matches('\n').len()));
        }
        offset += line.len();
    }
    None
}

/// The numbers of the first `[a, b, …]` after byte `from`, with its span.
fn first_array(text: &str, from: usize) -> Option<(usize, usize, Vec<String>)> {
    let open = from + text[from..].find('[')?;
    let close = open + text[open..].find(']')?;
    let items = text[open + 1..close]
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    Some((open, close + 1, items))
}

/// The obstacles written one per line as inline tables: (line start, line end, text).
fn obstacle_lines(text: &str) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim_start();
        if t.starts_with("{ shape = ") {
            out.push((
                offset,
                offset + line.trim_end_matches('\n').len(),
                line.to_string(),
            ));
        }
        offset += line.len();
    }
    out
}

/// A point inside the obstacle written on `line`.
fn inside(line: &str) -> Option<(f64, f64)> {
    let nums = |key: &str| -> Option<Vec<f64>> {
        let at = line.find(&format!("{key} = "))?;
        let (_, _, items) = first_array(line, at)?;
        items.iter().map(|s| s.parse().ok()).collect()
    };
    if let Some(c) = nums("center") {
        return (c.len() == 2).then(|| (c[0], c[1]));
    }
    let key = if line.contains("vertices = ") {
        "vertices"
    } else {
        "points"
    };
    // Just inside the outer bracket of `key = [[x, y], …]`.
    let at = line.find(&format!("{key} = ["))? + key.len() + 4;
    let mut points = Vec::new();
    let mut from = at;
    while let Some((_, end, items)) = first_array(line, from) {
        if items.len() != 2 || line[from..].trim_start().starts_with(']') {
            break;
        }
        let p: Option<Vec<f64>> = items.iter().map(|s| s.parse().ok()).collect();
        points.push(p?);
        from = end;
        if !line[from..].trim_start().starts_with(',') {
            break;
        }
    }
    match key {
        // A convex polygon holds its centroid; a wall, its own points.
        "vertices" if points.len() >= 3 => {
            let k = points.len() as f64;
            Some((
                points.iter().map(|p| p[0]).sum::<f64>() / k,
                points.iter().map(|p| p[1]).sum::<f64>() / k,
            ))
        }
        _ => points.first().map(|p| (p[0], p[1])),
    }
}

fn splice(text: &str, (a, b): (usize, usize), with: &str) -> String {
    format!("{}{with}{}", &text[..a], &text[b..])
}

/// The start's or the goal's position moved inside an obstacle.
fn into_an_obstacle(text: &str, rng: &mut StdRng) -> Option<(String, Expect)> {
    let obstacles = obstacle_lines(text);
    if obstacles.is_empty() {
        return None;
    }
    let (x, y) = inside(&obstacles[rng.random_range(0..obstacles.len())].2)?;
    let (field, key, from) = if rng.random_bool(0.5) {
        ("world.start", "start", line_of(text, "start")?.0)
    } else {
        let goal = line_of(text, "goal")?.0;
        let at = goal + text[goal..].find("position")?;
        ("world.goal.position", "position", at)
    };
    let _ = key;
    let (a, b, items) = first_array(text, from)?;
    let mut items = items;
    if items.len() < 2 {
        return None;
    }
    items[0] = format!("{x:?}");
    items[1] = format!("{y:?}");
    let text = splice(text, (a, b), &format!("[{}]", items.join(", ")));
    Some((text, Expect::Refusal(format!("field `{field}`"))))
}

const WRONG_TYPES: &[&str] = &[
    "\"8\"",
    "1979-05-27T07:32:00Z",
    "[1, 2]",
    "{ a = 1 }",
    "true",
];

/// The tables chosen by `type =` written as `[header]` sections, and their keys.
const TAGGED_SECTIONS: &[(&str, &str)] = &[
    ("[system]", "system"),
    ("[truth]", "truth"),
    ("[planner]", "planner"),
];

/// A key of a tagged table (a `[system]`, `[truth]` or `[planner]` section, or an obstacle)
/// given a value of the wrong type: the refusal must name it.
fn tagged_type_error(text: &str, rng: &mut StdRng) -> Option<(String, Expect)> {
    let wrong = WRONG_TYPES[rng.random_range(0..WRONG_TYPES.len())];
    let obstacles = obstacle_lines(text);
    if rng.random_bool(0.5) && !obstacles.is_empty() {
        let i = rng.random_range(0..obstacles.len());
        let (start, _, line) = &obstacles[i];
        let keys: Vec<(usize, &str)> = [
            "center",
            "radius",
            "half_extents",
            "angle",
            "vertices",
            "points",
            "thickness",
        ]
        .iter()
        .filter_map(|k| line.find(&format!(" {k} = ")).map(|at| (at + 1, *k)))
        .collect();
        if keys.is_empty() {
            return None;
        }
        let (at, key) = keys[rng.random_range(0..keys.len())];
        // A pair is a valid centre or half extent: give those a string instead.
        let wrong = if wrong == "[1, 2]" && matches!(key, "center" | "half_extents") {
            "\"8\""
        } else {
            wrong
        };
        let value_start = at + key.len() + 3;
        let rest = &line[value_start..];
        // The value ends at the comma or brace that closes it (arrays nest).
        let mut depth = 0i32;
        let mut end = rest.len();
        for (k, c) in rest.char_indices() {
            match c {
                '[' => depth += 1,
                ']' => depth -= 1,
                ',' | '}' if depth == 0 => {
                    end = k;
                    break;
                }
                _ => {}
            }
        }
        let span = (
            start + value_start,
            start + value_start + rest[..end].trim_end().len(),
        );
        return Some((
            splice(text, span, wrong),
            Expect::Refusal(format!("field `world.obstacles[{i}].{key}")),
        ));
    }
    let sections: Vec<(usize, &str)> = TAGGED_SECTIONS
        .iter()
        .filter_map(|(h, name)| {
            text.lines()
                .position(|l| l.trim_end() == *h || l.starts_with(&format!("{h} ")))
                .map(|k| (k, *name))
        })
        .collect();
    if sections.is_empty() {
        return None;
    }
    let (header, name) = sections[rng.random_range(0..sections.len())];
    let lines: Vec<&str> = text.lines().collect();
    // The section's own `key = value` lines, up to the next header.
    let keys: Vec<usize> = (header + 1..lines.len())
        .take_while(|&k| !lines[k].starts_with('['))
        .filter(|&k| {
            let l = lines[k];
            !l.starts_with('#')
                && !l.starts_with(' ')
                && l.contains(" = ")
                && !l.starts_with("type = ")
        })
        .collect();
    if keys.is_empty() {
        return None;
    }
    let k = keys[rng.random_range(0..keys.len())];
    let (key, value) = lines[k].split_once(" = ")?;
    let key = key.trim().to_string();
    // serde reads a struct from an array of its fields in order: `[1, 2]` is a valid table.
    let wrong = if wrong == "[1, 2]" && value.trim_start().starts_with('{') {
        "\"8\""
    } else {
        wrong
    };
    let mut out: Vec<String> = lines.iter().map(|l| (*l).to_string()).collect();
    out[k] = format!("{key} = {wrong}");
    Some((
        out.join("\n") + "\n",
        Expect::Refusal(format!("field `{name}.{key}")),
    ))
}

/// A wall of a drawn number of points added in the world's upper-left corner: one point is
/// refused, beyond the default `[limits] max_obstacle_points` (10⁵) the limit is named, and
/// every size is checked in time linear in the file.
fn wall_of_points(text: &str, rng: &mut StdRng) -> Option<(String, Expect)> {
    let bounds = line_of(text, "bounds")?;
    let line = &text[bounds.0..bounds.1];
    let (_, end, min) = first_array(line, line.find("min")?)?;
    let (_, _, max) = first_array(line, end)?;
    let num = |s: &String| s.parse::<f64>().ok();
    let (x0, y1) = (num(&min[0])?, num(&max[1])?);
    let (x1, y0) = (num(&max[0])?, num(&min[1])?);
    let k: usize = [1, 2, 3, 50, 1000, 20_000, 100_001][rng.random_range(0..7)];
    // A zigzag in a cell a tenth of the world across at its upper-left corner.
    let (w, h) = ((x1 - x0) / 10.0, (y1 - y0) / 10.0);
    let points: Vec<String> = (0..k)
        .map(|i| {
            let x = x0 + w * (0.2 + 0.6 * (i % 2) as f64);
            let y = y1 - h * (0.2 + 0.6 * i as f64 / k as f64);
            format!("[{x:.6}, {y:.6}]")
        })
        .collect();
    let wall = format!(
        "  {{ shape = \"wall\", points = [{}], thickness = {:.4} }},\n",
        points.join(", "),
        w.min(h) * 0.05
    );
    let at = text.find("obstacles = [\n")? + "obstacles = [\n".len();
    let mutated = format!("{}{wall}{}", &text[..at], &text[at..]);
    let expect = match k {
        1 => Expect::Refusal("field `world.obstacles[0].points".into()),
        k if k > 100_000 => Expect::Refusal("max_obstacle_points".into()),
        _ => Expect::Anything,
    };
    Some((mutated, expect))
}

/// One semantic mutation of the world `text`, with what `check` must say; `None` when the
/// text has nothing the drawn mutator can change.
pub fn mutate(text: &[u8], rng: &mut StdRng) -> Option<(Vec<u8>, Expect)> {
    let text = std::str::from_utf8(text).ok()?;
    let (out, expect) = match rng.random_range(0..3) {
        0 => into_an_obstacle(text, rng)?,
        1 => tagged_type_error(text, rng)?,
        _ => wall_of_points(text, rng)?,
    };
    Some((out.into_bytes(), expect))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_semantic_mutators_change_what_they_say() {
        let text = "[system]\ntype = \"dubins_car\"\nv_max = 3.0\n\n[world]\nbounds = { min = [-2.0, -3.0], max = [8.0, 3.0] }\nstart = [0.0, 0.0, 0.0, 1.5]\ngoal = { position = [6.0, 0.0], radius = 0.3 }\nobstacles = [\n  { shape = \"circle\", center = [3.0, 0.5], radius = 0.5 },\n]\n";
        let mut rng = StdRng::seed_from_u64(3);
        let (moved, expect) = into_an_obstacle(text, &mut rng).unwrap();
        assert!(
            moved.contains("start = [3.0, 0.5, 0.0, 1.5]")
                || moved.contains("position = [3.0, 0.5]"),
            "{moved}"
        );
        assert!(matches!(expect, Expect::Refusal(_)));
        assert_eq!(
            inside("  { shape = \"wall\", points = [[1.0, 2.0], [3.0, 4.0]], thickness = 0.1 },"),
            Some((1.0, 2.0))
        );
        assert_eq!(
            inside("  { shape = \"polygon\", vertices = [[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]] },"),
            Some((1.0, 1.0))
        );
        for seed in 0..20 {
            let mut rng = StdRng::seed_from_u64(seed);
            let (typed, Expect::Refusal(needle)) = tagged_type_error(text, &mut rng).unwrap()
            else {
                panic!("a type error is refused");
            };
            assert!(
                needle == "field `system.v_max" || needle.starts_with("field `world.obstacles[0]."),
                "{needle}"
            );
            assert!(
                WRONG_TYPES
                    .iter()
                    .any(|w| typed.contains(&format!("= {w}"))),
                "{typed}"
            );
        }
        let mut rng = StdRng::seed_from_u64(1);
        let (walled, _) = wall_of_points(text, &mut rng).unwrap();
        assert!(walled.contains("shape = \"wall\""), "{walled}");
    }
}
