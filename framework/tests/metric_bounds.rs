//! Rigorous bounds of the metric's quantities by branch and bound (`cl1::ccm::metric_bounds`)
//! against dense sampling: for the shipped car and bug-trap quadrotor metrics every rigorous
//! supremum is at least the sampled maximum and within 2 % of it, every rigorous infimum at
//! most the sampled minimum and within 2 %; a narrow peak that a coarse grid misses is
//! bounded; the searches are fast (timings printed).

use std::path::Path;
use std::time::Instant;

use cl1::ControlAffineSystem;
use cl1::ccm::{
    Basis, BoundStatus, Metric, MetricFile, RigorousBound, rigorous_alpha, rigorous_w_check,
    sup_block_lambda_max, sup_diagonal, sup_m_quadratic, w_lower_bound, w_upper_bound,
};
use cl1::certify::{DirectionMethod, TubeDirections};
use cl1::numerics::Bounds;
use cl1_systems::{DubinsCar, DubinsCarParams, PlanarQuadrotor, PlanarQuadrotorParams};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn load(name: &str) -> Metric {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../worlds/metrics")
        .join(format!("{name}.json"));
    let file: MetricFile = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    Metric::from_file(&file).unwrap()
}

/// Dense sampled extremes of every quantity the bounds cover.
struct Sampled {
    w_max: f64,
    w_min: f64,
    diag_max: Vec<f64>,
    block_max: f64,
    m_quadratic_max: f64,
}

/// `samples` uniform states of the metric's coordinates (a periodic one over `[−π, π]`).
fn sample(metric: &Metric, position: [usize; 2], b: &DMatrix<f64>, samples: usize) -> Sampled {
    let n = metric.state_dim();
    let coords = metric.coordinates().to_vec();
    let domain = metric.domain();
    let mut rng = StdRng::seed_from_u64(11);
    let mut s = Sampled {
        w_max: f64::NEG_INFINITY,
        w_min: f64::INFINITY,
        diag_max: vec![f64::NEG_INFINITY; n],
        block_max: f64::NEG_INFINITY,
        m_quadratic_max: f64::NEG_INFINITY,
    };
    let mut x = DVector::zeros(n);
    for _ in 0..samples {
        for (j, &i) in coords.iter().enumerate() {
            let (lo, hi) = if metric.basis().is_periodic(j) {
                (-std::f64::consts::PI, std::f64::consts::PI)
            } else {
                (domain.lower[i], domain.upper[i])
            };
            x[i] = rng.random_range(lo..=hi);
        }
        let w = metric.w(&x);
        let eig = w.clone().symmetric_eigenvalues();
        s.w_max = s.w_max.max(eig.max());
        s.w_min = s.w_min.min(eig.min());
        for i in 0..n {
            s.diag_max[i] = s.diag_max[i].max(w[(i, i)]);
        }
        let block = w.select_rows(&position).select_columns(&position);
        s.block_max = s.block_max.max(block.symmetric_eigenvalues().max());
        let m = w.cholesky().unwrap().inverse();
        let q = b.transpose() * m * b;
        s.m_quadratic_max = s.m_quadratic_max.max(q.symmetric_eigenvalues().max());
    }
    s
}

fn timed(what: &str, name: &str, f: impl FnOnce() -> RigorousBound) -> RigorousBound {
    let start = Instant::now();
    let r = f();
    eprintln!(
        "{name}: {what} = {:.6e} (attained {:.6e}), {} cells, converged {}, {:.3} s",
        r.value,
        r.attained,
        r.cells,
        r.converged,
        start.elapsed().as_secs_f64()
    );
    assert!(r.converged, "{name}: {what} did not converge: {r:?}");
    assert!(
        start.elapsed().as_secs_f64() < 2.0,
        "{name}: {what} took {:?}",
        start.elapsed()
    );
    r
}

fn check_sup(name: &str, what: &str, rigorous: f64, sampled: f64) {
    assert!(
        rigorous >= sampled,
        "{name}: rigorous {what} {rigorous} below the sampled maximum {sampled}"
    );
    assert!(
        rigorous <= 1.02 * sampled,
        "{name}: rigorous {what} {rigorous} more than 2 % above the sampled maximum {sampled}"
    );
}

