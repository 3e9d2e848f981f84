//! Stiffness scheduler, AMASC part: a `StiffnessCommand` (`tendon_msgs/msg/StiffnessCommand`) →
//! a ramped impedance for the set-point law and a rate-limited pretension target.
//!
//! On a request the scheduler ramps `K*`, `b*`, `x2*` linearly from the values it is scheduling now
//! to the requested ones over `ramp_time_s` (0 = step). Each step it inverts the stiffness model for
//! the pretension goal `x3_goal = K_eff⁻¹(clamp(K*(t), K_min, K_max))`:
//!
//! * [`InversionMethod::ClosedForm`]: the 3-term fit `a2 x3² + a1 x3 + a0 = K*` (§4.1, "allows us
//!   to easily calculate the pretension position for a desired stiffness");
//! * [`InversionMethod::Numerical`]: the eq. (11) fit's small-signal stiffness `2 F_z'(x3)`, inverted
//!   by bisection + Newton (`PulleyFit::pretension_for_stiffness`) — the paper notes eq. (11)
//!   "cannot be easily inverted"; this is the numerical option.
//!
//! The pretension target then moves toward the goal at most `pretension_rate_limit_m_per_s · dt`
//! per step (the §4.2 constant-velocity pretension drive) and always stays in `pretension_range_m`.
//! A `K*` outside `[K_min, K_max]` is still handed on unclamped (the set-point law emulates the rest,
//! eq. 7); the clamp and its reason are reported in [`ScheduleStatus`].

use serde::{Deserialize, Serialize};
use sim_plant::amasc::{PulleyFit, PulleyGeometry, ThreeTermFit, BENCH_FIBERGLASS_RATE_N_PER_M};
use thiserror::Error;

use crate::spring::{self, KEffModel, ModelError};

/// How `K*` is turned into a pretension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum InversionMethod {
    /// 3-term fit, closed form (the paper's choice).
    #[default]
    ClosedForm,
    /// Eq. (11) fit, numerical.
    Numerical,
}

impl InversionMethod {
    /// The `K_eff` model the set-point law must use to agree with this inversion.
    pub fn k_eff_model(self) -> KEffModel {
        match self {
            Self::ClosedForm => KEffModel::ThreeTerm,
            Self::Numerical => KEffModel::PulleySmallSignal,
        }
    }
}

/// Scheduler parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SchedulerParams {
    /// Joint this scheduler serves (requests for others are refused).
    pub joint: String,
    /// 3-term fit (closed-form inversion).
    pub k_eff_fit: ThreeTermFit,
    /// Eq. (11) fit (numerical inversion).
    pub spring_fit: PulleyFit,
    /// Inversion used.
    pub inversion: InversionMethod,
    /// `[min, max]` pretension, m.
    #[schemars(extend("x-constraints" = "[min, max] with both fits defined and K_eff increasing over it"))]
    pub pretension_range_m: [f64; 2],
    /// Largest pretension speed scheduled, m/s (plant default 0.1; not published).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub pretension_rate_limit_m_per_s: f64,
    /// `|x3_target − x3_goal|` below which the pretension counts as settled, m.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub settle_tolerance_m: f64,
}

impl Default for SchedulerParams {
    fn default() -> Self {
        Self {
            joint: "knee".to_owned(),
            k_eff_fit: ThreeTermFit::BENCH,
            spring_fit: PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, BENCH_FIBERGLASS_RATE_N_PER_M] },
            inversion: InversionMethod::ClosedForm,
            pretension_range_m: [0.04, 0.12],
            pretension_rate_limit_m_per_s: 0.1,
            settle_tolerance_m: 1e-6,
        }
    }
}

