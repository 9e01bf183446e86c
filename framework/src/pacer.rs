//! A fixed-rate schedule for running a controller on a robot: period `k` begins at
//! `t_k = t_0 + kT` on the monotonic clock, so the loop never drifts however long each step
//! takes, and a loop that falls behind skips the periods it missed rather than running a
//! burst of stale steps.
//!
//! ```no_run
//! use std::time::Duration;
//! use cl1::pacer::{Pacer, Wait};
//!
//! let mut pacer = Pacer::new(Duration::from_millis(1), Wait::Spin).unwrap();
//! for _ in 0..1000 {
//!     let tick = pacer.wait();
//!     // read the state, `controller.control(t, &x, &mut u)`, write the input …
//!     if tick.skipped > 0 { /* the loop fell behind by `tick.skipped` periods */ }
//! }
//! ```
//!
//! How to wait is the one real-time choice ([`Wait`]). Sleeping hands the CPU back and wakes
//! on a timer: the wake-up latency is the timer's, the scheduler's and, on a virtual machine,
//! the hypervisor's (`cl1 bench` measures it as `<system>_paced_wakeup`). Spinning polls the
//! clock: the step starts within a clock read of its period, at the price of a whole core,
//! which is how a control loop runs on a core of its own. Spinning on a core that other work
//! needs only takes time from that work; the operating system's scheduler still preempts a
//! spinning thread like any other.

use std::time::{Duration, Instant};

use crate::error::{Error, Result};

/// How [`Pacer::wait`] waits for the next period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Wait {
    /// Sleep until the period begins (the operating system's timer).
    Sleep,
    /// Poll the clock until the period begins (a core of its own).
    Spin,
    /// Sleep until this long before the period begins, then poll.
    SleepThenSpin(Duration),
}

/// One period's start, as [`Pacer::wait`] returns it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[must_use]
pub struct Tick {
    /// The period's index `k` (its start is `t_0 + kT`).
    pub index: u64,
    /// When the period began on the schedule.
    pub start: Instant,
    /// How late the caller got the CPU back after the period began.
    pub lateness: Duration,
    /// Periods skipped since the previous tick because the loop was behind (0 on time).
    pub skipped: u64,
}

impl Tick {
    /// The end of this period: the step's deadline.
    pub fn deadline(&self, period: Duration) -> Instant {
        self.start + period
    }
}

/// A fixed-rate schedule (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Pacer {
    origin: Instant,
    period: Duration,
    wait: Wait,
    next: u64,
}

impl Pacer {
    /// A schedule of `period` whose first period begins one period from now.
    pub fn new(period: Duration, wait: Wait) -> Result<Self> {
        if period.is_zero() {
            return Err(Error::setting(
                "period",
                "expected a positive control period",
            ));
        }
        Ok(Self {
            origin: Instant::now() + period,
            period,
            wait,
            next: 0,
        })
    }

    /// The period `T`.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// The start of period `k`, `t_0 + kT`.
    pub fn start_of(&self, k: u64) -> Instant {
        let ns = self.period.as_nanos() * u128::from(k);
        let secs = u64::try_from(ns / 1_000_000_000).unwrap_or(u64::MAX);
        self.origin + Duration::new(secs, (ns % 1_000_000_000) as u32)
    }

    /// Waits for the next period that has not yet ended and returns it. Periods that ended
    /// while the caller was busy are skipped and counted in [`Tick::skipped`].
    pub fn wait(&mut self) -> Tick {
        let now = Instant::now();
        let mut k = self.next;
        if now > self.start_of(k) + self.period {
            // Behind: the period that contains `now`.
            let elapsed = now.duration_since(self.origin).as_nanos();
            k = (elapsed / self.period.as_nanos()) as u64;
        }
        let skipped = k - self.next;
        let start = self.start_of(k);
        self.wait_until(start);
        self.next = k + 1;
        Tick {
            index: k,
            start,
            lateness: Instant::now().saturating_duration_since(start),
            skipped,
        }
    }

    fn wait_until(&self, target: Instant) {
        let spin_from = match self.wait {
            Wait::Sleep => {
                sleep_until(target);
                return;
            }
            Wait::Spin => target,
            Wait::SleepThenSpin(margin) => {
                let wake = target.checked_sub(margin).unwrap_or(target);
                sleep_until(wake);
                target
            }
        };
        // No `spin_loop` hint (PAUSE): under a hypervisor a PAUSE loop can make it deschedule
        // the virtual CPU as if it spun on a lock (pause-loop exiting). Observed on the 2-core
        // machine `cl1 bench` was measured on: polled step medians of 14.0 µs (car) and
        // 23.2 µs (quadrotor) with the hint, 11.1 µs and 17.3 µs without.
        while Instant::now() < spin_from {}
    }
}

/// Sleeps until `target` (again after an early return).
fn sleep_until(target: Instant) {
    loop {
        let now = Instant::now();
        if now >= target {
            return;
        }
        std::thread::sleep(target - now);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periods_begin_on_the_schedule_in_order() {
        for wait in [
            Wait::Sleep,
            Wait::Spin,
            Wait::SleepThenSpin(Duration::from_micros(200)),
        ] {
            let mut p = Pacer::new(Duration::from_millis(1), wait).unwrap();
            let mut last = None;
            for _ in 0..20 {
                let t = p.wait();
                // A period never begins early, and its start is on the schedule.
                assert!(Instant::now() >= t.start, "{wait:?}");
                assert_eq!(t.start, p.start_of(t.index));
                if let Some(prev) = last {
                    assert_eq!(t.index, prev + 1 + t.skipped, "{wait:?}");
                }
                last = Some(t.index);
            }
            assert!(last.unwrap() >= 19);
        }
    }

    #[test]
    fn a_loop_that_falls_behind_skips_the_missed_periods() {
        let period = Duration::from_millis(1);
        let mut p = Pacer::new(period, Wait::Spin).unwrap();
        let first = p.wait();
        std::thread::sleep(period * 5);
        let t = p.wait();
        // At least five periods ended during the sleep; the returned one has not ended.
        assert!(t.skipped >= 4, "{t:?}");
        assert_eq!(t.index, first.index + 1 + t.skipped);
        // The returned period had begun when the call was made: no waiting, no early start.
        assert!(t.start <= Instant::now() && t.deadline(period) > t.start);
    }

    #[test]
    fn a_zero_period_is_a_setting_error() {
        assert!(Pacer::new(Duration::ZERO, Wait::Spin).is_err());
    }

    #[test]
    fn long_schedules_do_not_overflow() {
        let p = Pacer::new(Duration::from_nanos(1), Wait::Sleep).unwrap();
        let k = 3 * u64::from(u32::MAX) + 7;
        assert_eq!(p.start_of(k) - p.start_of(0), Duration::from_nanos(k));
    }
}
