//! `cl1.World` (a checked world file, `cl1::spec` → `cl1::experiment::Experiment`),
//! `cl1.Results` (what `World.run` returns) and `cl1.check` (`cl1 check` on a path).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use cl1::ccm::MetricSource;
use cl1::experiment::{
    CertifyOverrides, Experiment, ExperimentOutcome, OverrideNames, PartialRuns, PlanFile,
    RunOptions, RunOverrides, Shard, Silent, TraceSelection, certificate_json, certify_world,
    merge_shards, plan_world, prepare_plan, results_json, run_experiment, run_shard,
};
use cl1::spec::{Command, WorldCheck};
use cl1::system::ControlAffineSystem;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Arc;

use crate::convert::{json_text, json_value, samples_by_row, serialized, vector};
use crate::errors::{IntoPyResult, bad_argument};

/// A checked world file: the experiment it describes, ready to check, run, certify or plan.
///
/// Load one with `World.load(path)` or `World.from_toml(text)`. The arguments of `run`,
/// `certify` and `plan` apply to that call only: the world keeps its own settings.
#[pyclass(module = "cl1", frozen)]
pub struct World {
    /// Locked only inside work that has released the GIL, or briefly while holding it, so a
    /// second thread waits for the first's work without deadlock.
    experiment: Mutex<Experiment>,
}

/// The experiment's run settings, restored after a call that overrides them.
struct Saved {
    seed: u64,
    runs: usize,
    modes: Vec<cl1::experiment::Mode>,
    certificate: cl1::certify::CertificateTargets,
}

impl Saved {
    fn of(e: &Experiment) -> Self {
        Saved {
            seed: e.seed,
            runs: e.monte_carlo.runs,
            modes: e.monte_carlo.modes.clone(),
            certificate: e.certificate,
        }
    }
    fn restore(self, e: &mut Experiment) {
        e.seed = self.seed;
        e.monte_carlo.runs = self.runs;
        e.monte_carlo.modes = self.modes;
        e.certificate = self.certificate;
    }
}

impl World {
    /// Runs `f` on the experiment with the GIL released, restoring its run settings after.
    fn with_experiment<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut Experiment) -> cl1::Result<T> + Send,
    ) -> PyResult<T> {
        py.detach(|| {
            let mut e = self.experiment.lock().unwrap_or_else(|p| p.into_inner());
            let saved = Saved::of(&e);
            let out = f(&mut e);
            saved.restore(&mut e);
            out
        })
        .py()
    }

    pub(crate) fn lock(&self) -> std::sync::MutexGuard<'_, Experiment> {
        self.experiment.lock().unwrap_or_else(|p| p.into_inner())
    }
}

fn parse_traces(traces: Option<&str>) -> PyResult<TraceSelection> {
    match traces {
        None => Ok(TraceSelection::default()),
        Some(name) => TraceSelection::from_name(name).ok_or_else(|| {
            bad_argument(
                "traces",
                format!("expected none, failed, sample or all, got `{name}`"),
            )
        }),
    }
}

/// The names the Python arguments have in override messages.
const PY_NAMES: OverrideNames = OverrideNames {
    runs: "runs",
    modes: "modes",
};

#[pymethods]
impl World {
    /// Reads and validates the world file at `path` (as `cl1 check`/`cl1 run` do). Its
    /// `[[plugins]]` libraries are opened only when pinned with a matching `sha256`, loaded
    /// with `cl1.plugins.load`, or with `trust_plugins=True` (the command line's
    /// `--trust-world-plugins`); otherwise the file is refused with `cl1.BadInput` before
    /// any library is opened. A malformed file raises `cl1.BadInput` naming the file, line,
    /// column and field.
    #[staticmethod]
    #[pyo3(signature = (path, trust_plugins = false))]
    fn load(py: Python<'_>, path: PathBuf, trust_plugins: bool) -> PyResult<Self> {
        let trust = crate::plugins::trust(trust_plugins)?;
        let experiment = py
            .detach(|| Experiment::load_trusting(&path, &trust))
            .py()?;
        Ok(World {
            experiment: Mutex::new(experiment),
        })
    }