/// What is wrong with [`SchedulerParams`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SchedulerParamsError {
    /// A field that must be finite and > 0 is not.
    #[error("{name} must be finite and > 0, got {value}")]
    NotPositive {
        /// Field.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// The eq. (11) small-signal stiffness is not increasing over the range (numerical inversion
    /// needs it monotonic).
    #[error("eq. (11) stiffness {k_lo_n_per_m} .. {k_hi_n_per_m} N/m is not increasing over the range")]
    SpringFitNotIncreasing {
        /// At the range minimum, N/m.
        k_lo_n_per_m: f64,
        /// At the range maximum, N/m.
        k_hi_n_per_m: f64,
    },
    /// Models / range.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl SchedulerParams {
    /// Check every field.
    pub fn validate(&self) -> Result<(), SchedulerParamsError> {
        for (name, value) in
            [("pretension_rate_limit_m_per_s", self.pretension_rate_limit_m_per_s), ("settle_tolerance_m", self.settle_tolerance_m)]
        {
            if !(value.is_finite() && value > 0.0) {
                return Err(SchedulerParamsError::NotPositive { name, value });
            }
        }
        spring::check_models(&self.k_eff_fit, &self.spring_fit, self.pretension_range_m)?;
        let [lo, hi] = self.pretension_range_m;
        let (k_lo, k_hi) = (self.spring_fit.k_eff_n_per_m(lo), self.spring_fit.k_eff_n_per_m(hi));
        if !(k_lo.is_finite() && k_hi.is_finite() && k_hi > k_lo) {
            return Err(SchedulerParamsError::SpringFitNotIncreasing { k_lo_n_per_m: k_lo, k_hi_n_per_m: k_hi });
        }
        Ok(())
    }

    /// Stiffness the model of the chosen inversion gives at `x3`, N/m.
    pub fn model_stiffness_n_per_m(&self, x3_m: f64) -> f64 {
        self.inversion.k_eff_model().k_eff_n_per_m(&self.k_eff_fit, &self.spring_fit, x3_m)
    }

    /// `[K_min, K_max]` over the pretension range for the chosen model, N/m.
    pub fn stiffness_range_n_per_m(&self) -> [f64; 2] {
        let [lo, hi] = self.pretension_range_m;
        [self.model_stiffness_n_per_m(lo), self.model_stiffness_n_per_m(hi)]
    }

    /// `x3` for a reachable `K*` (clamped into the stiffness range first), m.
    fn invert(&self, k_n_per_m: f64) -> f64 {
        let [k_lo, k_hi] = self.stiffness_range_n_per_m();
        let [lo, hi] = self.pretension_range_m;
        if k_n_per_m <= k_lo {
            return lo;
        }
        if k_n_per_m >= k_hi {
            return hi;
        }
        let r = match self.inversion {
            InversionMethod::ClosedForm => self.k_eff_fit.pretension_for_stiffness(k_n_per_m, self.pretension_range_m),
            InversionMethod::Numerical => self.spring_fit.pretension_for_stiffness(k_n_per_m, self.pretension_range_m),
        };
        // Both inversions succeed inside [k_lo, k_hi] for monotonic models (validated); the
        // fallback keeps the target in range if a round-off lands just outside.
        r.unwrap_or(if k_n_per_m - k_lo < k_hi - k_n_per_m { lo } else { hi }).clamp(lo, hi)
    }
}

/// A `StiffnessCommand` as the scheduler needs it (fields as in the `.msg`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessRequest {
    /// Joint name.
    pub joint: String,
    /// `K*`, N/m (finite, > 0).
    pub stiffness_n_per_m: f64,
    /// `b*`, N s/m (finite, ≥ 0).
    pub damping_n_s_per_m: f64,
    /// `x2*`, m (finite).
    pub setpoint_m: f64,
    /// Ramp duration, s (finite, ≥ 0; 0 = step).
    pub ramp_time_s: f64,
}

/// Why a request was refused (the running schedule continues unchanged).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RequestError {
    /// Addressed to another joint.
    #[error("request for joint {got:?}, this scheduler serves {expected:?}")]
    WrongJoint {
        /// Ours.
        expected: String,
        /// Theirs.
        got: String,
    },
    /// A field is NaN or infinite.
    #[error("request field {field} is not finite: {value}")]
    NonFinite {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// `K* ≤ 0`.
    #[error("stiffness must be > 0, got {stiffness_n_per_m} N/m")]
    NonPositiveStiffness {
        /// Value, N/m.
        stiffness_n_per_m: f64,
    },
    /// `b* < 0`.
    #[error("damping must be >= 0, got {damping_n_s_per_m} N s/m")]
    NegativeDamping {
        /// Value, N s/m.
        damping_n_s_per_m: f64,
    },
    /// `ramp_time_s < 0`.
    #[error("ramp time must be >= 0, got {ramp_time_s} s")]
    NegativeRampTime {
        /// Value, s.
        ramp_time_s: f64,
    },
}

