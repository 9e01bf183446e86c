//! Issue #20: a world file is data, so the plugin libraries it names are opened only when
//! trusted: pinned with a matching `sha256`, named on the command line (`--plugin PATH`), or
//! trusted all at once (`--trust-world-plugins`).
//!
//! The proof that a library was not opened is the marker fixture (`plugins/fixture_marker`):
//! its ELF initialiser writes the file named by `CL1_MARKER_OPENED` as soon as the dynamic
//! loader opens it, and its registration the file named by `CL1_MARKER_REGISTERED`. Every
//! test that asserts a marker is absent also shows, in the same test, the marker appearing
//! once the library is trusted, so the absence means something. In-process, the library
//! must not be mapped either (`/proc/self/maps`); that test runs in a child process of its
//! own, so no other test of this binary can have loaded the library.

mod plugin_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use cl1::Error;
use cl1::plugin::trust::PluginTrust;
use cl1::spec::{Experiment, WorldCheck};

/// Where the marker fixture leaves its files.
struct Markers {
    opened: PathBuf,
    registered: PathBuf,
}

impl Markers {
    fn in_dir(dir: &Path) -> Self {
        Self {
            opened: dir.join("opened"),
            registered: dir.join("registered"),
        }
    }

    fn none(&self) -> bool {
        !self.opened.exists() && !self.registered.exists()
    }

    fn both(&self) -> bool {
        self.opened.exists() && self.registered.exists()
    }
}

/// Runs `cl1 ARGS` with the marker variables set.
fn cl1(args: &[&str], markers: &Markers) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(args)
        .env("CL1_MARKER_OPENED", &markers.opened)
        .env("CL1_MARKER_REGISTERED", &markers.registered)
        .current_dir(plugin_support::repo_root())
        .output()
        .expect("the cl1 binary runs")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn sha256(path: &Path) -> String {
    cl1::io::sha256_hex(&std::fs::read(path).unwrap())
}

/// Adds `sha256 = PIN` to the marker's entry.
fn pin_marker(text: String, pin: &str) -> String {
    let marker = format!(
        "path = {:?}\n",
        plugin_support::marker().display().to_string()
    );
    assert!(text.contains(&marker));
    text.replacen(&marker, &format!("{marker}sha256 = \"{pin}\"\n"), 1)
}

#[test]
fn an_unpinned_world_is_refused_with_exit_2_before_any_of_its_libraries_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let markers = Markers::in_dir(dir.path());
    // The marker (plugins[2]) is pinned and so trusted; pendulum and matern are not. Every
    // entry is decided before any library is opened, so not even the trusted one opens.
    let world = plugin_support::marker_world(dir.path(), |t| {
        pin_marker(t, &sha256(&plugin_support::marker()))
    });
    let w = world.to_str().unwrap();
    let out_dir = dir.path().join("out");
    let out = out_dir.to_str().unwrap();
    let figure = dir.path().join("world.svg");
    for args in [
        vec!["run", w, "--out", out, "--quiet"],
        vec!["plan", w, "--out", out],
        vec!["certify", w, "--out", out],
        vec!["render", w, "--out", figure.to_str().unwrap()],
    ] {
        let o = cl1(&args, &markers);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        let pendulum = plugin_support::pendulum().canonicalize().unwrap();
        for part in [
            format!("{w}:15:1: plugins[0] `pendulum` ({})", pendulum.display()),
            "is not trusted, so it was not opened".to_string(),
            format!("pin it with `cl1 plugins pin {w} --write`"),
            format!("--plugin {} or --trust-world-plugins", pendulum.display()),
            "also not trusted: plugins[1] `matern`".to_string(),
        ] {
            assert!(err.contains(&part), "{args:?}: `{part}` in {err}");
        }
        assert!(
            !err.contains("plugins[2]"),
            "the pinned one is trusted: {err}"
        );
        assert!(
            markers.none(),
            "{args:?} opened a library of a refused world"
        );
        assert!(!out_dir.exists() && !figure.exists(), "nothing written");
    }
    // The markers work: trusting the other two, the same world opens the marker.
    let o = cl1(&["check", w, "--trust-world-plugins"], &markers);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(markers.both());
}

