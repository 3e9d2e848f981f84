//! Exact nanosecond conversions for `builtin_interfaces/Time` and `Duration`.
//!
//! ROS stores both as `sec: i32` plus `nanosec: u32` in [0, 1e9), so a negative value is
//! `sec < 0` with a positive `nanosec` (-0.25 s = { sec: -1, nanosec: 750_000_000 }). All arithmetic
//! goes through i64/i128 nanoseconds, never through f64, so a round trip is exact.

use crate::builtin_interfaces::msg::{Duration, Time};

const NS_PER_S: i64 = 1_000_000_000;
/// Largest and smallest representable values in ns (nanosec at most 999_999_999).
const MAX_NS: i64 = i32::MAX as i64 * NS_PER_S + (NS_PER_S - 1);
const MIN_NS: i64 = i32::MIN as i64 * NS_PER_S;

/// A value does not fit `sec: i32, nanosec: u32`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeError {
    #[error("{nanos} ns is outside the i32-seconds range [{MIN_NS}, {MAX_NS}] ns")]
    OutOfRange { nanos: i128 },
    #[error("{seconds} s is not finite")]
    NotFinite { seconds: f64 },
    #[error("time {sec} s + {nanosec} ns is negative and has no std::time::Duration")]
    Negative { sec: i32, nanosec: u32 },
}

/// (sec, nanosec) of `ns`, rounding toward -inf so that nanosec is in [0, 1e9).
fn split(ns: i128) -> Result<(i32, u32), TimeError> {
    if ns < i128::from(MIN_NS) || ns > i128::from(MAX_NS) {
        return Err(TimeError::OutOfRange { nanos: ns });
    }
    let sec = ns.div_euclid(i128::from(NS_PER_S));
    let nanosec = ns.rem_euclid(i128::from(NS_PER_S));
    // Both casts are in range by the check above.
    Ok((sec as i32, nanosec as u32))
}

/// Nearest ns of `s` seconds; floor/fraction split keeps sub-ns precision for large `s`.
fn sec_f64_to_ns(s: f64) -> Result<i128, TimeError> {
    if !s.is_finite() {
        return Err(TimeError::NotFinite { seconds: s });
    }
    if s.abs() > 3.0e9 {
        // Beyond i32 seconds anyway; avoid a lossy cast of a huge float.
        return Err(TimeError::OutOfRange { nanos: (s * 1e9) as i128 });
    }
    let whole = s.floor();
    let frac_ns = ((s - whole) * 1e9).round();
    Ok(whole as i128 * i128::from(NS_PER_S) + frac_ns as i128)
}

fn to_ns(sec: i32, nanosec: u32) -> i64 {
    i64::from(sec) * NS_PER_S + i64::from(nanosec)
}

fn clamp_ns(ns: i128) -> i128 {
    ns.clamp(i128::from(MIN_NS), i128::from(MAX_NS))
}

macro_rules! time_like {
    ($t:ident) => {
        impl $t {
            /// Exact `sec * 1e9 + nanosec` (also for a non-normalised nanosec >= 1e9).
            pub fn to_nanos(&self) -> i64 {
                to_ns(self.sec, self.nanosec)
            }

            /// From signed nanoseconds; an error outside the i32-seconds range (about ±68 years).
            pub fn try_from_nanos_i64(ns: i64) -> Result<$t, TimeError> {
                let (sec, nanosec) = split(i128::from(ns))?;
                Ok($t { sec, nanosec })
            }

            /// From seconds, rounded to the nearest ns; errors for NaN/inf or out of range.
            pub fn try_from_sec_f64(s: f64) -> Result<$t, TimeError> {
                let (sec, nanosec) = split(sec_f64_to_ns(s)?)?;
                Ok($t { sec, nanosec })
            }

            /// From seconds, rounded to the nearest ns, saturating at the range ends; NaN gives zero.
            pub fn from_sec_f64(s: f64) -> $t {
                let ns = match sec_f64_to_ns(s) {
                    Ok(ns) => ns,
                    Err(_) if s.is_nan() => 0,
                    Err(_) if s > 0.0 => i128::from(MAX_NS),
                    Err(_) => i128::from(MIN_NS),
                };
                let (sec, nanosec) = split(clamp_ns(ns)).unwrap_or((0, 0));
                $t { sec, nanosec }
            }

            /// Seconds as f64 (precision ~0.2 µs at 1e9 s; use `to_nanos` for exact arithmetic).
            pub fn to_sec_f64(&self) -> f64 {
                f64::from(self.sec) + f64::from(self.nanosec) / 1e9
            }
        }

        impl Eq for $t {}

        impl PartialOrd for $t {
            fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(other))
            }
        }

        /// Orders by total nanoseconds.
        impl Ord for $t {
            fn cmp(&self, other: &Self) -> std::cmp::Ordering {
                self.to_nanos().cmp(&other.to_nanos())
            }
        }

        /// Saturates at `i32::MAX` seconds (year 2038 for wall time).
        impl From<std::time::Duration> for $t {
            fn from(d: std::time::Duration) -> $t {
                let (sec, nanosec) = split(clamp_ns(d.as_nanos() as i128)).unwrap_or((0, 0));
                $t { sec, nanosec }
            }
        }

        impl TryFrom<$t> for std::time::Duration {
            type Error = TimeError;
            fn try_from(t: $t) -> Result<std::time::Duration, TimeError> {
                let ns = t.to_nanos();
                if ns < 0 {
                    return Err(TimeError::Negative { sec: t.sec, nanosec: t.nanosec });
                }
                Ok(std::time::Duration::from_nanos(ns as u64))
            }
        }
    };
}

