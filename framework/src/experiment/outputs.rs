//! Writing a run's outputs into a directory (design.md §7): `results.json`, one CSV per run
//! (`runs/<label>_<k>.csv`: `t, x, x_d, u, ‖x − x_d‖, ρ, UUB, E`), and the figures. The caller
//! hands a temporary directory that is renamed into place when everything is written.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::DVector;

use super::{ExperimentOutcome, figures};
use crate::error::{Error, Result};
use crate::spec::Experiment;

/// Rows of a run CSV per second at most (the control rate is decimated to this; the
/// results' maxima are taken at the full control rate).
pub const CSV_RATE_HZ: f64 = 100.0;

/// `results.json` as pretty-printed text with a final newline.
pub fn results_json(outcome: &ExperimentOutcome) -> String {
    serde_json::to_string_pretty(&outcome.results).expect("results serialise") + "\n"
}

/// Writes every output into `dir`.
pub fn write_outputs(
    dir: &Path,
    experiment: &Experiment,
    outcome: &ExperimentOutcome,
) -> Result<()> {
    std::fs::write(dir.join("results.json"), results_json(outcome))
        .map_err(|e| Error::io(dir, e))?;
    let runs = dir.join("runs");
    std::fs::create_dir(&runs).map_err(|e| Error::io(&runs, e))?;
    for (m, traces) in outcome.modes.iter().zip(&outcome.traces) {
        for (k, trace) in traces.iter().enumerate() {
            let path = runs.join(format!("{}_{k}.csv", m.label()));
            let text = run_csv(experiment, &m.tracker.reference, m.tracker.tube.rho, trace);
            std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        }
    }
    figures::write_figures(dir, experiment, outcome)
}

fn run_csv(
    experiment: &Experiment,
    reference: &crate::trajectory::Trajectory,
    rho: f64,
    trace: &super::RunTrace,
) -> String {
    let names = experiment.system.state_names();
    let (n, m) = (trace.states.nrows(), trace.inputs.nrows());
    let mut s = String::from("t");
    names
        .iter()
        .for_each(|v| write!(s, ",{v}").expect("String"));
    names
        .iter()
        .for_each(|v| write!(s, ",{v}_d").expect("String"));
    (0..m).for_each(|i| write!(s, ",u_{i}").expect("String"));
    s.push_str(",error,rho,uub,energy\n");
    let mut x_d = DVector::zeros(n);
    let mut next = 0.0;
    for (j, &t) in trace.times.iter().enumerate() {
        if t + 1e-9 < next && j + 1 != trace.times.len() {
            continue;
        }
        next = t + 1.0 / CSV_RATE_HZ;
        reference.state_at(t, &mut x_d);
        write!(s, "{t}").expect("String");
        trace
            .states
            .column(j)
            .iter()
            .chain(x_d.iter())
            .chain(trace.inputs.column(j).iter())
            .for_each(|v| write!(s, ",{v}").expect("String"));
        writeln!(
            s,
            ",{},{rho},{},{}",
            trace.errors[j], trace.bound[j], trace.energy[j]
        )
        .expect("String");
    }
    s
}