#[test]
fn check_validates_the_rest_of_an_untrusted_world_and_opens_none_of_it() {
    let dir = tempfile::tempdir().unwrap();
    let markers = Markers::in_dir(dir.path());
    let world = plugin_support::marker_world(dir.path(), |t| t);
    let w = world.to_str().unwrap();
    let o = cl1(&["check", w], &markers);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let (text, err) = (stdout(&o), stderr(&o));
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!("error: {w}:15:1: plugins[0] `pendulum`")),
        "{err}"
    );
    assert!(
        err.contains("also not trusted: plugins[1] `matern`, plugins[2] `marker`"),
        "{err}"
    );
    // Each library: path, size, hash and the declaration read from the file.
    let marker = plugin_support::marker().canonicalize().unwrap();
    let size = std::fs::metadata(&marker).unwrap().len();
    assert!(
        text.contains(&format!(
            "`marker`: {}, {size} bytes, sha256 {}: NOT TRUSTED, not opened",
            marker.display(),
            sha256(&marker)
        )),
        "{text}"
    );
    assert!(
        text.contains(&format!(
            "declares plugin cl1_fixture_marker, ABI {},",
            cl1::plugin::ABI_VERSION
        )),
        "{text}"
    );
    for line in [
        "system                    `inverted_pendulum` of the plugin `pendulum`",
        "truth                     `pendulum_friction` of the plugin `pendulum`",
        "learning.kernel           `matern52` of the plugin `matern`",
        "controller.l1.filter      `marker_first_order` of the plugin `marker`",
        "world.start               against the system's",
        "experiment.initial_error  its state names",
    ] {
        assert!(text.contains(line), "`{line}` in {text}");
    }
    assert!(markers.none(), "check opened an untrusted library");

    // What does not need the libraries is validated: an error anywhere else is reported
    // as for a trusted world, even in sections validated after the (stand-in) system.
    for (from, to, field) in [
        (
            "plant_step = 0.0005",
            "plant_step = -0.0005",
            "simulation.plant_step",
        ),
        ("runs = 10", "runs = 0", "experiment.runs"),
        ("start = [0.4, 0.0]", "start = [0.4, nan]", "world.start"),
        ("radius = 0.05 }", "radius = -0.05 }", "world.goal.radius"),
        ("a_s = 10.0", "a_s = -10.0", "controller.l1.a_s"),
        ("noise_std = 0.01", "noise_std = 0.0", "learning.noise_std"),
        ("inputs", "inputs", "learning.inputs"),
    ] {
        let bad = plugin_support::marker_world(dir.path(), |t| {
            if from == "inputs" {
                // Three state indices for a two-state start.
                t.replacen(
                    "batches = [0, 25, 100]",
                    "inputs = [0, 1, 2]\nbatches = [0, 25, 100]",
                    1,
                )
            } else {
                assert!(t.contains(from), "{from}");
                t.replacen(from, to, 1)
            }
        });
        let o = cl1(&["check", bad.to_str().unwrap()], &markers);
        assert_eq!(o.status.code(), Some(2), "{to}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(&format!("field `{field}`")), "{to}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(markers.none(), "{to}: a library was opened");
    }

    // Trusted, the same world validates completely, opening the libraries (the markers work).
    let world = plugin_support::marker_world(dir.path(), |t| t);
    let o = cl1(
        &["check", world.to_str().unwrap(), "--trust-world-plugins"],
        &markers,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("ok: "), "{}", stdout(&o));
    assert!(markers.both());
}

