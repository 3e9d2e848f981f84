//! The AMASC part of the scheduler (profile `direct`): `state` (`AmascState`) and
//! `stiffness_command` → [`amasc_control::StiffnessScheduler`] → `impedance` (`AmascImpedance`).

use std::time::Duration;

use amasc_control::{ScheduleStatus, SchedulerParams, StiffnessRequest, StiffnessScheduler};
use anyhow::Context as _;
use stiffness_schedule::direct::DirectProfile;
use tendon_msgs::{
    msg::{AmascImpedance, AmascState, StiffnessCommand},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Stamped, TickGrid},
    qos, Runtime,
};

use crate::SchedulerNodeParams;

fn status_name(s: &ScheduleStatus) -> &'static str {
    match s {
        ScheduleStatus::InRange => "in_range",
        ScheduleStatus::ClampedLow { .. } => "clamped_low",
        ScheduleStatus::ClampedHigh { .. } => "clamped_high",
    }
}

/// Accept one request; logs why it was refused or clamped.
fn accept(
    rt: &Runtime<SchedulerNodeParams>,
    sched: &mut StiffnessScheduler,
    law: &SchedulerParams,
    req: &StiffnessRequest,
    source: &str,
    requested: &mut f64,
) {
    match sched.request(req, law) {
        Ok(st) => {
            *requested = req.stiffness_n_per_m;
            match st {
                ScheduleStatus::InRange => rt.info(&format!(
                    "{source}: K* {:.1} N/m, b* {:.1} N s/m, x2* {:.4} m, ramp {} s",
                    req.stiffness_n_per_m, req.damping_n_s_per_m, req.setpoint_m, req.ramp_time_s
                )),
                ScheduleStatus::ClampedLow { requested_n_per_m, achievable_n_per_m }
                | ScheduleStatus::ClampedHigh { requested_n_per_m, achievable_n_per_m } => rt.warn(&format!(
                    "{source}: K* {requested_n_per_m:.1} N/m outside the mechanism's range {:.1}..{:.1} N/m: pretension clamped \
                     (springs give {achievable_n_per_m:.1} N/m), the set-point law emulates the rest",
                    law.stiffness_range_n_per_m()[0],
                    law.stiffness_range_n_per_m()[1]
                )),
            }
        }
        Err(e) => rt.warn(&format!("{source}: refused ({e}); keeping the current schedule")),
    }
}

