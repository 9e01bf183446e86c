//! `cl1 bench [--json]`: the real-time budget of one CL1-GP control step, part by part, for
//! both built-in systems (shipped metrics, a GP of 100 samples of the true uncertainty, the
//! piecewise-constant L1 law), measured in a closed-loop run so that the geodesic is
//! warm-started as in use; plus the GP's mean and gradient at N = 1000.
//!
//! `--json` prints `{"benchmarks": [{"name", "median_ns", "p99_ns", "max_ns", "samples",
//! ..}, ..]}` with the entries `car_control_step_n100`, `pvtol_control_step_n100`,
//! `gp_mean_grad_n1000`, `geodesic_car`, `geodesic_pvtol` and the parts of each step
//! (`<system>_gp_mean_jacobian_n100`, `<system>_geodesic_law`, `<system>_l1`,
//! `<system>_plant_rk4`), each with the control period's share of its median where it belongs
//! to a control step. The table shows the same.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use cl1::ccm::{CcmController, GeodesicSettings, GeodesicSolver, Metric, MetricFile};
use cl1::gp::{Dataset, MultiOutputGp};
use cl1::l1::{Cl1Controller, L1Augmentation, Law, StatePredictor};
use cl1::numerics::Rk4;
use cl1::sim::{Controller, SimSettings, Simulator};
use cl1::{
    ControlAffineSystem, Error, FirstOrderLowPass, LearnedModel, MatchedMean, Result,
    SquaredExponential, Trajectory, Uncertainty,
};
use nalgebra::{DMatrix, DVector};
use serde_json::json;

const CAR_METRIC: &str = include_str!("../../worlds/metrics/dubins_car.json");
/// The bug trap's metric (`worlds/quadrotor_bugtrap.toml`), the quadrotor's shipped one.
const QUAD_METRIC: &str = include_str!("../../worlds/metrics/planar_quadrotor_bugtrap.json");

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
}

/// Records the wall-clock time of every control call.
struct Timed {
    inner: Cl1Controller,
    micros: Vec<f64>,
    states: Vec<DVector<f64>>,
    inputs: Vec<DVector<f64>>,
    times: Vec<f64>,
}

impl Controller for Timed {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.inner.reset(t0, x0);
    }
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        let start = Instant::now();
        self.inner.control(t, x, u)?;
        self.micros.push(start.elapsed().as_secs_f64() * 1e6);
        self.states.push(x.clone());
        self.inputs.push(u.clone());
        self.times.push(t);
        Ok(())
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn metric(text: &str) -> Result<Arc<Metric>> {
    let file: MetricFile =
        serde_json::from_str(text).map_err(|e| Error::setting("metric", e.to_string()))?;
    Ok(Arc::new(Metric::from_file(&file)?))
}

/// A straight reference `x(t) = start + velocity·t` held by the learned model's input.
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
    Trajectory::new(
        times,
        states,
        inputs,
        case.system.angle_coordinates().to_vec(),
    )
}

/// One benchmark entry: its name, the control period it belongs to (if any) and the sampled
/// wall-clock times in nanoseconds.
struct Entry {
    name: String,
    period: Option<f64>,
    samples: Vec<f64>,
}

impl Entry {
    fn new(name: String, period: Option<f64>, micros: &[f64]) -> Self {
        Self {
            name,
            period,
            samples: micros.iter().map(|us| us * 1e3).collect(),
        }
    }

    /// `(median, p99, max)` in ns.
    fn stats(&self) -> (f64, f64, f64) {
        let mut v = self.samples.clone();
        (
            percentile(&mut v, 0.5),
            percentile(&mut v, 0.99),
            percentile(&mut v, 1.0),
        )
    }

