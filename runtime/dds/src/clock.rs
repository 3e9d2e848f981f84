//! Time as a value passed into control code. A law never reads a clock; the node binary asks the
//! runtime's [`Clock`] and hands the result in.

use std::sync::{
    atomic::{AtomicI64, Ordering},
    Arc,
};

/// Nanoseconds since the epoch of the clock (Unix epoch for wall time, simulation start for sim time).
pub trait Clock: Send + Sync + std::fmt::Debug {
    fn now_ns(&self) -> i64;
}

/// System time.
#[derive(Debug, Default, Clone, Copy)]
pub struct WallClock;

impl Clock for WallClock {
    fn now_ns(&self) -> i64 {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
    }
}

/// Simulation time: whatever `/clock` (or the lockstep plant) last said. Cloning shares the value.
#[derive(Debug, Default, Clone)]
pub struct SimClock(Arc<AtomicI64>);

impl SimClock {
    pub fn set_ns(&self, t_ns: i64) {
        self.0.store(t_ns, Ordering::SeqCst);
    }
}

impl Clock for SimClock {
    fn now_ns(&self) -> i64 {
        self.0.load(Ordering::SeqCst)
    }
}

/// One definition of the Time <-> ns conversion, in `tendon_msgs`.
pub use tendon_msgs::{ns_to_time, time_to_ns};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_conversion_is_exact() {
        for ns in [0i64, 1, 999_999_999, 1_000_000_000, 12_345_678_901, -1] {
            assert_eq!(time_to_ns(&ns_to_time(ns)), ns);
        }
        let c = SimClock::default();
        let c2 = c.clone();
        c.set_ns(42);
        assert_eq!(c2.now_ns(), 42);
    }
}
