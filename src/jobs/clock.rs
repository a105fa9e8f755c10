//! The time the job store reads: the system clock in service, a manual one in tests.
//!
//! Timestamps (`created_at`, …) come from [`Clock::now`], ages (the time to live)
//! from [`Clock::instant`], so that a wall-clock step never expires a job early.

use std::fmt::Debug;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

/// A source of time.
pub trait Clock: Send + Sync + Debug {
    /// Wall-clock time, for timestamps.
    fn now(&self) -> SystemTime;
    /// Monotonic time, for ages.
    fn instant(&self) -> Instant;
}

/// The system's clocks.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> SystemTime {
        SystemTime::now()
    }

    fn instant(&self) -> Instant {
        Instant::now()
    }
}

/// A clock that stands still until told to move: tests advance it instead of
/// sleeping.
///
/// ```
/// use std::time::Duration;
/// use fm2cover::jobs::{Clock, ManualClock};
/// let clock = ManualClock::new();
/// let t = clock.instant();
/// clock.advance(Duration::from_secs(60));
/// assert_eq!(clock.instant() - t, Duration::from_secs(60));
/// ```
#[derive(Debug)]
pub struct ManualClock {
    wall: SystemTime,
    mono: Instant,
    elapsed: Mutex<Duration>,
}

impl ManualClock {
    /// A clock at the system's time now, standing still.
    pub fn new() -> Self {
        Self {
            wall: SystemTime::now(),
            mono: Instant::now(),
            elapsed: Mutex::new(Duration::ZERO),
        }
    }

    /// Move both clocks on by `by`.
    pub fn advance(&self, by: Duration) {
        *self.elapsed.lock().unwrap_or_else(|e| e.into_inner()) += by;
    }

    fn elapsed(&self) -> Duration {
        *self.elapsed.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Default for ManualClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for ManualClock {
    fn now(&self) -> SystemTime {
        self.wall + self.elapsed()
    }

    fn instant(&self) -> Instant {
        self.mono + self.elapsed()
    }
}
