//! Issue #29, deliverable 6(c) and 3: the energy the CCM law uses is a proven upper bound of
//! the curve's energy, and the curve stays in the set the certificate is proven on.
//!
//! (c) On 1000 random pairs per shipped metric (the car's and the bug trap's), at three
//! scales of the offset, the solver's [`GeodesicSolver::energy_bound`] is at least an
//! independent fine quadrature of the same curve (composite 4-point Gauss–Legendre on 2500
//! panels, 10⁴ points; its own error on these smooth integrands is far below the 10⁻¹⁰
//! relative slack allowed). (3) With a proven set that the descended curve leaves, the solver
//! replaces it by the straight line (counted), whose every point lies in the set, and the
//! energy it reports is still an upper bound.

use cl1::ccm::{
    GeodesicSettings, GeodesicSolver, GeodesicStatus, Metric, MetricFile, MetricWorkspace,
    ProvenSet, chebyshev_values,
};
use cl1::numerics::Bounds;
use cl1::numerics::{small_cholesky, small_cholesky_solve};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn metric(text: &str) -> Metric {
    let file: MetricFile = serde_json::from_str(text).unwrap();
    Metric::from_file(&file).unwrap()
}

struct Fine {
    n: usize,
    ws: MetricWorkspace,
    w: DMatrix<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
    mv: Vec<f64>,
    tv: Vec<f64>,
    dv: Vec<f64>,
}

impl Fine {
    fn new(metric: &Metric, d: usize) -> Self {
        let n = metric.state_dim();
        Self {
            n,
            ws: metric.workspace(),
            w: DMatrix::zeros(n, n),
            x: vec![0.0; n],
            v: vec![0.0; n],
            mv: vec![0.0; n],
            tv: vec![0.0; d + 1],
            dv: vec![0.0; d + 1],
        }
    }
    /// composite 4-point GL, `panels` panels over s.
    fn energy(&mut self, metric: &Metric, coeffs: &[f64], d: usize, panels: usize) -> f64 {
        let g = [
            (-0.8611363115940526, 0.3478548451374538),
            (-0.3399810435848563, 0.6521451548625461),
            (0.3399810435848563, 0.6521451548625461),
            (0.8611363115940526, 0.3478548451374538),
        ];
        let n = self.n;
        let h = 1.0 / panels as f64;
        let mut total = 0.0;
        for p in 0..panels {
            let mid = (p as f64 + 0.5) * h;
            for &(u, wt) in &g {
                let s = mid + 0.5 * h * u;
                chebyshev_values(d, 2.0 * s - 1.0, &mut self.tv, &mut self.dv);
                for i in 0..n {
                    let (mut a, mut b) = (0.0, 0.0);
                    for k in 0..=d {
                        a += coeffs[k * n + i] * self.tv[k];
                        b += coeffs[k * n + i] * self.dv[k];
                    }
                    self.x[i] = a;
                    self.v[i] = 2.0 * b;
                }
                metric.eval(&self.x, &mut self.ws, &mut self.w, None);
                assert!(small_cholesky(&mut self.w));
                self.mv.copy_from_slice(&self.v);
                small_cholesky_solve(&self.w, &mut self.mv);
                let f: f64 = self.v.iter().zip(&self.mv).map(|(a, b)| a * b).sum();
                total += 0.5 * h * wt * f;
            }
        }
        total
    }
}

/// Points of the independent quadrature: 2500 panels of 4 Gauss–Legendre nodes.
const PANELS: usize = 2500;
/// Pairs per metric.
const PAIRS: usize = 1000;

/// The car's (angle θ = x_2) and the bug trap's metrics, with a reference state drawn from
/// the shipped worlds' state bounds.
fn cases() -> Vec<(&'static str, Metric, Vec<usize>)> {
    vec![
        (
            "car",
            metric(include_str!("../../worlds/metrics/dubins_car.json")),
            vec![2usize],
        ),
        (
            "quad",
            metric(include_str!(
                "../../worlds/metrics/planar_quadrotor_bugtrap.json"
            )),
            vec![],
        ),
    ]
}

fn reference(label: &str, rng: &mut StdRng) -> Vec<f64> {
    if label == "car" {
        vec![
            0.0,
            0.0,
            rng.random_range(-3.1..3.1),
            rng.random_range(1.0..2.0),
        ]
    } else {
        vec![
            0.0,
            0.0,
            rng.random_range(-0.5..0.5),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.8..0.8),
            rng.random_range(-0.8..0.8),
        ]
    }
}

