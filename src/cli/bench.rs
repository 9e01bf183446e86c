//! `cl1 bench [--json]`: the real-time budget of one CL1-GP control step, part by part, for
//! both built-in systems as shipped (the forest car at 1 kHz with `dubins_car.json`, the
//! bug-trap quadrotor at 2 kHz with `planar_quadrotor_bugtrap.json`; a GP of 100 samples of
//! the true uncertainty, the piecewise-constant L1 law), measured in a closed-loop run so that
//! the geodesic is warm-started as in use; plus the GP's mean and gradient at N = 1000.
//!
//! `--json` prints `{"benchmarks": [{"name", "median_ns", "p99_ns", "max_ns", "samples",
//! ..}, ..]}` with the entries `car_control_step_n100`, `pvtol_control_step_n100`,
//! `gp_mean_grad_n1000`, `geodesic_car`, `geodesic_pvtol` and the parts of each step
//! (`<system>_gp_mean_jacobian_n100`, `<system>_geodesic_law`, `<system>_l1`,
//! `<system>_plant_rk4`), each with the control period's share of its median where it belongs
//! to a control step. Extra fields: `capped`, the solves of the entry stopped by the
//! geodesic's evaluation budget (`GeodesicSettings::step_evaluations`); on the whole-step
//! entries `cpu_median_ns`, `cpu_p99_ns`, `cpu_max_ns`, the thread's CPU time of the same
//! steps (`CLOCK_THREAD_CPUTIME_ID`), which leaves out the time the thread was preempted.
//! The worst case is measured too: `<system>_control_step_jump` replays the run with the
//! measured state displaced by a jump on every other step, so that every geodesic solve
//! starts far from its warm start and spends the budget. `machine_fixed_loop` times constant
//! work (a fixed floating-point recurrence of about a car step's length) the same way: its
//! tail is the machine's, the yardstick for the steps' tails. `machine.gaps` (in the table,
//! "the machine") is what a thread reading the clock back to back for a second loses to the
//! machine (`machine_gaps.rs`): the rate, spacing and sizes of the interruptions that any
//! computation absorbs; the table prints each whole step's ratios against the real-time
//! targets (p99 ≤ 2×, max ≤ 5× the median) beside the median plus the largest such gap.
//! `<system>_paced_step` / `_paced_wakeup` and `<system>_polled_step` / `_polled_wakeup` run
//! the step as a robot's loop does, once per control period on a fixed schedule for a second
//! (`bench_paced.rs`, `cl1::pacer`), sleeping and polling between periods: the step's wall
//! time, the wake-up latency, `deadline_misses` (the periods whose step ended late or that
//! were skipped) and `worst_response_ns` (the latest a step ended after its period began).
//!
//! Method: one untimed closed-loop run of the same controller first (instructions, data and
//! the allocator's pages warm), then the timed run, every step of which is reported. The
//! timed run starts with [`Controller::reset`], which solves the first geodesic to
//! convergence, as a robot would before its loop starts. Wall time is
//! [`Instant`] (a monotonic clock) around each call; nothing is discarded.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use cl1::ccm::{
    CcmController, GeodesicSettings, GeodesicSolver, GeodesicStatus, Metric, MetricFile,
};
use cl1::gp::{Dataset, MultiOutputGp};
use cl1::l1::{Cl1Controller, L1Augmentation, Law, StatePredictor};
use cl1::numerics::Rk4;
use cl1::pacer::Wait;
use cl1::reference_flow::reference_step;
use cl1::sim::{Controller, SimSettings, Simulator};
use cl1::{
    ControlAffineSystem, Error, FirstOrderLowPass, LearnedModel, MatchedMean, Result,
    SquaredExponential, Trajectory, Uncertainty,
};
use nalgebra::{DMatrix, DVector};
use serde_json::json;

use super::quantiles::quantiles;
use super::{bench_paced, machine_gaps};

const CAR_METRIC: &str = include_str!("../../worlds/metrics/dubins_car.json");
/// The bug trap's metric (`worlds/quadrotor_bugtrap.toml`), the quadrotor's shipped one.
const QUAD_METRIC: &str = include_str!("../../worlds/metrics/planar_quadrotor_bugtrap.json");

