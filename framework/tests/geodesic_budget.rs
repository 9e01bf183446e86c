//! The control step's bounded geodesic solve (`GeodesicSolver::solve_within`, issue 17), on
//! the shipped car and bug-trap metrics with seeded far pairs and cold starts:
//!
//! * a solve never spends more than `b + 1` energy evaluations;
//! * a capped solve keeps a curve between the geodesic and the starting curve: its energy is
//!   at most the straight line's (the cold start) and at least the converged solve's, and
//!   the energy and end covectors it reports are that curve's;
//! * repeated capped solves on the same pair continue the same descent: the energy never
//!   rises, and they end converged at the unbounded solve's energy;
//! * a budget that never binds changes nothing, to the last bit.

use cl1::ccm::{GeodesicSettings, GeodesicSolver, GeodesicStatus, Metric, MetricFile};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn metric(text: &str) -> Metric {
    let file: MetricFile = serde_json::from_str(text).unwrap();
    Metric::from_file(&file).unwrap()
}

/// Seeded pairs `(x_d, x)`.
type Pairs = Vec<(Vec<f64>, Vec<f64>)>;

/// `(label, metric, angle coordinates, seeded far pairs)` for each shipped system.
fn cases() -> Vec<(&'static str, Metric, Vec<usize>, Pairs)> {
    let mut rng = StdRng::seed_from_u64(17);
    let mut pairs = |n: usize, scale: &[f64]| -> Pairs {
        (0..20)
            .map(|_| {
                let xd: Vec<f64> = (0..n)
                    .map(|i| rng.random_range(-0.5..0.5) * scale[i])
                    .collect();
                let x: Vec<f64> = (0..n)
                    .map(|i| xd[i] + rng.random_range(-1.0..1.0) * scale[i])
                    .collect();
                (xd, x)
            })
            .collect()
    };
    let car_pairs = pairs(4, &[1.0, 1.0, 1.5, 0.5])
        .into_iter()
        .map(|(mut xd, mut x)| {
            xd[3] += 1.5;
            x[3] += 1.5;
            (xd, x)
        })
        .collect();
    let quad_pairs = pairs(6, &[0.5, 0.5, 0.5, 0.8, 0.8, 0.8]);
    vec![
        (
            "car",
            metric(include_str!("../../worlds/metrics/dubins_car.json")),
            vec![2],
            car_pairs,
        ),
        (
            "bug-trap quadrotor",
            metric(include_str!(
                "../../worlds/metrics/planar_quadrotor_bugtrap.json"
            )),
            vec![],
            quad_pairs,
        ),
    ]
}

#[test]
fn a_bounded_solve_spends_at_most_its_budget_plus_one_and_keeps_an_upper_bound() {
    for (label, metric, angles, pairs) in cases() {
        let mut capped = 0;
        for budget in [1, 2, 4, 8] {
            let mut bounded = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
            let mut full = bounded.clone();
            for (xd, x) in &pairs {
                bounded.reset();
                let before = bounded.stats().evaluations;
                let status = bounded.solve_within(&metric, xd, x, budget);
                let spent = bounded.stats().evaluations - before;
                assert!(spent <= budget as u64 + 1, "{label}, b = {budget}: {spent}");
                full.reset();
                full.solve(&metric, xd, x);
                let straight = bounded.straight_line_energy(&metric, xd, x);
                let e = bounded.energy();
                assert!(
                    e <= straight * (1.0 + 1e-12),
                    "{label}, b = {budget}: {e} above the straight line's {straight}"
                );
                assert!(
                    e >= full.energy() * (1.0 - 1e-9),
                    "{label}, b = {budget}: {e} below the geodesic's {}",
                    full.energy()
                );
                if status == GeodesicStatus::Capped {
                    capped += 1;
                    // What the law reads (energy, end covectors) describes the kept curve,
                    // even when the budget ran out inside a line search: evaluating that
                    // curve again gives the same numbers.
                    let (e, mu1, mu0) = (
                        bounded.energy(),
                        bounded.covector_end().to_vec(),
                        bounded.covector_start().to_vec(),
                    );
                    bounded.solve_within(&metric, xd, x, 1);
                    assert_eq!(e.to_bits(), bounded.energy().to_bits(), "{label}");
                    assert_eq!(mu1, bounded.covector_end(), "{label}, b = {budget}");
                    assert_eq!(mu0, bounded.covector_start(), "{label}, b = {budget}");
                }
            }
        }
        assert!(
            capped > 20,
            "{label}: the far pairs should spend small budgets"
        );
    }
}

#[test]
fn repeated_capped_solves_continue_one_descent_to_the_unbounded_answer() {
    for (label, metric, angles, pairs) in cases() {
        for (xd, x) in &pairs {
            let mut full = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
            full.solve(&metric, xd, x);
            let mut bounded = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
            let mut last = f64::INFINITY;
            let mut status = GeodesicStatus::Capped;
            for _ in 0..200 {
                status = bounded.solve_within(&metric, xd, x, 4);
                assert!(
                    bounded.energy() <= last * (1.0 + 1e-12),
                    "{label}: the energy rose from {last} to {}",
                    bounded.energy()
                );
                last = bounded.energy();
                if status != GeodesicStatus::Capped {
                    break;
                }
            }
            assert_ne!(status, GeodesicStatus::Capped, "{label}: never finished");
            assert_ne!(status, GeodesicStatus::Fallback, "{label}");
            let rel = (last - full.energy()).abs() / full.energy();
            assert!(rel < 1e-6, "{label}: {last} vs {} ({rel:e})", full.energy());
        }
    }
}

/// Along a slowly moving pair, as in a control loop, a budget that never binds changes
/// nothing: the same statuses and the same energies and covectors, to the last bit.
#[test]
fn a_budget_that_never_binds_changes_nothing() {
    for (label, metric, angles, pairs) in cases() {
        let (xd0, x0) = &pairs[0];
        let mut bounded = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
        let mut full = bounded.clone();
        for k in 0..300 {
            let s = k as f64 * 1e-3;
            let xd: Vec<f64> = xd0.iter().map(|v| v + 0.2 * s).collect();
            let x: Vec<f64> = (0..x0.len())
                .map(|i| xd[i] + 0.3 * (x0[i] - xd0[i]) * (-s).exp())
                .collect();
            let a = full.solve(&metric, &xd, &x);
            let b = bounded.solve_within(&metric, &xd, &x, 1000);
            assert_eq!(a, b, "{label}, step {k}");
            assert_eq!(
                full.energy().to_bits(),
                bounded.energy().to_bits(),
                "{label}"
            );
            assert_eq!(full.covector_end(), bounded.covector_end(), "{label}");
        }
        assert_eq!(bounded.stats().capped, 0, "{label}");
        assert_eq!(full.stats(), bounded.stats(), "{label}");
    }
}
