//! The rigorous branch-and-bound suprema of the GP bound and of the GP mean, against dense
//! samples: never below them, within 5 % of them at a 1 % tolerance, on 1-D and 2-D data; a
//! narrow posterior-std peak a coarse sample misses; and the certificate's `gp_bounds` on the
//! shipped forest and quadrotor worlds (timed).

use std::path::Path;
use std::time::Instant;

use cl1::certify::{gp_bounds, tube_set};
use cl1::experiment::{FrozenHyperparameters, LearnedBatch};
use cl1::gp::{
    BoundReport, BoundSettings, MeanSupremumSettings, MultiOutputGp, SupremumMethod,
    UniformErrorBound, mean_suprema,
};
use cl1::numerics::branch_and_bound::SearchSettings;
use cl1::spec::Experiment;
use cl1::{Bounds, SquaredExponential};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const BNB: SupremumMethod = SupremumMethod::BranchAndBound {
    rel_tol: 0.01,
    max_cells: 200_000,
};

/// `n` noisy samples of a smooth function at uniform points of `domain` (one GP output per
/// function).
fn fit(
    n: usize,
    domain: &Bounds,
    kernel: &SquaredExponential,
    noise: f64,
    functions: &[fn(&[f64]) -> f64],
    seed: u64,
) -> MultiOutputGp {
    let d = domain.dim();
    let mut rng = StdRng::seed_from_u64(seed);
    let states = DMatrix::from_fn(d, n, |l, _| {
        rng.random_range(domain.lower[l]..=domain.upper[l])
    });
    let targets = DMatrix::from_fn(n, functions.len(), |k, i| {
        functions[i](states.column(k).as_slice()) + noise * rng.random_range(-1.0..1.0)
    });
    MultiOutputGp::fit(kernel, noise, (0..d).collect(), &states, &targets).unwrap()
}

/// The points of a dense grid of `per_axis` nodes per coordinate.
fn dense_grid(domain: &Bounds, per_axis: usize) -> Vec<Vec<f64>> {
    let d = domain.dim();
    let total = per_axis.pow(d as u32);
    (0..total)
        .map(|mut k| {
            (0..d)
                .map(|l| {
                    let i = k % per_axis;
                    k /= per_axis;
                    domain.lower[l]
                        + (domain.upper[l] - domain.lower[l]) * i as f64 / (per_axis - 1) as f64
                })
                .collect()
        })
        .collect()
}

/// Dense maxima of `σ_N`, of each `σ_{N,j}` (first output) and of the point bounds.
struct Dense {
    std: f64,
    entry_std: Vec<f64>,
    value: f64,
    gradient: f64,
}

fn dense_maxima(gp: &MultiOutputGp, bound: &UniformErrorBound, points: &[Vec<f64>]) -> Dense {
    let o = &gp.outputs()[0];
    let d = o.input_dim();
    let mut m = Dense {
        std: 0.0,
        entry_std: vec![0.0; d],
        value: 0.0,
        gradient: 0.0,
    };
    for z in points {
        let p = o.predict(z);
        m.std = m.std.max(p.variance.sqrt());
        for j in 0..d {
            m.entry_std[j] = m.entry_std[j].max(p.gradient_covariance[(j, j)].max(0.0).sqrt());
        }
        let b = bound.at(z);
        m.value = m.value.max(b.value);
        m.gradient = m.gradient.max(b.gradient);
    }
    m
}

