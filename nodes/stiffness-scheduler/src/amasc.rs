//! The AMASC part of the scheduler (profile `direct`): `state` (`AmascState`), `stiffness_command`
//! (any publisher: rclpy, `tendon topic pub`; applied at its header stamp, so a sender that publishes
//! ahead gets the same tick every run) and the timed `direct.*` requests →
//! [`amasc_control::StiffnessScheduler`] → `impedance` (`AmascImpedance`: ramped K*, b*, x2*, the
//! rate-limited pretension target, scheduled and achieved stiffness).
//!
//! A command with NaN/inf fields is the runtime's (policy `hold_last`: ignored, logged, counted); K* ≤ 0,
//! negative damping or ramp is refused by the law with a logged reason (the schedule continues); a K*
//! outside the mechanism's range is accepted, its pretension clamped to the range with a logged
//! warning, and handed to the set-point law to emulate (eq. 7). Safe output (and before any request):
//! tuned at the measured pretension, the leg held where it is.

use amasc_control::{ScheduleStatus, SchedulerError, SchedulerParams, StiffnessRequest, StiffnessScheduler};
use stiffness_schedule::direct::DirectProfile;
use tendon_contract::{Backend, Binder, Controller, In, InputSpec, Io, Out, OutputSpec, Policy, RunParams, Tick};
use tendon_msgs::msg::{AmascImpedance, AmascState, StiffnessCommand};

use crate::SchedulerNodeParams;

fn status_name(s: &ScheduleStatus) -> &'static str {
    match s {
        ScheduleStatus::InRange => "in_range",
        ScheduleStatus::ClampedLow { .. } => "clamped_low",
        ScheduleStatus::ClampedHigh { .. } => "clamped_high",
    }
}

#[derive(Debug)]
pub struct DirectScheduler {
    p: SchedulerNodeParams,
    law: SchedulerParams,
    sched: StiffnessScheduler,
    direct: DirectProfile,
    commands: In<StiffnessCommand>,
    impedance: Out<AmascImpedance>,
    requested: f64,
    last_status: &'static str,
    answered: u64,
    refused_steps: u64,
}

impl DirectScheduler {
    /// Accept one request; logs why it was refused or clamped.
    fn accept(&mut self, req: &StiffnessRequest, source: &str, io: &mut Io<'_>) {
        let law = &self.law;
        match self.sched.request(req, law) {
            Ok(st) => {
                self.requested = req.stiffness_n_per_m;
                match st {
                    ScheduleStatus::InRange => io.info(format!(
                        "{source}: K* {:.1} N/m, b* {:.1} N s/m, x2* {:.4} m, ramp {} s",
                        req.stiffness_n_per_m, req.damping_n_s_per_m, req.setpoint_m, req.ramp_time_s
                    )),
                    ScheduleStatus::ClampedLow { requested_n_per_m, achievable_n_per_m }
                    | ScheduleStatus::ClampedHigh { requested_n_per_m, achievable_n_per_m } => io.warn(format!(
                        "{source}: K* {requested_n_per_m:.1} N/m outside the mechanism's range {:.1}..{:.1} N/m: pretension clamped \
                         (springs give {achievable_n_per_m:.1} N/m), the set-point law emulates the rest",
                        law.stiffness_range_n_per_m()[0],
                        law.stiffness_range_n_per_m()[1]
                    )),
                }
            }
            Err(e) => io.warn(format!("{source}: refused ({e}); keeping the current schedule")),
        }
    }

    /// Tuned at the measured pretension, leg held where it is (no request yet, or a refused step).
    fn hold(&self, tick: &Tick, s: Option<&AmascState>) -> AmascImpedance {
        let law = &self.law;
        let [lo, hi] = law.pretension_range_m;
        let x3 = s.map_or(f64::NAN, |s| s.pretension_m);
        let x3c = if x3.is_finite() { x3.clamp(lo, hi) } else { lo };
        let k_now = law.model_stiffness_n_per_m(x3c);
        let leg = s.map_or(f64::NAN, |s| s.leg_position_m);
        AmascImpedance {
            header: tick.header.clone(),
            joint: law.joint.clone(),
            profile: "direct".into(),
            stiffness_n_per_m: k_now,
            damping_n_s_per_m: 38.0,
            setpoint_m: if leg.is_finite() { leg } else { 0.0 },
            pretension_target_m: x3c,
            pretension_goal_m: x3c,
            requested_stiffness_n_per_m: self.requested,
            scheduled_stiffness_n_per_m: k_now,
            achieved_stiffness_n_per_m: k_now,
            schedule_status: "no_request".into(),
            ..AmascImpedance::default()
        }
    }
}