fn check_shipped(name: &str, metric: &Metric, position: [usize; 2], b: &DMatrix<f64>) {
    let start = Instant::now();
    let s = sample(metric, position, b, 200_000);
    eprintln!(
        "{name}: 200 000 samples in {:.2} s",
        start.elapsed().as_secs_f64()
    );
    let upper = timed("w_upper", name, || w_upper_bound(metric).unwrap());
    check_sup(name, "w_upper", upper.value, s.w_max);
    let lower = timed("w_lower", name, || w_lower_bound(metric).unwrap());
    assert!(
        lower.value <= s.w_min && lower.value >= 0.98 * s.w_min,
        "{name}: rigorous w_lower {} vs sampled minimum {}",
        lower.value,
        s.w_min
    );
    for i in 0..metric.state_dim() {
        let d = timed(&format!("sup W_{i}{i}"), name, || {
            sup_diagonal(metric, i).unwrap()
        });
        check_sup(name, &format!("sup W_{i}{i}"), d.value, s.diag_max[i]);
    }
    let block = timed("sup λ_max(PWPᵀ)", name, || {
        sup_block_lambda_max(metric, position).unwrap()
    });
    check_sup(name, "sup λ_max(PWPᵀ)", block.value, s.block_max);
    let mq = timed("sup λ_max(BᵀMB)", name, || {
        sup_m_quadratic(metric, b).unwrap()
    });
    check_sup(name, "sup λ_max(BᵀMB)", mq.value, s.m_quadratic_max);

    let (a_lo, a_hi, converged) = rigorous_alpha(metric).unwrap();
    assert!(converged);
    assert_eq!(a_lo, 1.0 / upper.value);
    assert_eq!(a_hi, 1.0 / lower.value);
    let (w_lo, w_hi) = metric.w_bounds();
    eprintln!(
        "{name}: rigorous α̲ = {a_lo:.6e}, ᾱ = {a_hi:.6e}; stored α̲ = {:.6e}, ᾱ = {:.6e}; \
         stored w̲ {}, stored w̄ {}; sampled w ∈ [{:.6e}, {:.6e}]",
        metric.alpha_lower(),
        metric.alpha_upper(),
        if lower.value >= w_lo {
            "proven"
        } else {
            "not proven at 0.5 %"
        },
        if upper.value <= w_hi {
            "proven"
        } else {
            "not proven at 0.5 %"
        },
        s.w_min,
        s.w_max,
    );

    // The tube directions take the rigorous suprema with the factor formula unchanged.
    let dirs = TubeDirections::of(metric, position);
    assert_eq!(dirs.method, DirectionMethod::BranchAndBound);
    let scale = metric.alpha_lower().sqrt();
    let expected = (scale * block.value.sqrt()).min(1.0);
    assert!((dirs.position_factor - expected).abs() <= 1e-12 * expected);
    for i in 0..metric.state_dim() {
        let d = sup_diagonal(metric, i).unwrap().value;
        assert!(dirs.coordinate_factors[i] >= (scale * s.diag_max[i].sqrt()).min(1.0));
        assert!((dirs.coordinate_factors[i] - (scale * d.sqrt()).min(1.0)).abs() <= 1e-12);
    }
}

#[test]
fn shipped_car_metric_bounds_are_rigorous_and_tight() {
    let metric = load("dubins_car");
    let car = DubinsCar::new(DubinsCarParams::default()).unwrap();
    let mut b = DMatrix::zeros(4, 2);
    car.b(&DVector::from_vec(vec![0.0, 0.0, 0.3, 1.5]), &mut b);
    check_shipped("dubins_car", &metric, [0, 1], &b);
}

#[test]
fn shipped_bugtrap_quadrotor_metric_bounds_are_rigorous_and_tight() {
    let metric = load("planar_quadrotor_bugtrap");
    let quad = PlanarQuadrotor::new(PlanarQuadrotorParams::default()).unwrap();
    let mut b = DMatrix::zeros(6, 2);
    quad.b(&DVector::zeros(6), &mut b);
    check_shipped("planar_quadrotor_bugtrap", &metric, [0, 1], &b);
}