/// Seconds simulated per run.
const DURATION: f64 = 2.0;

/// Seconds of the machine's gap measurement ([`machine_gaps`]).
const GAP_SECONDS: f64 = 1.0;

/// Seconds of each system's paced loops ([`bench_paced`]): 1000 car and 2000 quadrotor periods.
const PACED_SECONDS: f64 = 1.0;

struct Case {
    name: &'static str,
    /// The prefix of its entries (`car`, `pvtol`).
    key: &'static str,
    system: Arc<dyn ControlAffineSystem>,
    truth: Arc<dyn Uncertainty>,
    metric: &'static str,
    gp_inputs: Vec<usize>,
    period: f64,
    start: Vec<f64>,
    error: Vec<f64>,
    velocity: Vec<f64>,
    /// The displacement of `<key>_control_step_jump`.
    jump: Vec<f64>,
}

/// The calling thread's CPU time in ns (excludes the time it was not running).
fn thread_cpu_ns() -> f64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as f64 * 1e9 + t.tv_nsec as f64
}

/// Wall and CPU time of one call, in ns.
fn timed<R>(f: impl FnOnce() -> R) -> (R, f64, f64) {
    let cpu = thread_cpu_ns();
    let start = Instant::now();
    let r = f();
    let wall = start.elapsed().as_nanos() as f64;
    (r, wall, thread_cpu_ns() - cpu)
}

/// Records the wall-clock and CPU time of every control call and what it saw and did
/// (buffers reserved up front: nothing grows during the run).
struct Timed {
    inner: Cl1Controller,
    wall: Vec<f64>,
    cpu: Vec<f64>,
    states: Vec<DVector<f64>>,
    inputs: Vec<DVector<f64>>,
    times: Vec<f64>,
}

impl Timed {
    fn new(inner: Cl1Controller, steps: usize) -> Self {
        Self {
            inner,
            wall: Vec::with_capacity(steps),
            cpu: Vec::with_capacity(steps),
            states: Vec::with_capacity(steps),
            inputs: Vec::with_capacity(steps),
            times: Vec::with_capacity(steps),
        }
    }
}

impl Controller for Timed {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.inner.reset(t0, x0);
    }
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        let (r, wall, cpu) = timed(|| self.inner.control(t, x, u));
        r?;
        self.wall.push(wall);
        self.cpu.push(cpu);
        self.states.push(x.clone());
        self.inputs.push(u.clone());
        self.times.push(t);
        Ok(())
    }
}

fn metric(text: &str) -> Result<Arc<Metric>> {
    let file: MetricFile =
        serde_json::from_str(text).map_err(|e| Error::setting("metric", e.to_string()))?;
    Ok(Arc::new(Metric::from_file(&file)?))
}

/// The reference the controller tracks, as `cl1 run` builds it (theory.md §8.5): the learned
/// model's solution, at the control period, under the held input of a straight plan
/// `x(t) = start + velocity·t` whose input cancels the learned mean at the start.
fn reference(case: &Case, model: &LearnedModel) -> Result<Trajectory> {
    let n = case.start.len();
    let k = 41;
    let times: Vec<f64> = (0..k).map(|i| 0.05 * i as f64).collect();
    let states = DMatrix::from_fn(n, k, |r, c| case.start[r] + case.velocity[r] * times[c]);
    let x0 = DVector::from_column_slice(&case.start);
    let mut nu = DVector::zeros(case.system.input_dim());
    if let Some(mean) = model.mean() {
        mean.mean(&x0, &mut nu);
    }
    let trim = case.system.trim_input() - nu;
    let inputs = DMatrix::from_fn(trim.len(), k, |r, _| trim[r]);
    let plan = Trajectory::new(
        times,
        states,
        inputs,
        case.system.angle_coordinates().to_vec(),
    )?;
    Trajectory::model_solution(&plan, model, reference_step(case.period))
}