impl Controller for DirectScheduler {
    const NAME: &'static str = crate::NODE_NAME;
    type Params = SchedulerNodeParams;
    type State = AmascState;

    fn run_defaults() -> RunParams {
        // 1 kHz: the set-point law's rate.
        RunParams::at(1000.0).input("stiffness_command", Policy::HoldLast)
    }
    fn validate(p: &SchedulerNodeParams, run: &RunParams) -> Result<(), String> {
        crate::validate(p, run)
    }
    fn new<B: Backend>(p: &SchedulerNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        Ok(DirectScheduler {
            law: p.law()?,
            p: p.clone(),
            sched: StiffnessScheduler::new(),
            direct: DirectProfile::new(),
            commands: b.input(InputSpec::command_at_stamp("stiffness_command"))?,
            impedance: b.output(OutputSpec::answer("impedance"))?,
            requested: f64::NAN,
            last_status: "",
            answered: 0,
            refused_steps: 0,
        })
    }
    fn describe(&self) -> String {
        let law = &self.law;
        let [k_lo, k_hi] = law.stiffness_range_n_per_m();
        format!(
            "'{}', profile direct, {:?} inversion, calibration {:?}: K_eff = {:.1} + {:.1} x3 + {:.1} x3^2, pretension {:?} m (<= {} m/s), \
             stiffness range {k_lo:.1}..{k_hi:.1} N/m",
            law.joint,
            law.inversion,
            self.p.calibration,
            law.k_eff_fit.a0_n_per_m,
            law.k_eff_fit.a1_n_per_m2,
            law.k_eff_fit.a2_n_per_m3,
            law.pretension_range_m,
            law.pretension_rate_limit_m_per_s
        )
    }

    fn update(&mut self, tick: &Tick, s: &AmascState, io: &mut Io<'_>) -> Result<(), String> {
        // The profile's entries due now, then the live commands due now: a live command overrides the
        // profile until its next entry, also when both fall on the same tick.
        let x3 = s.pretension_m;
        let [lo, hi] = self.law.pretension_range_m;
        let k_now = self.law.model_stiffness_n_per_m(x3.clamp(lo, hi));
        for req in self.direct.due(&self.p.direct, &self.law.joint, tick.elapsed_s, k_now) {
            self.accept(&req, "direct profile", io);
        }
        for c in io.take(&self.commands) {
            let req = StiffnessRequest {
                joint: c.joint.clone(),
                stiffness_n_per_m: c.stiffness_n_per_m,
                damping_n_s_per_m: c.damping_n_s_per_m,
                setpoint_m: c.setpoint_m,
                ramp_time_s: c.ramp_time_s,
            };
            self.accept(&req, "stiffness_command", io);
        }
        let msg = match self.sched.step(x3, &self.law, tick.dt_s) {
            Ok(o) => {
                let st = status_name(&o.status);
                if st != self.last_status {
                    io.info(format!(
                        "t = {:.3} s: schedule {st}, K* {:.1} N/m, x3 goal {:.4} m",
                        tick.t_s(),
                        o.stiffness_n_per_m,
                        o.pretension_goal_m
                    ));
                    self.last_status = st;
                }
                AmascImpedance {
                    header: tick.header.clone(),
                    joint: self.law.joint.clone(),
                    profile: "direct".into(),
                    stiffness_n_per_m: o.stiffness_n_per_m,
                    damping_n_s_per_m: o.damping_n_s_per_m,
                    setpoint_m: o.setpoint_m,
                    setpoint_velocity_m_per_s: o.setpoint_velocity_m_per_s,
                    pretension_target_m: o.pretension_target_m,
                    pretension_goal_m: o.pretension_goal_m,
                    requested_stiffness_n_per_m: self.requested,
                    scheduled_stiffness_n_per_m: o.scheduled_stiffness_n_per_m,
                    achieved_stiffness_n_per_m: o.achieved_stiffness_n_per_m,
                    settled: o.settled,
                    clamped: o.status != ScheduleStatus::InRange,
                    schedule_status: st.into(),
                }
            }
            // Nothing asked yet: not a fault, the leg is held tuned.
            Err(SchedulerError::NoRequest) => self.hold(tick, Some(s)),
            Err(e) => {
                self.refused_steps += 1;
                return Err(e.to_string());
            }
        };
        io.publish(&self.impedance, msg);
        self.answered += 1;
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, s: Option<&AmascState>, io: &mut Io<'_>) {
        let m = self.hold(tick, s);
        io.publish(&self.impedance, m);
        self.answered += 1;
    }

    fn params_changed(&mut self, p: &SchedulerNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        self.law = p.law()?;
        self.p = p.clone();
        Ok(None)
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({ "impedances_sent": self.answered, "refused_steps": self.refused_steps })
    }
}
