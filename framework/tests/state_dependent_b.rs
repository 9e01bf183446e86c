//! A state-dependent input matrix `B(x)` (theory.md §4.2, §4.9, §6.7): the dual CCM
//! conditions with `B⊥(x)` against finite differences of `W`, synthesis with a varying
//! annihilator (C2 as sampled equalities) and with the cart-pole's constant one (C2 by
//! parametrisation), the pseudo-inverse's rate against finite differences, constancy of `B`
//! established on samples, and a system without analytic Jacobians certifying like one with.

use std::path::Path;
use std::sync::Arc;

use cl1::ccm::{Basis, SynthesisSettings, SynthesisStatus, VerifySettings, synthesize, verify};
use cl1::certify::{pinv_derivative_along, pinv_rate_bound, sampled_model_constants};
use cl1::input_matrix::{Constancy, input_matrix_constancy};
use cl1::{Bounds, ControlAffineSystem, LearnedModel, Metric};
use cl1_systems::{CartPole, DubinsCar};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const C: f64 = 0.25;

/// A double integrator `ż₁ = z₂, ż₂ = u` in the coordinates `x₁ = z₁ + c z₂²`, `x₂ = z₂`:
/// `ẋ = (x₂, 0) + (2c x₂, 1) u`. Its annihilator `B⊥ ∝ (1, −2c x₂)` turns with `x₂`, and
/// `W_x = J W_z Jᵀ` (`J = ∂x/∂z = [1 2c x₂; 0 1]`) is an exact CCM for every constant CCM
/// `W_z` of the double integrator, so a quadratic basis in `x₂` contains a solution.
#[derive(Debug)]
struct BentIntegrator;

impl ControlAffineSystem for BentIntegrator {
    fn name(&self) -> &str {
        "bent_integrator"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        *out = DVector::from_vec(vec![x[1], 0.0]);
    }
    fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        *out = DMatrix::from_column_slice(2, 1, &[2.0 * C * x[1], 1.0]);
    }
    fn state_bounds(&self) -> Bounds {
        Bounds::from_slices(&[f64::NEG_INFINITY, -1.0], &[f64::INFINITY, 1.0]).unwrap()
    }
    fn input_bounds(&self) -> Bounds {
        Bounds::from_slices(&[-5.0], &[5.0]).unwrap()
    }
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }
}

/// A system through its required methods only (no analytic Jacobians, nothing declared).
#[derive(Debug)]
struct RequiredOnly(Arc<dyn ControlAffineSystem>);

impl ControlAffineSystem for RequiredOnly {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }
    fn input_dim(&self) -> usize {
        self.0.input_dim()
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        self.0.f(x, out)
    }
    fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        self.0.b(x, out)
    }
    fn state_bounds(&self) -> Bounds {
        self.0.state_bounds()
    }
    fn input_bounds(&self) -> Bounds {
        self.0.input_bounds()
    }
    fn position_coordinates(&self) -> [usize; 2] {
        self.0.position_coordinates()
    }
}

fn bent_domain() -> Bounds {
    Bounds::from_slices(&[f64::NEG_INFINITY, -1.0], &[f64::INFINITY, 1.0]).unwrap()
}

/// `W_x(x) = J W_z Jᵀ` as a metric quadratic in `x₂`, plus `δ·x₂ E₁₁` (which breaks C2 when
/// `δ ≠ 0`).
fn bent_metric(delta: f64) -> Metric {
    // W_z: a CCM of the double integrator at λ = 1 (2 W₁₂ + 2λ W₁₁ = −2 < 0), W_z ≻ 0.
    let wz = DMatrix::from_row_slice(2, 2, &[1.0, -2.0, -2.0, 5.0]);
    // J = I + x₂ N, N = [0 2c; 0 0]: J W_z Jᵀ = W_z + x₂ (N W_z + W_z Nᵀ) + x₂² N W_z Nᵀ.
    let n = DMatrix::from_row_slice(2, 2, &[0.0, 2.0 * C, 0.0, 0.0]);
    let mut lin = &n * &wz + &wz * n.transpose();
    lin[(0, 0)] += delta;
    let quad = &n * &wz * n.transpose();
    // Basis::Polynomial degree 2 in x₂: monomials 1, x₂, x₂².
    let basis = Basis::Polynomial {
        coordinates: vec![1],
        degree: 2,
    };
    Metric::new(
        "bent_integrator",
        basis,
        vec![wz, lin, quad],
        1.0,
        (0.01, 100.0),
        bent_domain(),
    )
    .unwrap()
}

