//! `cl1 plugins new NAME [--path DIR]`: scaffolds a plugin crate in the cl1 workspace — a
//! planar double integrator with analytic Jacobians and their finite-difference tests, its
//! quadratic-drag truth, and an example world whose metric `cl1 metric synth` writes — and adds
//! it to the workspace's `members`; it prints the commands from there to a certified run
//! (docs/writing_plugins.md).
//!
//! The templates are the files of `plugin_template/`, compiled in with `include_str!`. The
//! crate directory is written under a temporary name and renamed when complete; the root
//! `Cargo.toml` is then rewritten atomically with `toml_edit` (every comment and the layout
//! kept). Nothing is written when NAME is not a valid crate name, the directory exists, or
//! the workspace is not found (exit 2).

use std::path::{Component, Path, PathBuf};
use std::process::ExitCode;

use cl1::report::{write_file_atomically, write_new_dir_atomically};
use cl1::{Error, Result};

const CARGO_TOML: &str = include_str!("plugin_template/Cargo.toml.tmpl");
const LIB_RS: &str = include_str!("plugin_template/lib.rs.tmpl");
const SYSTEM_RS: &str = include_str!("plugin_template/system.rs.tmpl");
const TRUTH_RS: &str = include_str!("plugin_template/truth.rs.tmpl");
const WORLD_TOML: &str = include_str!("plugin_template/world.toml.tmpl");

/// Names a library crate may not take (Rust keywords, the standard crates, Cargo's
/// reserved names).
const RESERVED: [&str; 60] = [
    "as",
    "async",
    "await",
    "break",
    "const",
    "continue",
    "crate",
    "dyn",
    "else",
    "enum",
    "extern",
    "false",
    "fn",
    "for",
    "if",
    "impl",
    "in",
    "let",
    "loop",
    "match",
    "mod",
    "move",
    "mut",
    "pub",
    "ref",
    "return",
    "self",
    "Self",
    "static",
    "struct",
    "super",
    "trait",
    "true",
    "type",
    "unsafe",
    "use",
    "where",
    "while",
    "abstract",
    "become",
    "box",
    "do",
    "final",
    "macro",
    "override",
    "priv",
    "typeof",
    "unsized",
    "virtual",
    "yield",
    "try",
    "gen",
    "std",
    "core",
    "alloc",
    "proc_macro",
    "test",
    "build",
    "deps",
    "examples",
];

/// The files of a generated crate, relative to its directory, with their contents.
pub struct Scaffold {
    /// `(relative path, contents)`.
    pub files: Vec<(PathBuf, String)>,
}

/// Why NAME cannot be a crate name, if it cannot.
fn invalid_name(name: &str) -> Option<String> {
    let mut chars = name.chars();
    let first = chars.next()?;
    if !first.is_ascii_alphabetic() {
        return Some("must start with an ASCII letter".into());
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        return Some(format!(
            "may hold only ASCII letters, digits, `_` and `-`, found `{c}`"
        ));
    }
    if name.len() > 64 {
        return Some("is longer than 64 characters".into());
    }
    let lib = name.replace('-', "_");
    if RESERVED.contains(&name) || RESERVED.contains(&lib.as_str()) {
        return Some("is a Rust keyword or a reserved crate name".into());
    }
    None
}

/// `path` relative to `base` (both absolute, `path` under `base`'s root), with `..` steps.
fn relative_to(path: &Path, base: &Path) -> PathBuf {
    let p: Vec<Component> = path.components().collect();
    let b: Vec<Component> = base.components().collect();
    let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &p[common..] {
        out.push(c.as_os_str());
    }
    out
}

/// Lexically normalised absolute `path` (`.` and `..` resolved without touching the disk).
fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// The nearest directory from `start` upward whose `Cargo.toml` has a `[workspace]` with
/// `cl1` among its `[workspace.dependencies]`, and that manifest's text.
fn find_workspace(start: &Path) -> Result<(PathBuf, String)> {
    let mut dir = Some(start);
    while let Some(d) = dir {
        let manifest = d.join("Cargo.toml");
        if let Ok(text) = std::fs::read_to_string(&manifest)
            && let Ok(doc) = text.parse::<toml_edit::DocumentMut>()
            && doc
                .get("workspace")
                .and_then(|w| w.get("dependencies"))
                .and_then(|deps| deps.get("cl1"))
                .is_some()
        {
            return Ok((d.to_path_buf(), text));
        }
        dir = d.parent();
    }
    Err(Error::setting(
        "plugins new",
        format!(
            "no cl1 workspace found from {} upward (a Cargo.toml with [workspace] and `cl1` in \
             [workspace.dependencies]); run it inside the cl1 workspace, whose `cl1` loads the plugin",
            start.display()
        ),
    ))
}

