//! The one-sided 95 % Clopper–Pearson upper bound on a probability from `k` events in `n`
//! independent trials: the `p` with `P(X ≤ k | n, p) = 0.05`. A certified mode's runs that
//! left a tube are the events — once for the uniform tubes `ρ`, `ρ_position`, `ρ_i`, once for
//! the decaying ones `ρ(t)`, `ρ_position(t)`, `ρ_i(t)` (theory.md §6.3, §9.7); each bound is
//! set against the certificate's `δ` (a Monte Carlo can support, never prove, "violation
//! probability ≤ δ").

/// `P(X ≤ k)` for `X ~ Binomial(n, p)`, summed in log space.
fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return if k >= n { 1.0 } else { 0.0 };
    }
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    let mut log_choose = 0.0; // log C(n, 0)
    let mut total = 0.0;
    for i in 0..=k.min(n) {
        if i > 0 {
            log_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        total += (log_choose + i as f64 * lp + (n - i) as f64 * lq).exp();
    }
    total.min(1.0)
}

/// The upper end of the one-sided `confidence` Clopper–Pearson interval for `k` events in
/// `n` trials (`1` when `k ≥ n`; `None` without trials).
pub fn clopper_pearson_upper(k: usize, n: usize, confidence: f64) -> Option<f64> {
    if n == 0 {
        return None;
    }
    if k >= n {
        return Some(1.0);
    }
    let alpha = 1.0 - confidence;
    if k == 0 {
        return Some(1.0 - alpha.powf(1.0 / n as f64));
    }
    // P(X ≤ k | p) decreases in p: bisect for the p where it equals α.
    let (mut lo, mut hi) = (k as f64 / n as f64, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if binomial_cdf(k, n, mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_tabulated_bounds() {
        // Exact one-sided 95 % upper limits (Beta(k + 1, n − k) quantiles).
        let close = |a: f64, b: f64| (a - b).abs() < 5e-4;
        assert!(close(clopper_pearson_upper(0, 10, 0.95).unwrap(), 0.2589));
        assert!(close(clopper_pearson_upper(1, 10, 0.95).unwrap(), 0.3942));
        assert!(close(
            clopper_pearson_upper(0, 1000, 0.95).unwrap(),
            0.002991
        ));
        assert!(close(clopper_pearson_upper(5, 100, 0.95).unwrap(), 0.1024));
        assert_eq!(clopper_pearson_upper(3, 3, 0.95), Some(1.0));
        assert_eq!(clopper_pearson_upper(0, 0, 0.95), None);
        // The rule of three: 0 in n gives about 3/n.
        let u = clopper_pearson_upper(0, 10_000, 0.95).unwrap();
        assert!((u * 10_000.0 - 3.0).abs() < 0.01);
    }

    #[test]
    fn the_bound_holds_its_level() {
        // With p at the bound, observing ≤ k events has probability 5 %.
        for (k, n) in [(1, 20), (4, 50), (10, 300)] {
            let u = clopper_pearson_upper(k, n, 0.95).unwrap();
            assert!((binomial_cdf(k, n, u) - 0.05).abs() < 1e-9);
        }
    }
}