#[test]
fn a_wrong_pin_is_refused_whatever_else_is_trusted() {
    let dir = tempfile::tempdir().unwrap();
    let markers = Markers::in_dir(dir.path());
    let wrong = "0".repeat(64);
    let world = plugin_support::marker_world(dir.path(), |t| pin_marker(t, &wrong));
    let w = world.to_str().unwrap();
    for args in [
        vec!["check", w, "--trust-world-plugins"],
        vec!["run", w, "--trust-world-plugins", "--quiet"],
    ] {
        let o = cl1(&args, &markers);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("field `plugins[2].sha256`"), "{err}");
        assert!(
            err.contains(&format!(
                "sha256 mismatch: the world file pins {wrong}, the file has {}",
                sha256(&plugin_support::marker())
            )),
            "{err}"
        );
        assert!(markers.none(), "{args:?} opened a library with a wrong pin");
    }
    let world = plugin_support::marker_world(dir.path(), |t| pin_marker(t, "abc"));
    let o = cl1(&["check", world.to_str().unwrap()], &markers);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("is not 64 hexadecimal digits"),
        "{}",
        stderr(&o)
    );
    // With the right pin, the library is opened without any other trust in it.
    let world = plugin_support::marker_world(dir.path(), |t| {
        pin_marker(t, &sha256(&plugin_support::marker()).to_uppercase())
    });
    let o = cl1(
        &[
            "check",
            world.to_str().unwrap(),
            "--plugin",
            plugin_support::pendulum().to_str().unwrap(),
            "--plugin",
            plugin_support::matern().to_str().unwrap(),
        ],
        &markers,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(markers.both());
}

#[test]
fn a_library_named_with_plugin_is_trusted_and_no_other() {
    let dir = tempfile::tempdir().unwrap();
    let markers = Markers::in_dir(dir.path());
    let world = plugin_support::marker_world(dir.path(), |t| t);
    let w = world.to_str().unwrap();
    // matern named another way: without prefix and extension, through `.`.
    let matern = plugin_support::matern();
    let matern_other = matern.parent().unwrap().join(".").join("cl1_matern");
    let pendulum = plugin_support::pendulum();
    let named = [
        "--plugin",
        pendulum.to_str().unwrap(),
        "--plugin",
        matern_other.to_str().unwrap(),
    ];
    for command in ["check", "run"] {
        let mut args = vec![command, w];
        args.extend_from_slice(&named);
        if command == "run" {
            args.push("--quiet");
        }
        let o = cl1(&args, &markers);
        assert_eq!(o.status.code(), Some(2), "{command}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains(&format!("{w}:23:1: plugins[2] `marker`")),
            "{command}: only the marker is untrusted: {err}"
        );
        assert!(!err.contains("also not trusted"), "{err}");
        assert!(markers.none(), "{command}: the marker was opened");
    }
    // Naming the marker too trusts it (and opens it).
    let marker = plugin_support::marker();
    let mut args = vec!["check", w];
    args.extend_from_slice(&named);
    args.extend_from_slice(&["--plugin", marker.to_str().unwrap()]);
    let o = cl1(&args, &markers);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(markers.both());
}

