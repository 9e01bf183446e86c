//! Properties every built-in model must have, checked at random states inside its bounds
//! (positions drawn from `[−5, 5]²`):
//!
//! * the analytic `∂f/∂x` and `∂B/∂x_k` agree with central differences (`cl1::numerics`);
//! * `B† B = I_m`, `B⊥ᵀ B = 0`, `B⊥ᵀ B⊥ = I_{n−m}` and `B B† + B⊥ B⊥ᵀ = I_n`;
//! * the closed-form `B†` equals the trait's SVD default, and the closed-form `B⊥` spans the
//!   same subspace as the SVD default (an annihilator is unique only up to rotation, so the
//!   projectors `B⊥ B⊥ᵀ` are compared);
//! * the specialised `dynamics` equals the generic `f(x) + B(x) u`.
//!
//! The trait defaults are reached through [`TraitDefaults`], a wrapper that forwards only the
//! required methods, so every provided method runs the framework's generic implementation.

use approx::assert_relative_eq;
use cl1::numerics::{central_jacobian, central_matrix_derivative};
use cl1::{Bounds, ControlAffineSystem};
use cl1_systems::{DubinsCar, PlanarQuadrotor};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// A system seen through the required trait methods only.
#[derive(Debug)]
struct TraitDefaults<'a>(&'a dyn ControlAffineSystem);

impl ControlAffineSystem for TraitDefaults<'_> {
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

/// The point of `bounds` at unit coordinates `unit`, with infinite ends (the positions)
/// replaced by `±5`.
fn point_in(bounds: &Bounds, unit: &[f64]) -> DVector<f64> {
    let finite_or = |v: f64, fallback: f64| if v.is_finite() { v } else { fallback };
    DVector::from_iterator(
        bounds.dim(),
        (0..bounds.dim()).map(|i| {
            let (lo, hi) = (
                finite_or(bounds.lower[i], -5.0),
                finite_or(bounds.upper[i], 5.0),
            );
            lo + unit[i] * (hi - lo)
        }),
    )
}

fn unit_samples(len: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.0..=1.0f64, len)
}

fn check_jacobians(system: &dyn ControlAffineSystem, x: &DVector<f64>) {
    let (n, m) = (system.state_dim(), system.input_dim());
    let analytic = system
        .analytic_jacobians()
        .expect("built-in models are analytic");

    let (mut df, mut df_numeric, mut df_trait) = (
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 0),
    );
    analytic.df_dx(x, &mut df);
    central_jacobian(n, x, &mut df_numeric, |x, y| system.f(x, y));
    system.df_dx(x, &mut df_trait);
    assert_eq!(df.shape(), (n, n));
    assert_relative_eq!(df, df_numeric, epsilon = 1e-7, max_relative = 1e-6);
    assert_eq!(
        df_trait, df,
        "the trait's df_dx must dispatch to the analytic one"
    );

    for k in 0..n {
        let (mut db, mut db_numeric) =
            (DMatrix::from_element(1, 1, f64::NAN), DMatrix::zeros(0, 0));
        analytic.db_dx(x, k, &mut db);
        central_matrix_derivative(n, m, x, k, &mut db_numeric, |x, b| system.b(x, b));
        assert_eq!(db.shape(), (n, m));
        assert_relative_eq!(db, db_numeric, epsilon = 1e-7, max_relative = 1e-6);
        if analytic.input_matrix_is_constant() {
            assert!(
                db_numeric.amax() < 1e-9,
                "a model claiming constant B must have ∂B/∂x = 0"
            );
        }
    }
}

fn check_input_matrix_factors(system: &dyn ControlAffineSystem, x: &DVector<f64>) {
    let (n, m) = (system.state_dim(), system.input_dim());
    let defaults = TraitDefaults(system);
    let (mut b, mut b_pinv, mut b_perp) = (
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 0),
    );
    system.b(x, &mut b);
    system.b_pinv(x, &mut b_pinv);
    system.b_perp(x, &mut b_perp);
    assert_eq!(b.shape(), (n, m));
    assert_eq!(b_pinv.shape(), (m, n));
    assert_eq!(b_perp.shape(), (n, n - m));

    assert_relative_eq!(&b_pinv * &b, DMatrix::identity(m, m), epsilon = 1e-12);
    assert_relative_eq!(
        b_perp.transpose() * &b,
        DMatrix::zeros(n - m, m),
        epsilon = 1e-12
    );
    assert_relative_eq!(
        b_perp.transpose() * &b_perp,
        DMatrix::identity(n - m, n - m),
        epsilon = 1e-12
    );
    let projectors = &b * &b_pinv + &b_perp * b_perp.transpose();
    assert_relative_eq!(projectors, DMatrix::identity(n, n), epsilon = 1e-12);

    let (mut svd_pinv, mut svd_perp) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
    defaults.b_pinv(x, &mut svd_pinv);
    defaults.b_perp(x, &mut svd_perp);
    assert_relative_eq!(b_pinv, svd_pinv, epsilon = 1e-12, max_relative = 1e-10);
    assert_relative_eq!(
        &b_perp * b_perp.transpose(),
        &svd_perp * svd_perp.transpose(),
        epsilon = 1e-12
    );
    assert_relative_eq!(
        b.pseudo_inverse(1e-12).unwrap(),
        b_pinv,
        epsilon = 1e-12,
        max_relative = 1e-10
    );
}