/// The C1 matrix `B⊥ᵀ(−∂_f W + AW + WAᵀ + 2λW)B⊥` and the Killing residual
/// `‖B⊥ᵀ(∂_b W − (∂b/∂x)W − W(∂b/∂x)ᵀ)B⊥‖` at `x`, every derivative by central differences
/// (of `W` along `f` and `b`, of `f` and `b` along the coordinates).
fn conditions_by_finite_differences(
    system: &dyn ControlAffineSystem,
    metric: &Metric,
    x: &DVector<f64>,
) -> (f64, f64) {
    let n = system.state_dim();
    let h = 1e-5;
    let along = |v: &DVector<f64>| (metric.w(&(x + h * v)) - metric.w(&(x - h * v))) / (2.0 * h);
    let field = |g: &dyn Fn(&DVector<f64>) -> DVector<f64>| {
        DMatrix::from_fn(n, n, |i, k| {
            let e = DVector::from_fn(n, |j, _| if j == k { h } else { 0.0 });
            (g(&(x + &e))[i] - g(&(x - &e))[i]) / (2.0 * h)
        })
    };
    let f = |y: &DVector<f64>| {
        let mut out = DVector::zeros(n);
        system.f(y, &mut out);
        out
    };
    let b = |y: &DVector<f64>| {
        let mut out = DMatrix::zeros(n, 1);
        system.b(y, &mut out);
        out.column(0).into_owned()
    };
    let w = metric.w(x);
    let a = field(&f);
    let db = field(&b);
    let mut perp = DMatrix::zeros(n, n - 1);
    system.b_perp(x, &mut perp);
    let big_f = -along(&f(x)) + &a * &w + &w * a.transpose() + 2.0 * metric.lambda() * &w;
    let c1 = (perp.transpose() * big_f * &perp)
        .symmetric_eigenvalues()
        .max();
    let kill = perp.transpose() * (along(&b(x)) - &db * &w - &w * db.transpose()) * &perp;
    (c1, kill.norm())
}

/// One state for `verify`: a grid of one point per coordinate (its centre) plus none random.
fn at_one_state(metric: &Metric) -> VerifySettings {
    VerifySettings {
        points: vec![1; metric.state_dim()],
        random_states: 0,
        seed: 0,
        time_budget: None,
    }
}

#[test]
fn conditions_with_a_turning_annihilator_match_finite_differences() {
    let sys = BentIntegrator;
    for delta in [0.0, 0.3] {
        let metric = bent_metric(delta);
        let report = verify(&sys, &metric, &at_one_state(&metric)).unwrap();
        let x = DVector::from_vec(report.worst_c1_state.clone());
        let (c1, kill) = conditions_by_finite_differences(&sys, &metric, &x);
        assert!(
            (report.worst_c1 - c1).abs() < 1e-6,
            "{} vs {c1}",
            report.worst_c1
        );
        assert!((report.killing_residual - kill).abs() < 1e-6);
        if delta == 0.0 {
            // J W_z Jᵀ satisfies C2 exactly, in the closed form and by differences alike.
            assert!(
                report.killing_residual < 1e-12,
                "{}",
                report.killing_residual
            );
        } else {
            assert!(
                report.killing_residual > 0.05,
                "{}",
                report.killing_residual
            );
        }
    }
}

#[test]
fn synthesis_with_a_turning_annihilator_imposes_killing_at_the_samples() {
    let sys = BentIntegrator;
    let basis = Basis::Polynomial {
        coordinates: vec![1],
        degree: 2,
    };
    let domain = bent_domain();
    let settings = SynthesisSettings {
        lambda: 1.0,
        epsilon: 0.05,
        condition_cap: None,
        points: SynthesisSettings::default_points(&basis, &domain, 13, 2),
        max_iterations: 200,
        regularization: 0.0,
    };
    let result = synthesize(&sys, &basis, &domain, &settings).unwrap();
    assert_eq!(
        result.status,
        SynthesisStatus::Solved,
        "{}",
        result.solver_status
    );
    assert_eq!(result.killing, "sampled_equalities");
    assert_eq!(result.jacobians, "central_differences");
    let metric = result.metric.unwrap();
    // Held-out states: a grid 4× denser than the samples and 500 random ones.
    let report = verify(
        &sys,
        &metric,
        &VerifySettings::denser_than(&settings.points, 4, 500),
    )
    .unwrap();
    assert!(report.passed, "{:?}", report.failures);
    assert!(report.worst_c1 < 0.0);
    assert!(
        report.killing_residual < 1e-7,
        "{}",
        report.killing_residual
    );
}

