//! The machine's own interruptions, for `cl1 bench`: a thread that does nothing but read the
//! monotonic clock back to back sees a gap between two reads whenever the CPU was taken from
//! it (an interrupt, the hypervisor running something else on this virtual CPU, another
//! process). The gaps, their rate, their sizes and the spacing between them are what any
//! computation on this machine absorbs, whatever it computes: a step of median `m` cannot
//! have a maximum below about `m` plus the largest gap that lands in it (the method of
//! hardware-latency detectors such as Linux's `hwlatdetect` and `sysjitter`).
//!
//! A gap is counted when two consecutive reads are more than [`THRESHOLD_NS`] apart (a read
//! of the clock takes tens of nanoseconds). Nothing allocates while the loop runs: the gaps
//! are written into a buffer reserved before it, and the loop ends early if that fills.

use std::time::{Duration, Instant};

use serde_json::json;

use super::quantiles::quantiles;

/// Two consecutive clock reads further apart than this are a gap (ns).
pub const THRESHOLD_NS: u64 = 1_000;

/// The gaps seen in one measurement.
pub struct Gaps {
    /// Seconds the loop ran.
    pub seconds: f64,
    /// Each gap's length (ns), in order.
    pub lengths: Vec<f64>,
    /// Each gap's start since the loop began (ns), in order.
    pub starts: Vec<f64>,
}

/// Reads the clock back to back for `seconds` and records every gap above [`THRESHOLD_NS`]
/// (at most `capacity` of them).
pub fn measure(seconds: f64, capacity: usize) -> Gaps {
    let mut lengths = Vec::with_capacity(capacity);
    let mut starts = Vec::with_capacity(capacity);
    let duration = Duration::from_secs_f64(seconds);
    let begin = Instant::now();
    let mut last = begin;
    loop {
        let now = Instant::now();
        let gap = now.duration_since(last);
        if gap.as_nanos() > u128::from(THRESHOLD_NS) {
            if lengths.len() == capacity {
                break;
            }
            lengths.push(gap.as_nanos() as f64);
            starts.push(last.duration_since(begin).as_nanos() as f64);
        }
        last = now;
        if now.duration_since(begin) >= duration {
            break;
        }
    }
    Gaps {
        seconds: last.duration_since(begin).as_secs_f64(),
        lengths,
        starts,
    }
}

impl Gaps {
    /// Gaps per second.
    pub fn rate(&self) -> f64 {
        self.lengths.len() as f64 / self.seconds.max(1e-9)
    }

    /// The fraction of the time the loop did not have the CPU.
    pub fn lost_fraction(&self) -> f64 {
        self.lengths.iter().sum::<f64>() * 1e-9 / self.seconds.max(1e-9)
    }

    /// `(median, p99, max)` of the gaps' lengths (ns).
    pub fn length_quantiles(&self) -> (f64, f64, f64) {
        quantiles(&self.lengths)
    }

    /// The median spacing between the starts of consecutive gaps (ns; `0` with fewer than
    /// two): a periodic interruption shows as its period.
    pub fn median_spacing(&self) -> f64 {
        let d: Vec<f64> = self.starts.windows(2).map(|w| w[1] - w[0]).collect();
        quantiles(&d).0
    }

    /// The largest gap that would land in a window of `window_ns` (ns): what a computation of
    /// that length absorbs at worst here (gaps closer together than the window add up).
    pub fn worst_in_window(&self, window_ns: f64) -> f64 {
        let (mut worst, mut sum, mut first) = (0.0f64, 0.0, 0);
        for (&s, &l) in self.starts.iter().zip(&self.lengths) {
            sum += l;
            while s - self.starts[first] > window_ns {
                sum -= self.lengths[first];
                first += 1;
            }
            worst = worst.max(sum);
        }
        worst
    }

    /// The JSON form (`machine.gaps` in `cl1 bench --json`).
    pub fn to_json(&self) -> serde_json::Value {
        let (median, p99, max) = self.length_quantiles();
        json!({
            "threshold_ns": THRESHOLD_NS,
            "seconds": self.seconds,
            "count": self.lengths.len(),
            "per_second": self.rate(),
            "lost_fraction": self.lost_fraction(),
            "median_ns": median,
            "p99_ns": p99,
            "max_ns": max,
            "median_spacing_ns": self.median_spacing(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaps(starts: &[f64], lengths: &[f64]) -> Gaps {
        Gaps {
            seconds: 1.0,
            lengths: lengths.to_vec(),
            starts: starts.to_vec(),
        }
    }

    #[test]
    fn a_periodic_interruption_shows_its_period_rate_and_share() {
        // 1000 gaps of 5 µs, one every millisecond, over one second.
        let starts: Vec<f64> = (0..1000).map(|k| 1e6 * f64::from(k)).collect();
        let g = gaps(&starts, &[5e3; 1000]);
        assert_eq!(g.median_spacing(), 1e6);
        assert_eq!(g.rate(), 1000.0);
        assert!((g.lost_fraction() - 5e-3).abs() < 1e-12);
        assert_eq!(g.length_quantiles(), (5e3, 5e3, 5e3));
        // A 10 µs computation holds one gap at most; a 2.5 ms one holds three.
        assert_eq!(g.worst_in_window(1e4), 5e3);
        assert_eq!(g.worst_in_window(2.5e6), 1.5e4);
    }

    #[test]
    fn gaps_closer_than_the_window_add_up() {
        let g = gaps(&[0.0, 3e3, 1e6], &[2e3, 40e3, 7e3]);
        assert_eq!(g.worst_in_window(5e3), 42e3);
        assert_eq!(g.worst_in_window(1e3), 40e3);
        assert_eq!(g.length_quantiles().2, 40e3);
    }

    #[test]
    fn the_loop_stops_at_its_capacity_or_its_duration() {
        let g = measure(0.02, 4);
        assert!(g.lengths.len() <= 4 && g.lengths.len() == g.starts.len());
        assert!(g.lengths.len() == 4 || g.seconds >= 0.02);
        assert!(g.lengths.iter().all(|&l| l > THRESHOLD_NS as f64));
        assert!(g.starts.windows(2).all(|w| w[0] < w[1]));
    }
}