/// One benchmark entry: its name, the control period it belongs to (if any), the sampled
/// wall-clock times in ns, and optionally the capped solves and the CPU times in ns.
struct Entry {
    name: String,
    period: Option<f64>,
    samples: Vec<f64>,
    capped: Option<u64>,
    cpu: Option<Vec<f64>>,
    misses: Option<u64>,
    worst_response: Option<f64>,
}

impl Entry {
    fn new(name: String, period: Option<f64>, samples: Vec<f64>) -> Self {
        Self {
            name,
            period,
            samples,
            capped: None,
            cpu: None,
            misses: None,
            worst_response: None,
        }
    }

    /// A paced loop's missed deadlines and the latest a step ended after its period began.
    fn deadlines(mut self, misses: u64, worst_response: f64) -> Self {
        self.misses = Some(misses);
        self.worst_response = Some(worst_response);
        self
    }

    fn capped(mut self, capped: u64) -> Self {
        self.capped = Some(capped);
        self
    }

    fn cpu(mut self, cpu: Vec<f64>) -> Self {
        self.cpu = Some(cpu);
        self
    }

    fn to_json(&self) -> serde_json::Value {
        let (median, p99, max) = quantiles(&self.samples);
        let mut e = json!({
            "name": self.name,
            "median_ns": median,
            "p99_ns": p99,
            "max_ns": max,
            "samples": self.samples.len(),
        });
        if let Some(t) = self.period {
            e["control_period_s"] = json!(t);
            e["share_of_period"] = json!(median * 1e-9 / t);
        }
        if let Some(c) = self.capped {
            e["capped"] = json!(c);
        }
        if let Some(m) = self.misses {
            e["deadline_misses"] = json!(m);
        }
        if let Some(r) = self.worst_response {
            e["worst_response_ns"] = json!(r);
        }
        if let Some(cpu) = &self.cpu {
            let (median, p99, max) = quantiles(cpu);
            e["cpu_median_ns"] = json!(median);
            e["cpu_p99_ns"] = json!(p99);
            e["cpu_max_ns"] = json!(max);
        }
        e
    }
}

/// The GP's mean and its Jacobian at N = 1000 (four inputs, one output), at 2000 states.
fn gp_n1000() -> Result<Entry> {
    let car = cl1_systems::DubinsCar::default();
    let truth = cl1_systems::QuadraticDrag::default();
    let data = Dataset::from_truth(&car, &truth, &car.state_bounds(), 1000, 0.01, 3)?;
    let kernel = SquaredExponential::new(0.5, vec![1.0; 4])?;
    let gp = MultiOutputGp::fit(&kernel, 0.01, vec![0, 1, 2, 3], &data.states, &data.targets)?;
    let (mut nu, mut jac) = (DVector::zeros(2), DMatrix::zeros(2, 4));
    let mut ns = Vec::with_capacity(2000);
    for k in 0..2000 {
        let x = data.states.column(k % data.states.ncols()).into_owned();
        let s = Instant::now();
        gp.mean(&x, &mut nu);
        gp.mean_jacobian(&x, &mut jac);
        ns.push(s.elapsed().as_nanos() as f64);
    }
    Ok(Entry::new("gp_mean_grad_n1000".into(), None, ns))
}

/// The machine's own tail: a fixed floating-point recurrence of about a control step's
/// length (no memory traffic, no allocation, no branches that depend on data), timed back to
/// back like the steps. Its p99 and maximum over its median are what the machine does to
/// constant work (interrupts, the hypervisor, other processes), not what cl1 does.
fn fixed_loop() -> Entry {
    let mut acc = 1.0f64;
    let mut wall = Vec::with_capacity(4000);
    let mut cpu = Vec::with_capacity(4000);
    for _ in 0..4000 {
        let ((), w, c) = timed(|| {
            for i in 0..1000 {
                acc = (acc * 1.000_000_1 + f64::from(i) * 1e-9).sqrt() + 0.5;
            }
        });
        wall.push(w);
        cpu.push(c);
    }
    std::hint::black_box(acc);
    Entry::new("machine_fixed_loop".into(), None, wall).cpu(cpu)
}

/// The learned model, metric and reference of a case, and fresh controllers on them.
struct Setup {
    gp: Arc<MultiOutputGp>,
    model: LearnedModel,
    metric: Arc<Metric>,
    traj: Trajectory,
}

