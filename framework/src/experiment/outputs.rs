//! Writing a run's outputs into a directory (README.md, "Set up and run"): `results.json`; `runs.csv`, one
//! row per run of every mode (the columnar summary a notebook loads with one
//! `pandas.read_csv`); one CSV per kept trace (`runs/<label>_<k>.csv`:
//! `t, x, x_d, u, ‖x − x_d‖, ρ, UUB, E`; which runs keep theirs is
//! [`super::TraceSelection`]); and the figures. The caller hands a temporary directory that is
//! renamed into place when everything is written.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::DVector;

use super::Experiment;
use super::{ExperimentOutcome, figures};
use crate::error::{Error, Result};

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
    write_run_table(&dir.join("runs.csv"), experiment, outcome)?;
    let runs = dir.join("runs");
    std::fs::create_dir(&runs).map_err(|e| Error::io(&runs, e))?;
    for (m, traces) in outcome.modes.iter().zip(&outcome.traces) {
        for (k, trace) in traces {
            // A stop request between files: the caller's atomic writer removes the rest.
            crate::interrupt::check()?;
            let path = runs.join(format!("{}_{k}.csv", m.label()));
            let text = run_csv(experiment, &m.tracker.reference, m.tracker.tube.rho, trace);
            std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        }
    }
    crate::interrupt::check()?;
    figures::write_figures(dir, experiment, outcome)
}

/// `runs.csv`: one row per run, every mode, the columns of [`super::RunResult`] (the initial
/// state one column per state, the per-coordinate margins by their maximum) plus whether its
/// trace was kept.
fn write_run_table(
    path: &Path,
    experiment: &Experiment,
    outcome: &ExperimentOutcome,
) -> Result<()> {
    let io = |e: csv::Error| Error::io(path, std::io::Error::other(e));
    let mut w = csv::Writer::from_path(path).map_err(io)?;
    let mut header: Vec<String> = ["label", "mode", "data_size", "run", "seed"]
        .map(String::from)
        .to_vec();
    header.extend(
        experiment
            .system
            .state_names()
            .iter()
            .map(|v| format!("x0_{v}")),
    );
    header.extend(RUN_COLUMNS.map(String::from));
    w.write_record(&header).map_err(io)?;
    for ((m, r), traces) in outcome
        .modes
        .iter()
        .zip(&outcome.results.modes)
        .zip(&outcome.traces)
    {
        let traced: std::collections::HashSet<usize> = traces.iter().map(|(k, _)| *k).collect();
        for run in &r.runs {
            let mut row = vec![
                r.label.clone(),
                r.name.clone(),
                m.data_size.to_string(),
                run.index.to_string(),
                run.seed.to_string(),
            ];
            row.extend(run.x0.iter().map(f64::to_string));
            row.extend(run_columns(run, traced.contains(&run.index)));
            w.write_record(&row).map_err(io)?;
        }
    }
    w.flush().map_err(|e| Error::io(path, e))
}

/// The columns of `runs.csv` after the initial state, in the order of [`run_columns`].
const RUN_COLUMNS: [&str; 24] = [
    "reached_goal",
    "collided",
    "collision_time",
    "max_error",
    "max_error_over_rho",
    "max_position_error_over_rho_position",
    "max_coordinate_error_over_margin",
    "tube_violations",
    "position_violations",
    "coordinate_violations",
    "uub_violations",
    "saturated_steps",
    "guarantee_void",
    "geodesic_capped",
    "geodesic_capped_poor_quality",
    "geodesic_proof_fallbacks",
    "geodesic_unproven_energy",
    "geodesic_outside_proven_set",
    "failed",
    "final_error",
    "max_energy",
    "min_clearance",
    "steps",
    "traced",
];

/// One run's values of [`RUN_COLUMNS`] (the per-coordinate margins by their maximum).
fn run_columns(run: &super::RunResult, traced: bool) -> [String; 24] {
    let worst_coordinate = run
        .max_coordinate_error_over_margin
        .iter()
        .copied()
        .fold(0.0, f64::max);
    [
        run.reached_goal.to_string(),
        run.collided.to_string(),
        run.collision_time
            .map_or_else(String::new, |t| t.to_string()),
        run.max_error.to_string(),
        run.max_error_over_rho.to_string(),
        run.max_position_error_over_rho_position.to_string(),
        worst_coordinate.to_string(),
        run.tube_violations.to_string(),
        run.position_violations.to_string(),
        run.coordinate_violations.to_string(),
        run.uub_violations.to_string(),
        run.saturated_steps.to_string(),
        run.guarantee_void.to_string(),
        run.geodesic_capped.to_string(),
        run.geodesic_capped_poor_quality.to_string(),
        run.geodesic_proof_fallbacks.to_string(),
        run.geodesic_unproven_energy.to_string(),
        run.geodesic_outside_proven_set.to_string(),
        run.failed().to_string(),
        run.final_error.to_string(),
        run.max_energy.to_string(),
        run.min_clearance.to_string(),
        run.steps.to_string(),
        traced.to_string(),
    ]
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
