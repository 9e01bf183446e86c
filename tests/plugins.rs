//! Runtime plugins: the registrar and factories without loading anything, real cdylibs of the
//! workspace loaded at run time, and the refusals (wrong ABI, panicking registration, hash
//! mismatch, missing file) as typed errors and exit status 2.

mod common;
mod plugin_support;

use std::sync::{Arc, Mutex};

use cl1::plugin::{
    self, ABI_VERSION, ComponentKind, LoadedPlugin, LogLevel, PluginComponent, PluginFailure,
    PluginSet, Registrar,
};
use cl1::{ControlAffineSystem, Error};
use common::cl1;
use nalgebra::{DMatrix, DVector};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn component(plugin: &str, name: &str, params: serde_json::Value) -> PluginComponent {
    PluginComponent {
        plugin: plugin.into(),
        name: name.into(),
        params,
    }
}

/// A registration function of this test crate: one system factory that panics.
fn register_test_factories(r: &mut Registrar) {
    r.system("panics", |_| panic!("factory panics on purpose"));
    r.filter("first_order_copy", |params| {
        let p: serde_json::Value = plugin::parse_params(params)?;
        let bandwidth = p["bandwidth"]
            .as_f64()
            .ok_or_else(|| Error::setting("bandwidth", "expected a number"))?;
        Ok(Box::new(cl1::FirstOrderLowPass::new(bandwidth)?))
    });
}

#[test]
fn registrar_and_factories_work_without_loading_anything() {
    // The example crate linked statically ("static first"): same register function as its cdylib.
    let pendulum = LoadedPlugin::linked("cl1_pendulum", cl1_pendulum::register).unwrap();
    let provides = pendulum.registrar().provides();
    assert_eq!(
        provides,
        vec![
            (ComponentKind::System, "inverted_pendulum"),
            (ComponentKind::Uncertainty, "pendulum_friction")
        ]
    );
    let local = LoadedPlugin::linked("local", register_test_factories).unwrap();
    let mut set = PluginSet::new();
    assert!(set.insert("pendulum", pendulum.clone()));
    assert!(set.insert("local", local));
    assert!(!set.insert("pendulum", pendulum), "a name binds once");

    let sys = component(
        "pendulum",
        "inverted_pendulum",
        serde_json::json!({ "mass": 2.0 }),
    )
    .build_system(&set)
    .unwrap();
    assert_eq!(
        (sys.name(), sys.state_dim(), sys.input_dim()),
        ("inverted_pendulum", 2, 1)
    );
    let mut b = DMatrix::zeros(2, 1);
    sys.b(&DVector::zeros(2), &mut b);
    assert!((b[(1, 0)] - 0.5).abs() < 1e-12, "1/(m l²) with m = 2: {b}");
    let h = component("pendulum", "pendulum_friction", serde_json::json!({}))
        .build_uncertainty(&set, sys.as_ref())
        .unwrap();
    let mut hx = DVector::zeros(1);
    h.h(&DVector::from_column_slice(&[0.0, 2.0]), &mut hx);
    assert!(
        (hx[0] + 1.0).abs() < 1e-12,
        "default friction 0.5 at ω = 2: {hx}"
    );
    let filter = component(
        "local",
        "first_order_copy",
        serde_json::json!({ "bandwidth": 15.0 }),
    )
    .build_filter(&set)
    .unwrap();
    assert_eq!(filter.bandwidth(), 15.0);

    // A bad parameter names its key under `params`; an unknown key too.
    let e = component(
        "pendulum",
        "inverted_pendulum",
        serde_json::json!({ "mass": -1.0 }),
    )
    .build_system(&set)
    .unwrap_err();
    assert!(
        matches!(&e, Error::InvalidSetting { name, .. } if name == "params.mass"),
        "{e}"
    );
    let e = component(
        "pendulum",
        "inverted_pendulum",
        serde_json::json!({ "mas": 1.0 }),
    )
    .build_system(&set)
    .unwrap_err();
    assert!(
        matches!(&e, Error::InvalidSetting { name, .. } if name == "params.mas"),
        "{e}"
    );
    // An unknown factory lists what the library has; an unknown plugin lists the declared ones.
    let e = component("pendulum", "cart_pole", serde_json::json!({}))
        .build_system(&set)
        .unwrap_err();
    assert!(
        matches!(&e, Error::InvalidSetting { name, reason } if name == "name" && reason.contains("inverted_pendulum")),
        "{e}"
    );
    let e = component("nope", "x", serde_json::json!({}))
        .build_system(&set)
        .unwrap_err();
    assert!(e.to_string().contains("declared: pendulum, local"), "{e}");
    // The uncertainty refuses another system, at `name`.
    let car = cl1_systems::DubinsCar::new(cl1_systems::DubinsCarParams::default()).unwrap();
    let e = component("pendulum", "pendulum_friction", serde_json::json!({}))
        .build_uncertainty(&set, &car)
        .unwrap_err();
    assert!(
        matches!(&e, Error::InvalidSetting { name, .. } if name == "name"),
        "{e}"
    );

    // A panicking factory is an error, caught inside the factory wrapper; the process goes on.
    let e = component("local", "panics", serde_json::json!({}))
        .build_system(&set)
        .unwrap_err();
    assert!(
        matches!(&e, Error::Plugin { failure: PluginFailure::FactoryPanicked { message, .. }, .. } if message.contains("on purpose")),
        "{e}"
    );
    assert!(e.is_bad_input());

    // A panicking registration, and a name registered twice, fail the whole plugin.
    let e = LoadedPlugin::linked("bad", |_| panic!("registration panics")).unwrap_err();
    assert!(
        e.to_string().contains("panicked: registration panics"),
        "{e}"
    );
    let e = LoadedPlugin::linked("twice", |r| {
        cl1_pendulum::register(r);
        cl1_pendulum::register(r);
    })
    .unwrap_err();
    assert!(e.to_string().contains("registered twice"), "{e}");
}