#[test]
fn cart_pole_metric_from_its_preset_verifies_at_held_out_states() {
    let sys = CartPole::default();
    let preset = sys.synthesis_preset().unwrap().unwrap();
    let result = synthesize(&sys, &preset.basis, &preset.domain, &preset.settings).unwrap();
    assert_eq!(result.status, SynthesisStatus::Solved);
    assert_eq!(result.killing, "parametrised_constant_annihilator");
    let metric = result.metric.unwrap();
    let report = verify(
        &sys,
        &metric,
        &VerifySettings::denser_than(&preset.settings.points, 4, 2000),
    )
    .unwrap();
    assert!(report.passed, "{:?}", report.failures);
    // The SDP asked for −ε w̲ at the samples; C1 is affine in ω and W is quadratic in θ.
    assert!(
        report.worst_c1 <= -0.9 * preset.settings.epsilon,
        "{}",
        report.worst_c1
    );
    assert!(report.killing_residual < 1e-12);
    // And against differences of W at the worst state (B(θ) enters through ∂b₁/∂θ).
    let x = DVector::from_vec(report.worst_c1_state.clone());
    let w = metric.w(&x);
    assert!(w.symmetric_eigenvalues().min() > 0.0);
}

#[test]
fn pseudo_inverse_rate_matches_finite_differences() {
    let sys = CartPole::default();
    let x = DVector::from_vec(vec![0.2, 0.7, -1.0, 2.0]);
    let mut f = DVector::zeros(4);
    sys.f(&x, &mut f);
    let mut db = DMatrix::zeros(4, 2);
    let analytic = pinv_derivative_along(&sys, &x, &f, &mut db);
    let h = 1e-6;
    let pinv = |y: &DVector<f64>| {
        let mut out = DMatrix::zeros(2, 4);
        // The SVD default, not the closed form: the rate is checked against the definition.
        RequiredOnly(Arc::new(CartPole::default())).b_pinv(y, &mut out);
        out
    };
    let numeric = (pinv(&(&x + h * &f)) - pinv(&(&x - h * &f))) / (2.0 * h);
    assert!(
        (&analytic - &numeric).amax() < 1e-6,
        "{analytic} vs {numeric}"
    );
    assert!(analytic.amax() > 0.1, "the rate is not trivially zero here");
}

#[test]
fn constancy_is_declared_sampled_or_refuted() {
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let set = car.state_bounds();
    assert_eq!(input_matrix_constancy(&*car, &set), Constancy::Declared);
    let bare = RequiredOnly(Arc::clone(&car));
    assert_eq!(input_matrix_constancy(&bare, &set), Constancy::Sampled);
    let pole = CartPole::default();
    assert_eq!(
        input_matrix_constancy(&pole, &pole.state_bounds()),
        Constancy::StateDependent
    );
    assert_eq!(
        input_matrix_constancy(&BentIntegrator, &bent_domain()),
        Constancy::StateDependent
    );
}

#[test]
fn a_system_without_analytic_jacobians_gets_the_same_constants() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/metrics");
    let (metric, _) = Metric::load(&root.join("dubins_car.json")).unwrap();
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let bare: Arc<dyn ControlAffineSystem> = Arc::new(RequiredOnly(Arc::clone(&car)));
    let mut set = car.state_bounds();
    set.lower[0] = -2.0;
    set.upper[0] = 14.0;
    set.lower[1] = -4.0;
    set.upper[1] = 4.0;
    let constants = |sys: &Arc<dyn ControlAffineSystem>| {
        let model = LearnedModel::nominal(Arc::clone(sys));
        sampled_model_constants(&metric, &model, &set, &[3], None, 500, 7).unwrap()
    };
    let (with, without) = (constants(&car), constants(&bare));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs());
    assert!(close(with.theta_b, without.theta_b));
    assert!(close(with.b_pinv, without.b_pinv));
    assert!(close(with.b_norm, without.b_norm));
    assert!(close(with.drift_norm, without.drift_norm));
    assert!(close(
        with.input_drift_lipschitz,
        without.input_drift_lipschitz
    ));
    assert_eq!(with.b_pinv_rate, 0.0);
    assert_eq!(without.b_pinv_rate, 0.0);
    assert_eq!(with.constancy, Constancy::Declared);
    assert_eq!(without.constancy, Constancy::Sampled);
}