    fn to_json(&self) -> serde_json::Value {
        let (median, p99, max) = self.stats();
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
    let mut micros = Vec::with_capacity(2000);
    for k in 0..2000 {
        let x = data.states.column(k % data.states.ncols()).into_owned();
        let s = Instant::now();
        gp.mean(&x, &mut nu);
        gp.mean_jacobian(&x, &mut jac);
        micros.push(s.elapsed().as_secs_f64() * 1e6);
    }
    Ok(Entry::new("gp_mean_grad_n1000".into(), None, &micros))
}

fn run_case(case: &Case) -> Result<(Vec<Entry>, String)> {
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
    let n = system.state_dim();
    let make = || -> Result<Cl1Controller> {
        let ccm = CcmController::new(
            metric.clone(),
            model.clone(),
            traj.clone(),
            GeodesicSettings::default(),
            None,
        )?;
        let l1 = L1Augmentation::new(
            StatePredictor::diagonal(10.0, n)?,
            Law::PiecewiseConstant,
            Box::new(FirstOrderLowPass::new(20.0)?),
            system.input_dim(),
        )?;
        Ok(Cl1Controller::new(
            ccm,
            Some(l1),
            model.clone(),
            case.period,
            Some(system.input_bounds()),
        ))
    };
    let mut timed = Timed {
        inner: make()?,
        micros: vec![],
        states: vec![],
        inputs: vec![],
        times: vec![],
    };
    let settings = SimSettings {
        plant_step: case.period,
        control_period: case.period,
        duration: 2.0,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: true,
    };
    let mut sim = Simulator::new(system.clone(), Some(case.truth.clone()), settings)?;
    let x0 = DVector::from_iterator(n, case.start.iter().zip(&case.error).map(|(a, e)| a + e));
    sim.run(&x0, &mut timed, &mut ())?;

    // Parts, replayed on the recorded states (the geodesic warm-starts along the same path).
    let (mut gp_t, mut ccm_t, mut l1_t, mut plant_t, mut geo_t) =
        (vec![], vec![], vec![], vec![], vec![]);
    let mut geodesic = GeodesicSolver::new(
        &metric,
        system.angle_coordinates(),
        GeodesicSettings::default(),
    );
    let mut x_d = DVector::zeros(n);
    let (mut nu, mut jac) = (
        DVector::zeros(system.input_dim()),
        DMatrix::zeros(system.input_dim(), n),
    );
    let mut ccm = CcmController::new(
        metric.clone(),
        model.clone(),
        traj.clone(),
        GeodesicSettings::default(),
        None,
    )?;
    ccm.reset(0.0, &timed.states[0]);
    let mut l1 = L1Augmentation::new(
        StatePredictor::diagonal(10.0, n)?,
        Law::PiecewiseConstant,
        Box::new(FirstOrderLowPass::new(20.0)?),
        system.input_dim(),
    )?;
    l1.reset(&timed.states[0]);
    let (mut rk, mut b, mut h, mut w) = (
        Rk4::new(n),
        DMatrix::zeros(n, system.input_dim()),
        DVector::zeros(system.input_dim()),
        DVector::zeros(system.input_dim()),
    );
    let mut u = DVector::zeros(system.input_dim());
    for k in 0..timed.states.len() {
        let x = &timed.states[k];
        let s = Instant::now();
        gp.mean(x, &mut nu);
        gp.mean_jacobian(x, &mut jac);
        gp_t.push(s.elapsed().as_secs_f64() * 1e6);
        let s = Instant::now();
        ccm.control(timed.times[k], x, &mut u)?;
        ccm_t.push(s.elapsed().as_secs_f64() * 1e6);
        traj.state_at(timed.times[k], &mut x_d);
        let s = Instant::now();
        geodesic.solve(&metric, x_d.as_slice(), x.as_slice());
        geo_t.push(s.elapsed().as_secs_f64() * 1e6);
        let s = Instant::now();
        if k > 0 {
            l1.propagate(
                &timed.states[k - 1],
                &timed.inputs[k - 1],
                &model,
                case.period,
            );
        }
        let _ = l1.adapt(x, &model, case.period);
        l1_t.push(s.elapsed().as_secs_f64() * 1e6);
        let mut xp = x.clone();
        let s = Instant::now();
        rk.step(&mut xp, case.period, |x, dx| {
            system.f(x, dx);
            system.b(x, &mut b);
            case.truth.h(x, &mut h);
            w.copy_from(&timed.inputs[k]);
            w += &h;
            dx.gemv(1.0, &b, &w, 1.0);
        });
        plant_t.push(s.elapsed().as_secs_f64() * 1e6);
    }
    let (key, period) = (case.key, Some(case.period));
    let entries = vec![
        Entry::new(format!("{key}_control_step_n100"), period, &timed.micros),
        Entry::new(format!("{key}_gp_mean_jacobian_n100"), period, &gp_t),
        Entry::new(format!("{key}_geodesic_law"), period, &ccm_t),
        Entry::new(format!("{key}_l1"), period, &l1_t),
        Entry::new(format!("{key}_plant_rk4"), period, &plant_t),
        Entry::new(format!("geodesic_{key}"), period, &geo_t),
    ];
    let g = timed.inner.ccm().geodesic_stats();
    let stats = format!(
        "{} solves, {} poor quality, {} fallbacks",
        g.solves, g.poor_quality, g.fallbacks
    );
    Ok((entries, stats))
}

/// Runs the benchmark and prints a table (or JSON).
pub fn run(as_json: bool) -> Result<ExitCode> {
    let cases = [
        Case {
            name: "dubins_car",
            key: "car",
            system: Arc::new(cl1_systems::DubinsCar::default()),
            truth: Arc::new(cl1_systems::QuadraticDrag::default()),
            metric: CAR_METRIC,
            gp_inputs: vec![3],
            period: 1e-3,
            start: vec![0.0, 0.0, 0.0, 1.5],
            error: vec![0.2, -0.2, 0.1, 0.1],
            velocity: vec![1.5, 0.0, 0.0, 0.0],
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
        },
    ];
    let mut entries = Vec::new();
    let mut notes = Vec::new();
    for case in &cases {
        let (e, stats) = run_case(case)?;
        entries.extend(e);
        notes.push(format!(
            "{}: control period {} ms; geodesic {stats}",
            case.name,
            case.period * 1e3
        ));
    }
    entries.push(gp_n1000()?);
    if as_json {
        let list: Vec<serde_json::Value> = entries.iter().map(Entry::to_json).collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({ "benchmarks": list })).unwrap_or_default()
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!("cl1 bench — over a 2 s closed-loop run per system (µs)");
    println!(
        "\n  {:<32} {:>9} {:>9} {:>9} {:>8} {:>9}",
        "name", "median", "p99", "max", "samples", "% period"
    );
    for e in &entries {
        let (median, p99, max) = e.stats();
        println!(
            "  {:<32} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>9}",
            e.name,
            median * 1e-3,
            p99 * 1e-3,
            max * 1e-3,
            e.samples.len(),
            e.period
                .map_or_else(String::new, |t| format!("{:.2}", 100.0 * median * 1e-9 / t))
        );
    }
    println!();
    for n in notes {
        println!("{n}");
    }
    Ok(ExitCode::SUCCESS)
}