    /// Validates world-file text. `path` names it in messages and anchors the relative
    /// paths inside it (metric files, plugin libraries); plugin trust as in `World.load`.
    #[staticmethod]
    #[pyo3(signature = (text, path = PathBuf::from("<string>"), trust_plugins = false))]
    fn from_toml(
        py: Python<'_>,
        text: String,
        path: PathBuf,
        trust_plugins: bool,
    ) -> PyResult<Self> {
        let trust = crate::plugins::trust(trust_plugins)?;
        let experiment = py
            .detach(|| Experiment::parse_trusting(&text, &path, &trust))
            .py()?;
        Ok(World {
            experiment: Mutex::new(experiment),
        })
    }

    /// The experiment's name.
    #[getter]
    fn name(&self) -> String {
        self.lock().name.clone()
    }

    /// The world file's path (or the `path` given to `from_toml`).
    #[getter]
    fn path(&self) -> PathBuf {
        self.lock().file.clone()
    }

    /// The master seed of the world file.
    #[getter]
    fn seed(&self) -> u64 {
        self.lock().seed
    }

    /// What `cl1 check` reports of the file, as a dict: `name`, `description`, `file`,
    /// `file_hash`, `system` (name, dimensions, state and input names, vehicle radius),
    /// `truth`, `world` (bounds, obstacles by kind, `shapes`: each obstacle as the world file
    /// writes it), `start`, `goal`, `sections` (which of
    /// metric, learning, controller, planner, truth are present), `metric`, `modes`, `runs`,
    /// `seed`, `commands` (those the file can feed), `missing` (per other command, the
    /// sections it lacks), and `summary` (the text `cl1 check` prints).
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.lock();
        summary_dict(py, &e)
    }

    /// Runs the experiment end to end (learn → certify → plan → track → report) as
    /// `cl1 run --runs RUNS --seed SEED --modes MODES --jobs JOBS`, writing nothing, and
    /// returns its `Results`. `runs`, `seed`, `modes` (names: ccm, ccm_own_plan, cl1, cl1_gp)
    /// replace the world file's for this call; `jobs` is the number of worker threads
    /// (default: all cores; the results do not depend on it); `traces` which runs keep their
    /// full trace (`none`, `failed`, `sample` — the default, the first 10 runs of every
    /// mode and every failed run — or `all`). Invalid values raise `cl1.BadInput` before any
    /// work. The GIL is released while it runs.
    #[pyo3(signature = (runs = None, seed = None, modes = None, jobs = None, traces = None))]
    fn run(
        &self,
        py: Python<'_>,
        runs: Option<usize>,
        seed: Option<u64>,
        modes: Option<Vec<String>>,
        jobs: Option<usize>,
        traces: Option<&str>,
    ) -> PyResult<Results> {
        if jobs == Some(0) {
            return Err(bad_argument("jobs", "expected at least one thread"));
        }
        let options = RunOptions {
            jobs,
            traces: parse_traces(traces)?,
            ..RunOptions::default()
        };
        let overrides = RunOverrides { seed, runs, modes };
        let (outcome, system) = self.with_experiment(py, |e| {
            e.require(Command::Run)?;
            overrides.apply(e, PY_NAMES)?;
            let outcome = run_experiment(e, &options, &Silent)?;
            Ok((outcome, Arc::clone(&e.system)))
        })?;
        Ok(Results {
            json: results_json(&outcome),
            state_names: system.state_names(),
            outcome,
            system,
        })
    }

    /// Learns, certifies and plans once (`cl1 run --write-plan`) and returns the plan file's
    /// JSON text (`plan.json`), which every shard of a split tracks. `runs`, `seed` and
    /// `modes` replace the world file's for this call, as in `run`. The GIL is released.
    #[pyo3(signature = (runs = None, seed = None, modes = None))]
    fn write_plan(
        &self,
        py: Python<'_>,
        runs: Option<usize>,
        seed: Option<u64>,
        modes: Option<Vec<String>>,
    ) -> PyResult<String> {
        let overrides = RunOverrides { seed, runs, modes };
        self.with_experiment(py, |e| {
            e.require(Command::Run)?;
            overrides.apply(e, PY_NAMES)?;
            Ok(prepare_plan(e, &Silent)?.to_json())
        })
    }

    /// Runs shard `(k, n)` of a split Monte Carlo (`cl1 run --shard K/N`): the runs `i` with
    /// `i mod n = k − 1`, tracking `plan` (the text `write_plan` returned; `None`: this shard
    /// certifies and plans itself). Returns `(plan, partial)`, the JSON texts of the plan it
    /// tracked and of its runs, for `merge`. `1 ≤ k ≤ n ≤ runs` (the runs per mode), else
    /// `cl1.BadInput` naming `shard`. The GIL is released while it runs.
    #[pyo3(signature = (shard, plan = None, runs = None, seed = None, modes = None, jobs = None, traces = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_shard(
        &self,
        py: Python<'_>,
        shard: (usize, usize),
        plan: Option<String>,
        runs: Option<usize>,
        seed: Option<u64>,
        modes: Option<Vec<String>>,
        jobs: Option<usize>,
        traces: Option<&str>,
    ) -> PyResult<(String, String)> {
        if jobs == Some(0) {
            return Err(bad_argument("jobs", "expected at least one thread"));
        }
        let shard = Shard::named(shard.0, shard.1, "shard").py()?;
        let plan = plan
            .map(|t| PlanFile::from_json(&t, "plan"))
            .transpose()
            .py()?;
        let options = RunOptions {
            jobs,
            traces: parse_traces(traces)?,
            shard: Some(shard),
            ..RunOptions::default()
        };
        let overrides = RunOverrides { seed, runs, modes };
        self.with_experiment(py, |e| {
            e.require(Command::Run)?;
            overrides.apply(e, PY_NAMES)?;
            let (plan, partial) = run_shard(e, plan, &options, &Silent)?;
            Ok((plan.to_json(), partial.to_json()))
        })
    }

    /// Merges the shards of one split (`cl1 merge`): `plan` is the plan text every shard
    /// tracked, `partials` their partial texts (any order). Returns the `Results` a single
    /// `run` of the same runs and seed gives — the same `results.json`, byte for byte. A split
    /// with a shard missing or given twice, of another world or plan, with a shard field out
    /// of range or a partial edited after its shard wrote it (its digest), raises
    /// `cl1.BadInput`. The GIL is released while it runs.
    fn merge(&self, py: Python<'_>, plan: String, partials: Vec<String>) -> PyResult<Results> {
        let plan = PlanFile::from_json(&plan, "plan").py()?;
        let partials = partials
            .iter()
            .enumerate()
            .map(|(i, t)| PartialRuns::from_json(t, &format!("partials[{i}]")))
            .collect::<cl1::Result<Vec<_>>>()
            .py()?;
        let (outcome, system) = self.with_experiment(py, |e| {
            let outcome = merge_shards(e, plan, partials)?;
            Ok((outcome, Arc::clone(&e.system)))
        })?;
        Ok(Results {
            json: results_json(&outcome),
            state_names: system.state_names(),
            outcome,
            system,
        })
    }

    /// The certificates of the world (`cl1 certify`): the prior-only design (mode `cl1`) and
    /// every GP batch (mode `cl1_gp`), as the dict of the `certificate.json` that command
    /// writes. `epsilon`, `rho_a` (m) and `suprema` (`rigorous` or `sampled`) replace the
    /// `[certificate]` targets for this call. The GIL is released while it runs.
    ///
    /// What a certificate states (README, "Certification", **Guarantee**): its `rigorous`
    /// means every constant of the argument for the loop named in `covers` is proven, no more;
    /// `covers` is `"sampled_data"` for the piecewise-constant law (the loop as it runs, with
    /// its predictor hold, feedback hold and filter delay counted) and `"continuous_time"` for
    /// the projection law; `uncounted` names the proof steps not yet proven (reference between
    /// knots, rounding); `probability` says that 1 − δ is
    /// over the GP model of h with known hyperparameters (Assumption 4).
    #[pyo3(signature = (epsilon = None, rho_a = None, suprema = None))]
    fn certify<'py>(
        &self,
        py: Python<'py>,
        epsilon: Option<f64>,
        rho_a: Option<f64>,
        suprema: Option<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let overrides = CertifyOverrides {
            epsilon,
            rho_a,
            suprema,
        };
        let doc = self.with_experiment(py, |e| {
            e.require(Command::Certify)?;
            overrides.apply(e, ["epsilon", "rho_a", "suprema"])?;
            let certs = certify_world(e)?;
            Ok(certificate_json(e, &certs))
        })?;
        json_value(py, &doc)
    }

    /// Plans with the world's `[planner]` (`cl1 plan`): a constant tube of radius `rho`
    /// (default: the planner's `tube_radius`), on the nominal model, or with `data_size=N`
    /// on the GP mean of N samples of the truth. Returns a dict: `status`, `solved`, `times`
    /// (K,), `states` (K, n), `inputs` (K, m), `positions` (K, 2), `state_names`,
    /// `input_names`, `rho`, `planner`, and `summary` (the `plan.json` dict). An unsolved
    /// plan is returned (its `solved` is False), not raised.
    #[pyo3(signature = (rho = None, data_size = None))]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        rho: Option<f64>,
        data_size: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (wp, positions, names) = self.with_experiment(py, |e| {
            e.require(Command::Plan)?;
            let wp = plan_world(e, rho, data_size, "rho")?;
            let positions = positions_of(e.system.as_ref(), wp.plan.trajectory.states());
            Ok((
                wp,
                positions,
                (e.system.state_names(), e.system.input_names()),
            ))
        })?;
        let t = &wp.plan.trajectory;
        let d = PyDict::new(py);
        d.set_item("status", wp.plan.status.as_str())?;
        d.set_item("solved", wp.plan.status.is_solved())?;
        d.set_item("times", vector(py, t.times().to_vec()))?;
        d.set_item("states", samples_by_row(py, t.states()))?;
        d.set_item("inputs", samples_by_row(py, t.inputs()))?;
        d.set_item("positions", samples_by_row(py, &positions))?;
        d.set_item("state_names", names.0)?;
        d.set_item("input_names", names.1)?;
        d.set_item("rho", wp.rho)?;
        d.set_item("planner", wp.planner)?;
        d.set_item("summary", json_value(py, &wp.summary)?)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let e = self.lock();
        format!(
            "World({:?}, file={:?})",
            e.name,
            e.file.display().to_string()
        )
    }
}

