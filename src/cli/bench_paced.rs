//! The paced loop of `cl1 bench`: the control step as a robot's loop runs it, once per control
//! period on a fixed absolute schedule `t_k = t_0 + kT` (`clock_nanosleep` with
//! `TIMER_ABSTIME` on the monotonic clock, the method of `cyclictest`), instead of back to
//! back. Each period records the wake-up latency (when the thread ran again minus `t_k`: the
//! timer, the scheduler and the machine) and the step's wall time; a period whose step ends
//! after `t_k + T` is a missed deadline. The schedule never drifts: after an overrun the
//! next sleep returns at once and the loop catches up.
//!
//! The states are the closed-loop run's, replayed in order (the geodesic warm-starts along
//! the same path); buffers are reserved before the loop, and the step does not allocate.

use nalgebra::DVector;
use rustix::thread::clock_nanosleep_absolute;
use rustix::time::{ClockId, Timespec, clock_gettime};

use cl1::Result;
use cl1::sim::Controller;

/// What one paced run measured.
pub struct Paced {
    /// Wake-up latency of each period (ns).
    pub wakeup: Vec<f64>,
    /// Wall time of each step (ns).
    pub step: Vec<f64>,
    /// Periods whose step ended after the period's end.
    pub misses: u64,
    /// The largest wake-up latency plus step time (ns): how late the worst step ended after
    /// its period began.
    pub worst_response: f64,
}

fn now_ns() -> i128 {
    let t = clock_gettime(ClockId::Monotonic);
    i128::from(t.tv_sec) * 1_000_000_000 + i128::from(t.tv_nsec)
}

fn timespec(ns: i128) -> Timespec {
    Timespec {
        tv_sec: (ns / 1_000_000_000) as _,
        tv_nsec: (ns % 1_000_000_000) as _,
    }
}

/// Runs `controller` on `states[k]` at `times[k]` once per `period` seconds, for the first
/// `steps` states (after a reset at the first one), and returns the latencies and step times.
pub fn run(
    controller: &mut dyn Controller,
    states: &[DVector<f64>],
    times: &[f64],
    period: f64,
    steps: usize,
    input_dim: usize,
) -> Result<Paced> {
    let steps = steps.min(states.len());
    let mut u = DVector::zeros(input_dim);
    controller.reset(times[0], &states[0]);
    let mut wakeup = Vec::with_capacity(steps);
    let mut step = Vec::with_capacity(steps);
    let (mut misses, mut worst_response) = (0, 0.0f64);
    let period_ns = (period * 1e9).round() as i128;
    // One period of slack before the first deadline.
    let start = now_ns() + period_ns;
    for k in 0..steps {
        let target = start + k as i128 * period_ns;
        // An interrupted sleep (a signal) is repeated until the target is reached.
        while clock_nanosleep_absolute(ClockId::Monotonic, &timespec(target)).is_err() {
            if now_ns() >= target {
                break;
            }
        }
        let woke = now_ns();
        controller.control(times[k], &states[k], &mut u)?;
        let done = now_ns();
        let late = (woke - target) as f64;
        wakeup.push(late);
        step.push((done - woke) as f64);
        worst_response = worst_response.max((done - target) as f64);
        misses += u64::from(done > target + period_ns);
    }
    Ok(Paced {
        wakeup,
        step,
        misses,
        worst_response,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A controller that only counts its calls and the times it was given.
    struct Counter {
        resets: usize,
        times: Vec<f64>,
    }

    impl Controller for Counter {
        fn reset(&mut self, _: f64, _: &DVector<f64>) {
            self.resets += 1;
        }
        fn control(&mut self, t: f64, _: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
            self.times.push(t);
            u.fill(0.0);
            Ok(())
        }
    }

    #[test]
    fn every_period_runs_one_step_in_order_on_a_schedule_that_does_not_drift() {
        let states = vec![DVector::zeros(2); 50];
        let times: Vec<f64> = (0..50).map(|k| 1e-3 * f64::from(k)).collect();
        let mut c = Counter {
            resets: 0,
            times: Vec::new(),
        };
        let begin = now_ns();
        let p = run(&mut c, &states, &times, 1e-3, 40, 1).unwrap();
        let elapsed = now_ns() - begin;
        assert_eq!(c.resets, 1);
        assert_eq!(c.times, times[..40]);
        assert_eq!((p.wakeup.len(), p.step.len()), (40, 40));
        // Absolute deadlines: the loop cannot end before its 40th period began (one period of
        // slack first), however the sleeps went.
        assert!(elapsed >= 40 * 1_000_000, "{elapsed} ns");
        assert!(p.wakeup.iter().all(|&l| l >= 0.0));
        assert!(p.worst_response >= p.step.iter().cloned().fold(0.0, f64::max));
    }
}
