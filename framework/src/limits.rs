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
/// Largest number of obstacle points in a world: every polygon vertex and wall point, one per
/// circle or box (a wall of `k` points is `k − 1` capsules to build and index).
pub const MAX_OBSTACLE_POINTS: usize = 100_000;
/// Largest number of BIT* batches (`search.max_batches`).
pub const MAX_BIT_BATCHES: usize = 10_000;
/// Largest number of BIT* samples per batch (`search.batch_size`).
pub const MAX_BIT_BATCH_SIZE: usize = 100_000;
/// Largest wall-clock budget of a search (s): one day.
pub const MAX_TIME_BUDGET: f64 = 86_400.0;
/// Largest world or metric file (bytes): far beyond [`MAX_OBSTACLES`] obstacles' worth of
/// text, refused before it is read whole.
pub const MAX_DOCUMENT_BYTES: u64 = 64_000_000;
/// Largest plugin library file (bytes), checked from its metadata before any of it is read
/// (the workspace's plugins are under 50 MB with line tables).
pub const MAX_PLUGIN_BYTES: u64 = 256_000_000;
/// Largest magnitude of a physical parameter, length or rate: beyond it sums and squares
/// overflow long before any result means anything.
pub const MAX_MAGNITUDE: f64 = 1e12;

/// The work ceilings of one experiment: the defaults above, raised (or lowered) deliberately
/// by a world file's `[limits]` section. Every field is optional there; a value must be a
/// positive number (a count for the integer ones).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Planner knots per trajectory ([`MAX_KNOTS`]).
    pub max_knots: f64,
    /// Plant steps of one run ([`MAX_STEPS_PER_RUN`]).
    pub max_steps_per_run: f64,
    /// Plant steps of the whole experiment ([`MAX_TOTAL_STEPS`]).
    pub max_total_steps: f64,
    /// Points of one GP data set ([`MAX_GRAM_POINTS`]).
    pub max_gram_points: usize,
    /// Obstacles of the world ([`MAX_OBSTACLES`]).
    pub max_obstacles: usize,
    /// Obstacle points of the world: polygon vertices, wall points, one per circle or box
    /// ([`MAX_OBSTACLE_POINTS`]).
    pub max_obstacle_points: usize,
    /// BIT* batches ([`MAX_BIT_BATCHES`]).
    pub max_bit_batches: usize,
    /// BIT* samples per batch ([`MAX_BIT_BATCH_SIZE`]).
    pub max_bit_batch_size: usize,
    /// Bytes of each plugin library file the world names ([`MAX_PLUGIN_BYTES`]).
    pub max_plugin_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_knots: MAX_KNOTS,
            max_steps_per_run: MAX_STEPS_PER_RUN,
            max_total_steps: MAX_TOTAL_STEPS,
            max_gram_points: MAX_GRAM_POINTS,
            max_obstacles: MAX_OBSTACLES,
            max_obstacle_points: MAX_OBSTACLE_POINTS,
            max_bit_batches: MAX_BIT_BATCHES,
            max_bit_batch_size: MAX_BIT_BATCH_SIZE,
            max_plugin_bytes: MAX_PLUGIN_BYTES,
        }
    }
}

impl Limits {
    /// The first field that is not a positive number (its key and value), if any.
    pub fn first_invalid(&self) -> Option<(&'static str, String)> {
        for (key, v) in [
            ("max_knots", self.max_knots),
            ("max_steps_per_run", self.max_steps_per_run),
            ("max_total_steps", self.max_total_steps),
        ] {
            if !(v.is_finite() && v >= 1.0) {
                return Some((key, num(v)));
            }
        }
        for (key, v) in [
            ("max_gram_points", self.max_gram_points),
            ("max_obstacles", self.max_obstacles),
            ("max_obstacle_points", self.max_obstacle_points),
            ("max_bit_batches", self.max_bit_batches),
            ("max_bit_batch_size", self.max_bit_batch_size),
        ] {
            if v == 0 {
                return Some((key, "0".into()));
            }
        }
        if self.max_plugin_bytes == 0 {
            return Some(("max_plugin_bytes", "0".into()));
        }
        None
    }

    /// The hint a refusal ends with: which key raises the limit.
    pub fn raise_hint(key: &str) -> String {
        format!("raise it deliberately with `[limits] {key} = …` in the world file")
    }
}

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