/// The planar positions of the columns of `states` (`2 × K`).
fn positions_of(
    system: &dyn ControlAffineSystem,
    states: &nalgebra::DMatrix<f64>,
) -> nalgebra::DMatrix<f64> {
    let mut out = nalgebra::DMatrix::zeros(2, states.ncols());
    for k in 0..states.ncols() {
        let p = system.position(&states.column(k).into_owned());
        out[(0, k)] = p.x;
        out[(1, k)] = p.y;
    }
    out
}

fn summary_dict<'py>(py: Python<'py>, e: &Experiment) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let sys = &e.system;
    d.set_item("valid", true)?;
    d.set_item("name", &e.name)?;
    d.set_item("description", &e.description)?;
    d.set_item("file", e.file.display().to_string())?;
    d.set_item("file_hash", &e.file_hash)?;
    let s = PyDict::new(py);
    s.set_item("name", sys.name())?;
    s.set_item("state_dim", sys.state_dim())?;
    s.set_item("input_dim", sys.input_dim())?;
    s.set_item("state_names", sys.state_names())?;
    s.set_item("input_names", sys.input_names())?;
    s.set_item("vehicle_radius", sys.vehicle_radius())?;
    d.set_item("system", s)?;
    d.set_item("truth", e.truth.as_ref().map(|t| t.name().to_string()))?;
    let b = e.world.bounds();
    let w = PyDict::new(py);
    w.set_item("bounds_min", vec![b.min[0], b.min[1]])?;
    w.set_item("bounds_max", vec![b.max[0], b.max[1]])?;
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for o in e.world.obstacles() {
        *kinds.entry(o.kind()).or_default() += 1;
    }
    w.set_item("obstacles", e.world.obstacles().len())?;
    w.set_item("obstacle_kinds", kinds)?;
    let shapes = PyList::empty(py);
    for o in e.world.obstacles() {
        shapes.append(serialized(py, o)?)?;
    }
    w.set_item("shapes", shapes)?;
    d.set_item("world", w)?;
    d.set_item("start", e.start.as_slice().to_vec())?;
    let g = PyDict::new(py);
    g.set_item("position", vec![e.goal.position.x, e.goal.position.y])?;
    g.set_item("radius", e.goal.radius)?;
    d.set_item("goal", g)?;
    let sections = PyDict::new(py);
    sections.set_item("truth", e.truth.is_some())?;
    sections.set_item("metric", e.metric.is_some())?;
    sections.set_item("learning", e.learning.is_some())?;
    sections.set_item("controller", e.controller.is_some())?;
    sections.set_item("planner", e.planner.is_some())?;
    d.set_item("sections", sections)?;
    d.set_item(
        "metric",
        match &e.metric {
            None => None,
            Some(MetricSource::Synthesize(_)) => Some("synthesize".to_string()),
            Some(MetricSource::File(f)) => Some(f.display().to_string()),
        },
    )?;
    d.set_item("planner", e.planner.as_ref().map(|p| p.name().to_string()))?;
    d.set_item(
        "modes",
        e.monte_carlo
            .modes
            .iter()
            .map(|m| m.as_str())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("runs", e.monte_carlo.runs)?;
    d.set_item("seed", e.seed)?;
    let (ready, missing): (Vec<Command>, Vec<Command>) = Command::ALL
        .into_iter()
        .partition(|c| e.missing_for(*c).is_empty());
    d.set_item(
        "commands",
        ready.iter().map(|c| c.as_str()).collect::<Vec<_>>(),
    )?;
    let m = PyDict::new(py);
    for c in missing {
        m.set_item(c.as_str(), e.missing_for(c))?;
    }
    d.set_item("missing", m)?;
    d.set_item("summary", e.summary())?;
    Ok(d)
}

