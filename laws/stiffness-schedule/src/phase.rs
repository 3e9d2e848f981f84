//! Phase-based stiffness profile for landing (seed 004 §4.2, Fig. 13): the leg holds
//! `touchdown_stiffness` in flight and at touchdown, then ramps linearly to
//! `stance_stiffness` over `ramp_duration_s`, and holds it for the rest of stance.
//!
//! ```text
//! flight ──(F_foot ≥ contact_force_threshold_n)──▶ touchdown (t_td) ──(hold_s)──▶ ramp ──▶ stance
//!   ▲                                                                                    │
//!   └───────────────────(F_foot < liftoff_force_threshold_n)─────────────────────────────┘
//! K(t) = K_td                                   t − t_td < hold_s
//!      = K_td + (K_st − K_td) (t − t_td − hold_s) / ramp_duration_s   during the ramp
//!      = K_st                                   after it
//! ```
//!
//! The ramp is started by the contact event (measured foot force crossing a threshold),
//! not by a clock: a late or early touchdown shifts the whole profile with it. Pure: time
//! and the foot force are arguments.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Profile parameters (flat: every field is a ROS 2 parameter, set in the launch file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseProfileParams {
    /// K_td, stiffness in flight and at touchdown, N/m (§4.2: 10 kN/m).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub touchdown_stiffness_n_per_m: f64,
    /// K_st, stance stiffness after the ramp, N/m (§4.2: 20 kN/m).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub stance_stiffness_n_per_m: f64,
    /// Hold K_td this long after touchdown, s.
    #[schemars(range(min = 0.0))]
    pub hold_s: f64,
    /// Ramp duration, s (0.2 s: the landing period of Fig. 13).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub ramp_duration_s: f64,
    /// Foot force that means contact, N.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "> liftoff_force_threshold_n"))]
    pub contact_force_threshold_n: f64,
    /// Foot force below which the foot has left the ground, N (hysteresis).
    #[schemars(range(min = 0.0), extend("x-constraints" = "< contact_force_threshold_n"))]
    pub liftoff_force_threshold_n: f64,
}

impl Default for PhaseProfileParams {
    fn default() -> Self {
        PhaseProfileParams {
            touchdown_stiffness_n_per_m: 10e3,
            stance_stiffness_n_per_m: 20e3,
            hold_s: 0.0,
            ramp_duration_s: 0.2,
            contact_force_threshold_n: 30.0,
            liftoff_force_threshold_n: 10.0,
        }
    }
}

/// Why the parameters were refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum PhaseProfileError {
    /// A field is NaN/inf or outside its range.
    #[error("{name} = {value} is out of range ({rule})")]
    OutOfRange { name: &'static str, value: f64, rule: &'static str },
}

impl PhaseProfileParams {
    /// Check every field.
    pub fn validate(&self) -> Result<(), PhaseProfileError> {
        let bad = |name, value, rule| Err(PhaseProfileError::OutOfRange { name, value, rule });
        for (name, v) in [
            ("touchdown_stiffness_n_per_m", self.touchdown_stiffness_n_per_m),
            ("stance_stiffness_n_per_m", self.stance_stiffness_n_per_m),
            ("ramp_duration_s", self.ramp_duration_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "finite and > 0");
            }
        }
        for (name, v) in [("hold_s", self.hold_s), ("liftoff_force_threshold_n", self.liftoff_force_threshold_n)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "finite and >= 0");
            }
        }
        if !(self.contact_force_threshold_n.is_finite() && self.contact_force_threshold_n > self.liftoff_force_threshold_n) {
            return bad("contact_force_threshold_n", self.contact_force_threshold_n, "finite and > liftoff_force_threshold_n");
        }
        Ok(())
    }
}

/// Where in the landing the leg is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "phase", rename_all = "snake_case")]
pub enum Phase {
    /// No contact yet (or lifted off).
    Flight,
    /// In contact since `touchdown_s` (hold or ramp).
    Landing {
        /// Touchdown time, s.
        touchdown_s: f64,
    },
    /// Ramp done.
    Stance {
        /// Touchdown time, s.
        touchdown_s: f64,
    },
}