#[test]
fn pin_write_round_trips_the_world_file_outside_the_hash_lines_and_its_pins_are_accepted() {
    let shipped =
        std::fs::read_to_string(plugin_support::repo_root().join("worlds/pendulum_upright.toml"))
            .unwrap();
    assert!(
        !shipped
            .lines()
            .any(|l| l.trim_start().starts_with("sha256")),
        "the shipped world pins no build output"
    );
    let dir = tempfile::tempdir().unwrap();
    let markers = Markers::in_dir(dir.path());
    let stale = "f".repeat(64);
    // matern carries a stale pin (with a comment after it), the others none.
    let world = plugin_support::marker_world(dir.path(), |t| {
        let matern = format!(
            "path = {:?}\n",
            plugin_support::matern().display().to_string()
        );
        t.replacen(
            &matern,
            &format!("{matern}sha256 = \"{stale}\"   # old build\n"),
            1,
        )
    });
    let w = world.to_str().unwrap();
    let original = std::fs::read_to_string(&world).unwrap();

    let o = cl1(&["plugins", "pin", w], &markers);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    for (k, (lib, name)) in [
        (plugin_support::pendulum(), "cl1_pendulum"),
        (plugin_support::matern(), "cl1_matern"),
        (plugin_support::marker(), "cl1_fixture_marker"),
    ]
    .iter()
    .enumerate()
    {
        let lib = lib.canonicalize().unwrap();
        let size = std::fs::metadata(&lib).unwrap().len();
        for part in [
            format!("plugins[{k}] `"),
            format!("library      {} ({size} bytes)", lib.display()),
            format!(
                "declaration  plugin {name}, ABI {}, cl1 ",
                cl1::plugin::ABI_VERSION
            ),
            format!("sha256 = \"{}\"", sha256(&lib)),
        ] {
            assert!(text.contains(&part), "`{part}` in {text}");
        }
    }
    assert!(text.contains("matches this cl1"), "{text}");
    assert!(
        text.contains(&format!("replaces the pin {stale}")),
        "{text}"
    );
    assert!(text.contains("3 pin(s) not written"), "{text}");
    assert_eq!(
        std::fs::read_to_string(&world).unwrap(),
        original,
        "written without --write"
    );
    // The declaration was read from the file: the marker's code never ran.
    assert!(markers.none(), "pinning opened a library");

    let o = cl1(&["plugins", "pin", w, "--write"], &markers);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains(&format!("pinned 3 of 3 in {w}")),
        "{}",
        stdout(&o)
    );
    assert!(markers.none(), "pinning opened a library");
    let pinned = std::fs::read_to_string(&world).unwrap();
    let is_pin = |l: &&str| l.starts_with("sha256 = ");
    let outside = |s: &str| {
        s.split_inclusive('\n')
            .filter(|l| !is_pin(l))
            .collect::<String>()
    };
    assert_eq!(
        outside(&pinned),
        outside(&original),
        "only the hash lines change"
    );
    let pins: Vec<&str> = pinned.split_inclusive('\n').filter(is_pin).collect();
    assert_eq!(
        pins,
        [
            format!("sha256 = \"{}\"\n", sha256(&plugin_support::pendulum())),
            format!(
                "sha256 = \"{}\"   # old build\n",
                sha256(&plugin_support::matern())
            ),
            format!("sha256 = \"{}\"\n", sha256(&plugin_support::marker())),
        ]
    );
    // The stale pin was rewritten on its own line; each new one follows its entry's path.
    let line_of = |s: &str, what: &str| s.lines().position(|l| l.contains(what));
    assert_eq!(
        line_of(&original, &stale).map(|l| l + 1),
        line_of(&pinned, &sha256(&plugin_support::matern())),
        "one line (the pendulum's pin) was added above it"
    );
    // Pinned, the world is trusted without any flag, and pinning again changes nothing.
    let o = cl1(&["check", w], &markers);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(markers.both());
    let o = cl1(&["plugins", "pin", w, "--write"], &markers);
    assert!(
        stdout(&o).contains("every library is pinned already"),
        "{}",
        stdout(&o)
    );
    assert_eq!(std::fs::read_to_string(&world).unwrap(), pinned);
}

/// The libraries mapped into this process (`/proc/self/maps`) whose path mentions `name`.
#[cfg(target_os = "linux")]
fn mapped(name: &str) -> Vec<String> {
    std::fs::read_to_string("/proc/self/maps")
        .unwrap()
        .lines()
        .filter(|l| l.contains(name))
        .map(str::to_string)
        .collect()
}