/// `cl1 check PATH` as a dict. With every plugin library trusted (see `World.load`), the
/// dict of `World.check()` (its `valid` is True). Otherwise the file is validated without
/// its untrusted libraries, which are never opened: `valid` is False, `name`, `file`,
/// `unvalidated` (field and reason of what needed them), `refusal` (the message `run` would
/// raise) and `report` (the text `cl1 check` prints). A malformed file raises `cl1.BadInput`.
#[pyfunction]
#[pyo3(signature = (path, trust_plugins = false))]
pub fn check<'py>(
    py: Python<'py>,
    path: PathBuf,
    trust_plugins: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let trust = crate::plugins::trust(trust_plugins)?;
    let found = py
        .detach(|| Experiment::inspect(Path::new(&path), &trust))
        .py()?;
    match found {
        WorldCheck::Complete(e) => summary_dict(py, &e),
        WorldCheck::Partial(p) => {
            let d = PyDict::new(py);
            d.set_item("valid", false)?;
            d.set_item("name", &p.name)?;
            d.set_item("file", p.file.display().to_string())?;
            let list = PyList::empty(py);
            for u in &p.unvalidated {
                let item = PyDict::new(py);
                item.set_item("field", &u.field)?;
                item.set_item("reason", &u.reason)?;
                list.append(item)?;
            }
            d.set_item("unvalidated", list)?;
            d.set_item("refusal", p.refusal.to_string())?;
            d.set_item("report", p.report())?;
            Ok(d)
        }
    }
}