/// Why a step was refused (state untouched).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SchedulerError {
    /// `dt_s` not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    BadTimeStep {
        /// Step, s.
        dt_s: f64,
    },
    /// Measured pretension not finite.
    #[error("measured pretension is not finite: {value}")]
    NonFiniteMeasurement {
        /// Value, m.
        value: f64,
    },
    /// No request has been accepted yet.
    #[error("no stiffness request accepted yet")]
    NoRequest,
    /// `restore` got a non-finite field.
    #[error("snapshot field {field} is not finite: {value}")]
    BadSnapshot {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
}

/// Whether the scheduled `K*` is reachable by the mechanism.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum ScheduleStatus {
    /// Reachable: the pretension goal realises `K*` (per the model).
    InRange,
    /// Below `K_min`: pretension at its minimum, the set-point law emulates the rest.
    ClampedLow {
        /// Requested `K*(t)`, N/m.
        requested_n_per_m: f64,
        /// `K_min`, N/m.
        achievable_n_per_m: f64,
    },
    /// Above `K_max`: pretension at its maximum, the set-point law emulates the rest.
    ClampedHigh {
        /// Requested `K*(t)`, N/m.
        requested_n_per_m: f64,
        /// `K_max`, N/m.
        achievable_n_per_m: f64,
    },
}

/// One scheduler step's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScheduledImpedance {
    /// `K*(t)` for the set-point law (not clamped: out-of-range is emulated), N/m.
    pub stiffness_n_per_m: f64,
    /// `b*(t)`, N s/m.
    pub damping_n_s_per_m: f64,
    /// `x2*(t)`, m.
    pub setpoint_m: f64,
    /// `ẋ2*(t)` of the ramp, m/s.
    pub setpoint_velocity_m_per_s: f64,
    /// Rate-limited pretension target `x3*` for this step, m (always in range).
    pub pretension_target_m: f64,
    /// Unlimited inversion result `x3_goal`, m.
    pub pretension_goal_m: f64,
    /// Model stiffness at `x3*` (what is being scheduled physically), N/m.
    pub scheduled_stiffness_n_per_m: f64,
    /// Model stiffness at the measured `x3` (what the springs give now), N/m.
    pub achieved_stiffness_n_per_m: f64,
    /// Ramp progress in [0, 1].
    pub ramp_progress: f64,
    /// Ramp done and `x3*` at the goal.
    pub settled: bool,
    /// Reachability of `K*(t)`.
    pub status: ScheduleStatus,
}

/// Ramp endpoints and progress (snapshot / restore).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchedulerState {
    /// `[K*, b*, x2*]` at the ramp start.
    pub from: [f64; 3],
    /// `[K*, b*, x2*]` requested.
    pub to: [f64; 3],
    /// Ramp duration, s.
    pub ramp_time_s: f64,
    /// Time since the request, s.
    pub elapsed_s: f64,
    /// Pretension target of the last step, m (`None`: start from the measurement).
    pub pretension_target_m: Option<f64>,
}

