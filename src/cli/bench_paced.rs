//! The paced loops of `cl1 bench`: the control step as a robot's loop runs it, once per control
//! period on a fixed schedule ([`cl1::pacer::Pacer`]), instead of back to back; once sleeping
//! between periods ([`Wait::Sleep`], the method of `cyclictest`) and once polling the clock
//! ([`Wait::Spin`], a core of its own). Each period records the wake-up latency (when the
//! thread ran again minus the period's start: the timer, the scheduler and the machine) and
//! the step's wall time; a period whose step ends after the period's end, or that the loop
//! skipped because it was behind, is a missed deadline.
//!
//! The states are the closed-loop run's, replayed in order (the geodesic warm-starts along
//! the same path); buffers are reserved before the loop, and the step does not allocate.

use std::time::{Duration, Instant};

use nalgebra::DVector;

use cl1::Result;
use cl1::pacer::{Pacer, Wait};
use cl1::sim::Controller;

/// What one paced run measured.
pub struct Paced {
    /// Wake-up latency of each period (ns).
    pub wakeup: Vec<f64>,
    /// Wall time of each step (ns).
    pub step: Vec<f64>,
    /// Periods whose step ended after the period's end, plus periods skipped.
    pub misses: u64,
    /// The latest a step ended after its period began (ns).
    pub worst_response: f64,
}

/// The replayed states and their times.
pub struct Replay<'a> {
    /// The measured states, in order.
    pub states: &'a [DVector<f64>],
    /// Their times.
    pub times: &'a [f64],
}

/// Runs `controller` on the replayed states, one per period of `period` seconds waited for
/// with `wait`, for `steps` periods (at most the replay's length), after a reset at the first
/// state.
pub fn run(
    controller: &mut dyn Controller,
    replay: &Replay<'_>,
    period: f64,
    steps: usize,
    wait: Wait,
    input_dim: usize,
) -> Result<Paced> {
    let steps = steps.min(replay.states.len());
    let mut u = DVector::zeros(input_dim);
    controller.reset(replay.times[0], &replay.states[0]);
    let mut wakeup = Vec::with_capacity(steps);
    let mut step = Vec::with_capacity(steps);
    let (mut misses, mut worst_response) = (0, 0.0f64);
    let period = Duration::from_secs_f64(period);
    let mut pacer = Pacer::new(period, wait)?;
    for (x, &t) in replay.states.iter().zip(replay.times).take(steps) {
        let tick = pacer.wait();
        let woke = Instant::now();
        controller.control(t, x, &mut u)?;
        let done = Instant::now();
        wakeup.push(woke.duration_since(tick.start).as_nanos() as f64);
        step.push(done.duration_since(woke).as_nanos() as f64);
        worst_response = worst_response.max(done.duration_since(tick.start).as_nanos() as f64);
        misses += tick.skipped + u64::from(done > tick.deadline(period));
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
    fn every_period_runs_one_step_in_order_and_the_loop_cannot_end_early() {
        let states = vec![DVector::zeros(2); 50];
        let times: Vec<f64> = (0..50).map(|k| 1e-3 * f64::from(k)).collect();
        let replay = Replay {
            states: &states,
            times: &times,
        };
        for wait in [Wait::Sleep, Wait::Spin] {
            let mut c = Counter {
                resets: 0,
                times: Vec::new(),
            };
            let begin = Instant::now();
            let p = run(&mut c, &replay, 1e-3, 40, wait, 1).unwrap();
            assert_eq!(c.resets, 1);
            assert_eq!(c.times, times[..40]);
            assert_eq!((p.wakeup.len(), p.step.len()), (40, 40));
            // A fixed schedule: the 40th period begins 40 periods after the start (one of
            // slack first), however the waits went.
            assert!(begin.elapsed() >= Duration::from_millis(40), "{wait:?}");
            assert!(p.worst_response >= p.step.iter().cloned().fold(0.0, f64::max));
        }
    }
}