/// The outcome of `World.run`: `results.json` as `cl1 run` writes it, the runs as rows, the
/// plans and the kept traces as arrays.
#[pyclass(module = "cl1", frozen)]
pub struct Results {
    outcome: ExperimentOutcome,
    /// `results.json`, exactly as `cl1 run` writes it.
    json: String,
    state_names: Vec<String>,
    system: Arc<dyn ControlAffineSystem>,
}

#[pymethods]
impl Results {
    /// `results.json` as a dict: exactly the content `cl1 run` writes for the same world,
    /// seed, runs and modes.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_text(py, &self.json)
    }

    /// `results.json` as text, byte for byte what `cl1 run` writes.
    fn to_json(&self) -> String {
        self.json.clone()
    }

    /// Whether every certified mode planned and every certified run stayed in its tubes,
    /// hit nothing and never saturated (`cl1 run`'s exit status 0).
    #[getter]
    fn certified_runs_safe(&self) -> bool {
        self.outcome.results.certified_runs_safe
    }

    /// One dict per run of every mode, in the order of `results.json`: `mode` (the label,
    /// e.g. `cl1_gp_n50`), `mode_name`, `data_size`, `rho`, `certified`, then every field
    /// of the run (`index`, `seed`, `x0`, `reached_goal`, `collided`, `max_error`,
    /// `max_error_over_rho`, …). `pandas.DataFrame(results.runs())` makes the table.
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for m in &self.outcome.results.modes {
            for r in &m.runs {
                let row = PyDict::new(py);
                row.set_item("mode", &m.label)?;
                row.set_item("mode_name", &m.name)?;
                row.set_item("data_size", m.data_size)?;
                row.set_item("rho", m.rho)?;
                row.set_item("certified", m.certified)?;
                let fields = serialized(py, r)?;
                row.call_method1("update", (fields,))?;
                list.append(row)?;
            }
        }
        Ok(list)
    }

    /// One dict per mode: `mode` (label), `rho`, `rho_position`, `certified`, then the
    /// fields of its summary (`runs`, `reached_goal`, `collisions`, `max_error_over_rho`,
    /// …) and its plan's `plan_status` and `plan_cost`: the table `cl1 run` prints.
    fn modes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (m, p) in self
            .outcome
            .results
            .modes
            .iter()
            .zip(&self.outcome.results.plans)
        {
            let row = PyDict::new(py);
            row.set_item("mode", &m.label)?;
            row.set_item("rho", m.rho)?;
            row.set_item("rho_position", m.rho_position)?;
            row.set_item("certified", m.certified)?;
            row.call_method1("update", (serialized(py, &m.summary)?,))?;
            row.set_item("plan_status", &p.status)?;
            row.set_item("plan_cost", p.cost)?;
            list.append(row)?;
        }
        Ok(list)
    }

    /// Per mode label, its plan: `status`, `times` (K,), `states` (K, n), `inputs` (K, m),
    /// `positions` (K, 2).
    fn plans<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for m in &self.outcome.modes {
            let t = &m.plan.trajectory;
            let p = PyDict::new(py);
            p.set_item("status", m.plan.status.as_str())?;
            p.set_item("times", vector(py, t.times().to_vec()))?;
            p.set_item("states", samples_by_row(py, t.states()))?;
            p.set_item("inputs", samples_by_row(py, t.inputs()))?;
            let positions = positions_of(self.system.as_ref(), t.states());
            p.set_item("positions", samples_by_row(py, &positions))?;
            d.set_item(m.label(), p)?;
        }
        Ok(d)
    }

    /// The kept traces (`run(traces=...)`), one dict each: `mode` (label), `index` (the
    /// run), `times` (K,), `states` (K, n), `inputs` (K, m), `errors` (K,) `‖x − x_d‖`,
    /// `bound` (K,) and `energy` (K,).
    fn traces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (m, traces) in self.outcome.modes.iter().zip(&self.outcome.traces) {
            for (index, t) in traces {
                let d = PyDict::new(py);
                d.set_item("mode", m.label())?;
                d.set_item("index", *index)?;
                d.set_item("times", vector(py, t.times.clone()))?;
                d.set_item("states", samples_by_row(py, &t.states))?;
                d.set_item("inputs", samples_by_row(py, &t.inputs))?;
                let positions = positions_of(self.system.as_ref(), &t.states);
                d.set_item("positions", samples_by_row(py, &positions))?;
                d.set_item("errors", vector(py, t.errors.clone()))?;
                d.set_item("bound", vector(py, t.bound.clone()))?;
                d.set_item("energy", vector(py, t.energy.clone()))?;
                list.append(d)?;
            }
        }
        Ok(list)
    }

    /// The state coordinates' names (the columns of `states`).
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.state_names.clone()
    }

    /// Wall-clock seconds per stage (never part of `results.json`).
    #[getter]
    fn timings(&self) -> Vec<(String, f64)> {
        self.outcome
            .timings
            .iter()
            .map(|s| (s.name.to_string(), s.seconds))
            .collect()
    }

    fn __repr__(&self) -> String {
        let r = &self.outcome.results;
        format!(
            "Results(world={:?}, seed={}, runs_per_mode={}, modes={:?})",
            r.world.name,
            r.seed,
            r.runs_per_mode,
            r.modes.iter().map(|m| m.label.as_str()).collect::<Vec<_>>()
        )
    }
}
