//! Chebyshev–Gauss–Lobatto nodes, Clenshaw–Curtis weights and Chebyshev polynomial tables
//! for the pseudospectral geodesic (theory.md §4.6).
//!
//! Nodes `t_j = cos(πj/K)`, `j = 0..K` (so `t_0 = +1` is the end point `x`, `t_K = −1` the
//! start `x_d`), with weights (`θ_j = πj/K`, summing to 2):
//!
//! * `K` even: `w_0 = w_K = 1/(K² − 1)`,
//!   `w_j = (2/K)[1 − Σ_{q=1}^{K/2−1} 2cos(2qθ_j)/(4q² − 1) − cos(Kθ_j)/(K² − 1)]`;
//! * `K` odd: `w_0 = w_K = 1/K²`, `w_j = (2/K)[1 − Σ_{q=1}^{(K−1)/2} 2cos(2qθ_j)/(4q² − 1)]`.
//!
//! `T_0 = 1`, `T_1 = t`, `T_k = 2tT_{k−1} − T_{k−2}`; `T_k' = k U_{k−1}` with `U_0 = 1`,
//! `U_1 = 2t`, `U_k = 2tU_{k−1} − U_{k−2}`.

use std::f64::consts::PI;

/// Nodes and weights of the `(K + 1)`-point Clenshaw–Curtis rule on `[−1, 1]`.
pub fn clenshaw_curtis(k: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(k >= 1, "Clenshaw–Curtis needs K ≥ 1");
    let kf = k as f64;
    let nodes: Vec<f64> = (0..=k).map(|j| (PI * j as f64 / kf).cos()).collect();
    let mut weights = vec![0.0; k + 1];
    for (j, w) in weights.iter_mut().enumerate() {
        if j == 0 || j == k {
            *w = if k.is_multiple_of(2) {
                1.0 / (kf * kf - 1.0)
            } else {
                1.0 / (kf * kf)
            };
            continue;
        }
        let theta = PI * j as f64 / kf;
        let mut s = 1.0;
        let qmax = if k.is_multiple_of(2) {
            k / 2 - 1
        } else {
            (k - 1) / 2
        };
        for q in 1..=qmax {
            let qf = q as f64;
            s -= 2.0 * (2.0 * qf * theta).cos() / (4.0 * qf * qf - 1.0);
        }
        if k.is_multiple_of(2) {
            s -= (kf * theta).cos() / (kf * kf - 1.0);
        }
        *w = 2.0 / kf * s;
    }
    (nodes, weights)
}

/// `T_k(t)` and `T_k'(t)` for `k = 0..=degree`, written into `t_out` and `dt_out`.
pub fn chebyshev_values(degree: usize, t: f64, t_out: &mut [f64], dt_out: &mut [f64]) {
    let (mut t_prev, mut t_cur) = (1.0, t);
    let (mut u_prev, mut u_cur) = (1.0, 2.0 * t); // U_0, U_1
    t_out[0] = 1.0;
    dt_out[0] = 0.0;
    if degree == 0 {
        return;
    }
    t_out[1] = t;
    dt_out[1] = 1.0; // 1·U_0
    for k in 2..=degree {
        let t_next = 2.0 * t * t_cur - t_prev;
        t_prev = t_cur;
        t_cur = t_next;
        t_out[k] = t_cur;
        dt_out[k] = k as f64 * u_cur; // k U_{k−1}
        let u_next = 2.0 * t * u_cur - u_prev;
        u_prev = u_cur;
        u_cur = u_next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_integrate_polynomials_up_to_degree_k_exactly() {
        for k in 2..=9 {
            let (t, w) = clenshaw_curtis(k);
            assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
            for p in 0..=k {
                let quad: f64 = t.iter().zip(&w).map(|(t, w)| w * t.powi(p as i32)).sum();
                let exact = if p % 2 == 0 {
                    2.0 / (p as f64 + 1.0)
                } else {
                    0.0
                };
                assert!(
                    (quad - exact).abs() < 1e-13,
                    "K={k} p={p}: {quad} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn chebyshev_derivatives_match_the_closed_forms() {
        let (mut tv, mut dv) = ([0.0; 6], [0.0; 6]);
        for &t in &[-1.0, -0.3, 0.5, 1.0] {
            chebyshev_values(5, t, &mut tv, &mut dv);
            let th = f64::acos(t);
            for k in 0..=5 {
                assert!((tv[k] - (k as f64 * th).cos()).abs() < 1e-12);
            }
            // T_5' = 80t⁴ − 60t² + 5, T_k'(±1) = (±1)^{k+1} k².
            assert!((dv[5] - (80.0 * t.powi(4) - 60.0 * t * t + 5.0)).abs() < 1e-12);
        }
        chebyshev_values(5, -1.0, &mut tv, &mut dv);
        assert_eq!(dv[4], -16.0);
    }
}