/// The `direct` profile: AMASC state in, AMASC impedance out (chained lockstep).
pub fn run(mut rt: Runtime<SchedulerNodeParams>) -> anyhow::Result<()> {
    let p = rt.params().get();
    let law = p.law().map_err(anyhow::Error::msg).context("scheduler parameters")?;
    let state_q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<AmascState>("state", state_q)?;
    let cmd_sub = rt.subscription::<StiffnessCommand>("stiffness_command", qos::command())?;
    let imp_pub = rt.publisher::<AmascImpedance>("impedance", out_q)?;
    let [k_lo, k_hi] = law.stiffness_range_n_per_m();
    rt.info(&format!(
        "stiffness scheduler '{}' at {} Hz, profile {:?}, {:?} inversion, calibration {:?}: K_eff = {:.1} + {:.1} x3 + {:.1} x3^2, \
         pretension {:?} m (<= {} m/s), stiffness range {k_lo:.1}..{k_hi:.1} N/m; {} -> {}",
        law.joint,
        p.rate_hz,
        p.profile,
        law.inversion,
        p.calibration,
        law.k_eff_fit.a0_n_per_m,
        law.k_eff_fit.a1_n_per_m2,
        law.k_eff_fit.a2_n_per_m3,
        law.pretension_range_m,
        law.pretension_rate_limit_m_per_s,
        cmd_sub.topic(),
        imp_pub.topic()
    ));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && imp_pub.subscription_count(rt) >= 1,
        || format!("no plant on {} or no set-point law on {}", state_sub.topic(), imp_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let mut sched = StiffnessScheduler::new();
    let mut direct = DirectProfile::new();
    let mut requested = f64::NAN;
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let mut last_status = "";
    let mut answered: u64 = 0;
    let mut refused_steps: u64 = 0;
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(c) = cmd_sub.take() {
            let req = StiffnessRequest {
                joint: c.joint.clone(),
                stiffness_n_per_m: c.stiffness_n_per_m,
                damping_n_s_per_m: c.damping_n_s_per_m,
                setpoint_m: c.setpoint_m,
                ramp_time_s: c.ramp_time_s,
            };
            accept(&rt, &mut sched, &law, &req, &format!("stiffness_command from {}", cmd_sub.topic()), &mut requested);
        }
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            let Some(dt_s) = grid.accept(t_ns) else { continue };
            let x3 = s.pretension_m;
            let [lo, hi] = law.pretension_range_m;
            let k_now = law.model_stiffness_n_per_m(if x3.is_finite() { x3.clamp(lo, hi) } else { lo });
            for req in direct.due(&p.direct, &law.joint, grid.elapsed_s(t_ns), k_now) {
                accept(&rt, &mut sched, &law, &req, "direct profile", &mut requested);
            }
            let mut msg = AmascImpedance {
                header: Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() },
                joint: law.joint.clone(),
                profile: "direct".into(),
                ..AmascImpedance::default()
            };
            match sched.step(x3, &law, dt_s) {
                Ok(o) => {
                    let st = status_name(&o.status);
                    if st != last_status {
                        rt.info(&format!(
                            "t = {:.3} s: schedule {st}, K* {:.1} N/m, x3 goal {:.4} m",
                            t_ns as f64 / 1e9,
                            o.stiffness_n_per_m,
                            o.pretension_goal_m
                        ));
                        last_status = st;
                    }
                    msg.stiffness_n_per_m = o.stiffness_n_per_m;
                    msg.damping_n_s_per_m = o.damping_n_s_per_m;
                    msg.setpoint_m = o.setpoint_m;
                    msg.setpoint_velocity_m_per_s = o.setpoint_velocity_m_per_s;
                    msg.pretension_target_m = o.pretension_target_m;
                    msg.pretension_goal_m = o.pretension_goal_m;
                    msg.requested_stiffness_n_per_m = requested;
                    msg.scheduled_stiffness_n_per_m = o.scheduled_stiffness_n_per_m;
                    msg.achieved_stiffness_n_per_m = o.achieved_stiffness_n_per_m;
                    msg.settled = o.settled;
                    msg.clamped = o.status != ScheduleStatus::InRange;
                    msg.schedule_status = st.into();
                }
                Err(e) => {
                    // Still answer the tick (the set-point law waits): tuned at the measured pretension.
                    refused_steps += 1;
                    if refused_steps == 1 || refused_steps.is_power_of_two() {
                        rt.warn(&format!(
                            "schedule step at t = {:.6} s refused ({e}); holding x3 (count {refused_steps})",
                            t_ns as f64 / 1e9
                        ));
                    }
                    let x3c = if x3.is_finite() { x3.clamp(lo, hi) } else { lo };
                    msg.stiffness_n_per_m = k_now;
                    msg.damping_n_s_per_m = 38.0;
                    msg.setpoint_m = if s.leg_position_m.is_finite() { s.leg_position_m } else { 0.0 };
                    msg.pretension_target_m = x3c;
                    msg.pretension_goal_m = x3c;
                    msg.requested_stiffness_n_per_m = requested;
                    msg.scheduled_stiffness_n_per_m = k_now;
                    msg.achieved_stiffness_n_per_m = k_now;
                    msg.schedule_status = "no_request".into();
                }
            }
            if let Err(e) = imp_pub.publish(msg) {
                rt.warn(&format!("impedance for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({ "impedances_sent": answered, "refused_steps": refused_steps }));
    Ok(())
}