fn check_dynamics(system: &dyn ControlAffineSystem, x: &DVector<f64>, u: &DVector<f64>) {
    let (mut fast, mut generic) = (DVector::zeros(system.state_dim()), DVector::zeros(0));
    system.dynamics(x, u, &mut fast);
    let mut f = DVector::zeros(0);
    TraitDefaults(system).f(x, &mut f);
    generic.clone_from(&f);
    let mut b = DMatrix::zeros(0, 0);
    system.b(x, &mut b);
    generic.gemv(1.0, &b, u, 1.0);
    assert_relative_eq!(fast, generic, epsilon = 1e-12, max_relative = 1e-12);
}

fn check_model(system: &dyn ControlAffineSystem, unit_x: &[f64], unit_u: &[f64]) {
    let x = point_in(&system.state_bounds(), unit_x);
    let u = point_in(&system.input_bounds(), unit_u);
    assert!(system.state_bounds().contains(&x) && system.input_bounds().contains(&u));
    check_jacobians(system, &x);
    check_input_matrix_factors(system, &x);
    check_dynamics(system, &x, &u);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn dubins_car_has_the_model_properties(x in unit_samples(4), u in unit_samples(2)) {
        check_model(&DubinsCar::default(), &x, &u);
    }

    #[test]
    fn planar_quadrotor_has_the_model_properties(x in unit_samples(6), u in unit_samples(2)) {
        check_model(&PlanarQuadrotor::default(), &x, &u);
    }

    /// The properties do not depend on the default physical constants.
    #[test]
    fn planar_quadrotor_with_other_constants_has_the_model_properties(
        x in unit_samples(6),
        u in unit_samples(2),
        mass in 0.1..3.0f64,
        inertia in 1e-3..0.1f64,
        arm in 0.05..0.5f64,
        gravity in 1.0..20.0f64,
    ) {
        let params = cl1_systems::PlanarQuadrotorParams { mass, inertia, arm, gravity, ..Default::default() };
        check_model(&PlanarQuadrotor::new(params).unwrap(), &x, &u);
    }
}

/// The properties fail for a wrong closed form: a guard that the checks above can fail.
#[test]
#[should_panic(expected = "assert_relative_eq!(&b_pinv * &b,")]
fn a_wrong_pseudo_inverse_is_caught() {
    #[derive(Debug)]
    struct WrongPinv(PlanarQuadrotor);
    impl ControlAffineSystem for WrongPinv {
        fn name(&self) -> &str {
            "wrong"
        }
        fn state_dim(&self) -> usize {
            6
        }
        fn input_dim(&self) -> usize {
            2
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
            [0, 1]
        }
        fn analytic_jacobians(&self) -> Option<&dyn cl1::AnalyticJacobians> {
            self.0.analytic_jacobians()
        }
        fn b_pinv(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
            self.0.b_pinv(x, out);
            out[(0, 5)] *= -1.0; // swaps the sign of the moment row: B†B ≠ I.
        }
    }
    check_model(&WrongPinv(PlanarQuadrotor::default()), &[0.5; 6], &[0.5; 2]);
}

/// The closed-form drift enclosures contain `f` and `|∂f/∂x|` at every sampled state of
/// random cells.
#[test]
fn drift_enclosures_contain_the_sampled_drift_and_its_jacobian() {
    use cl1::numerics::Interval;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    let car = DubinsCar::new(Default::default()).unwrap();
    let quad = PlanarQuadrotor::new(Default::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(9);
    for sys in [&car as &dyn ControlAffineSystem, &quad] {
        let n = sys.state_dim();
        let bounds = sys
            .drift_bounds()
            .expect("built-in models enclose their drift");
        let b = sys.state_bounds();
        let (mut f, mut jac) = (DVector::zeros(n), DMatrix::zeros(n, n));
        let (mut range, mut abs) = (vec![Interval::point(0.0); n], DMatrix::zeros(n, n));
        let analytic = sys.analytic_jacobians().unwrap();
        for _ in 0..200 {
            let (mut lo, mut hi) = (DVector::zeros(n), DVector::zeros(n));
            for i in 0..n {
                let (l, h) = if b.lower[i].is_finite() {
                    (b.lower[i], b.upper[i])
                } else {
                    (-5.0, 5.0)
                };
                let width = (h - l) * rng.random_range(0.0..0.5);
                lo[i] = rng.random_range(l..=h - width);
                hi[i] = lo[i] + width;
            }
            let cell = Bounds::new(lo.clone(), hi.clone()).unwrap();
            bounds.drift_range(&cell, &mut range);
            bounds.drift_jacobian_abs(&cell, &mut abs);
            for _ in 0..50 {
                let x = DVector::from_fn(n, |i, _| rng.random_range(lo[i]..=hi[i]));
                sys.f(&x, &mut f);
                analytic.df_dx(&x, &mut jac);
                for i in 0..n {
                    assert!(
                        range[i].lo <= f[i] && f[i] <= range[i].hi,
                        "{} f_{i}",
                        sys.name()
                    );
                    for j in 0..n {
                        assert!(
                            jac[(i, j)].abs() <= abs[(i, j)],
                            "{} ∂f_{i}/∂x_{j}",
                            sys.name()
                        );
                    }
                }
            }
        }
    }
}