time_like!(Time);
time_like!(Duration);

impl Time {
    /// From nanoseconds since the epoch (or sim start); saturates at `i32::MAX` s (~68 years).
    pub fn from_nanos(ns: u64) -> Time {
        let (sec, nanosec) = split(clamp_ns(i128::from(ns))).unwrap_or((0, 0));
        Time { sec, nanosec }
    }

    /// `self + d`, exact; `None` if the result leaves the representable range.
    pub fn checked_add(&self, d: &Duration) -> Option<Time> {
        Time::try_from_nanos_i64(self.to_nanos().checked_add(d.to_nanos())?).ok()
    }

    /// `self - earlier`, exact; `None` if out of the Duration range.
    pub fn checked_sub(&self, earlier: &Time) -> Option<Duration> {
        Duration::try_from_nanos_i64(self.to_nanos().checked_sub(earlier.to_nanos())?).ok()
    }
}

impl Duration {
    /// From signed nanoseconds, saturating at the i32-seconds range ends.
    pub fn from_nanos(ns: i64) -> Duration {
        let (sec, nanosec) = split(clamp_ns(i128::from(ns))).unwrap_or((0, 0));
        Duration { sec, nanosec }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_quarter_second_normalises_nanosec() {
        let d = Duration::from_sec_f64(-0.25);
        assert_eq!((d.sec, d.nanosec), (-1, 750_000_000));
        assert_eq!(d.to_nanos(), -250_000_000);
    }

    #[test]
    fn nanos_round_trip_is_exact_at_the_range_ends() {
        for ns in [0u64, 1, 999_999_999, 1_000_000_000, 1_234_567_890_123, MAX_NS as u64] {
            assert_eq!(Time::from_nanos(ns).to_nanos(), ns as i64, "{ns}");
        }
        let t = Time::from_nanos(u64::MAX);
        assert_eq!((t.sec, t.nanosec), (i32::MAX, 999_999_999));
        assert!(Time::try_from_nanos_i64(MAX_NS + 1).is_err());
        assert!(Time::try_from_nanos_i64(MIN_NS - 1).is_err());
    }

    #[test]
    fn sec_f64_rounds_to_nearest_ns() {
        let t = Time::from_sec_f64(1.1);
        assert_eq!((t.sec, t.nanosec), (1, 100_000_000));
        // 0.1 + 0.2 = 0.30000000000000004 must still land on 300 ms.
        assert_eq!(Time::from_sec_f64(0.1 + 0.2).to_nanos(), 300_000_000);
        // At 1e9 s f64 resolution is ~0.12 µs; the floor/fraction split loses nothing more.
        assert_eq!(Time::from_sec_f64(1_000_000_000.5).to_nanos(), 1_000_000_000_500_000_000);
        assert_eq!(Time::from_sec_f64(f64::NAN).to_nanos(), 0);
        assert_eq!(Time::from_sec_f64(f64::INFINITY).to_nanos(), MAX_NS);
        assert!(matches!(Time::try_from_sec_f64(f64::NAN), Err(TimeError::NotFinite { .. })));
        assert!((Time::from_nanos(2_500_000_001).to_sec_f64() - 2.500_000_001).abs() < 1e-12);
    }

    #[test]
    fn add_sub_and_order_are_exact() {
        let t = Time::from_nanos(5_999_999_999);
        let dt = Duration::from_nanos(2);
        let t2 = t.checked_add(&dt).unwrap_or_default();
        assert_eq!((t2.sec, t2.nanosec), (6, 1));
        assert_eq!(t2.checked_sub(&t).map(|d| d.to_nanos()), Some(2));
        assert!(t < t2);
        assert_eq!(Time::from(std::time::Duration::from_millis(1500)).to_nanos(), 1_500_000_000);
        let back: Result<std::time::Duration, _> = Time::from_nanos(42).try_into();
        assert_eq!(back, Ok(std::time::Duration::from_nanos(42)));
        let neg: Result<std::time::Duration, _> = Duration::from_nanos(-1).try_into();
        assert!(matches!(neg, Err(TimeError::Negative { sec: -1, nanosec: 999_999_999 })));
    }
}
