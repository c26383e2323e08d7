//! The loop's clock, injected: [`MonotonicClock`] (CLOCK_MONOTONIC + `clock_nanosleep`
//! with `TIMER_ABSTIME`, so deadlines never drift) in the daemon, [`FakeClock`] (advances
//! instantly) in tests, so the loop's logic runs without wall time.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A monotonic time source that can sleep until an absolute deadline.
pub trait Clock {
    /// Now [ns] on this clock.
    fn now_ns(&mut self) -> u64;
    /// Returns at or after `deadline_ns` (at once if it has passed).
    fn sleep_until_ns(&mut self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC with absolute-deadline sleeps.
#[derive(Debug, Default, Clone, Copy)]
pub struct MonotonicClock;

/// CLOCK_MONOTONIC now [ns].
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Clock for MonotonicClock {
    fn now_ns(&mut self) -> u64 {
        monotonic_now_ns()
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; the remaining-time pointer may be null with
            // TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // A signal (SIGTERM) interrupts with EINTR: sleep on to the same absolute deadline;
            // the loop checks its stop flag once per period anyway.
            if rc != libc::EINTR {
                break;
            }
        }
    }
}

/// A clock that never waits: sleeping jumps to the deadline plus a configurable wake-up
/// latency, and tests may advance it to model work. Clones share the same time.
#[derive(Debug, Clone, Default)]
pub struct FakeClock {
    now: Arc<AtomicU64>,
    wake_latency_ns: Arc<AtomicU64>,
}

impl FakeClock {
    /// A fake clock at `start_ns`.
    pub fn new(start_ns: u64) -> Self {
        Self { now: Arc::new(AtomicU64::new(start_ns)), wake_latency_ns: Arc::default() }
    }

    /// Every wake-up from now on arrives this late [ns].
    pub fn set_wake_latency_ns(&self, ns: u64) {
        self.wake_latency_ns.store(ns, Ordering::Relaxed);
    }

    /// Moves time forward (e.g. to model the cost of work) [ns].
    pub fn advance_ns(&self, ns: u64) {
        self.now.fetch_add(ns, Ordering::Relaxed);
    }

    /// Current fake time [ns].
    pub fn get_ns(&self) -> u64 {
        self.now.load(Ordering::Relaxed)
    }
}

impl Clock for FakeClock {
    fn now_ns(&mut self) -> u64 {
        self.get_ns()
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let now = self.get_ns();
        if deadline_ns > now {
            let late = self.wake_latency_ns.load(Ordering::Relaxed);
            self.now.store(deadline_ns + late, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fake_clock_jumps_to_the_deadline_plus_its_latency() {
        let mut c = FakeClock::new(1_000);
        c.set_wake_latency_ns(7);
        c.sleep_until_ns(5_000);
        assert_eq!(c.now_ns(), 5_007);
        // A passed deadline returns at once, time unchanged.
        c.sleep_until_ns(4_000);
        assert_eq!(c.now_ns(), 5_007);
        c.clone().advance_ns(3);
        assert_eq!(c.now_ns(), 5_010, "clones share time");
    }

    #[test]
    fn the_monotonic_clock_sleeps_to_an_absolute_deadline() {
        let mut c = MonotonicClock;
        let t0 = c.now_ns();
        c.sleep_until_ns(t0 + 2_000_000);
        assert!(c.now_ns() >= t0 + 2_000_000, "woke before the deadline");
        // A deadline in the past returns without sleeping (nothing to assert about time).
        c.sleep_until_ns(t0);
    }
}