impl Setup {
    fn new(case: &Case) -> Result<Self> {
        let system = &case.system;
        let data = Dataset::from_truth(
            system.as_ref(),
            case.truth.as_ref(),
            &system.state_bounds(),
            100,
            0.01,
            1,
        )?;
        let kernel = SquaredExponential::new(0.5, vec![1.0; case.gp_inputs.len()])?;
        let gp = Arc::new(MultiOutputGp::fit(
            &kernel,
            0.01,
            case.gp_inputs.clone(),
            &data.states,
            &data.targets,
        )?);
        let model = LearnedModel::with_mean(system.clone(), gp.clone());
        let metric = metric(case.metric)?;
        let traj = reference(case, &model)?;
        Ok(Self {
            gp,
            model,
            metric,
            traj,
        })
    }

    fn ccm(&self) -> Result<CcmController> {
        CcmController::new(
            self.metric.clone(),
            self.model.clone(),
            self.traj.clone(),
            GeodesicSettings::default(),
            None,
        )
    }

    fn l1(&self, case: &Case) -> Result<L1Augmentation> {
        L1Augmentation::new(
            StatePredictor::diagonal(10.0, case.system.state_dim())?,
            Law::PiecewiseConstant,
            Box::new(FirstOrderLowPass::new(20.0)?),
            case.system.input_dim(),
        )
    }

    fn controller(&self, case: &Case) -> Result<Cl1Controller> {
        Ok(Cl1Controller::new(
            self.ccm()?,
            Some(self.l1(case)?),
            self.model.clone(),
            case.period,
            Some(case.system.input_bounds()),
        ))
    }
}

/// The closed-loop run: one untimed warm-up run, then the timed one.
fn closed_loop(case: &Case, setup: &Setup) -> Result<Timed> {
    let system = &case.system;
    let settings = SimSettings {
        plant_step: case.period,
        control_period: case.period,
        duration: DURATION,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: true,
    };
    let n = system.state_dim();
    let x0 = DVector::from_iterator(n, case.start.iter().zip(&case.error).map(|(a, e)| a + e));
    let steps = (DURATION / case.period).round() as usize + 2;
    let mut sim = Simulator::new(system.clone(), Some(case.truth.clone()), settings)?;
    sim.run(&x0, &mut setup.controller(case)?, &mut ())?;
    let mut timed = Timed::new(setup.controller(case)?, steps);
    sim.run(&x0, &mut timed, &mut ())?;
    Ok(timed)
}

/// Whole control steps on the recorded states with `case.jump` added on every other step
/// (every geodesic solve starts from the other pair's curve): the budget's worst case.
fn jump_steps(case: &Case, setup: &Setup, run: &Timed) -> Result<Entry> {
    let mut controller = setup.controller(case)?;
    let jump = DVector::from_column_slice(&case.jump);
    let mut x = run.states[0].clone();
    let mut u = DVector::zeros(case.system.input_dim());
    controller.reset(run.times[0], &x);
    let mut wall = Vec::with_capacity(run.states.len());
    let mut cpu = Vec::with_capacity(run.states.len());
    let capped_before = controller.ccm().geodesic_stats().capped;
    for (k, state) in run.states.iter().enumerate() {
        x.copy_from(state);
        if k % 2 == 1 {
            x += &jump;
        }
        let (r, w, c) = timed(|| controller.control(run.times[k], &x, &mut u));
        r?;
        wall.push(w);
        cpu.push(c);
    }
    let capped = controller.ccm().geodesic_stats().capped - capped_before;
    Ok(Entry::new(
        format!("{}_control_step_jump", case.key),
        Some(case.period),
        wall,
    )
    .capped(capped)
    .cpu(cpu))
}

