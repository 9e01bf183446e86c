//! Geodesics and closed-loop CCM tracking (theory.md §4.6–4.8).
//!
//! * constant metric: the geodesic energy is exactly `(x − x_d)ᵀM(x − x_d)`;
//! * non-constant metric: the optimised energy is at most the straight line's, the quality
//!   check passes, and the analytic gradient matches finite differences of the energy;
//! * closed loop on the nominal model (car with the analytic metric, quadrotor with a
//!   synthesised one), seeded random initial errors: the energy decays at least like
//!   `E(0)e^{−2λt}` and `‖x − x_d‖ ≤ √(ᾱ/α̲)‖x₀ − x_d(0)‖e^{−λt}`, up to the tolerances
//!   stated at each assertion (ZOH at 1 kHz, RK4 at 1 ms, D = 3 curves).

use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

use cl1::ccm::{
    Basis, CcmController, GeodesicSettings, GeodesicSolver, GeodesicStatus, Metric,
    SynthesisSettings, SynthesisStatus, analytic_car_metric, synthesize,
};
use cl1::numerics::{Bounds, Rk4, wrap_angle};
use cl1::sim::{Controller, SimSettings, Simulator};
use cl1::{ControlAffineSystem, LearnedModel, Trajectory};
use cl1_systems::{DubinsCar, PlanarQuadrotor};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn car_metric() -> Metric {
    analytic_car_metric(1.0, 0.5, 1.0, (0.5, 3.0)).unwrap()
}

fn quad_metric() -> Arc<Metric> {
    static METRIC: OnceLock<Arc<Metric>> = OnceLock::new();
    METRIC
        .get_or_init(|| {
            let quad = PlanarQuadrotor::default();
            let inf = f64::INFINITY;
            let domain = Bounds::from_slices(
                &[-inf, -inf, -PI / 3.0, -2.5, -1.5, -PI / 2.0],
                &[inf, inf, PI / 3.0, 2.5, 1.5, PI / 2.0],
            )
            .unwrap();
            let basis = Basis::Polynomial {
                coordinates: vec![2, 3],
                degree: 4,
            };
            let settings = SynthesisSettings {
                lambda: 0.8,
                epsilon: 5.0,
                condition_cap: None,
                points: SynthesisSettings::default_points(&basis, &domain, 9, 2),
                max_iterations: 200,
                regularization: 0.01,
            };
            let s = synthesize(&quad, &basis, &domain, &settings).unwrap();
            assert_eq!(s.status, SynthesisStatus::Solved);
            Arc::new(s.metric.unwrap())
        })
        .clone()
}

