//! Issue #18: no function in the workspace's sources (`framework/src`, the CLI's `src`,
//! `systems/src`, `python/src` and every `plugins/*/src`) is longer than [`LIMIT`] lines (from its `fn` line
//! to its closing brace) unless a comment directly above it, among its doc comments and
//! attributes, gives the reason on a line containing `Long:`.
//!
//! The scan is a small lexer, not a pattern match: comments (line and nested block), string
//! literals (escaped, raw `r#"…"#`, byte) and character literals are skipped, so a brace or a
//! `fn` inside them is never counted; a lifetime `'a` is told from a character `'a'`. A
//! function is an `fn NAME` outside those; its body is the first `{` at bracket depth 0 after
//! the name (a `;` first: a declaration without a body), matched to its closing brace.

use std::path::{Path, PathBuf};

/// The longest a function may be without a written reason.
const LIMIT: usize = 80;

/// One function found: where it starts and how many lines it spans.
#[derive(Debug, Clone, PartialEq)]
struct Function {
    name: String,
    line: usize,
    lines: usize,
}

/// The source with every comment, string and character literal replaced by spaces (newlines
/// kept, so line numbers stay), ready for brace matching.
fn code_only(source: &str) -> String {
    let chars: Vec<char> = source.chars().collect();
    let mut out = String::with_capacity(source.len());
    let blank = |out: &mut String, c: char| out.push(if c == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
            }
        } else if let Some(hashes) = raw_string_start(&chars, i) {
            // r"…", r#"…"#, br#"…"#: up to the quote followed by as many hashes.
            let open = i + usize::from(chars[i] == 'b') + 1 + hashes;
            for &c in &chars[i..=open] {
                blank(&mut out, c);
            }
            i = open + 1;
            while i < chars.len() {
                let closes =
                    chars[i] == '"' && (1..=hashes).all(|k| chars.get(i + k) == Some(&'#'));
                if closes {
                    for _ in 0..=hashes {
                        out.push(' ');
                    }
                    i += hashes + 1;
                    break;
                }
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '"' {
            blank(&mut out, c);
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
                if i < chars.len() {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' {
            // A character literal: '\…' or one character followed by a quote; else a lifetime.
            let end = if next == Some('\\') {
                (i + 3..chars.len()).find(|&k| chars[k] == '\'')
            } else if chars.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(end) => {
                    for &c in &chars[i..=end] {
                        blank(&mut out, c);
                    }
                    i = end + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// The number of `#` of a raw string (`r"`, `r#"`, `br"`, …) starting at `i`, if one does.
fn raw_string_start(chars: &[char], i: usize) -> Option<usize> {
    let identifier = |c: char| c.is_alphanumeric() || c == '_';
    if i > 0 && identifier(chars[i - 1]) {
        return None;
    }
    let mut k = i;
    if chars.get(k) == Some(&'b') {
        k += 1;
    }
    if chars.get(k) != Some(&'r') {
        return None;
    }
    k += 1;
    let hashes = chars[k..].iter().take_while(|&&c| c == '#').count();
    (chars.get(k + hashes) == Some(&'"')).then_some(hashes)
}

/// Every function with a body in `source`.
fn functions(source: &str) -> Vec<Function> {
    let code: Vec<char> = code_only(source).chars().collect();
    let line_at = |i: usize| code[..i].iter().filter(|&&c| c == '\n').count() + 1;
    let identifier = |c: char| c.is_alphanumeric() || c == '_';
    let mut found = Vec::new();
    let mut i = 0;
    while i + 2 < code.len() {
        let keyword = code[i] == 'f'
            && code[i + 1] == 'n'
            && code[i + 2].is_whitespace()
            && (i == 0 || !identifier(code[i - 1]));
        if !keyword {
            i += 1;
            continue;
        }
        let mut k = i + 2;
        while k < code.len() && code[k].is_whitespace() {
            k += 1;
        }
        let name: String = code[k..].iter().take_while(|&&c| identifier(c)).collect();
        if name.is_empty() {
            i += 2;
            continue;
        }
        // The body: the first `{` outside (), [] and <> of the signature; `;` first: none.
        let mut depth = 0i32;
        let mut open = None;
        let mut j = k + name.len();
        while j < code.len() {
            match code[j] {
                '(' | '[' => depth += 1,
                ')' | ']' => depth -= 1,
                '{' if depth == 0 => {
                    open = Some(j);
                    break;
                }
                ';' if depth == 0 => break,
                _ => {}
            }
            j += 1;
        }
        let Some(open) = open else {
            i = j;
            continue;
        };
        let mut braces = 0i32;
        let mut close = open;
        for (offset, &c) in code[open..].iter().enumerate() {
            match c {
                '{' => braces += 1,
                '}' => braces -= 1,
                _ => {}
            }
            if braces == 0 {
                close = open + offset;
                break;
            }
        }
        let line = line_at(i);
        found.push(Function {
            name,
            line,
            lines: line_at(close) - line + 1,
        });
        // Nested functions are scanned too: continue inside the body.
        i = open + 1;
    }
    found
}

/// Whether the comments directly above line `line` (1-based), among doc comments,
/// attributes and plain comments, give a reason (`Long:`).
fn has_reason(source: &str, line: usize) -> bool {
    let lines: Vec<&str> = source.lines().collect();
    lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .take_while(|l| l.starts_with("//") || l.starts_with("#[") || l.starts_with("#!["))
        .any(|l| l.starts_with("//") && l.contains("Long:"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source directory") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source directories scanned: the framework's, the CLI's, the built-in systems', the
/// Python bindings' and each plugin's.
fn source_dirs(workspace: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = ["framework/src", "src", "systems/src", "python/src"]
        .iter()
        .map(|d| workspace.join(d))
        .collect();
    let mut plugins: Vec<PathBuf> = std::fs::read_dir(workspace.join("plugins"))
        .expect("readable plugins/")
        .map(|e| e.expect("a directory entry").path().join("src"))
        .filter(|src| src.is_dir())
        .collect();
    plugins.sort();
    dirs.extend(plugins);
    dirs
}

#[test]
fn no_function_in_the_workspace_is_long_without_a_reason() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("framework/ lies in the workspace");
    let mut files = Vec::new();
    for dir in source_dirs(workspace) {
        rust_files(&dir, &mut files);
    }
    files.sort();
    let mut long = Vec::new();
    let mut counted = 0;
    for file in &files {
        let source = std::fs::read_to_string(file).expect("readable source");
        for f in functions(&source) {
            counted += 1;
            if f.lines > LIMIT && !has_reason(&source, f.line) {
                let shown = file.strip_prefix(workspace).unwrap_or(file).display();
                long.push(format!("{shown}:{} {} ({} lines)", f.line, f.name, f.lines));
            }
        }
    }
    // The scan found the workspace's functions (it is not vacuous): the CLI's `main`, a
    // built-in system's and a plugin's files among them.
    assert!(counted > 1500, "only {counted} functions found");
    for part in [
        "src/main.rs",
        "systems/src/dubins_car.rs",
        "plugins/pendulum/src/lib.rs",
    ] {
        assert!(
            files.iter().any(|f| f.ends_with(part)),
            "{part} was not scanned"
        );
    }
    assert!(
        long.is_empty(),
        "functions longer than {LIMIT} lines without a `Long:` reason above them \
         (split them, or write why they stay whole):\n{}",
        long.join("\n")
    );
}

#[test]
fn the_scanner_skips_literals_and_comments_and_counts_whole_bodies() {
    let source = r####"
/// A doc comment with fn fake() { and a brace.
fn first(x: &str) -> char {
    let s = "fn in_a_string() { {";
    let r = r#"raw " fn raw() { "#;
    let c = '{';
    let e = '\'';
    /* block /* nested { */ fn in_comment() { */
    let _l: &'static str = s;
    c
}

// Long: kept whole so that it reads against its pseudo-code.
#[inline]
fn second<T: Fn(u8) -> [u8; 2]>(f: T) -> [u8; 2] where T: Copy {
    fn inner() {}
    f(0)
}

trait Declared {
    fn no_body(&self);
}
"####;
    let found = functions(source);
    let names: Vec<&str> = found.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["first", "second", "inner"]);
    assert_eq!((found[0].line, found[0].lines), (3, 9));
    assert_eq!((found[1].line, found[1].lines), (15, 4));
    assert_eq!(found[2].lines, 1);
    assert!(!has_reason(source, found[0].line));
    assert!(has_reason(source, found[1].line));
}
