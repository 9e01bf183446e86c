//! Mapping between positions in a TOML document and dotted field paths, so that every
//! world-file error names its line, column and field.
//!
//! Paths look like `world.obstacles[2].radius`. The document is parsed once more with
//! `toml::de::DeTable`, which keeps the byte span of every key and value.

use std::ops::Range;

pub use crate::io::line_column;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// One step of a field path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Segment {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Vec<Segment> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            out.push(Segment::Key(key.to_string()));
        }
        for idx in rest.split('[').filter(|s| !s.is_empty()) {
            if let Ok(i) = idx.trim_end_matches(']').parse() {
                out.push(Segment::Index(i));
            }
        }
    }
    out
}

/// A spanned view of a world file.
pub struct Locator<'a> {
    src: &'a str,
    root: Option<Spanned<DeTable<'a>>>,
}

impl<'a> Locator<'a> {
    /// Parses `src` for spans (a document that does not parse has no spans).
    pub fn new(src: &'a str) -> Self {
        Self {
            src,
            root: DeTable::parse(src).ok(),
        }
    }

    /// The span of the value at `path`, or of its deepest existing ancestor.
    pub fn span_of(&self, path: &str) -> Option<Range<usize>> {
        let root = self.root.as_ref()?;
        let mut span = None;
        let mut table: Option<&DeTable<'_>> = Some(root.get_ref());
        let mut array: Option<&[Spanned<DeValue<'_>>]> = None;
        for seg in parse_path(path) {
            let value: &Spanned<DeValue<'_>> = match (&seg, table, array) {
                (Segment::Key(k), Some(t), _) => match t.get(k.as_str()) {
                    Some(v) => v,
                    None => break,
                },
                (Segment::Index(i), _, Some(a)) => match a.get(*i) {
                    Some(v) => v,
                    None => break,
                },
                _ => break,
            };
            span = Some(value.span());
            table = None;
            array = None;
            match value.get_ref() {
                DeValue::Table(t) => table = Some(t),
                DeValue::Array(a) => array = Some(a.as_ref()),
                _ => {}
            }
        }
        span
    }

    /// Line and column of the value at `path`.
    pub fn position_of(&self, path: &str) -> Option<(usize, usize)> {
        self.span_of(path).map(|s| line_column(self.src, s.start))
    }

    /// The dotted path of the innermost key or value whose span contains `offset`.
    ///
    /// A `[table]` header's value span covers only the header, not the keys below it, so
    /// the whole tree is searched and the smallest containing span wins.
    pub fn path_at(&self, offset: usize) -> Option<String> {
        type Best = Option<(usize, String)>;
        fn consider(span: Range<usize>, path: &str, offset: usize, best: &mut Best) {
            let covers = (span.start..span.end.max(span.start + 1)).contains(&offset);
            if covers && best.as_ref().is_none_or(|(len, _)| span.len() <= *len) {
                *best = Some((span.len(), path.to_string()));
            }
        }
        fn table(t: &DeTable<'_>, path: &str, offset: usize, best: &mut Best) {
            for (k, v) in t.iter() {
                let p = if path.is_empty() {
                    k.get_ref().to_string()
                } else {
                    format!("{path}.{}", k.get_ref())
                };
                consider(k.span(), &p, offset, best);
                value(v, &p, offset, best);
            }
        }
        fn value(v: &Spanned<DeValue<'_>>, path: &str, offset: usize, best: &mut Best) {
            consider(v.span(), path, offset, best);
            match v.get_ref() {
                DeValue::Table(t) => table(t, path, offset, best),
                DeValue::Array(a) => {
                    for (i, item) in a.iter().enumerate() {
                        value(item, &format!("{path}[{i}]"), offset, best);
                    }
                }
                _ => {}
            }
        }
        let mut best = None;
        table(self.root.as_ref()?.get_ref(), "", offset, &mut best);
        best.map(|(_, p)| p)
    }
}

/// An error at `field` of the world file `path`, with the line and column `locator` finds.
pub(super) fn error_at(
    path: &std::path::Path,
    locator: &Locator<'_>,
    field: &str,
    message: impl Into<String>,
) -> crate::error::Error {
    let pos = locator.position_of(field);
    super::SpecError {
        file: path.to_path_buf(),
        line: pos.map(|p| p.0),
        column: pos.map(|p| p.1),
        field: Some(field.to_string()),
        message: crate::input_error::one_line(&message.into()),
    }
    .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "name = \"x\"\n[world]\nstart = [0.0, 1.0]\nobstacles = [\n  { shape = \"circle\", radius = -1.0 },\n]\n";

    #[test]
    fn paths_resolve_to_lines_and_columns() {
        let loc = Locator::new(DOC);
        assert_eq!(loc.position_of("name"), Some((1, 8)));
        assert_eq!(loc.position_of("world.start"), Some((3, 9)));
        assert_eq!(loc.position_of("world.obstacles[0].radius"), Some((5, 32)));
        // A missing leaf falls back to its deepest ancestor.
        assert_eq!(loc.position_of("world.obstacles[0].center"), Some((5, 3)));
    }

    #[test]
    fn offsets_resolve_to_paths() {
        let loc = Locator::new(DOC);
        let offset = DOC.find("-1.0").unwrap();
        assert_eq!(
            loc.path_at(offset).as_deref(),
            Some("world.obstacles[0].radius")
        );
        assert_eq!(line_column(DOC, 0), (1, 1));
    }
}