#[test]
fn the_law_energy_is_above_a_fine_quadrature_of_the_curve() {
    for (label, metric, angles) in cases() {
        let n = metric.state_dim();
        let mut rng = StdRng::seed_from_u64(29);
        let mut solver = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
        let d = solver.degree();
        let mut fine = Fine::new(&metric, d);
        let (mut below_quadrature, mut tightest) = (0, f64::INFINITY);
        for k in 0..PAIRS {
            let scale = [0.02, 0.2, 1.0][k % 3];
            let xd = reference(label, &mut rng);
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    let half = if i == 3 && label == "car" { 0.5 } else { 1.0 };
                    xd[i] + scale * half * rng.random_range(-1.0..1.0)
                })
                .collect();
            solver.reset();
            solver.solve(&metric, &xd, &x);
            let c = solver.coefficients().to_vec();
            let exact = fine.energy(&metric, &c, d, PANELS);
            let bound = solver.energy_bound();
            assert!(
                bound >= exact * (1.0 - 1e-10),
                "{label}, pair {k}: bound {bound} below the fine quadrature {exact}"
            );
            tightest = tightest.min(bound / exact);
            below_quadrature += usize::from(solver.energy() < exact);
        }
        // The bound is not vacuous: within 1 % of the energy on the tightest pair.
        assert!(tightest < 1.01, "{label}: tightest bound/energy {tightest}");
        // The descent's quadrature alone would not do: it lies below the curve's energy on
        // some pairs (what the bound is for).
        assert!(
            below_quadrature > 0,
            "{label}: the quadrature was never below"
        );
    }
}

#[test]
fn a_curve_leaving_the_proven_set_is_replaced_by_the_line_inside_it() {
    let (_, metric, angles) = cases().remove(0);
    let mut solver = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
    let d = solver.degree();
    let mut fine = Fine::new(&metric, d);
    // A pair whose geodesic bends in v: find one on the car's metric, then prove over the
    // box spanned by the two end points only (so the bent curve leaves it, the line does not).
    let mut rng = StdRng::seed_from_u64(30);
    let (xd, x, bent) = (0..200)
        .find_map(|_| {
            let xd = reference("car", &mut rng);
            let x: Vec<f64> = (0..4)
                .map(|i| xd[i] + 0.8 * rng.random_range(-1.0..1.0))
                .collect();
            solver.reset();
            solver.solve(&metric, &xd, &x);
            let c = solver.coefficients();
            // v along the curve at 101 points: does it leave [min, max] of the end points?
            let (lo, hi) = (xd[3].min(x[3]), xd[3].max(x[3]));
            let mut tv = vec![0.0; d + 1];
            let mut dv = vec![0.0; d + 1];
            let leaves = (0..=100).any(|j| {
                chebyshev_values(d, -1.0 + 0.02 * j as f64, &mut tv, &mut dv);
                let v: f64 = (0..=d).map(|k| c[k * 4 + 3] * tv[k]).sum();
                v < lo - 1e-6 || v > hi + 1e-6
            });
            leaves.then(|| (xd.clone(), x.clone(), c.to_vec()))
        })
        .expect("a pair whose geodesic leaves the box of its end points in v");
    assert!(bent.iter().any(|&c| c != 0.0));
    let mut theta_x = x[2];
    theta_x = xd[2] + (theta_x - xd[2] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    // (10⁻⁹ of slack: the enclosures are widened against rounding.)
    let lower = [xd[0].min(x[0]), xd[1].min(x[1]), -10.0, xd[3].min(x[3])].map(|v| v - 1e-9);
    let upper = [xd[0].max(x[0]), xd[1].max(x[1]), 10.0, xd[3].max(x[3])].map(|v| v + 1e-9);
    let set = Bounds::from_slices(&lower, &upper).unwrap();
    let mut solver = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
    solver
        .set_proven_set(Some(ProvenSet {
            bounds: set,
            alpha_upper: metric.alpha_upper(),
        }))
        .unwrap();
    solver.reset();
    let status = solver.solve(&metric, &xd, &x);
    let stats = solver.stats();
    assert_eq!(status, GeodesicStatus::Fallback);
    assert_eq!(stats.proof_fallbacks, 1, "{stats:?}");
    assert_eq!(stats.fallbacks, 0, "{stats:?}");
    assert_eq!(stats.outside_proven_set, 0, "{stats:?}");
    assert_eq!(stats.unbounded, 0, "{stats:?}");
    assert_eq!(solver.inside_proven_set(), Some(true));
    // The curve is the straight line from x_d to x (θ shifted to the nearest turn).
    let c = solver.coefficients().to_vec();
    let end = [x[0], x[1], theta_x, x[3]];
    for i in 0..4 {
        assert!((c[i] - 0.5 * (end[i] + xd[i])).abs() < 1e-12);
        assert!((c[4 + i] - 0.5 * (end[i] - xd[i])).abs() < 1e-12);
        assert!((2..=d).all(|k| c[k * 4 + i] == 0.0));
    }
    let exact = fine.energy(&metric, &c, d, PANELS);
    assert!(solver.energy_bound() >= exact * (1.0 - 1e-10));
    // A set that excludes an end point: the line cannot be shown inside, and that is counted.
    let mut far = lower;
    far[3] = upper[3] + 0.1;
    let beyond = Bounds::from_slices(&far, &[upper[0], upper[1], 10.0, upper[3] + 0.2]).unwrap();
    solver
        .set_proven_set(Some(ProvenSet {
            bounds: beyond,
            alpha_upper: metric.alpha_upper(),
        }))
        .unwrap();
    solver.solve(&metric, &xd, &x);
    assert_eq!(solver.stats().outside_proven_set, 1);
    assert_eq!(solver.inside_proven_set(), Some(false));
    // ᾱ must be a positive number.
    let bad = Bounds::from_slices(&lower, &upper).unwrap();
    assert!(
        solver
            .set_proven_set(Some(ProvenSet {
                bounds: bad,
                alpha_upper: f64::NAN,
            }))
            .is_err()
    );
}
