//! Where elapsed times come from: a monotonic clock, `fn() -> Duration` (the time since any fixed
//! origin). With the `std` feature the default reads [`std::time::Instant`]; without it there is
//! no clock until the application supplies one ([`Solver::set_clock`](crate::Solver::set_clock)),
//! and [`UpdateInfo::elapsed`](crate::UpdateInfo::elapsed) and
//! [`InitInfo::elapsed`](crate::InitInfo::elapsed) are zero.
//!
//! On a microcontroller the clock is typically a cycle counter read and scaled:
//!
//! ```
//! use core::sync::atomic::{AtomicU64, Ordering};
//! use core::time::Duration;
//!
//! // A stand-in for a hardware counter at 1 MHz.
//! static TICKS: AtomicU64 = AtomicU64::new(0);
//! fn board_clock() -> Duration {
//!     Duration::from_micros(TICKS.fetch_add(7, Ordering::Relaxed))
//! }
//! let clock: cgmres::Clock = board_clock;
//! let (a, b) = (clock(), clock());
//! assert_eq!(b - a, Duration::from_micros(7));
//! ```

use core::time::Duration;

/// A monotonic clock: the time since a fixed origin of its choosing.
pub type Clock = fn() -> Duration;

/// The default clock: [`std::time::Instant`] since the first reading in this process (with
/// `std`), or none, always zero (without).
pub(crate) const DEFAULT: Clock = default_clock;

#[cfg(feature = "std")]
fn default_clock() -> Duration {
    use std::sync::OnceLock;
    use std::time::Instant;
    static ORIGIN: OnceLock<Instant> = OnceLock::new();
    ORIGIN.get_or_init(Instant::now).elapsed()
}

#[cfg(not(feature = "std"))]
fn default_clock() -> Duration {
    Duration::ZERO
}

/// A reading of `clock` to measure from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stopwatch {
    clock: Clock,
    start: Duration,
}

impl Stopwatch {
    #[inline]
    pub(crate) fn start(clock: Clock) -> Self {
        Stopwatch {
            clock,
            start: clock(),
        }
    }

    /// The time since the start (zero if the clock went backwards).
    #[inline]
    pub(crate) fn elapsed(&self) -> Duration {
        (self.clock)().saturating_sub(self.start)
    }
}