/// The scheduler.
#[derive(Debug, Clone, Default)]
pub struct StiffnessScheduler {
    state: Option<SchedulerState>,
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

impl SchedulerState {
    fn progress(&self) -> f64 {
        if self.ramp_time_s > 0.0 {
            (self.elapsed_s / self.ramp_time_s).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    fn now(&self) -> [f64; 3] {
        let s = self.progress();
        [lerp(self.from[0], self.to[0], s), lerp(self.from[1], self.to[1], s), lerp(self.from[2], self.to[2], s)]
    }
}

impl StiffnessScheduler {
    /// Empty scheduler (steps fail with `NoRequest` until a request is accepted).
    pub fn new() -> Self {
        Self::default()
    }

    /// Copy of the internal state.
    pub fn snapshot(&self) -> Option<SchedulerState> {
        self.state
    }

    /// Replace the internal state (checked finite).
    pub fn restore(&mut self, state: Option<SchedulerState>) -> Result<(), SchedulerError> {
        if let Some(s) = &state {
            let mut fields = vec![
                ("ramp_time_s", s.ramp_time_s),
                ("elapsed_s", s.elapsed_s),
                ("from[0]", s.from[0]),
                ("from[1]", s.from[1]),
                ("from[2]", s.from[2]),
                ("to[0]", s.to[0]),
                ("to[1]", s.to[1]),
                ("to[2]", s.to[2]),
            ];
            if let Some(x) = s.pretension_target_m {
                fields.push(("pretension_target_m", x));
            }
            for (field, value) in fields {
                if !value.is_finite() {
                    return Err(SchedulerError::BadSnapshot { field, value });
                }
            }
        }
        self.state = state;
        Ok(())
    }

    /// Accept a new request; the ramp starts from what is scheduled now (or jumps, for the first).
    /// Returns the reachability of the requested end value.
    pub fn request(&mut self, req: &StiffnessRequest, p: &SchedulerParams) -> Result<ScheduleStatus, RequestError> {
        if req.joint != p.joint {
            return Err(RequestError::WrongJoint { expected: p.joint.clone(), got: req.joint.clone() });
        }
        for (field, value) in [
            ("stiffness_n_per_m", req.stiffness_n_per_m),
            ("damping_n_s_per_m", req.damping_n_s_per_m),
            ("setpoint_m", req.setpoint_m),
            ("ramp_time_s", req.ramp_time_s),
        ] {
            if !value.is_finite() {
                return Err(RequestError::NonFinite { field, value });
            }
        }
        if req.stiffness_n_per_m <= 0.0 {
            return Err(RequestError::NonPositiveStiffness { stiffness_n_per_m: req.stiffness_n_per_m });
        }
        if req.damping_n_s_per_m < 0.0 {
            return Err(RequestError::NegativeDamping { damping_n_s_per_m: req.damping_n_s_per_m });
        }
        if req.ramp_time_s < 0.0 {
            return Err(RequestError::NegativeRampTime { ramp_time_s: req.ramp_time_s });
        }
        let to = [req.stiffness_n_per_m, req.damping_n_s_per_m, req.setpoint_m];
        let (from, x3) = match &self.state {
            Some(s) => (s.now(), s.pretension_target_m),
            None => (to, None),
        };
        self.state = Some(SchedulerState { from, to, ramp_time_s: req.ramp_time_s, elapsed_s: 0.0, pretension_target_m: x3 });
        Ok(reachability(req.stiffness_n_per_m, p))
    }

    /// Advance by `dt_s` given the measured pretension.
    pub fn step(&mut self, measured_pretension_m: f64, p: &SchedulerParams, dt_s: f64) -> Result<ScheduledImpedance, SchedulerError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(SchedulerError::BadTimeStep { dt_s });
        }
        if !measured_pretension_m.is_finite() {
            return Err(SchedulerError::NonFiniteMeasurement { value: measured_pretension_m });
        }
        let mut s = self.state.ok_or(SchedulerError::NoRequest)?;
        let [lo, hi] = p.pretension_range_m;
        let before = s.now();
        s.elapsed_s += dt_s;
        let [k, b, x2] = s.now();
        let v2 = (x2 - before[2]) / dt_s;
        let goal = p.invert(k);
        let prev = s.pretension_target_m.unwrap_or(measured_pretension_m).clamp(lo, hi);
        let max_move = p.pretension_rate_limit_m_per_s * dt_s;
        let target = (prev + (goal - prev).clamp(-max_move, max_move)).clamp(lo, hi);
        s.pretension_target_m = Some(target);
        let progress = s.progress();
        self.state = Some(s);
        Ok(ScheduledImpedance {
            stiffness_n_per_m: k,
            damping_n_s_per_m: b,
            setpoint_m: x2,
            setpoint_velocity_m_per_s: v2,
            pretension_target_m: target,
            pretension_goal_m: goal,
            scheduled_stiffness_n_per_m: p.model_stiffness_n_per_m(target),
            achieved_stiffness_n_per_m: p.model_stiffness_n_per_m(measured_pretension_m.clamp(lo, hi)),
            ramp_progress: progress,
            settled: progress >= 1.0 && (target - goal).abs() <= p.settle_tolerance_m,
            status: reachability(k, p),
        })
    }
}

fn reachability(k: f64, p: &SchedulerParams) -> ScheduleStatus {
    let [k_lo, k_hi] = p.stiffness_range_n_per_m();
    if k < k_lo {
        ScheduleStatus::ClampedLow { requested_n_per_m: k, achievable_n_per_m: k_lo }
    } else if k > k_hi {
        ScheduleStatus::ClampedHigh { requested_n_per_m: k, achievable_n_per_m: k_hi }
    } else {
        ScheduleStatus::InRange
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn req(k: f64, ramp: f64) -> StiffnessRequest {
        StiffnessRequest { joint: "knee".into(), stiffness_n_per_m: k, damping_n_s_per_m: 38.0, setpoint_m: 0.0, ramp_time_s: ramp }
    }

    #[test]
    fn closed_form_goal_realises_k_star_and_rate_limit_holds() {
        let p = SchedulerParams::default();
        p.validate().unwrap();
        let mut s = StiffnessScheduler::new();
        assert_eq!(s.step(0.05, &p, 1e-3), Err(SchedulerError::NoRequest));
        assert_eq!(s.request(&req(1500.0, 0.0), &p).unwrap(), ScheduleStatus::InRange);
        let mut prev = 0.04;
        let mut out = s.step(0.04, &p, 1e-3).unwrap();
        for _ in 0..2000 {
            assert!((out.pretension_target_m - prev).abs() <= 1e-4 + 1e-15);
            prev = out.pretension_target_m;
            out = s.step(prev, &p, 1e-3).unwrap();
        }
        assert!(out.settled);
        let k = p.k_eff_fit.k_eff_n_per_m(out.pretension_target_m);
        assert!((k - 1500.0).abs() < 1e-6, "K_eff(x3*) = {k}");
    }

    #[test]
    fn ramp_is_linear_and_restarts_from_current_values() {
        let p = SchedulerParams::default();
        let mut s = StiffnessScheduler::new();
        s.request(&req(1000.0, 0.0), &p).unwrap();
        s.step(0.06, &p, 1e-3).unwrap();
        s.request(&req(2000.0, 1.0), &p).unwrap();
        let mut out = s.step(0.06, &p, 0.25).unwrap();
        assert!((out.stiffness_n_per_m - 1250.0).abs() < 1e-9);
        out = s.step(0.06, &p, 0.25).unwrap();
        assert!((out.stiffness_n_per_m - 1500.0).abs() < 1e-9);
        s.request(&req(1000.0, 0.5), &p).unwrap();
        out = s.step(0.06, &p, 0.25).unwrap();
        assert!((out.stiffness_n_per_m - 1250.0).abs() < 1e-9);
    }

    #[test]
    fn bad_requests_are_refused_out_of_range_clamped() {
        let p = SchedulerParams::default();
        let mut s = StiffnessScheduler::new();
        assert!(matches!(s.request(&req(f64::NAN, 0.0), &p), Err(RequestError::NonFinite { .. })));
        assert!(matches!(s.request(&req(-1.0, 0.0), &p), Err(RequestError::NonPositiveStiffness { .. })));
        assert!(matches!(s.request(&req(1000.0, -1.0), &p), Err(RequestError::NegativeRampTime { .. })));
        let mut r = req(1000.0, 0.0);
        r.damping_n_s_per_m = -1.0;
        assert!(matches!(s.request(&r, &p), Err(RequestError::NegativeDamping { .. })));
        r = req(1000.0, 0.0);
        r.joint = "hip".into();
        assert!(matches!(s.request(&r, &p), Err(RequestError::WrongJoint { .. })));
        assert!(s.snapshot().is_none());
        let [_, k_hi] = p.stiffness_range_n_per_m();
        let st = s.request(&req(3.0 * k_hi, 0.0), &p).unwrap();
        assert!(matches!(st, ScheduleStatus::ClampedHigh { achievable_n_per_m, .. } if achievable_n_per_m == k_hi));
        let out = s.step(0.12, &p, 1e-3).unwrap();
        assert_eq!(out.pretension_target_m, 0.12);
        assert_eq!(out.stiffness_n_per_m, 3.0 * k_hi, "handed on unclamped");
    }

    #[test]
    fn snapshot_restore_roundtrip() {
        let p = SchedulerParams::default();
        let mut a = StiffnessScheduler::new();
        a.request(&req(1800.0, 0.3), &p).unwrap();
        for _ in 0..100 {
            a.step(0.03, &p, 1e-3).unwrap();
        }
        // serde_json round-trips floats to ~1 ulp only (no `float_roundtrip`), so restore the copy.
        let json = serde_json::to_string(&a.snapshot()).unwrap();
        let parsed: Option<SchedulerState> = serde_json::from_str(&json).unwrap();
        assert!((parsed.unwrap().elapsed_s - 0.1).abs() < 1e-12);
        let mut b = StiffnessScheduler::new();
        b.restore(a.snapshot()).unwrap();
        assert_eq!(a.step(0.04, &p, 1e-3).unwrap(), b.step(0.04, &p, 1e-3).unwrap());
    }
}
