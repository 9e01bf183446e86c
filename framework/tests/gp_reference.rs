//! Issue 15's reference suite: on every data set of `tests/gp_reference/` (written, with
//! scikit-learn's results, by `tools/gp_reference/generate.py`), cl1's fitted log marginal
//! likelihood is at least scikit-learn's best over its own 5 starts minus `10⁻³·|LML|`, with
//! 5 starts too. The model is the same (squared-exponential ARD + white noise, zero mean,
//! no extra jitter), so the two likelihoods are the same function of the hyperparameters.
//!
//! What was wrong: the logistic change of variables of the old fit flattened the gradient on
//! the faces of its box, so starts ended there hundreds of nats below scikit-learn.

use std::path::{Path, PathBuf};
use std::time::Instant;

use cl1::SquaredExponential;
use cl1::gp::{FitSettings, fit_hyperparameters};
use cl1::io::read_table;
use nalgebra::DVector;

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gp_reference")
}

/// Fits set `name` with 5 starts and checks it against scikit-learn's result.
fn check_set(name: &str) {
    let dir = fixture_dir();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reference.json")).unwrap())
            .unwrap();
    let set = doc["sets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
        .unwrap_or_else(|| panic!("{name} is not in reference.json"));
    let x = read_table(&dir.join(format!("{name}.inputs.csv"))).unwrap();
    let y = read_table(&dir.join(format!("{name}.targets.csv"))).unwrap();
    let inputs = x.values.transpose();
    let targets: DVector<f64> = y.values.column(0).into_owned();
    assert_eq!(inputs.ncols(), set["points"].as_u64().unwrap() as usize);
    let d = inputs.nrows();
    // scikit-learn's initial kernel: σ_f² = 1, ℓ = 1, σ² = 1.
    let kernel = SquaredExponential::new(1.0, vec![1.0; d]).unwrap();
    let settings = FitSettings {
        restarts: 5,
        ..FitSettings::default()
    };
    let started = Instant::now();
    let (gp, report) = fit_hyperparameters(&kernel, 1.0, &inputs, &targets, &settings)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let seconds = started.elapsed().as_secs_f64();
    let ours = gp.log_marginal_likelihood();
    let theirs = set["sklearn"]["log_marginal_likelihood"].as_f64().unwrap();
    println!(
        "{name} (scikit-learn {}): sklearn {theirs:.4} ({:.2} s), cl1 {ours:.4} ({seconds:.2} s)",
        doc["sklearn_version"].as_str().unwrap(),
        set["sklearn"]["fit_seconds"].as_f64().unwrap(),
    );
    for s in &report.starts {
        println!(
            "  {:?}: LML {:?}, {} iterations, {} evaluations, {:?}",
            s.origin, s.log_marginal_likelihood, s.iterations, s.evaluations, s.termination
        );
    }
    assert_eq!(report.starts.len(), 5);
    assert!(
        ours >= theirs - 1e-3 * theirs.abs(),
        "{name}: cl1 {ours} < scikit-learn {theirs}"
    );
}

/// The suite holds the sets issue 15 asks for, and each has a test below.
#[test]
fn the_suite_has_every_set() {
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(fixture_dir().join("reference.json")).unwrap(),
    )
    .unwrap();
    let names: Vec<&str> = doc["sets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, SETS);
    let points: Vec<u64> = doc["sets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["points"].as_u64().unwrap())
        .collect();
    assert_eq!(points.iter().min(), Some(&30));
    assert_eq!(points.iter().max(), Some(&2000));
    assert!(doc["sklearn_version"].as_str().unwrap().starts_with('1'));
}

macro_rules! reference_sets {
    ($($name:ident),* $(,)?) => {
        const SETS: &[&str] = &[$(stringify!($name)),*];
        $(
            #[test]
            fn $name() {
                check_set(stringify!($name));
            }
        )*
    };
}

reference_sets!(
    sine_1d_n30,
    tiny_scale_2d_n200,
    huge_scale_3d_n300,
    ard_4d_n500,
    nearly_noiseless_1d_n100,
    pure_noise_2d_n150,
    constant_column_2d_n120,
    half_noise_1d_n2000,
    offset_2d_n80,
);