/// A phase change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhaseEvent {
    /// Contact detected.
    Touchdown,
    /// Ramp finished.
    StanceReached,
    /// Foot left the ground.
    Liftoff,
}

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseOutput {
    /// K_virtual to command, N/m.
    pub stiffness_n_per_m: f64,
    /// Phase after this tick.
    pub phase: Phase,
    /// The phase change this tick, if any.
    pub event: Option<PhaseEvent>,
}

/// The profile's state machine. Snapshot = the `phase` field (serialisable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseProfile {
    /// Current phase.
    pub phase: Phase,
}

impl Default for PhaseProfile {
    fn default() -> Self {
        PhaseProfile { phase: Phase::Flight }
    }
}

impl PhaseProfile {
    /// K at `t_s` for the measured foot force (non-finite force = no contact change).
    pub fn step(&mut self, p: &PhaseProfileParams, t_s: f64, foot_force_n: f64) -> PhaseOutput {
        let f = if foot_force_n.is_finite() { Some(foot_force_n) } else { None };
        let mut event = None;
        self.phase = match self.phase {
            Phase::Flight if f.is_some_and(|f| f >= p.contact_force_threshold_n) => {
                event = Some(PhaseEvent::Touchdown);
                Phase::Landing { touchdown_s: t_s }
            }
            Phase::Landing { .. } | Phase::Stance { .. } if f.is_some_and(|f| f < p.liftoff_force_threshold_n) => {
                event = Some(PhaseEvent::Liftoff);
                Phase::Flight
            }
            Phase::Landing { touchdown_s } if t_s - touchdown_s >= p.hold_s + p.ramp_duration_s => {
                event = Some(PhaseEvent::StanceReached);
                Phase::Stance { touchdown_s }
            }
            other => other,
        };
        let (k_td, k_st) = (p.touchdown_stiffness_n_per_m, p.stance_stiffness_n_per_m);
        let k = match self.phase {
            Phase::Flight => k_td,
            Phase::Stance { .. } => k_st,
            Phase::Landing { touchdown_s } => {
                let s = ((t_s - touchdown_s - p.hold_s) / p.ramp_duration_s).clamp(0.0, 1.0);
                k_td + (k_st - k_td) * s
            }
        };
        PhaseOutput { stiffness_n_per_m: k, phase: self.phase, event }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_starts_at_contact_not_at_a_time() {
        let p = PhaseProfileParams::default();
        for t_contact in [0.137, 0.5] {
            let mut pr = PhaseProfile::default();
            let mut ks = Vec::new();
            for k in 0..1000 {
                let t = k as f64 * 1e-3;
                let f = if t >= t_contact { 500.0 } else { 0.0 };
                ks.push((t, pr.step(&p, t, f)));
            }
            for (t, o) in &ks {
                let dt = t - t_contact;
                let want = if dt < 0.0 { 10e3 } else { 10e3 + 10e3 * (dt / 0.2).clamp(0.0, 1.0) };
                assert!((o.stiffness_n_per_m - want).abs() < 1e-6, "t {t}: {} vs {want}", o.stiffness_n_per_m);
            }
            let td: Vec<_> = ks.iter().filter(|(_, o)| o.event == Some(PhaseEvent::Touchdown)).collect();
            assert_eq!(td.len(), 1);
            assert!((td[0].0 - t_contact).abs() < 1.1e-3);
        }
    }

    #[test]
    fn liftoff_returns_to_flight_and_bad_params_are_refused() {
        let p = PhaseProfileParams::default();
        let mut pr = PhaseProfile::default();
        pr.step(&p, 0.0, 100.0);
        assert!(matches!(pr.phase, Phase::Landing { .. }));
        // NaN force: no change.
        pr.step(&p, 0.001, f64::NAN);
        assert!(matches!(pr.phase, Phase::Landing { .. }));
        let o = pr.step(&p, 0.002, 0.0);
        assert_eq!(o.event, Some(PhaseEvent::Liftoff));
        assert_eq!(o.stiffness_n_per_m, 10e3);
        assert!(PhaseProfileParams { ramp_duration_s: 0.0, ..p }.validate().is_err());
        assert!(PhaseProfileParams { contact_force_threshold_n: 5.0, ..p }.validate().is_err());
        assert!(PhaseProfileParams { stance_stiffness_n_per_m: f64::NAN, ..p }.validate().is_err());
        assert!(p.validate().is_ok());
    }
}