/// Runs in a child process of its own (this test binary, this test only, with the marker
/// variables set), so that no other test can have loaded the library into the process.
#[cfg(target_os = "linux")]
#[test]
fn an_untrusted_library_is_not_mapped_into_the_process() {
    const CHILD: &str = "CL1_TRUST_TEST_WORLD";
    let Some(world) = std::env::var_os(CHILD).map(PathBuf::from) else {
        let dir = tempfile::tempdir().unwrap();
        let markers = Markers::in_dir(dir.path());
        let world = plugin_support::marker_world(dir.path(), |t| t);
        let out = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "an_untrusted_library_is_not_mapped_into_the_process",
            ])
            .args(["--nocapture", "--test-threads=1"])
            .env(CHILD, &world)
            .env("CL1_MARKER_OPENED", &markers.opened)
            .env("CL1_MARKER_REGISTERED", &markers.registered)
            .output()
            .unwrap();
        let all = format!("{}{}", stdout(&out), stderr(&out));
        assert!(out.status.success(), "{all}");
        assert!(all.contains("1 passed"), "the child ran the test: {all}");
        assert!(
            markers.both(),
            "the child's control step opened the library"
        );
        return;
    };
    let markers = Markers {
        opened: std::env::var_os("CL1_MARKER_OPENED").unwrap().into(),
        registered: std::env::var_os("CL1_MARKER_REGISTERED").unwrap().into(),
    };
    let libraries = ["libcl1_pendulum", "libcl1_matern", "libcl1_fixture_marker"];
    let none_mapped = || libraries.iter().all(|l| mapped(l).is_empty());
    assert!(none_mapped(), "mapped before the test");

    // Loading (run, plan, certify) refuses the file before opening anything.
    match Experiment::load(&world) {
        Err(Error::Untrusted(e)) => {
            assert_eq!(e.entries.len(), 3, "{e}");
            assert_eq!(e.line, Some(15));
        }
        other => panic!("expected the untrusted-plugin refusal, got {other:?}"),
    }
    assert!(none_mapped(), "a refused library was mapped");
    assert!(markers.none(), "a refused library ran");

    // Checking validates without them and opens none.
    match Experiment::inspect(&world, &PluginTrust::pinned_only()).unwrap() {
        WorldCheck::Partial(p) => {
            assert_eq!(p.refusal.entries.len(), 3);
            assert!(
                p.unvalidated
                    .iter()
                    .any(|u| u.field == "controller.l1.filter")
            );
        }
        WorldCheck::Complete(_) => panic!("an untrusted world validated completely"),
    }
    assert!(none_mapped(), "check mapped an untrusted library");
    assert!(markers.none(), "check ran an untrusted library");

    // Control: trusting the world's libraries maps the marker (from its sealed copy) and
    // runs it.
    let trust = PluginTrust::every_world_plugin();
    Experiment::load_trusting(&world, &trust).unwrap();
    let maps = mapped("libcl1_fixture_marker.so");
    assert!(!maps.is_empty(), "the trusted library is mapped");
    assert!(
        maps.iter()
            .all(|l| l.contains("/memfd:cl1-plugin:libcl1_fixture_marker.so")),
        "mapped from the sealed copy of the hashed bytes: {maps:?}"
    );
    assert!(markers.both());
}

#[cfg(target_os = "linux")]
#[test]
fn the_declaration_read_from_the_file_is_the_one_the_loader_reads() {
    use cl1::plugin::library_file::LibraryFile;
    use cl1::plugin::{ABI_VERSION, PluginFailure};
    for path in [plugin_support::pendulum(), plugin_support::matern()] {
        let file = LibraryFile::read(&path.canonicalize().unwrap()).unwrap();
        let declared = file.declaration.clone().unwrap();
        assert!(
            file.incompatibility().is_none(),
            "{:?}",
            file.incompatibility()
        );
        let info = cl1::plugin::load(&path).unwrap().info().clone();
        assert_eq!(
            (
                declared.name.as_str(),
                declared.abi_version,
                declared.framework_version.as_str(),
                declared.rustc_version.as_str(),
                declared.dependency_versions.as_deref(),
                file.sha256.as_str(),
                file.path.as_path(),
            ),
            (
                info.name.as_str(),
                info.abi_version,
                info.framework_version.as_str(),
                info.rustc_version.as_str(),
                Some(info.dependency_versions.as_str()),
                info.sha256.as_str(),
                info.path.as_path(),
            )
        );
        assert_eq!(file.size, std::fs::metadata(&path).unwrap().len());
    }
    // The wrong-ABI fixture is seen to be incompatible from its bytes alone.
    let file = LibraryFile::read(&plugin_support::wrong_abi()).unwrap();
    assert_eq!(
        file.incompatibility(),
        Some(PluginFailure::AbiMismatch {
            plugin: ABI_VERSION + 1000,
            host: ABI_VERSION
        })
    );
    assert!(
        file.declaration_line()
            .to_string()
            .contains("would be refused by this cl1: plugin ABI version"),
        "{}",
        file.declaration_line()
    );
    // So is the wrong-nalgebra fixture, naming the crate and both versions.
    let file = LibraryFile::read(&plugin_support::wrong_deps()).unwrap();
    assert_eq!(
        file.incompatibility(),
        Some(PluginFailure::DependencyMismatch {
            dependency: "nalgebra".into(),
            plugin: "0.34.1".into(),
            host: "0.35.0".into(),
        })
    );
    let line = file.declaration_line().to_string();
    assert!(
        line.contains("nalgebra 0.34.1") && line.contains("host uses nalgebra 0.35.0"),
        "{line}"
    );
}