/// The parts of a step, replayed on the recorded states (the geodesic warm-starts along the
/// same path, with the step's budget, after a converged solve at the first state).
fn parts(case: &Case, setup: &Setup, run: &Timed) -> Result<Vec<Entry>> {
    let system = &case.system;
    let (gp, metric, model, traj) = (&setup.gp, &setup.metric, &setup.model, &setup.traj);
    let n = system.state_dim();
    let samples = run.states.len();
    let mut t: [Vec<f64>; 5] = std::array::from_fn(|_| Vec::with_capacity(samples));
    let settings = GeodesicSettings::default();
    let budget = settings.step_evaluations;
    let mut geodesic = GeodesicSolver::new(metric, system.angle_coordinates(), settings);
    let mut x_d = DVector::zeros(n);
    traj.state_at(run.times[0], &mut x_d);
    geodesic.solve(metric, x_d.as_slice(), run.states[0].as_slice());
    let (mut nu, mut jac) = (
        DVector::zeros(system.input_dim()),
        DMatrix::zeros(system.input_dim(), n),
    );
    let mut ccm = setup.ccm()?;
    ccm.reset(run.times[0], &run.states[0]);
    let mut l1 = setup.l1(case)?;
    l1.reset(&run.states[0]);
    let (mut rk, mut b, mut h, mut w) = (
        Rk4::new(n),
        DMatrix::zeros(n, system.input_dim()),
        DVector::zeros(system.input_dim()),
        DVector::zeros(system.input_dim()),
    );
    let mut u = DVector::zeros(system.input_dim());
    let mut xp = DVector::zeros(n);
    let mut geodesic_capped = 0;
    for k in 0..samples {
        let x = &run.states[k];
        let s = Instant::now();
        gp.mean(x, &mut nu);
        gp.mean_jacobian(x, &mut jac);
        t[0].push(s.elapsed().as_nanos() as f64);
        let s = Instant::now();
        ccm.control(run.times[k], x, &mut u)?;
        t[1].push(s.elapsed().as_nanos() as f64);
        traj.state_at(run.times[k], &mut x_d);
        let s = Instant::now();
        let status = geodesic.solve_within(metric, x_d.as_slice(), x.as_slice(), budget);
        t[2].push(s.elapsed().as_nanos() as f64);
        geodesic_capped += u64::from(status == GeodesicStatus::Capped);
        let s = Instant::now();
        if k > 0 {
            l1.propagate_between(
                &run.states[k - 1],
                x,
                &run.inputs[k - 1],
                model,
                case.period,
            );
        }
        let _ = l1.adapt(x, model, case.period);
        t[3].push(s.elapsed().as_nanos() as f64);
        xp.copy_from(x);
        let s = Instant::now();
        rk.step(&mut xp, case.period, |x, dx| {
            system.f(x, dx);
            system.b(x, &mut b);
            case.truth.h(x, &mut h);
            w.copy_from(&run.inputs[k]);
            w += &h;
            dx.gemv(1.0, &b, &w, 1.0);
        });
        t[4].push(s.elapsed().as_nanos() as f64);
    }
    let (key, period) = (case.key, Some(case.period));
    let [gp_t, ccm_t, geo_t, l1_t, plant_t] = t;
    let law_capped = ccm.geodesic_stats().capped;
    Ok(vec![
        Entry::new(format!("{key}_gp_mean_jacobian_n100"), period, gp_t),
        Entry::new(format!("{key}_geodesic_law"), period, ccm_t).capped(law_capped),
        Entry::new(format!("{key}_l1"), period, l1_t),
        Entry::new(format!("{key}_plant_rk4"), period, plant_t),
        Entry::new(format!("geodesic_{key}"), period, geo_t).capped(geodesic_capped),
    ])
}

fn run_case(case: &Case) -> Result<(Vec<Entry>, String)> {
    let setup = Setup::new(case)?;
    let run = closed_loop(case, &setup)?;
    let g = run.inner.ccm().geodesic_stats();
    let mut entries = vec![
        Entry::new(
            format!("{}_control_step_n100", case.key),
            Some(case.period),
            run.wall.clone(),
        )
        .capped(g.capped)
        .cpu(run.cpu.clone()),
    ];
    entries.extend(parts(case, &setup, &run)?);
    entries.push(jump_steps(case, &setup, &run)?);
    let (paced, paced_note) = paced_steps(case, &setup, &run)?;
    entries.extend(paced);
    let budget = GeodesicSettings::default().step_evaluations;
    let stats = format!(
        "{} solves (the first at reset, to convergence), {} capped at {budget} evaluations \
         ({} at worst; {} of them failing the quality check), {} poor quality, {} fallbacks, \
         {:.2} evaluations per solve",
        g.solves,
        g.capped,
        budget + 1,
        g.capped_poor_quality,
        g.poor_quality,
        g.fallbacks,
        g.evaluations as f64 / g.solves.max(1) as f64
    );
    Ok((entries, format!("{stats}\n  {paced_note}")))
}