/// The supremum's combination of per-entry std maxima (one output), as `supremum` does it.
fn combined_gradient(r: &BoundReport, entry_std: &[f64]) -> f64 {
    let c = &r.outputs[0].constants;
    entry_std
        .iter()
        .enumerate()
        .map(|(j, s)| (c.beta_entry.sqrt() * s + c.gamma_entry[j]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// B&B ≥ the dense maximum and ≤ 1.05× it, for the std, every entry std, and the combined
/// value and Jacobian bounds; returns the ratios.
fn check_against_dense(gp: &MultiOutputGp, domain: &Bounds, per_axis: usize) -> Vec<f64> {
    let bound =
        UniformErrorBound::new(gp, domain.clone(), BoundSettings::with_delta(0.01)).unwrap();
    let t = Instant::now();
    let r = bound.supremum(&BNB).unwrap();
    let elapsed = t.elapsed();
    assert!(r.rigorous && r.method == "branch_and_bound", "{r:?}");
    assert_eq!(r.converged, Some(true), "{r:?}");
    let dense = dense_maxima(gp, &bound, &dense_grid(domain, per_axis));
    let o = &r.outputs[0];
    let mut ratios = vec![o.std / dense.std];
    ratios.extend(o.entry_std.iter().zip(&dense.entry_std).map(|(a, b)| a / b));
    // The value bound of one output is monotone in σ: its dense maximum is the bound at the
    // dense std maximum; the Jacobian bound is compared with the same per-entry combination.
    ratios.push(r.value / dense.value);
    ratios.push(r.gradient / combined_gradient(&r, &dense.entry_std));
    eprintln!(
        "d = {}, N = {}: B&B / dense (σ, σ_j…, value, Jacobian) = {ratios:?}, {} cells, {elapsed:?}",
        domain.dim(),
        gp.len(),
        r.cells.unwrap()
    );
    for q in &ratios {
        assert!(*q >= 1.0 - 1e-12 && *q <= 1.05, "ratios {ratios:?}");
    }
    // Every point bound lies below the supremum of its combination.
    assert!(dense.gradient <= r.gradient * (1.0 + 1e-12));
    ratios
}

fn smooth_1d(x: &[f64]) -> f64 {
    (3.0 * x[0]).sin() + 0.5 * (5.0 * x[0]).cos()
}

fn smooth_2d(x: &[f64]) -> f64 {
    (2.0 * x[0]).sin() * (1.5 * x[1]).cos() + 0.3 * x[0] * x[1]
}

fn smooth_2d_b(x: &[f64]) -> f64 {
    0.5 * (x[0] - x[1]).cos() + 0.2 * x[1] * x[1]
}

#[test]
fn the_branch_and_bound_supremum_is_within_5_percent_of_a_dense_sample_in_1d() {
    let domain = Bounds::from_slices(&[0.0], &[2.0]).unwrap();
    let kernel = SquaredExponential::new(1.0, vec![0.4]).unwrap();
    let gp = fit(30, &domain, &kernel, 0.01, &[smooth_1d], 1);
    check_against_dense(&gp, &domain, 20_001);
}

#[test]
fn the_branch_and_bound_supremum_is_within_5_percent_of_a_dense_sample_in_2d() {
    let domain = Bounds::from_slices(&[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    let kernel = SquaredExponential::new(1.0, vec![0.5, 0.7]).unwrap();
    let gp = fit(60, &domain, &kernel, 0.01, &[smooth_2d], 2);
    check_against_dense(&gp, &domain, 400);
}

/// `(sup ‖μ‖, sup ‖∇μ‖_F)` over a dense grid.
fn dense_mean(gp: &MultiOutputGp, points: &[Vec<f64>]) -> (f64, f64) {
    let d = gp.input_coordinates().len();
    let mut g = vec![0.0; d];
    let (mut v, mut j) = (0.0f64, 0.0f64);
    for z in points {
        let (mut v2, mut j2) = (0.0, 0.0);
        for o in gp.outputs() {
            let m = o.mean_and_gradient(z, &mut g);
            v2 += m * m;
            j2 += g.iter().map(|a| a * a).sum::<f64>();
        }
        v = v.max(v2.sqrt());
        j = j.max(j2.sqrt());
    }
    (v, j)
}

/// The rigorous mean suprema at tolerance `rel_tol` are ≥ the dense maxima and within
/// `limit` of them; returns the ratios.
fn check_mean(
    gp: &MultiOutputGp,
    domain: &Bounds,
    per_axis: usize,
    rel_tol: f64,
    limit: f64,
) -> (f64, f64) {
    let mut settings = MeanSupremumSettings::default();
    settings.search.rel_tol = rel_tol;
    let t = Instant::now();
    let s = mean_suprema(gp, domain, &settings).unwrap();
    let elapsed = t.elapsed();
    assert!(
        s.rigorous && s.converged && s.method == "branch_and_bound",
        "{s:?}"
    );
    let (v, j) = dense_mean(gp, &dense_grid(domain, per_axis));
    let ratios = (s.value / v, s.jacobian / j);
    eprintln!(
        "d = {}, N = {}, {} outputs, tol {rel_tol}: mean B&B / dense (‖ν‖, ‖∂ν‖_F) = {ratios:?}, {} cells, {elapsed:?}",
        domain.dim(),
        gp.len(),
        gp.outputs().len(),
        s.cells
    );
    for q in [ratios.0, ratios.1] {
        assert!(q >= 1.0 - 1e-12 && q <= limit, "{ratios:?}");
    }
    ratios
}

/// At 1 % (within 5 %) and at 0.1 %, the tolerance `gp_bounds` uses for the mean (within
/// 0.2 %).
#[test]
fn rigorous_mean_suprema_are_within_5_percent_of_a_dense_sample() {
    let d1 = Bounds::from_slices(&[0.0], &[2.0]).unwrap();
    let k1 = SquaredExponential::new(1.0, vec![0.4]).unwrap();
    let d2 = Bounds::from_slices(&[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    let k2 = SquaredExponential::new(1.0, vec![0.5, 0.7]).unwrap();
    let cases = [
        (fit(30, &d1, &k1, 0.01, &[smooth_1d], 1), &d1, 20_001),
        (fit(60, &d2, &k2, 0.01, &[smooth_2d], 2), &d2, 400),
        // Two outputs combined: ‖μ‖ = (μ₁² + μ₂²)^{1/2}.
        (
            fit(60, &d2, &k2, 0.01, &[smooth_2d, smooth_2d_b], 3),
            &d2,
            400,
        ),
    ];
    for (gp, domain, per_axis) in &cases {
        check_mean(gp, domain, *per_axis, 0.01, 1.05);
        check_mean(gp, domain, *per_axis, 1e-3, 1.002);
    }
}

/// Data on a fine grid with one small gap, and a sparser stretch: the posterior std has a
/// narrow maximum in the gap and a field of lower bumps in the sparse stretch, where 50
/// samples plus compass search get stuck for many seeds; branch and bound does not.
#[test]
fn a_narrow_std_peak_a_coarse_sample_misses_is_bounded() {
    // Spacing 0.0023 (≈ ℓ/2) on [0, 0.7] without (0.4, 0.415); then 0.0085 (≈ 1.7ℓ) on
    // [0.7, 1]: a bumpy region of moderate std (a trap for local ascent) and a narrow gap.
    let mut xs: Vec<f64> = (0..=304)
        .map(|k| k as f64 * 0.0023)
        .filter(|x| !(0.4..0.415).contains(x))
        .collect();
    xs.extend((1..=35).map(|k| 0.7 + k as f64 * 0.0085));
    let states = DMatrix::from_fn(1, xs.len(), |_, k| xs[k]);
    let targets = DMatrix::from_fn(xs.len(), 1, |k, _| (20.0 * xs[k]).sin());
    let kernel = SquaredExponential::new(1.0, vec![0.005]).unwrap();
    let gp = MultiOutputGp::fit(&kernel, 0.01, vec![0], &states, &targets).unwrap();
    let domain = Bounds::from_slices(&[0.0], &[1.0]).unwrap();
    let bound =
        UniformErrorBound::new(&gp, domain.clone(), BoundSettings::with_delta(0.01)).unwrap();
    // 50 samples (plus compass search) per seed: the std maximum found, ×1.02.
    let coarse: Vec<f64> = (0..20)
        .map(|seed| {
            bound
                .supremum(&SupremumMethod::Sampled { samples: 50, seed })
                .unwrap()
                .outputs[0]
                .std
        })
        .collect();
    let bnb = bound.supremum(&BNB).unwrap();
    let dense = dense_maxima(&gp, &bound, &dense_grid(&domain, 20_001));
    let misses = coarse.iter().filter(|&&c| c < 0.9 * dense.std).count();
    eprintln!(
        "narrow peak: dense σ max {:.4}, sampled(50) per seed {coarse:.3?} ({misses}/20 below 0.9×), B&B {:.4} ({} cells)",
        dense.std,
        bnb.outputs[0].std,
        bnb.cells.unwrap()
    );
    // The peak is narrow: the gap's std is far above the std between the dense data.
    let between = (0..100)
        .map(|k| {
            gp.outputs()[0]
                .variance(&[0.3 + 0.0023 * k as f64 / 100.0])
                .sqrt()
        })
        .fold(0.0, f64::max);
    assert!(dense.std > 50.0 * between, "{} {between}", dense.std);
    let above_half = (0..=4000)
        .filter(|k| {
            gp.outputs()[0]
                .variance(&[0.39 + 0.04 * *k as f64 / 4000.0])
                .sqrt()
                > 0.5 * dense.std
        })
        .count() as f64
        * 0.04
        / 4000.0;
    assert!(
        above_half < 0.015,
        "the peak is {above_half} wide at half height"
    );
    // The coarse sample under-estimates for many seeds (here seed 4), even with its 2 %
    // margin; branch and bound never does.
    assert!(misses >= 5, "{coarse:?}");
    assert!(coarse[4] < 0.7 * dense.std, "{coarse:?}");
    assert!(bnb.rigorous && bnb.converged == Some(true));
    assert!(bnb.outputs[0].std >= dense.std && bnb.value >= dense.value);
    assert!(bnb.outputs[0].std <= 1.05 * dense.std);
}

/// An exhausted budget still gives an upper bound, reported as not converged.
#[test]
fn an_exhausted_cell_budget_is_reported_and_still_bounds() {
    let domain = Bounds::from_slices(&[-1.0, -1.0], &[1.0, 1.0]).unwrap();
    let kernel = SquaredExponential::new(1.0, vec![0.5, 0.7]).unwrap();
    let gp = fit(60, &domain, &kernel, 0.01, &[smooth_2d], 2);
    let bound =
        UniformErrorBound::new(&gp, domain.clone(), BoundSettings::with_delta(0.01)).unwrap();
    let r = bound
        .supremum(&SupremumMethod::BranchAndBound {
            rel_tol: 0.01,
            max_cells: 20,
        })
        .unwrap();
    assert!(r.rigorous && r.converged == Some(false), "{r:?}");
    let dense = dense_maxima(&gp, &bound, &dense_grid(&domain, 200));
    assert!(r.outputs[0].std >= dense.std && r.value >= dense.value);
    let m = mean_suprema(
        &gp,
        &domain,
        &MeanSupremumSettings {
            search: SearchSettings {
                max_cells: 10,
                ..SearchSettings::default()
            },
            ..MeanSupremumSettings::default()
        },
    )
    .unwrap();
    let (v, j) = dense_mean(&gp, &dense_grid(&domain, 200));
    assert!(
        m.rigorous && !m.converged && m.value >= v && m.jacobian >= j,
        "{m:?}"
    );
    // Bad settings are errors.
    for bad in [
        SupremumMethod::BranchAndBound {
            rel_tol: -1.0,
            max_cells: 10,
        },
        SupremumMethod::BranchAndBound {
            rel_tol: 0.01,
            max_cells: 0,
        },
    ] {
        assert!(bound.supremum(&bad).is_err());
    }
    assert_eq!(BNB.name(), "branch_and_bound");
    assert!(BNB.rigorous());
    let json = serde_json::to_value(&BNB).unwrap();
    assert_eq!(json["method"], "branch_and_bound");
}

fn world(name: &str) -> Experiment {
    cl1_systems::link();
    Experiment::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../worlds/{name}.toml")))
        .unwrap()
}

/// The certificate's bounds on the shipped worlds' batches are proven, and quick: the forest
/// (one GP input, two outputs) and the quadrotor (two inputs, one output along `E`).
#[test]
fn gp_bounds_of_the_shipped_worlds_are_rigorous_and_fast() {
    for name in ["dubins_forest", "quadrotor_bugtrap"] {
        let experiment = world(name);
        let frozen = FrozenHyperparameters::for_experiment(&experiment).unwrap();
        let set = tube_set(experiment.system.as_ref(), &experiment.world).unwrap();
        let learning = experiment.learning.as_ref().unwrap();
        let prior = learning.prior_bound.map(|p| (p.value, p.jacobian));
        for n in [25, 100] {
            let batch = LearnedBatch::learn(&experiment, &frozen, n).unwrap();
            let t = Instant::now();
            let h = gp_bounds(&batch.gp, &set, prior, learning.delta, experiment.seed).unwrap();
            let elapsed = t.elapsed();
            eprintln!(
                "{name} N = {n}: gp_bounds {elapsed:?}, gp ({:.4}, {:.4}), mean ({:.4}, {:.4}), {:?}",
                h.gp_value, h.gp_jacobian, h.mean_sup, h.mean_jacobian_sup, h.value_source
            );
            assert!(h.rigorous, "{h:?}");
            assert_eq!(h.gp_method, cl1::certify::Method::BranchAndBound);
            assert_eq!(h.mean_method, cl1::certify::Method::BranchAndBound);
            // The sampled supremum (×1.02) is close to the proven one.
            let coords = batch.gp.input_coordinates();
            let lo: Vec<f64> = coords.iter().map(|&i| set.lower[i]).collect();
            let hi: Vec<f64> = coords.iter().map(|&i| set.upper[i]).collect();
            let domain = Bounds::from_slices(&lo, &hi).unwrap();
            let sampled = UniformErrorBound::new(
                &batch.gp,
                domain,
                BoundSettings::with_delta(learning.delta),
            )
            .unwrap()
            .supremum(&SupremumMethod::Sampled {
                samples: 2000,
                seed: 1,
            })
            .unwrap();
            assert!(
                h.gp_value >= sampled.value / 1.02 - 1e-12 && h.gp_value <= 1.05 * sampled.value,
                "{} vs sampled {}",
                h.gp_value,
                sampled.value
            );
            assert!(elapsed.as_secs_f64() < 1.0, "{name} N = {n}: {elapsed:?}");
        }
    }
}