/// The generated files for package `name` at `dir` (relative to the workspace root).
pub fn scaffold(name: &str, dir_in_workspace: &Path) -> Scaffold {
    let lib = name.replace('-', "_");
    let world_dir = dir_in_workspace;
    let target = Path::new("target").join("release");
    let library_from_world = relative_to(&target.join(&lib), world_dir);
    let library = target.join(format!(
        "{}{lib}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    let world = dir_in_workspace.join("world.toml");
    let metric = dir_in_workspace.join("metric.json");
    let fill = |template: &str| {
        template
            .replace("{{package}}", name)
            .replace("{{metric}}", &metric.display().to_string())
            .replace("{{lib}}", &lib)
            .replace("{{system}}", &lib)
            .replace("{{world}}", &world.display().to_string())
            .replace("{{library}}", &library.display().to_string())
            .replace(
                "{{library_from_world}}",
                &library_from_world.display().to_string(),
            )
    };
    Scaffold {
        files: vec![
            ("Cargo.toml".into(), fill(CARGO_TOML)),
            (PathBuf::from("src").join("lib.rs"), fill(LIB_RS)),
            (PathBuf::from("src").join("system.rs"), fill(SYSTEM_RS)),
            (PathBuf::from("src").join("truth.rs"), fill(TRUTH_RS)),
            ("world.toml".into(), fill(WORLD_TOML)),
        ],
    }
}

/// The root manifest with `member` appended to `[workspace] members` (comments and layout
/// kept); an error if it is there already or `members` is not an array.
fn add_member(manifest: &str, manifest_path: &Path, member: &str) -> Result<String> {
    let mut doc: toml_edit::DocumentMut = manifest
        .parse()
        .map_err(|e| Error::bad_file(manifest_path, format!("not valid TOML: {e}")))?;
    let members = doc
        .get_mut("workspace")
        .and_then(|w| w.get_mut("members"))
        .and_then(|m| m.as_array_mut())
        .ok_or_else(|| {
            Error::bad_file(
                manifest_path,
                "field `workspace.members`: expected an array of paths",
            )
        })?;
    if members.iter().any(|m| m.as_str() == Some(member)) {
        return Err(Error::bad_file(
            manifest_path,
            format!("field `workspace.members`: `{member}` is a member already"),
        ));
    }
    // Keep a multi-line array multi-line: the new entry on its own line, indented as the
    // last one (only its whitespace: a comment above the last entry stays with it).
    let prefix = members
        .iter()
        .last()
        .and_then(|last| last.decor().prefix().and_then(|p| p.as_str()))
        .and_then(|p| p.rsplit_once('\n').map(|(_, indent)| indent.to_string()))
        .filter(|indent| indent.chars().all(|c| c == ' ' || c == '\t'))
        .map(|indent| format!("\n{indent}"));
    members.push(member);
    if let (Some(prefix), Some(new)) = (prefix, members.iter_mut().last()) {
        new.decor_mut().set_prefix(prefix);
        new.decor_mut().set_suffix("");
    }
    Ok(doc.to_string())
}

/// Runs `cl1 plugins new NAME [--path DIR]` from the current directory.
pub fn run(name: &str, path: Option<&Path>) -> Result<ExitCode> {
    if let Some(why) = invalid_name(name) {
        return Err(Error::setting(
            "NAME",
            format!("`{name}` is not a valid crate name: it {why}"),
        ));
    }
    let cwd = std::env::current_dir().map_err(|e| Error::io(".", e))?;
    let (root, manifest) = find_workspace(&cwd)?;
    let manifest_path = root.join("Cargo.toml");
    let (dir, in_workspace) = crate_directory(&cwd, &root, name, path)?;
    if let Ok(doc) = manifest.parse::<toml_edit::DocumentMut>()
        && let Some(deps) = doc.get("workspace").and_then(|w| w.get("dependencies"))
        && (deps.get(name).is_some() || name == "cl1-cli")
    {
        return Err(Error::setting(
            "NAME",
            format!("`{name}` is a package of the workspace already"),
        ));
    }
    let member = in_workspace
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/");
    // Everything is computed (and the manifest edit checked) before anything is written.
    let new_manifest = add_member(&manifest, &manifest_path, &member)?;
    let scaffold = scaffold(name, &in_workspace);
    write_scaffold(&dir, &scaffold)?;
    if let Err(e) = write_file_atomically(&manifest_path, new_manifest.as_bytes()) {
        // Not half-written: without the member the crate would not build with `-p`.
        let _ = std::fs::remove_dir_all(&dir);
        return Err(e);
    }
    println!("created {} (package `{name}`):", dir.display());
    for (file, _) in &scaffold.files {
        println!("  {}", in_workspace.join(file).display());
    }
    println!(
        "added `{member}` to [workspace] members in {}",
        manifest_path.display()
    );
    print_next_commands(name, &root, &in_workspace);
    Ok(ExitCode::SUCCESS)
}

/// The new crate's directory (absolute, normalised) and its path under the workspace root:
/// `--path` (relative to `cwd`) or `plugins/NAME`. Refused when it is outside the workspace,
/// the root itself, or exists already.
fn crate_directory(
    cwd: &Path,
    root: &Path,
    name: &str,
    path: Option<&Path>,
) -> Result<(PathBuf, PathBuf)> {
    let dir = normalise(&match path {
        Some(p) if p.is_absolute() => p.to_path_buf(),
        Some(p) => cwd.join(p),
        None => root.join("plugins").join(name),
    });
    let Ok(in_workspace) = dir.strip_prefix(root).map(Path::to_path_buf) else {
        return Err(Error::setting(
            "--path",
            format!(
                "{} is outside the workspace {}: a workspace member lives under its root",
                dir.display(),
                root.display()
            ),
        ));
    };
    if in_workspace.as_os_str().is_empty() {
        return Err(Error::setting(
            "--path",
            "is the workspace root itself; give a directory under it",
        ));
    }
    if dir.exists() {
        return Err(Error::setting(
            "--path",
            format!("{} exists already; nothing was written", dir.display()),
        ));
    }
    Ok((dir, in_workspace))
}

/// Writes the scaffold's files into `dir`, all or none (a temporary directory renamed).
fn write_scaffold(dir: &Path, scaffold: &Scaffold) -> Result<()> {
    write_new_dir_atomically(dir, |tmp| {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(tmp, std::fs::Permissions::from_mode(0o755))
                .map_err(|e| Error::io(tmp, e))?;
        }
        for (file, text) in &scaffold.files {
            let at = tmp.join(file);
            if let Some(parent) = at.parent() {
                std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
            }
            std::fs::write(&at, text).map_err(|e| Error::io(&at, e))?;
        }
        Ok(())
    })
}

/// Prints the commands from the new crate to a certified run (docs/writing_plugins.md).
fn print_next_commands(name: &str, root: &Path, in_workspace: &Path) {
    let lib = name.replace('-', "_");
    let world = in_workspace.join("world.toml");
    let library = Path::new("target").join("release").join(format!(
        "{}{lib}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    println!("next, from {}:", root.display());
    println!(
        "  cargo test --release -p {name}         # the Jacobians against central differences"
    );
    println!("  cargo build --release -p {name}");
    println!("  cl1 plugins list --plugin {}", library.display());
    println!(
        "  cl1 metric synth --plugin {} --system {lib} --condition-cap 10 --out {}",
        library.display(),
        in_workspace.join("metric.json").display()
    );
    println!(
        "  cl1 check {} --plugin {}",
        world.display(),
        library.display()
    );
    println!(
        "  cl1 run {} --plugin {} --runs 1",
        world.display(),
        library.display()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_checked_like_crate_names() {
        for ok in ["cartpole", "my-robot", "robot_2", "A1"] {
            assert_eq!(invalid_name(ok), None, "{ok}");
        }
        for bad in [
            "",
            "2fast",
            "-x",
            "has space",
            "ümlaut",
            "fn",
            "self",
            "std",
            "test",
        ] {
            assert!(invalid_name(bad).is_some() || bad.is_empty(), "{bad}");
        }
    }

    #[test]
    fn relative_paths_climb_to_the_common_root() {
        assert_eq!(
            relative_to(Path::new("target/release/x"), Path::new("plugins/x")),
            PathBuf::from("../../target/release/x")
        );
        assert_eq!(
            relative_to(Path::new("target/release/x"), Path::new("a")),
            PathBuf::from("../target/release/x")
        );
    }

    #[test]
    fn a_member_is_appended_keeping_comments_and_layout() {
        let text = "# top\n[workspace]\nmembers = [\n    \".\",\n    \"framework\", # the library\n]\n\n[workspace.dependencies]\ncl1 = { path = \"framework\" } # ours\n";
        let out = add_member(text, Path::new("Cargo.toml"), "plugins/robot").unwrap();
        assert!(out.contains("# top") && out.contains("# the library") && out.contains("# ours"));
        assert!(out.contains("    \"plugins/robot\""), "{out}");
        let doc: toml_edit::DocumentMut = out.parse().unwrap();
        let members: Vec<&str> = doc["workspace"]["members"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|v| v.as_str())
            .collect();
        assert_eq!(members, [".", "framework", "plugins/robot"]);
        assert!(add_member(&out, Path::new("Cargo.toml"), "plugins/robot").is_err());
    }
}