/// The step in loops paced at the control period ([`bench_paced`]) for [`PACED_SECONDS`]
/// each, sleeping (`<key>_paced_*`) and polling the clock (`<key>_polled_*`): the step's wall
/// time and the wake-up latency, each period's deadline checked.
fn paced_steps(case: &Case, setup: &Setup, run: &Timed) -> Result<(Vec<Entry>, String)> {
    let steps = (PACED_SECONDS / case.period).round() as usize;
    let replay = bench_paced::Replay {
        states: &run.states,
        times: &run.times,
    };
    let (mut entries, mut notes) = (Vec::new(), Vec::new());
    for (label, wait) in [("paced", Wait::Sleep), ("polled", Wait::Spin)] {
        let mut controller = setup.controller(case)?;
        let p = bench_paced::run(
            &mut controller,
            &replay,
            case.period,
            steps,
            wait,
            case.system.input_dim(),
        )?;
        notes.push(format!(
            "{label} ({}) at {} ms for {} periods: {} deadline misses; the latest a step \
             ended after its period began: {:.1} µs ({:.1} % of the period)",
            if wait == Wait::Sleep {
                "sleeping"
            } else {
                "polling"
            },
            case.period * 1e3,
            p.step.len(),
            p.misses,
            p.worst_response * 1e-3,
            100.0 * p.worst_response * 1e-9 / case.period
        ));
        let (key, period) = (case.key, Some(case.period));
        entries.push(
            Entry::new(format!("{key}_{label}_step"), period, p.step)
                .deadlines(p.misses, p.worst_response),
        );
        entries.push(Entry::new(
            format!("{key}_{label}_wakeup"),
            period,
            p.wakeup,
        ));
    }
    Ok((entries, notes.join("\n  ")))
}

fn cases() -> [Case; 2] {
    [
        Case {
            name: "dubins_car",
            key: "car",
            system: Arc::new(cl1_systems::DubinsCar::default()),
            truth: Arc::new(cl1_systems::QuadraticDrag::default()),
            metric: CAR_METRIC,
            gp_inputs: vec![3],
            // The forest's 1 kHz.
            period: 1e-3,
            start: vec![0.0, 0.0, 0.0, 1.5],
            error: vec![0.2, -0.2, 0.1, 0.1],
            velocity: vec![1.5, 0.0, 0.0, 0.0],
            jump: vec![1.0, -1.0, 1.5, 0.5],
        },
        Case {
            name: "planar_quadrotor",
            key: "pvtol",
            system: Arc::new(cl1_systems::PlanarQuadrotor::default()),
            truth: Arc::new(cl1_systems::PvtolDragOffset::default()),
            metric: QUAD_METRIC,
            gp_inputs: vec![3, 4],
            // The bug trap's 2 kHz.
            period: 5e-4,
            start: vec![0.0; 6],
            error: vec![0.1, -0.1, 0.05, 0.05, -0.05, 0.0],
            velocity: vec![0.0; 6],
            jump: vec![0.5, -0.5, 0.3, 0.3, -0.3, 0.3],
        },
    ]
}