/// `W = [[p(z), 0.3], [0.3, 1]]` with `p = 100 − 1000((z₁ − 0.31)² + (z₂ − 0.17)²)` on
/// `[−1, 1]²`: `λ_max` peaks sharply near `(0.31, 0.17)`, between the nodes of a 5-point grid
/// (`±1, ±0.5, 0`), whose maximum is far below the peak (a grid × 1.02 is no bound). `W` is
/// indefinite away from the peak, which the upper bound does not need.
#[test]
fn a_narrow_peak_between_grid_nodes_is_bounded() {
    let basis = Basis::Polynomial {
        coordinates: vec![0, 1],
        degree: 2,
    };
    // Monomials 1, z1, z2, z1², z1 z2, z2².
    let (c1, c2, s) = (0.31, 0.17, 1000.0);
    let scalar = [
        100.0 - s * (c1 * c1 + c2 * c2),
        2.0 * s * c1,
        2.0 * s * c2,
        -s,
        0.0,
        -s,
    ];
    let mut coefficients: Vec<DMatrix<f64>> = scalar
        .iter()
        .map(|&a| DMatrix::from_row_slice(2, 2, &[a, 0.0, 0.0, 0.0]))
        .collect();
    coefficients[0] += DMatrix::from_row_slice(2, 2, &[0.0, 0.3, 0.3, 1.0]);
    let domain = Bounds::from_slices(&[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    let metric = Metric::new("test", basis, coefficients, 1.0, (1.0, 100.0), domain).unwrap();
    let lambda_max = |z: [f64; 2]| {
        metric
            .w(&DVector::from_vec(z.to_vec()))
            .symmetric_eigenvalues()
            .max()
    };
    let nodes = [-1.0, -0.5, 0.0, 0.5, 1.0];
    let grid = nodes
        .iter()
        .flat_map(|&a| nodes.iter().map(move |&b| [a, b]))
        .map(lambda_max)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut rng = StdRng::seed_from_u64(3);
    let dense = (0..200_000)
        .map(|_| lambda_max([rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)]))
        .fold(f64::NEG_INFINITY, f64::max);
    let r = w_upper_bound(&metric).unwrap();
    eprintln!(
        "narrow peak: grid max {grid:.4}, dense max {dense:.4}, rigorous {:.4} ({} cells)",
        r.value, r.cells
    );
    assert!(grid * 1.02 < 0.5 * dense, "the grid must miss the peak");
    assert!(r.converged);
    assert!(r.value >= dense && r.value >= lambda_max([c1, c2]));
    assert!(r.value <= 1.005 * lambda_max([c1, c2]) + 1e-9);
    let d = sup_diagonal(&metric, 0).unwrap();
    assert!(d.value >= 100.0 && d.value <= 100.5, "{d:?}");
    // Its λ_min is far below zero in the corners; the rigorous infimum says so.
    let low = w_lower_bound(&metric).unwrap();
    assert!(low.value < 0.0 && low.value <= low.attained);
    let b = DMatrix::identity(2, 2);
    assert!(sup_m_quadratic(&metric, &b).is_err());
}

/// A constant metric: exact values in one evaluation.
#[test]
fn a_constant_metric_is_exact() {
    let w = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.5]);
    let eig = w.clone().symmetric_eigenvalues();
    let metric = Metric::new(
        "test",
        Basis::Constant,
        vec![w.clone()],
        1.0,
        (eig.min(), eig.max()),
        Bounds::unbounded(3),
    )
    .unwrap();
    let upper = w_upper_bound(&metric).unwrap();
    let lower = w_lower_bound(&metric).unwrap();
    assert_eq!((upper.cells, lower.cells), (1, 1));
    assert!(upper.converged && lower.converged);
    assert!((upper.value - eig.max()).abs() < 1e-14);
    assert!((lower.value - eig.min()).abs() < 1e-14);
    assert_eq!(sup_diagonal(&metric, 1).unwrap().value, 2.0);
    let top = sup_block_lambda_max(&metric, [0, 1]).unwrap().value;
    let block = w
        .view((0, 0), (2, 2))
        .into_owned()
        .symmetric_eigenvalues()
        .max();
    assert!((top - block).abs() < 1e-14);
    let b = DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]);
    assert!((sup_m_quadratic(&metric, &b).unwrap().value - 2.0).abs() < 1e-14);
    let (a_lo, a_hi, converged) = rigorous_alpha(&metric).unwrap();
    assert!(converged && (a_lo - 1.0 / eig.max()).abs() < 1e-15);
    assert!((a_hi - 1.0 / eig.min()).abs() < 1e-14);
}

/// A box without a finite range in a coordinate `W` depends on is refused.
#[test]
fn an_unbounded_coordinate_is_refused() {
    let basis = Basis::Polynomial {
        coordinates: vec![0],
        degree: 1,
    };
    let metric = Metric::new(
        "test",
        basis,
        vec![DMatrix::identity(1, 1), DMatrix::identity(1, 1)],
        1.0,
        (1.0, 2.0),
        Bounds::unbounded(1),
    )
    .unwrap();
    let e = w_upper_bound(&metric).unwrap_err().to_string();
    assert!(e.contains("finite box"), "{e}");
}

/// The verification's rigorous check: the shipped metrics' stored bounds are proven (at the
/// finer tolerances where 0.5 % does not decide); a stored `w̄` below a value of `λ_max(W)` is
/// found violated, a stored `w̲` far below the infimum proven.
#[test]
fn stored_bounds_are_checked_rigorously() {
    for name in ["dubins_car", "planar_quadrotor_bugtrap", "planar_quadrotor"] {
        let metric = load(name);
        let start = Instant::now();
        let check = rigorous_w_check(&metric).unwrap();
        eprintln!(
            "{name}: rigorous w ∈ [{:.6e}, {:.6e}] (rel_tol {:?}) vs stored {:?}: {:?}/{:?}, \
             {:.2} s",
            check.w_lower,
            check.w_upper,
            check.rel_tol,
            metric.w_bounds(),
            check.lower_status,
            check.upper_status,
            start.elapsed().as_secs_f64()
        );
        assert!(check.verified() && check.converged, "{name}: {check:?}");
        assert!(check.w_lower >= metric.w_bounds().0 && check.w_upper <= metric.w_bounds().1);
    }
    let metric = load("dubins_car");
    let (lo, hi) = metric.w_bounds();
    // 0.99 w̄ = 18.28, below the sampled maximum 18.3679.
    let wrong = metric.clone().with_w_bounds(0.5 * lo, 0.99 * hi).unwrap();
    let check = rigorous_w_check(&wrong).unwrap();
    assert_eq!(check.lower_status, BoundStatus::Proven);
    assert_eq!(check.upper_status, BoundStatus::Violated, "{check:?}");
    assert!(!check.verified());
}
