//! The landing part of the scheduler (profile `phase`, seed 004 §4.2, Fig. 13): `state`
//! (`VirtualLegState`) → the pure touchdown → ramp → stance profile
//! ([`stiffness_schedule::phase`]) → `scheduled_stiffness` (`StiffnessCommand`, K_virtual for t_k).
//!
//! The ramp is started by the contact event (the ground force crossing
//! `contact_force_threshold_n`), not by a clock. Chained lockstep: every state on the tick grid is
//! answered with a command stamped the same t_k; `virtual_leg_node` with `stiffness.source:
//! upstream` waits for it before it answers the plant. `ramp_time_s` is 0 in every command (the
//! profile itself ramps, one value per tick). Live overrides still go to the leg controller's own
//! `stiffness_command` topic.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use stiffness_schedule::phase::{Phase, PhaseEvent, PhaseProfile, PhaseProfileParams};
use tendon_msgs::{
    msg::{StiffnessCommand, VirtualLegState},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Stamped, TickGrid},
    qos, Runtime,
};

use crate::SchedulerNodeParams;

/// `phase.*` parameters (set in the launch file, e.g. `launch-configs/virtual_leg_landing.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseParams {
    /// Leg name written to each command's `joint`.
    pub leg: String,
    /// K_td, K_st, hold, ramp and the contact/liftoff force thresholds (10 → 20 kN/m over 0.2 s).
    pub profile: PhaseProfileParams,
}

impl Default for PhaseParams {
    fn default() -> Self {
        PhaseParams { leg: "left".into(), profile: PhaseProfileParams::default() }
    }
}

impl PhaseParams {
    /// The profile's ranges (K > 0, ramp > 0, contact threshold > liftoff threshold ≥ 0).
    pub fn validate(&self) -> Result<(), String> {
        self.profile.validate().map_err(|e| format!("phase.profile: {e}"))
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Flight => "flight",
        Phase::Landing { .. } => "landing",
        Phase::Stance { .. } => "stance",
    }
}

/// The `phase` profile: virtual-leg state in, K_virtual(t_k) out (chained lockstep).
pub fn run(mut rt: Runtime<SchedulerNodeParams>) -> anyhow::Result<()> {
    let p = rt.params().get();
    let pp = p.phase.profile;
    let state_q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<VirtualLegState>("state", state_q)?;
    let k_pub = rt.publisher::<StiffnessCommand>("scheduled_stiffness", out_q)?;
    rt.info(&format!(
        "stiffness scheduler at {} Hz, profile phase: K {:.0} N/m in flight and at touchdown (ground force >= {} N), hold {} s, \
         ramp to {:.0} N/m over {} s, liftoff below {} N; {} -> {}",
        p.rate_hz,
        pp.touchdown_stiffness_n_per_m,
        pp.contact_force_threshold_n,
        pp.hold_s,
        pp.stance_stiffness_n_per_m,
        pp.ramp_duration_s,
        pp.liftoff_force_threshold_n,
        state_sub.topic(),
        k_pub.topic()
    ));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && k_pub.subscription_count(rt) >= 1,
        || format!("no plant on {} or no leg controller on {}", state_sub.topic(), k_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let mut profile = PhaseProfile::default();
    // dt is not used: the profile is stepped with t.
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let (mut answered, mut touchdowns) = (0u64, 0u64);
    let (mut touchdown_s, mut stance_s) = (f64::NAN, f64::NAN);
    let mut last_k = f64::NAN;
    let mut last_phase = "flight";
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            if grid.accept(t_ns).is_none() {
                continue;
            }
            // Same clock as virtual_leg_node's own profile: time from the first state.
            let t = grid.elapsed_s(t_ns);
            let o = profile.step(&pp, t, s.ground_force_n);
            if let Some(ev) = o.event {
                rt.info(&format!("phase event {ev:?} at t = {t:.4} s (GRF {:.1} N), K {:.0} N/m", s.ground_force_n, o.stiffness_n_per_m));
                match ev {
                    PhaseEvent::Touchdown => {
                        touchdowns += 1;
                        if touchdown_s.is_nan() {
                            touchdown_s = t;
                        }
                    }
                    PhaseEvent::StanceReached => {
                        if stance_s.is_nan() {
                            stance_s = t;
                        }
                    }
                    PhaseEvent::Liftoff => {}
                }
            }
            if phase_name(o.phase) != last_phase {
                last_phase = phase_name(o.phase);
            }
            last_k = o.stiffness_n_per_m;
            let msg = StiffnessCommand {
                header: Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() },
                joint: p.phase.leg.clone(),
                stiffness_n_per_m: o.stiffness_n_per_m,
                damping_n_s_per_m: 0.0,
                setpoint_m: 0.0,
                ramp_time_s: 0.0,
            };
            if let Err(e) = k_pub.publish(msg) {
                rt.warn(&format!("stiffness for t = {t:.6} s not published: {e}"));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({
        "profile": "phase",
        "stiffness_commands_sent": answered,
        "touchdowns": touchdowns,
        "touchdown_s": touchdown_s,
        "stance_reached_s": stance_s,
        "last_stiffness_n_per_m": last_k,
        "last_phase": last_phase,
    }));
    Ok(())
}