/// Runs the benchmark and prints a table (or JSON).
pub fn run(as_json: bool) -> Result<ExitCode> {
    let mut entries = Vec::new();
    let mut notes = Vec::new();
    for case in &cases() {
        let (e, stats) = run_case(case)?;
        entries.extend(e);
        notes.push(format!(
            "{}: control period {} ms; geodesic {stats}",
            case.name,
            case.period * 1e3
        ));
    }
    entries.push(gp_n1000()?);
    entries.push(fixed_loop());
    let gaps = machine_gaps::measure(GAP_SECONDS, 1 << 16);
    if as_json {
        let list: Vec<serde_json::Value> = entries.iter().map(Entry::to_json).collect();
        let all = json!({ "benchmarks": list, "machine": { "gaps": gaps.to_json() } });
        println!("{}", serde_json::to_string_pretty(&all).unwrap_or_default());
        return Ok(ExitCode::SUCCESS);
    }
    print_table(&entries, &notes);
    print_targets(&entries, &gaps);
    Ok(ExitCode::SUCCESS)
}

/// The real-time targets of a control step: p99 within 2× and maximum within 5× its median.
const P99_TARGET: f64 = 2.0;
const MAX_TARGET: f64 = 5.0;

/// Whether each whole control step meets the targets, beside what the machine takes from any
/// computation ([`machine_gaps`]): a step of median `m` that absorbs the worst the clock loop
/// lost within any `m` ns, `g`, lasts `m + g`, so where `(m + g)/m` exceeds the target no
/// change in the step can meet it on this machine.
fn print_targets(entries: &[Entry], gaps: &machine_gaps::Gaps) {
    let (g_median, g_p99, g_max) = gaps.length_quantiles();
    println!(
        "\nthe machine: a thread reading the clock back to back for {:.1} s lost the CPU {} times \
         (gaps over {} µs; {:.0} per second, median spacing {:.2} ms), {:.2} % of the time; \
         gap median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        gaps.seconds,
        gaps.lengths.len(),
        machine_gaps::THRESHOLD_NS as f64 * 1e-3,
        gaps.rate(),
        gaps.median_spacing() * 1e-6,
        100.0 * gaps.lost_fraction(),
        g_median * 1e-3,
        g_p99 * 1e-3,
        g_max * 1e-3
    );
    println!(
        "\nreal-time targets: p99 ≤ {P99_TARGET}× and max ≤ {MAX_TARGET}× the median; in \
         brackets, the median plus the most the machine took from the clock loop within a \
         median step, over the median"
    );
    let whole_steps = ["_control_step_n100", "_paced_step", "_polled_step"];
    for e in entries
        .iter()
        .filter(|e| whole_steps.iter().any(|s| e.name.ends_with(s)))
    {
        let (median, p99, max) = quantiles(&e.samples);
        let verdict = |r: f64, target: f64| if r <= target { "holds" } else { "exceeds" };
        let floor = (median + gaps.worst_in_window(median)) / median;
        println!(
            "  {:<32} p99 {:>5.2}× {:<8} max {:>5.2}× {:<8} (median + machine: {:.2}×)",
            e.name,
            p99 / median,
            verdict(p99 / median, P99_TARGET),
            max / median,
            verdict(max / median, MAX_TARGET),
            floor
        );
    }
}

fn print_table(entries: &[Entry], notes: &[String]) {
    println!("cl1 bench — over a {DURATION} s closed-loop run per system, wall clock (µs)");
    println!(
        "\n  {:<32} {:>9} {:>9} {:>9} {:>8} {:>7} {:>9}",
        "name", "median", "p99", "max", "samples", "capped", "% period"
    );
    for e in entries {
        let (median, p99, max) = quantiles(&e.samples);
        println!(
            "  {:<32} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>7} {:>9}",
            e.name,
            median * 1e-3,
            p99 * 1e-3,
            max * 1e-3,
            e.samples.len(),
            e.capped.map_or_else(String::new, |c| c.to_string()),
            e.period
                .map_or_else(String::new, |t| format!("{:.2}", 100.0 * median * 1e-9 / t))
        );
    }
    println!("\n  the same steps in the thread's CPU time (µs; leaves out preemption)");
    for e in entries {
        if let Some(cpu) = &e.cpu {
            let (median, p99, max) = quantiles(cpu);
            println!(
                "  {:<32} {:>9.2} {:>9.2} {:>9.2}",
                e.name,
                median * 1e-3,
                p99 * 1e-3,
                max * 1e-3
            );
        }
    }
    println!();
    for n in notes {
        println!("{n}");
    }
}