static LOGGED: Mutex<Vec<String>> = Mutex::new(Vec::new());

fn capture(level: LogLevel, plugin: &str, message: &str) {
    LOGGED
        .lock()
        .unwrap()
        .push(format!("{} {plugin}: {message}", level.as_str()));
}

#[test]
fn a_real_cdylib_is_loaded_checked_and_builds_working_components() {
    let path = plugin_support::pendulum();
    let started = std::time::Instant::now();
    let lib = plugin::load(&path).unwrap();
    let first_load = started.elapsed();
    let info = lib.info();
    assert_eq!(info.name, "cl1_pendulum");
    assert_eq!(info.abi_version, ABI_VERSION);
    // The version and the fingerprint of the sources it was built from.
    assert!(
        info.framework_version
            .starts_with(concat!(env!("CARGO_PKG_VERSION"), "+src.")),
        "{}",
        info.framework_version
    );
    assert_eq!(
        info.framework_version.len(),
        env!("CARGO_PKG_VERSION").len() + "+src.".len() + 16
    );
    assert!(
        info.rustc_version.starts_with("rustc "),
        "{}",
        info.rustc_version
    );
    assert_eq!(
        info.sha256,
        cl1::io::sha256_hex(&std::fs::read(&path).unwrap())
    );
    eprintln!(
        "loaded {} in {:.1} ms (hash + dlopen + checks + registration: {:.1} ms)",
        path.display(),
        first_load.as_secs_f64() * 1e3,
        info.load_time.as_secs_f64() * 1e3
    );
    // Loading again (the extension left out) returns the same library: opened once.
    let again = plugin::load(&path.with_file_name("cl1_pendulum")).unwrap();
    assert!(Arc::ptr_eq(&lib, &again));
    assert!(
        plugin::loaded_plugins()
            .iter()
            .any(|p| Arc::ptr_eq(p, &lib))
    );

    // The loaded system agrees with the same crate linked statically.
    plugin::set_log_sink(Some(capture));
    let loaded = lib
        .registrar()
        .build_system("inverted_pendulum", r#"{"length": 0.8}"#)
        .unwrap();
    plugin::set_log_sink(None);
    let linked = cl1_pendulum::InvertedPendulum::new(cl1_pendulum::InvertedPendulumParams {
        length: 0.8,
        ..Default::default()
    })
    .unwrap();
    let x = DVector::from_column_slice(&[0.3, -0.7]);
    let (mut a, mut b) = (DVector::zeros(2), DVector::zeros(2));
    loaded.f(&x, &mut a);
    linked.f(&x, &mut b);
    assert_eq!(a, b);
    let (mut ja, mut jb) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
    loaded.df_dx(&x, &mut ja);
    linked.df_dx(&x, &mut jb);
    assert_eq!(ja, jb);
    // The plugin logged through the host's sink.
    let logged = LOGGED.lock().unwrap().clone();
    assert!(
        logged
            .iter()
            .any(|l| l.starts_with("debug ") && l.contains("l = 0.8")),
        "{logged:?}"
    );
    // Objects keep working after the handles are dropped: libraries are never unloaded.
    drop((lib, again));
    loaded.f(&x, &mut a);
    assert_eq!(a, b);

    // The kernel plugin, with the GP.
    let matern = plugin::load(&plugin_support::matern()).unwrap();
    let k = matern
        .registrar()
        .build_kernel("matern52", r#"{"lengthscales": [0.5]}"#, 2)
        .unwrap();
    assert_eq!(k.name(), "matern52");
    assert!((k.value(&[0.1, 0.2], &[0.1, 0.2]) - 1.0).abs() < 1e-12);
    let e = matern
        .registrar()
        .build_kernel("matern52", r#"{"lengthscales": [1, 2, 3]}"#, 2)
        .unwrap_err();
    assert!(
        matches!(&e, Error::InvalidSetting { name, .. } if name == "lengthscales"),
        "{e}"
    );
    let clone = k.box_clone();
    assert_eq!(
        clone.value(&[0.0, 0.0], &[0.3, 0.1]),
        k.value(&[0.0, 0.0], &[0.3, 0.1])
    );
    // cl1 plugins list shows what the library provides and its versions.
    let out = cl1(&[
        "plugins",
        "list",
        "--plugin",
        plugin_support::matern().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("kernel matern52 (cl1_matern)"), "{text}");
    assert!(
        text.contains("kernel squared_exponential (built-in)"),
        "{text}"
    );
    assert!(text.contains("system dubins_car (built-in)"), "{text}");
    assert!(
        text.contains(&format!(
            "ABI {ABI_VERSION}, cl1 {}",
            env!("CARGO_PKG_VERSION")
        )),
        "{text}"
    );
}

#[test]
fn a_wrong_abi_library_is_refused_and_its_registration_never_runs() {
    let path = plugin_support::wrong_abi();
    match plugin::load(&path) {
        Err(Error::Plugin {
            failure: PluginFailure::AbiMismatch { plugin, host },
            ..
        }) => {
            assert_eq!(host, ABI_VERSION);
            assert_eq!(plugin, cl1_fixture_abi());
        }
        other => panic!("expected an ABI mismatch, got {other:?}"),
    }
    // The fixture's registration writes a marker file when it runs: it must not exist.
    let dir = tempfile::tempdir().unwrap();
    let marker = dir.path().join("registered");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(["plugins", "list", "--plugin", path.to_str().unwrap()])
        .env("CL1_FIXTURE_MARKER", &marker)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains(&format!(
            "plugin ABI version {} != host ABI version {ABI_VERSION}",
            cl1_fixture_abi()
        )),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(!marker.exists(), "the wrong-ABI registration ran");
}

#[test]
fn a_library_built_against_another_nalgebra_is_refused_naming_both_versions() {
    // The host's declaration states the nalgebra it is built against: the exact pin of
    // framework/Cargo.toml, which is also what Cargo.lock resolved.
    let lock = std::fs::read_to_string(plugin_support::repo_root().join("Cargo.lock")).unwrap();
    assert!(
        lock.contains("name = \"nalgebra\"\nversion = \"0.35.0\""),
        "the lock's nalgebra is not 0.35.0"
    );
    assert_eq!(
        plugin::DEPENDENCY_VERSIONS.trim_end_matches('\0'),
        "nalgebra 0.35.0"
    );
    // A real library (export_plugin!) declares the same versions as the host.
    let lib = plugin::load(&plugin_support::pendulum()).unwrap();
    assert_eq!(lib.info().dependency_versions, "nalgebra 0.35.0");

    let path = plugin_support::wrong_deps();
    match plugin::load(&path) {
        Err(Error::Plugin {
            failure:
                PluginFailure::DependencyMismatch {
                    dependency,
                    plugin,
                    host,
                },
            ..
        }) => {
            assert_eq!(
                (dependency.as_str(), plugin.as_str(), host.as_str()),
                ("nalgebra", "0.34.1", "0.35.0")
            );
        }
        other => panic!("expected a nalgebra mismatch, got {other:?}"),
    }
    let dir = tempfile::tempdir().unwrap();
    let marker = dir.path().join("registered");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(["plugins", "list", "--plugin", path.to_str().unwrap()])
        .env("CL1_FIXTURE_MARKER", &marker)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("plugin built against nalgebra 0.34.1, host uses nalgebra 0.35.0"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(!marker.exists(), "the wrong-nalgebra registration ran");
}

/// The ABI version the wrong-ABI fixture declares (`ABI_VERSION + 1000`).
fn cl1_fixture_abi() -> u32 {
    ABI_VERSION + 1000
}

#[test]
fn a_panicking_registration_is_an_error_and_the_process_goes_on() {
    let path = plugin_support::panicking();
    match plugin::load(&path) {
        Err(
            e @ Error::Plugin {
                failure: PluginFailure::RegistrationFailed { .. },
                ..
            },
        ) => {
            assert!(e.is_bad_input());
            assert!(
                e.to_string()
                    .contains("panicked: the fixture's registration panics on purpose"),
                "{e}"
            );
        }
        other => panic!("expected a failed registration, got {other:?}"),
    }
    // The process goes on: another library still loads and works.
    let lib = plugin::load(&plugin_support::pendulum()).unwrap();
    assert!(
        lib.registrar()
            .has(ComponentKind::System, "inverted_pendulum")
    );
    // From the CLI: the registration did run (marker written), and the error is exit 2.
    let dir = tempfile::tempdir().unwrap();
    let marker = dir.path().join("registered");
    let list = |backtrace: Option<&str>| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_cl1"));
        cmd.args(["plugins", "list", "--plugin", path.to_str().unwrap()])
            .env("CL1_FIXTURE_MARKER", &marker)
            .env_remove("RUST_BACKTRACE");
        if let Some(value) = backtrace {
            cmd.env("RUST_BACKTRACE", value);
        }
        cmd.output().unwrap()
    };
    let out = list(None);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    // Issue #28: one line, with the panic's message and location, no hook output.
    let err = stderr(&out);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: plugin ")
            && err.contains(
                "registration failed: panicked: the fixture's registration panics on purpose \
                 (at plugins/fixture_panic/src/lib.rs:"
            ),
        "{err}"
    );
    assert!(
        marker.exists(),
        "the panicking fixture's registration runs (the marker works)"
    );
    assert_eq!(stderr(&list(Some("0"))), err);
    // A backtrace only when asked for: the hook's message and backtrace, then the same line.
    let err = stderr(&list(Some("1")));
    assert!(
        err.contains("panicked at plugins/fixture_panic/src/lib.rs:")
            && err.contains("stack backtrace:"),
        "{err}"
    );
    assert!(
        err.lines()
            .last()
            .is_some_and(|l| l.starts_with("error: plugin ")),
        "{err}"
    );
}

/// The end of the last `PT_LOAD` segment of an ELF library's bytes (little-endian, 64-bit).
fn end_of_segments(elf: &[u8]) -> usize {
    let word = |at: usize| u64::from_le_bytes(elf[at..at + 8].try_into().unwrap()) as usize;
    let half = |at: usize| u16::from_le_bytes(elf[at..at + 2].try_into().unwrap()) as usize;
    let (phoff, phentsize, phnum) = (word(32), half(54), half(56));
    (0..phnum)
        .map(|i| phoff + i * phentsize)
        .filter(|&h| elf[h..h + 4] == 1u32.to_le_bytes())
        .map(|h| word(h + 8) + word(h + 32))
        .max()
        .expect("a PT_LOAD segment")
}

#[cfg(target_os = "linux")]
#[test]
fn a_truncated_library_is_refused_before_it_is_mapped_not_killed_by_sigbus() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(plugin_support::pendulum()).unwrap();
    // Cut inside the loaded segments (the dynamic loader mapped past the end of the file
    // and the process died of SIGBUS, exit 135), and after them (only the section header
    // table and debug information are missing: it used to load).
    let inside = end_of_segments(&bytes) / 2;
    let sixty = bytes.len() * 6 / 10;
    assert!(
        sixty > end_of_segments(&bytes),
        "the segments end before 60%"
    );
    let write = |name: &str, len: usize| {
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes[..len]).unwrap();
        path.to_str().unwrap().to_string()
    };
    let (cut, cut60) = (write("libcut.so", inside), write("lib60.so", sixty));
    let refused = |out: std::process::Output, needles: &[&str]| {
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        for needle in needles {
            assert!(err.contains(needle), "{needle}: {err}");
        }
    };
    let segment = format!("plugin {cut}: truncated: PT_LOAD segment ");
    let size = format!(", the file has {inside} bytes; not loaded");
    refused(
        cl1(&["--plugin", &cut, "plugins", "list"]),
        &["error: ", &segment, &size],
    );
    refused(
        cl1(&["--plugin", &cut60, "plugins", "list"]),
        &[&format!(
            "plugin {cut60}: truncated: the section header table ends at byte {}, the file has {sixty} bytes",
            bytes.len()
        )],
    );
    // A world naming it, trusted: refused at the entry's path, before it is opened.
    let world = plugin_support::pendulum_world(dir.path(), |t| {
        t.replace(&plugin_support::pendulum().display().to_string(), &cut)
    });
    refused(
        cl1(&["check", world.to_str().unwrap(), "--trust-world-plugins"]),
        &["field `plugins[0].path`: ", &segment, &size],
    );
    // Its pin is never written: a pin would admit these very bytes.
    let before = std::fs::read(&world).unwrap();
    refused(
        cl1(&["plugins", "pin", world.to_str().unwrap(), "--write"]),
        &[&segment, &size],
    );
    assert_eq!(
        std::fs::read(&world).unwrap(),
        before,
        "the world file is untouched"
    );
}

#[test]
fn a_plugin_file_over_the_size_limit_is_refused_from_its_metadata_unread() {
    use cl1::limits::MAX_PLUGIN_BYTES;
    use cl1::plugin::library_file::LibraryFile;

    // A sparse file one byte over the limit: no disk space, and nothing of it is read.
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("libbig.so");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(MAX_PLUGIN_BYTES + 1)
        .unwrap();
    let needle = format!(
        "the file has {} bytes, more than the limit of {MAX_PLUGIN_BYTES} bytes for a plugin library (raise it deliberately with `[limits] max_plugin_bytes = …` in the world file); not read",
        MAX_PLUGIN_BYTES + 1
    );
    let refused = |out: &std::process::Output| {
        let err = stderr(out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(&needle), "{err}");
        assert!(err.contains(big.to_str().unwrap()), "{err}");
    };
    // Named on the command line; named by an untrusted world for `check` and `plugins pin`.
    refused(&cl1(&[
        "--plugin",
        big.to_str().unwrap(),
        "plugins",
        "list",
    ]));
    let world = plugin_support::pendulum_world(dir.path(), |t| {
        t.replace(
            &plugin_support::pendulum().display().to_string(),
            big.to_str().unwrap(),
        )
    });
    refused(&cl1(&["check", world.to_str().unwrap()]));
    refused(&cl1(&["plugins", "pin", world.to_str().unwrap()]));
    // Through the library, with a world file's lower limit: typed failures.
    let small = dir.path().join("libsmall.so");
    std::fs::write(&small, [0u8; 1001]).unwrap();
    match plugin::load_limited(&small, None, 1000) {
        Err(Error::Plugin {
            failure: PluginFailure::TooLarge { size, limit },
            ..
        }) => assert_eq!((size, limit), (1001, 1000)),
        other => panic!("expected a refusal of the size, got {other:?}"),
    }
    let e = LibraryFile::read_limited(&small, 1000).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
    assert!(e.to_string().contains("max_plugin_bytes"), "{e}");
    // Through a world file's own `[limits] max_plugin_bytes`: the real library (a few MB)
    // over a 1000-byte limit, pinned (hashed in `check`) and unpinned (`plugins pin`).
    let lowered = plugin_support::pendulum_world(dir.path(), |t| {
        format!("{t}\n[limits]\nmax_plugin_bytes = 1000\n")
    });
    let over = |out: &std::process::Output| {
        let err = stderr(out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("limit of 1000 bytes"), "{err}");
    };
    over(&cl1(&["check", lowered.to_str().unwrap()]));
    over(&cl1(&["plugins", "pin", lowered.to_str().unwrap()]));
    over(&cl1(&[
        "--trust-world-plugins",
        "check",
        lowered.to_str().unwrap(),
    ]));
}

#[test]
fn a_sha256_pin_is_checked_before_loading() {
    let dir = tempfile::tempdir().unwrap();
    let good = cl1::io::sha256_hex(&std::fs::read(plugin_support::pendulum()).unwrap());
    let pinned = plugin_support::pendulum_world(dir.path(), |t| {
        t.replacen(
            "name = \"pendulum\"\n",
            &format!(
                "name = \"pendulum\"\nsha256 = \"{}\"\n",
                good.to_uppercase()
            ),
            1,
        )
    });
    // The pinned library is trusted; the other one is trusted by naming it on the command line.
    let out = cl1(&[
        "check",
        pinned.to_str().unwrap(),
        "--plugin",
        plugin_support::matern().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));

    let wrong = "0".repeat(64);
    let bad = plugin_support::pendulum_world(dir.path(), |t| {
        t.replacen(
            "name = \"pendulum\"\n",
            &format!("name = \"pendulum\"\nsha256 = \"{wrong}\"\n"),
            1,
        )
    });
    // A wrong pin is refused even when every world-file plugin is trusted.
    let out = cl1(&["check", bad.to_str().unwrap(), "--trust-world-plugins"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains(":17:") && err.contains("field `plugins[0].sha256`"),
        "{err}"
    );
    assert!(
        err.contains(&format!("pins {wrong}, the file has {good}")),
        "{err}"
    );
    // The same through the library: a typed error.
    match plugin::load_pinned(&plugin_support::matern(), Some(&wrong)) {
        Err(Error::Plugin {
            failure: PluginFailure::HashMismatch { expected, .. },
            ..
        }) => assert_eq!(expected, wrong),
        other => panic!("expected a hash mismatch, got {other:?}"),
    }
}

#[test]
fn missing_libraries_and_unknown_names_are_clear_errors_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = plugin_support::pendulum_world(dir.path(), |t| {
        let start = t.find("path = ").unwrap();
        let end = start + t[start..].find('\n').unwrap();
        format!("{}path = \"no/such/libthing\"{}", &t[..start], &t[end..])
    });
    let out = cl1(&["check", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("field `plugins[0].path`") && err.contains("no plugin library found"),
        "{err}"
    );
    assert!(
        err.contains(&format!("libthing{}", std::env::consts::DLL_SUFFIX)),
        "{err}"
    );

    let out = cl1(&["plugins", "list", "--plugin", "no/such/lib"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no plugin library found"),
        "{}",
        stderr(&out)
    );

    for (from, to, field) in [
        (
            "plugin = \"pendulum\"\nname = \"inverted_pendulum\"",
            "plugin = \"pendulm\"\nname = \"inverted_pendulum\"",
            "system.plugin",
        ),
        (
            "name = \"inverted_pendulum\"",
            "name = \"cart_pole\"",
            "system.name",
        ),
        (
            "params = { mass = 1.0, length = 1.0 }",
            "params = { mass = 1.0, length = -1.0 }",
            "system.params.length",
        ),
        (
            "name = \"matern52\"",
            "name = \"matern32\"",
            "learning.kernel.name",
        ),
    ] {
        let world = plugin_support::pendulum_world(dir.path(), |t| {
            assert!(t.contains(from), "{from}");
            t.replacen(from, to, 1)
        });
        let out = cl1(&["check", world.to_str().unwrap(), "--trust-world-plugins"]);
        assert_eq!(out.status.code(), Some(2), "{to}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains(&format!("field `{field}`")), "{to}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}
