//! A run that diverges stops the experiment with an error naming the mode, the run, its seed
//! and the time, which is not bad input (the CLI exits 1, not 2).

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use cl1::experiment::{RunOptions, Silent, run_experiment};
use cl1::spec::Experiment;
use cl1::{Error, Uncertainty};
use nalgebra::DVector;

/// The world's truth until it has been evaluated `after` times, NaN from then on.
#[derive(Debug)]
struct TurnsNan {
    inner: Arc<dyn Uncertainty>,
    calls: AtomicUsize,
    after: usize,
}

impl Uncertainty for TurnsNan {
    fn name(&self) -> &str {
        "turns_nan"
    }
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn input_dim(&self) -> usize {
        self.inner.input_dim()
    }
    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        if self.calls.fetch_add(1, Ordering::Relaxed) >= self.after {
            out.fill(f64::NAN);
        } else {
            self.inner.h(x, out);
        }
    }
}

#[test]
fn a_diverging_run_names_its_mode_run_and_time() {
    let _ = cl1_systems::link();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/dubins_forest.toml");
    let mut experiment = Experiment::load(path).unwrap();
    let inner = experiment.truth.clone().unwrap();
    // Learning samples the truth a few hundred times; the simulated runs call it ~32 000
    // times each (RK4 at 1 kHz for 8 s), so the NaN arrives inside the tracking stage.
    experiment.truth = Some(Arc::new(TurnsNan {
        inner,
        calls: AtomicUsize::new(0),
        after: 50_000,
    }));
    experiment.monte_carlo.runs = 3;
    experiment.monte_carlo.modes = vec![cl1::experiment::Mode::Cl1];
    let options = RunOptions {
        jobs: Some(1),
        ..RunOptions::default()
    };
    let err = run_experiment(&experiment, &options, &Silent).unwrap_err();
    let message = err.to_string();
    match &err {
        Error::InRun {
            mode, run, source, ..
        } => {
            assert_eq!(mode, "cl1");
            assert!(*run < 3, "{message}");
            assert!(
                matches!(
                    **source,
                    Error::NonFiniteState { .. } | Error::NonFiniteInput { .. }
                ),
                "{message}"
            );
        }
        other => panic!("expected a run failure, got {other:?}"),
    }
    assert!(!err.is_bad_input(), "a diverging run is not bad input");
    assert!(message.starts_with("mode `cl1`, run "), "{message}");
    assert!(message.contains(" at t = "), "says when: {message}");
}
