//! exploratory

use cl1::ccm::{
    GeodesicSettings, GeodesicSolver, Metric, MetricFile, MetricWorkspace, chebyshev_values,
};
use cl1::numerics::{small_cholesky, small_cholesky_solve};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::time::Instant;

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

#[test]
fn explore() {
    let cases = [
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
    ];
    for (label, metric, angles) in cases {
        let n = metric.state_dim();
        let mut rng = StdRng::seed_from_u64(29);
        let mut solver = GeodesicSolver::new(&metric, &angles, GeodesicSettings::default());
        let d = solver.degree();
        let mut fine = Fine::new(&metric, d);
        for scale in [0.02, 0.2, 1.0] {
            let (mut worst, mut below, mut maxq, mut minr) = (1.0f64, 0, 0.0f64, f64::INFINITY);
            let t0 = Instant::now();
            let mut pieces = 0;
            for _ in 0..300 {
                let xd: Vec<f64> = if label == "car" {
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
                };
                let x: Vec<f64> = (0..n)
                    .map(|i| {
                        xd[i]
                            + scale
                                * rng.random_range(-1.0..1.0)
                                * if i == 3 && label == "car" { 0.5 } else { 1.0 }
                    })
                    .collect();
                solver.reset();
                solver.solve(&metric, &xd, &x);
                let c = solver.coefficients().to_vec();
                let ef = fine.energy(&metric, &c, d, 2500);
                let eb = solver.energy_bound();
                let q = solver.energy();
                worst = worst.max(eb / ef);
                minr = minr.min(eb / ef);
                maxq = maxq.max((ef - q) / ef);
                if q < ef {
                    below += 1;
                }
                pieces = pieces.max(solver.bound_pieces());
            }
            eprintln!(
                "{label} scale {scale}: bound/fine max {worst:.6e} min {minr:.12} ; quad below fine {below}/300, max rel {maxq:.3e}; pieces {pieces}; {:?}",
                t0.elapsed()
            );
        }
    }
}