#[test]
fn constant_metric_geodesic_energy_is_exact() {
    let m_inv = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, -0.1, 0.3, 1.5, 0.2, -0.1, 0.2, 1.0]);
    let metric = Metric::new(
        "test",
        Basis::Constant,
        vec![m_inv.clone()],
        1.0,
        (0.5, 3.0),
        Bounds::unbounded(3),
    )
    .unwrap();
    let m = m_inv.try_inverse().unwrap();
    let mut solver = GeodesicSolver::new(&metric, &[], GeodesicSettings::default());
    let (xd, x) = ([0.1, -0.4, 2.0], [1.3, 0.5, -0.7]);
    assert_eq!(solver.solve(&metric, &xd, &x), GeodesicStatus::Straight);
    let d = DVector::from_column_slice(&x) - DVector::from_column_slice(&xd);
    let exact = (d.transpose() * &m * &d)[0];
    assert!(
        (solver.energy() - exact).abs() < 1e-12 * exact,
        "{} vs {exact}",
        solver.energy()
    );
    assert!(solver.quality() < 1e-12);
    for (a, b) in solver.tangent_end().iter().zip(d.iter()) {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn car_geodesic_beats_the_straight_line_and_passes_the_quality_check() {
    let metric = car_metric();
    let mut rng = StdRng::seed_from_u64(3);
    for degree in [3, 5] {
        let mut solver = GeodesicSolver::new(
            &metric,
            &[2],
            GeodesicSettings {
                degree,
                ..Default::default()
            },
        );
        let mut better = 0;
        for _ in 0..20 {
            let xd = [
                0.0,
                0.0,
                rng.random_range(-PI..PI),
                rng.random_range(1.0..2.0),
            ];
            let x = [
                xd[0] + rng.random_range(-0.5..0.5),
                xd[1] + rng.random_range(-0.5..0.5),
                xd[2] + rng.random_range(-0.4..0.4),
                xd[3] + rng.random_range(-0.3..0.3),
            ];
            solver.reset();
            let status = solver.solve(&metric, &xd, &x);
            let straight = solver.straight_line_energy(&metric, &xd, &x);
            assert!(
                solver.energy() <= straight * (1.0 + 1e-12),
                "{} > {straight}",
                solver.energy()
            );
            if solver.energy() < straight * (1.0 - 1e-6) {
                better += 1;
            }
            if degree == 5 {
                assert_eq!(
                    status,
                    GeodesicStatus::Converged,
                    "quality {}",
                    solver.quality()
                );
            }
        }
        assert!(
            better >= 15,
            "the metric is not constant: optimisation should usually help ({better}/20)"
        );
    }
}

#[test]
fn geodesic_energy_is_consistent_with_its_end_point_derivative() {
    // First variation: dE/dx = 2 M(x) γ_s(1) at a geodesic (theory.md §4.7).
    let metric = car_metric();
    let mut solver = GeodesicSolver::new(
        &metric,
        &[2],
        GeodesicSettings {
            degree: 6,
            gradient_tolerance: 1e-10,
            ..Default::default()
        },
    );
    let xd = [0.0, 0.0, 0.3, 1.5];
    let x = [0.3, -0.2, 0.6, 1.3];
    solver.solve(&metric, &xd, &x);
    let mu = solver.covector_end().to_vec();
    for i in 0..4 {
        let h = 1e-5;
        let mut xp = x;
        xp[i] += h;
        let mut xm = x;
        xm[i] -= h;
        solver.reset();
        solver.solve(&metric, &xd, &xp);
        let ep = solver.energy();
        solver.reset();
        solver.solve(&metric, &xd, &xm);
        let em = solver.energy();
        let fd = (ep - em) / (2.0 * h);
        assert!(
            (fd - 2.0 * mu[i]).abs() < 1e-4 * (1.0 + fd.abs()),
            "coordinate {i}: {fd} vs {}",
            2.0 * mu[i]
        );
    }
}

/// Integrates the nominal model under a constant input: a reference with knots at every
/// control step.
fn reference(
    system: &dyn ControlAffineSystem,
    x0: &[f64],
    u: &[f64],
    duration: f64,
    dt: f64,
) -> Trajectory {
    let steps = (duration / dt).round() as usize;
    let n = system.state_dim();
    let u = DVector::from_column_slice(u);
    let mut x = DVector::from_column_slice(x0);
    let mut rk = Rk4::new(n);
    let mut states = Vec::new();
    let mut times = Vec::new();
    for k in 0..=steps {
        times.push(k as f64 * dt);
        states.extend(x.iter().copied());
        for _ in 0..1 {
            rk.step(&mut x, dt, |x, d| system.dynamics(x, &u, d));
        }
    }
    let inputs = DMatrix::from_fn(u.len(), steps + 1, |r, _| u[r]);
    Trajectory::new(
        times,
        DMatrix::from_vec(n, steps + 1, states),
        inputs,
        system.angle_coordinates().to_vec(),
    )
    .unwrap()
}

/// Records the controller's energy at every step.
struct Recording {
    inner: CcmController,
    energies: Vec<f64>,
    errors: Vec<f64>,
    angles: Vec<usize>,
}

impl Controller for Recording {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.inner.reset(t0, x0);
    }
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> cl1::Result<()> {
        self.inner.control(t, x, u)?;
        self.energies.push(self.inner.energy());
        let mut e = x - self.inner.reference_state();
        for &a in &self.angles {
            e[a] = wrap_angle(e[a]);
        }
        self.errors.push(e.norm());
        Ok(())
    }
}

fn closed_loop(
    system: Arc<dyn ControlAffineSystem>,
    metric: Arc<Metric>,
    traj: Trajectory,
    x0: DVector<f64>,
    duration: f64,
) -> Recording {
    let dt = 1e-3;
    let controller = CcmController::new(
        metric,
        LearnedModel::nominal(system.clone()),
        traj,
        GeodesicSettings::default(),
        None,
    )
    .unwrap();
    let mut rec = Recording {
        inner: controller,
        energies: vec![],
        errors: vec![],
        angles: system.angle_coordinates().to_vec(),
    };
    let mut sim = Simulator::new(
        system,
        None,
        SimSettings {
            plant_step: dt,
            control_period: dt,
            duration,
            seed: 0,
            measurement_noise_std: 0.0,
            saturate_inputs: false,
        },
    )
    .unwrap();
    sim.run(&x0, &mut rec, &mut ()).unwrap();
    rec
}

