//! `direct` profile: a timed list of stiffness requests (simulated time), each applied once when
//! its time comes; live `StiffnessCommand`s are taken as they arrive. Entry `i` is
//! `(time_s[i], stiffness_n_per_m[i], damping_n_s_per_m[i], setpoint_m[i], ramp_time_s[i])`;
//! a stiffness of 0 means "the stiffness the springs have at the measured pretension" (tuned).

use serde::{Deserialize, Serialize};

use amasc_control::scheduler::StiffnessRequest;

/// Parameters (parallel arrays: one ROS 2 array parameter each).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DirectParams {
    /// Entry times, s (non-decreasing).
    #[schemars(inner(range(min = 0.0)), extend("x-constraints" = "non-decreasing; every direct.* array has the same length"))]
    pub time_s: Vec<f64>,
    /// `K*`, N/m (0 = `K_eff` at the measured `x3`).
    #[schemars(inner(range(min = 0.0)))]
    pub stiffness_n_per_m: Vec<f64>,
    /// `b*`, N s/m (Table 3's leg damping is `b2 = 38`).
    #[schemars(inner(range(min = 0.0)))]
    pub damping_n_s_per_m: Vec<f64>,
    /// `x2*`, m.
    pub setpoint_m: Vec<f64>,
    /// Ramp, s.
    #[schemars(inner(range(min = 0.0)))]
    pub ramp_time_s: Vec<f64>,
    /// `stiffness_n_per_m` entries are multiples of `K_eff` at the measured `x3` (unitless), e.g.
    /// 2.0 = "twice what the springs give now" (the Fig. 14 mistuned cases).
    pub stiffness_relative: bool,
}

impl Default for DirectParams {
    fn default() -> Self {
        Self {
            time_s: vec![0.0],
            stiffness_n_per_m: vec![0.0],
            damping_n_s_per_m: vec![38.0],
            setpoint_m: vec![0.0],
            ramp_time_s: vec![0.0],
            stiffness_relative: false,
        }
    }
}

impl DirectParams {
    /// Says what is wrong (lengths, non-finite, negative, unordered).
    pub fn validate(&self) -> Result<(), String> {
        let n = self.time_s.len();
        for (name, v) in [
            ("stiffness_n_per_m", &self.stiffness_n_per_m),
            ("damping_n_s_per_m", &self.damping_n_s_per_m),
            ("setpoint_m", &self.setpoint_m),
            ("ramp_time_s", &self.ramp_time_s),
        ] {
            if v.len() != n {
                return Err(format!("direct.{name} has {} entries, direct.time_s has {n}", v.len()));
            }
        }
        for i in 0..n {
            let (t, k, b, x, r) =
                (self.time_s[i], self.stiffness_n_per_m[i], self.damping_n_s_per_m[i], self.setpoint_m[i], self.ramp_time_s[i]);
            if ![t, k, b, x, r].iter().all(|v| v.is_finite()) {
                return Err(format!("direct entry {i} has a non-finite field"));
            }
            if t < 0.0 || k < 0.0 || b < 0.0 || r < 0.0 {
                return Err(format!("direct entry {i}: time {t} s, stiffness {k} N/m, damping {b} N s/m, ramp {r} s must be >= 0"));
            }
            if i > 0 && t < self.time_s[i - 1] {
                return Err(format!("direct.time_s must be non-decreasing (entry {i}: {t} s)"));
            }
        }
        Ok(())
    }
}

/// Plays a [`DirectParams`] list.
#[derive(Debug, Clone, Default)]
pub struct DirectProfile {
    next: usize,
}

impl DirectProfile {
    /// At the start of the list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Entries due at `t_s` (in order), with a 0 stiffness replaced by `k_now_n_per_m`.
    pub fn due(&mut self, p: &DirectParams, joint: &str, t_s: f64, k_now_n_per_m: f64) -> Vec<StiffnessRequest> {
        let mut out = Vec::new();
        while self.next < p.time_s.len() && p.time_s[self.next] <= t_s + 1e-12 {
            let i = self.next;
            let k = p.stiffness_n_per_m.get(i).copied().unwrap_or(0.0);
            out.push(StiffnessRequest {
                joint: joint.to_owned(),
                stiffness_n_per_m: if p.stiffness_relative {
                    k * k_now_n_per_m
                } else if k == 0.0 {
                    k_now_n_per_m
                } else {
                    k
                },
                damping_n_s_per_m: p.damping_n_s_per_m.get(i).copied().unwrap_or(0.0),
                setpoint_m: p.setpoint_m.get(i).copied().unwrap_or(0.0),
                ramp_time_s: p.ramp_time_s.get(i).copied().unwrap_or(0.0),
            });
            self.next += 1;
        }
        out
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn plays_entries_once_in_order_and_resolves_tuned() {
        let p = DirectParams {
            time_s: vec![0.0, 0.5, 0.5],
            stiffness_n_per_m: vec![0.0, 900.0, 1200.0],
            damping_n_s_per_m: vec![38.0; 3],
            setpoint_m: vec![0.0, 0.01, 0.02],
            ramp_time_s: vec![0.0; 3],
            stiffness_relative: false,
        };
        p.validate().unwrap();
        let mut d = DirectProfile::new();
        let a = d.due(&p, "knee", 0.0, 1000.0);
        assert_eq!(a.len(), 1);
        assert_eq!(a[0].stiffness_n_per_m, 1000.0);
        assert!(d.due(&p, "knee", 0.4, 1000.0).is_empty());
        let b = d.due(&p, "knee", 0.5, 1000.0);
        assert_eq!(b.iter().map(|r| r.stiffness_n_per_m).collect::<Vec<_>>(), [900.0, 1200.0]);
        assert!(d.due(&p, "knee", 10.0, 1000.0).is_empty());
    }

    #[test]
    fn bad_lists_are_refused_with_reason() {
        let mut p = DirectParams::default();
        p.setpoint_m.push(1.0);
        assert!(p.validate().unwrap_err().contains("setpoint_m"));
        let p = DirectParams { damping_n_s_per_m: vec![-1.0], ..DirectParams::default() };
        assert!(p.validate().is_err());
        let p = DirectParams { stiffness_n_per_m: vec![f64::NAN], ..DirectParams::default() };
        assert!(p.validate().is_err());
    }
}
