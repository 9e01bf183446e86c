//! Ceilings on the work and memory a world file may ask for, checked by `cl1 check` (and so
//! by every command that loads a world) before anything is allocated. README "Exit status"
//! lists them; a value beyond one is bad input (exit 2) naming the field and the number.

/// Largest number of planner knots per trajectory (ALTRO `horizon / time_step`, a BIT* edge
/// `duration / time_step`).
pub const MAX_KNOTS: f64 = 1e5;
/// Largest number of plant integration steps of one simulated run
/// (`(plan duration + extra_time) / plant_step`).
pub const MAX_STEPS_PER_RUN: f64 = 1e8;
/// Largest number of plant steps of a whole experiment (steps per run × runs × modes).
pub const MAX_TOTAL_STEPS: f64 = 1e11;
/// Largest data set (points) of one GP batch or of the hyperparameter fit: its Gram matrix
/// holds `N²` doubles (2·10⁴ points: 3.2 GB).
pub const MAX_GRAM_POINTS: usize = 20_000;
/// Largest number of obstacles in a world.
pub const MAX_OBSTACLES: usize = 10_000;
/// Largest number of BIT* batches (`search.max_batches`).
pub const MAX_BIT_BATCHES: usize = 10_000;
/// Largest number of BIT* samples per batch (`search.batch_size`).
pub const MAX_BIT_BATCH_SIZE: usize = 100_000;
/// Largest wall-clock budget of a search (s): one day.
pub const MAX_TIME_BUDGET: f64 = 86_400.0;
/// Largest magnitude of a physical parameter, length or rate: beyond it sums and squares
/// overflow long before any result means anything.
pub const MAX_MAGNITUDE: f64 = 1e12;

/// A number for a message: plain when moderate (`0.25`, `1500`), in exponent form when huge
/// or tiny (`1e308`, `1e-12`), so that no message holds a 309-digit number.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Whether `v` is a number no larger than `limit` (NaN is not).
pub fn within(v: f64, limit: f64) -> bool {
    v.is_finite() && v <= limit
}

/// Bytes of an `n × n` matrix of doubles, in MB.
pub fn gram_megabytes(n: usize) -> f64 {
    (n as f64) * (n as f64) * 8.0 / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_at_every_scale() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-1e308), "-1e308");
        assert_eq!(num(1e-12), "1e-12");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(1500.0), "1500");
        assert_eq!(num(1e12), "1e12");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        assert!(num(f64::MAX).len() < 30, "{}", num(f64::MAX));
    }

    #[test]
    fn gram_size() {
        assert_eq!(gram_megabytes(1000), 8.0);
        assert!((gram_megabytes(MAX_GRAM_POINTS) - 3200.0).abs() < 1e-9);
    }
}