fn check_decay(rec: &Recording, metric: &Metric, dt: f64, label: &str) {
    let lambda = metric.lambda();
    let e0 = rec.energies[0];
    let gain = (metric.alpha_upper() / metric.alpha_lower()).sqrt();
    let err0 = rec.errors[0];
    for (k, (&e, &err)) in rec.energies.iter().zip(&rec.errors).enumerate() {
        let t = k as f64 * dt;
        // Tolerance: 2 % of E(0) relative plus 1e-9 absolute covers the ZOH (one step of
        // 1 ms per step, O(λ·dt) relative) and the D = 3 curve's energy gap.
        let bound = e0 * (-2.0 * lambda * t).exp();
        assert!(
            e <= bound * 1.02 + 1e-9,
            "{label}: E({t:.3}) = {e:.3e} > {bound:.3e}"
        );
        let ebound = gain * err0 * (-lambda * t).exp();
        assert!(
            err <= ebound * 1.01 + 1e-6,
            "{label}: ‖x − x_d‖({t:.3}) = {err:.3e} > {ebound:.3e}"
        );
    }
    let worst_ratio = rec
        .energies
        .iter()
        .enumerate()
        .map(|(k, e)| e / (e0 * (-2.0 * lambda * k as f64 * dt).exp()))
        .fold(0.0f64, f64::max);
    eprintln!("{label}: max E(t)/(E(0)e^(−2λt)) = {worst_ratio:.6}");
    let last = *rec.energies.last().unwrap();
    assert!(
        last < 0.05 * e0,
        "{label}: the energy did not decay ({last:.3e} vs {e0:.3e})"
    );
}

#[test]
fn car_closed_loop_contracts_at_rate_lambda() {
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let metric = Arc::new(car_metric());
    let duration = 3.0;
    let traj = reference(&*car, &[0.0, 0.0, 0.0, 1.5], &[0.4, 0.05], duration, 1e-3);
    let mut rng = StdRng::seed_from_u64(11);
    for run in 0..3 {
        let x0 = DVector::from_vec(vec![
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.2..0.2),
            1.5 + rng.random_range(-0.2..0.2),
        ]);
        let rec = closed_loop(car.clone(), metric.clone(), traj.clone(), x0, duration);
        let stats = rec.inner.geodesic_stats();
        eprintln!(
            "car run {run}: E {:.3e} → {:.3e}, stats {stats:?}",
            rec.energies[0],
            rec.energies.last().unwrap()
        );
        assert_eq!(stats.fallbacks, 0);
        check_decay(&rec, &metric, 1e-3, &format!("car run {run}"));
    }
}

#[test]
fn quadrotor_closed_loop_contracts_at_rate_lambda() {
    let quad: Arc<dyn ControlAffineSystem> = Arc::new(PlanarQuadrotor::default());
    let metric = quad_metric();
    let duration = 3.0;
    let hover = quad.trim_input();
    let traj = reference(&*quad, &[0.0; 6], hover.as_slice(), duration, 1e-3);
    let mut rng = StdRng::seed_from_u64(5);
    for run in 0..2 {
        let x0 = DVector::from_vec(vec![
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.15..0.15),
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
        ]);
        let rec = closed_loop(quad.clone(), metric.clone(), traj.clone(), x0, duration);
        let stats = rec.inner.geodesic_stats();
        eprintln!(
            "quad run {run}: E {:.3e} → {:.3e}, stats {stats:?}",
            rec.energies[0],
            rec.energies.last().unwrap()
        );
        assert_eq!(stats.fallbacks, 0);
        check_decay(&rec, &metric, 1e-3, &format!("quad run {run}"));
    }
}

/// The learned mean `ν = h` exactly (perfect learning of the car's drag `h = (0, −c v²)`).
#[derive(Debug)]
struct ExactDrag(f64);

impl cl1::MatchedMean for ExactDrag {
    fn state_dim(&self) -> usize {
        4
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn mean(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out[0] = 0.0;
        out[1] = -self.0 * x[3] * x[3];
    }
    fn mean_jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        out[(1, 3)] = -2.0 * self.0 * x[3];
    }
}