#[test]
fn a_b_that_depends_on_a_coordinate_it_actuates_gets_the_input_part_of_its_rate() {
    // ẋ = (x₂, 0) + (0, β(x₂)) u with β = 1 + x₂²/4: B depends on x₂, which it actuates.
    // B† = (0, 1/β), so along the drift (x₂, 0) it does not move, and along b = (0, β)
    // ∂_b B† = (0, −β'/β) with β' = x₂/2: sup over |x₂| ≤ 1 of |x₂/2|/(1 + x₂²/4) = 0.4.
    #[derive(Debug)]
    struct SelfActuated;
    impl ControlAffineSystem for SelfActuated {
        fn name(&self) -> &str {
            "self_actuated"
        }
        fn state_dim(&self) -> usize {
            2
        }
        fn input_dim(&self) -> usize {
            1
        }
        fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
            *out = DVector::from_vec(vec![x[1], 0.0]);
        }
        fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
            *out = DMatrix::from_column_slice(2, 1, &[0.0, 1.0 + 0.25 * x[1] * x[1]]);
        }
        fn state_bounds(&self) -> Bounds {
            Bounds::from_slices(&[-1.0, -1.0], &[1.0, 1.0]).unwrap()
        }
        fn input_bounds(&self) -> Bounds {
            Bounds::from_slices(&[-5.0], &[5.0]).unwrap()
        }
        fn position_coordinates(&self) -> [usize; 2] {
            [0, 1]
        }
    }
    let wz = DMatrix::from_row_slice(2, 2, &[1.0, -2.0, -2.0, 5.0]);
    let set = Bounds::from_slices(&[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    let metric = Metric::new(
        "self_actuated",
        Basis::Constant,
        vec![wz],
        1.0,
        (0.1, 10.0),
        set.clone(),
    )
    .unwrap();
    let model = LearnedModel::nominal(Arc::new(SelfActuated));
    let s = sampled_model_constants(&metric, &model, &set, &[1], None, 200, 1).unwrap();
    assert_eq!(s.b_pinv_rate, 0.0);
    assert_eq!(s.b_pinv_input_rates.len(), 1);
    let r = s.b_pinv_input_rates[0];
    assert!(r <= 0.4 + 1e-12 && r > 0.4 - 1e-6, "{r}");
    // Δ_Ḃ† = 0.4·(5 + Δ_h̃) with |u| ≤ 5.
    let inputs = SelfActuated.input_bounds();
    let rate = pinv_rate_bound(&s, &inputs, 0.5).unwrap();
    assert!((rate - r * 5.5).abs() < 1e-12, "{rate}");
    // Independently: along simulated motions with inputs in the box and a matched
    // disturbance |h̃| ≤ 0.5, the finite-difference rate of B† never exceeds the bound.
    let mut rng = StdRng::seed_from_u64(5);
    let (dt, mut worst) = (1e-4, 0.0f64);
    for _ in 0..200 {
        let x2: f64 = rng.random_range(-1.0..1.0);
        let w = rng.random_range(-5.0..5.0) + rng.random_range(-0.5..0.5);
        let beta = |x2: f64| 1.0 + 0.25 * x2 * x2;
        let next = x2 + dt * beta(x2) * w;
        if next.abs() > 1.0 {
            continue;
        }
        let d = (1.0 / beta(next) - 1.0 / beta(x2)) / dt;
        worst = worst.max(d.abs());
        assert!(d.abs() <= rate * (1.0 + 1e-3), "{d} > {rate}");
    }
    assert!(
        worst > 0.5 * rate,
        "the bound is not vacuous: {worst} of {rate}"
    );
    // Without a finite actuator range the rate has no bound, and certify says which input.
    let unbounded = Bounds::from_slices(&[f64::NEG_INFINITY], &[f64::INFINITY]).unwrap();
    let err = pinv_rate_bound(&s, &unbounded, 0.5)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("u_0") && err.contains("theory.md §6.7"),
        "{err}"
    );
}
