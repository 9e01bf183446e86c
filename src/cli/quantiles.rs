//! Order statistics of timing samples for `cl1 bench`: the `q`-quantile as the sample at rank
//! `round((n − 1)·q)` of the sorted samples (the median, the 99th percentile, the maximum).

/// The `q`-quantile of `sorted` (ascending; `0` when empty).
pub fn quantile_of_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// `(median, p99, max)` of `samples` (each `0` when empty).
pub fn quantiles(samples: &[f64]) -> (f64, f64, f64) {
    let mut v = samples.to_vec();
    v.sort_by(f64::total_cmp);
    (
        quantile_of_sorted(&v, 0.5),
        quantile_of_sorted(&v, 0.99),
        quantile_of_sorted(&v, 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_of_the_sorted_samples() {
        let v: Vec<f64> = (1..=101).rev().map(f64::from).collect();
        assert_eq!(quantiles(&v), (51.0, 100.0, 101.0));
        assert_eq!(quantiles(&[]), (0.0, 0.0, 0.0));
    }
}
