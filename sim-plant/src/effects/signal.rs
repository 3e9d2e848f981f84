//! A sampled input between its samples: zero-order hold (a DAQ's commanded output) or linear
//! interpolation (a measured signal). Sub-steps query the mean over an interval, which stays
//! continuous in a time shift (so a fitted `time_delay` has a gradient).

use serde::{Deserialize, Serialize};

/// How a sampled input is reconstructed between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Hold {
    /// Held until the next sample (commanded inputs).
    Zoh,
    /// Straight line between samples (measured inputs).
    Linear,
}

/// A sampled signal `v(t_k)` with strictly increasing `t`; held constant before the first and
/// after the last sample.
#[derive(Debug, Clone, Copy)]
pub struct InputSignal<'a> {
    /// Sample times, s (strictly increasing).
    pub t: &'a [f64],
    /// Values.
    pub v: &'a [f64],
    /// Reconstruction.
    pub hold: Hold,
}

impl InputSignal<'_> {
    /// Index k of the last sample with t_k ≤ t (0 before the start).
    #[inline]
    fn seg(&self, t: f64) -> usize {
        self.t.partition_point(|&tk| tk <= t).saturating_sub(1)
    }

    /// v(t).
    pub fn at(&self, t: f64) -> f64 {
        let n = self.t.len();
        if n == 0 {
            return 0.0;
        }
        if t <= self.t[0] {
            return self.v[0];
        }
        let k = self.seg(t);
        if k + 1 >= n {
            return self.v[n - 1];
        }
        match self.hold {
            Hold::Zoh => self.v[k],
            Hold::Linear => {
                let a = (t - self.t[k]) / (self.t[k + 1] - self.t[k]);
                self.v[k] + a * (self.v[k + 1] - self.v[k])
            }
        }
    }

    /// dv/dt at t (0 for a held signal, the segment slope for a linear one).
    pub fn slope(&self, t: f64) -> f64 {
        let n = self.t.len();
        if self.hold == Hold::Zoh || n < 2 || t < self.t[0] {
            return 0.0;
        }
        let k = self.seg(t);
        if k + 1 >= n {
            return 0.0;
        }
        (self.v[k + 1] - self.v[k]) / (self.t[k + 1] - self.t[k])
    }

    /// Mean of v over [a, b] (b > a); exact for both reconstructions.
    pub fn mean(&self, a: f64, b: f64) -> f64 {
        if b <= a {
            return self.at(a);
        }
        match self.hold {
            Hold::Linear => {
                // Piecewise linear: Simpson on each piece would be exact; with one piece
                // per sub-step the trapezoid of the endpoints plus interior knots is exact.
                let mut acc = 0.0;
                let mut t0 = a;
                let mut k = self.seg(a);
                while t0 < b {
                    let next = if k + 1 < self.t.len() && self.t[k + 1] > t0 { self.t[k + 1].min(b) } else { b };
                    acc += 0.5 * (self.at(t0) + self.at(next)) * (next - t0);
                    t0 = next;
                    k += 1;
                }
                acc / (b - a)
            }
            Hold::Zoh => {
                let mut acc = 0.0;
                let mut t0 = a;
                let mut k = self.seg(a);
                while t0 < b {
                    let next = if k + 1 < self.t.len() && self.t[k + 1] > t0 { self.t[k + 1].min(b) } else { b };
                    acc += self.at(t0) * (next - t0);
                    t0 = next;
                    k += 1;
                }
                acc / (b - a)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_of_held_signal_is_continuous_in_a_shift() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let v = [0.0, 1.0, 0.0, 0.0];
        let s = InputSignal { t: &t, v: &v, hold: Hold::Zoh };
        assert!((s.mean(0.5, 1.5) - 0.5).abs() < 1e-12);
        assert!((s.mean(0.75, 1.75) - 0.75).abs() < 1e-12);
        let l = InputSignal { t: &t, v: &v, hold: Hold::Linear };
        assert!((l.at(1.5) - 0.5).abs() < 1e-12);
        assert!((l.mean(0.0, 2.0) - 0.5).abs() < 1e-12);
        assert!((l.slope(1.2) + 1.0).abs() < 1e-12);
    }
}