#[test]
fn the_law_on_the_learned_model_contracts_the_uncertain_plant() {
    // Plant: car + drag h. Controller: CCM law on f̄ = f + Bν with ν = h, the same metric
    // (theory.md §1.2: a Killing CCM stays a CCM for f + Bν). The energy decays like e^{−2λt}.
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let drag: Arc<dyn cl1::Uncertainty> = Arc::new(cl1_systems::QuadraticDrag::default());
    let metric = Arc::new(car_metric());
    let duration: f64 = 3.0;
    let dt: f64 = 1e-3;
    // The reference is planned with the learned model: constant speed needs a = c v².
    let c = 0.1;
    let learned = LearnedModel::with_mean(car.clone(), Arc::new(ExactDrag(c)));
    let u_ref = [0.3, c * 1.5 * 1.5];
    let traj = {
        let steps = (duration / dt).round() as usize;
        let (mut b, mut nu) = (DMatrix::zeros(4, 2), DVector::zeros(2));
        let u = DVector::from_column_slice(&u_ref);
        let mut x = DVector::from_vec(vec![0.0, 0.0, 0.0, 1.5]);
        let mut rk = Rk4::new(4);
        let mut states = Vec::new();
        for _ in 0..=steps {
            states.extend(x.iter().copied());
            rk.step(&mut x, dt, |x, d| {
                learned.dynamics(x, &u, &mut b, &mut nu, d)
            });
        }
        let times = (0..=steps).map(|k| k as f64 * dt).collect();
        Trajectory::new(
            times,
            DMatrix::from_vec(4, steps + 1, states),
            DMatrix::from_fn(2, steps + 1, |r, _| u_ref[r]),
            vec![2],
        )
        .unwrap()
    };
    let x0 = DVector::from_vec(vec![0.2, -0.2, 0.1, 1.4]);
    let run = |model: LearnedModel| {
        let controller = CcmController::new(
            metric.clone(),
            model,
            traj.clone(),
            GeodesicSettings::default(),
            None,
        )
        .unwrap();
        let mut rec = Recording {
            inner: controller,
            energies: vec![],
            errors: vec![],
            angles: vec![2],
        };
        let settings = SimSettings {
            plant_step: dt,
            control_period: dt,
            duration,
            seed: 0,
            measurement_noise_std: 0.0,
            saturate_inputs: false,
        };
        Simulator::new(car.clone(), Some(drag.clone()), settings)
            .unwrap()
            .run(&x0, &mut rec, &mut ())
            .unwrap();
        rec
    };
    let rec = run(learned.clone());
    check_decay(&rec, &metric, dt, "learned");
}

#[test]
fn geodesics_take_the_short_way_round_the_heading() {
    let metric = car_metric();
    let mut solver = GeodesicSolver::new(&metric, &[2], GeodesicSettings::default());
    let xd = [0.0, 0.0, PI - 0.1, 1.5];
    let across = [0.1, 0.0, -PI + 0.1, 1.5]; // 0.2 rad away across ±π
    solver.solve(&metric, &xd, &across);
    let e_across = solver.energy();
    assert!((solver.end_point()[2] - (PI + 0.1)).abs() < 1e-12);
    solver.reset();
    solver.solve(&metric, &xd, &[0.1, 0.0, PI + 0.1, 1.5]);
    assert!((solver.energy() - e_across).abs() < 1e-12 * e_across);
    assert!(
        e_across < 1.0,
        "the long way round would cost ≫ 1: {e_across}"
    );
}

#[test]
fn bounded_controller_keeps_inputs_within_bounds() {
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let metric = Arc::new(car_metric());
    let duration = 2.0;
    let traj = reference(&*car, &[0.0, 0.0, 0.0, 1.5], &[0.2, 0.0], duration, 1e-3);
    let bounds = Bounds::from_slices(&[-2.0, -1.0], &[2.0, 1.0]).unwrap();
    let mut controller = CcmController::new(
        metric,
        LearnedModel::nominal(car.clone()),
        traj,
        GeodesicSettings::default(),
        Some(bounds.clone()),
    )
    .unwrap();
    let x0 = DVector::from_vec(vec![0.0, 0.5, 0.3, 1.3]);
    struct Check<'a>(&'a Bounds, usize);
    impl cl1::sim::Monitor for Check<'_> {
        fn observe(&mut self, _: f64, _: &DVector<f64>, u: &DVector<f64>) -> cl1::sim::Verdict {
            assert!(self.0.contains(u), "{u}");
            self.1 += 1;
            cl1::sim::Verdict::Continue
        }
    }
    let e0 = {
        let m = car_metric();
        let mut g = GeodesicSolver::new(&m, &[2], GeodesicSettings::default());
        g.solve(&m, &[0.0, 0.0, 0.0, 1.5], x0.as_slice());
        g.energy()
    };
    let mut check = Check(&bounds, 0);
    let settings = SimSettings {
        plant_step: 1e-3,
        control_period: 1e-3,
        duration,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: false,
    };
    let record = Simulator::new(car, None, settings)
        .unwrap()
        .run(&x0, &mut controller, &mut check)
        .unwrap();
    assert_eq!(check.1, record.times.len());
    assert!(controller.qp_status().is_some());
    let e = controller.energy();
    eprintln!("bounded: E {e0:.3e} → {e:.3e}");
    assert!(e < 0.1 * e0, "still converges under the bounds: {e0} → {e}");
}
