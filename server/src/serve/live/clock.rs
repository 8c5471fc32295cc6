//! Where the live wing's time comes from: a [`Clock`] gives a monotonic instant (for the
//! scenario clock and the rate limits) and the wall-clock UTC (for `now` mode and telemetry).
//! The server runs on [`SystemClock`]; tests drive a [`ManualClock`], so what they check never
//! depends on the hour or on how fast the machine is.

use std::sync::Mutex;
use std::time::Duration;

use feedtrack_solver::astro::Utc;

/// A source of time.
pub trait Clock: Send + Sync + 'static {
    /// Monotonic time since the clock's own origin.
    fn mono(&self) -> Duration;
    /// The wall clock, as UTC.
    fn utc(&self) -> Utc;
}

/// The machine's clocks (the wall clock shifted by a fixed offset, zero but in tests).
pub struct SystemClock {
    origin: std::time::Instant,
    offset_ms: f64,
}

impl SystemClock {
    /// A clock whose monotonic origin is now.
    pub fn new() -> Self {
        Self {
            origin: std::time::Instant::now(),
            offset_ms: 0.0,
        }
    }

    /// A clock whose wall clock shows `utc` now and runs on at the machine's rate (the test
    /// hook `FEEDTRACK_TEST_START_UTC`: a test whose answers depend on the sky does not
    /// depend on the hour it runs at).
    pub fn starting_at(utc: Utc) -> Self {
        Self {
            origin: std::time::Instant::now(),
            offset_ms: utc.unix_ms() - system_unix_ms(),
        }
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::new()
    }
}

/// Milliseconds since the Unix epoch by the system clock (0 before 1970).
pub fn system_unix_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

impl Clock for SystemClock {
    fn mono(&self) -> Duration {
        self.origin.elapsed()
    }
    fn utc(&self) -> Utc {
        Utc::from_unix_ms(system_unix_ms() + self.offset_ms)
    }
}

/// A clock that moves only when told (tests).
pub struct ManualClock {
    state: Mutex<(Duration, f64)>,
}

impl ManualClock {
    /// Stopped at monotonic zero and wall-clock `unix_ms`.
    pub fn new(unix_ms: f64) -> Self {
        Self {
            state: Mutex::new((Duration::ZERO, unix_ms)),
        }
    }

    /// Moves both clocks on by `dt`.
    pub fn advance(&self, dt: Duration) {
        let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        s.0 += dt;
        s.1 += dt.as_secs_f64() * 1e3;
    }
}

impl Clock for ManualClock {
    fn mono(&self) -> Duration {
        self.state.lock().unwrap_or_else(|p| p.into_inner()).0
    }
    fn utc(&self) -> Utc {
        Utc::from_unix_ms(self.state.lock().unwrap_or_else(|p| p.into_inner()).1)
    }
}
