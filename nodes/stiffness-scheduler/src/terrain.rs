//! The `terrain` profile (issue 6, seed 001 §2): terrain adaptation for the Raibert hopper.
//! `state` (`tendon_msgs/msg/HopperState`) → [`stiffness_schedule::terrain::StiffnessSchedule`] → `leg_stiffness`
//! (`tendon_msgs/msg/StiffnessCommand`, stamped t_k: chained lockstep, `raibert_node` with
//! `stiffness_source: upstream` waits for it).
//!
//! Each stance feeds the ground fit `F_n = k_g p + b_g ṗ` (foot load cell against penetration) and the
//! knee fit `F = K̂_leg Δx`; at lift-off the schedule sets `K_leg = 1/(1/K_s* − 1/k̂_g)` so the vertical
//! stiffness of leg and ground in series stays at `K_s*` (`terrain.*` = `raibert::ScheduleParams`).
//! The new value is published from lift-off on, i.e. in flight only: the controller holds the
//! stiffness latched at touchdown through the stance, and the AMASC pretension (rate-limited) moves only
//! while the leg is unloaded. A contact loss shorter than `MIN_STANCE_S` after touchdown is a foot
//! rebound and does not end the stance. `terrain.enabled: false` keeps `K_s*` (clamped to the leg range):
//! the same graph without adaptation.

use std::time::Duration;

use stiffness_schedule::terrain::StiffnessSchedule;
use tendon_msgs::{
    msg::{HopperState, StiffnessCommand},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Stamped, TickGrid},
    qos, Runtime,
};

use crate::SchedulerNodeParams;

/// A stance shorter than this is a foot rebound, not a hop, s.
const MIN_STANCE_S: f64 = 0.05;

pub fn run(mut rt: Runtime<SchedulerNodeParams>) -> anyhow::Result<()> {
    let p = rt.params().get();
    let tp = p.terrain;
    let state_q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<HopperState>("state", state_q)?;
    let k_pub = rt.publisher::<StiffnessCommand>("leg_stiffness", out_q)?;
    rt.info(&format!(
        "stiffness scheduler, profile terrain at {} Hz: series target K_s* {:.0} N/m, leg range {:?} N/m, adaptation {}, leg correction {}; {} -> {}",
        p.rate_hz,
        tp.target_series_stiffness_n_per_m,
        tp.leg_stiffness_range_n_per_m,
        tp.enabled,
        tp.leg_correction,
        state_sub.topic(),
        k_pub.topic()
    ));
    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && k_pub.subscription_count(rt) >= 1,
        || format!("no plant on {} or no controller on {}", state_sub.topic(), k_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let mut sched = StiffnessSchedule::new();
    // dt is not used: the schedule counts stances.
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let mut touchdown_ns: Option<i64> = None;
    let (mut answered, mut stances) = (0u64, 0u64);
    let mut last_k = sched.leg_stiffness_n_per_m(&tp);
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            if grid.accept(t_ns).is_none() {
                continue;
            }
            if s.in_contact {
                touchdown_ns.get_or_insert(t_ns);
                sched.stance_sample(&tp, s.foot_normal_force_n, s.foot_penetration_m, s.foot_penetration_rate_m_per_s);
                let compression = s.knee_setpoint_m - s.leg_extension_m;
                let force =
                    if s.knee_tangent_stiffness_n_per_m > 0.0 { s.knee_spring_force_n } else { s.knee_stiffness_n_per_m * compression };
                sched.leg_sample(force, compression, s.knee_stiffness_n_per_m);
            } else if let Some(td) = touchdown_ns {
                if (t_ns - td) as f64 * 1e-9 >= MIN_STANCE_S {
                    // Lift-off: the new leg stiffness, from now on (flight only).
                    sched.liftoff(&tp);
                    touchdown_ns = None;
                    stances += 1;
                    let k = sched.leg_stiffness_n_per_m(&tp);
                    if (k - last_k).abs() > 1.0 && (stances <= 3 || stances.is_power_of_two() || (k - last_k).abs() > 500.0) {
                        rt.info(&format!(
                            "t = {:.3} s: lift-off {stances}: ground {:?} N/m, leg ratio {:.3} -> K_leg {k:.0} N/m",
                            t_ns as f64 / 1e9,
                            sched.ground().map(|g| g.stiffness_n_per_m.round()),
                            sched.leg_ratio()
                        ));
                    }
                    last_k = k;
                }
            }
            let msg = StiffnessCommand {
                header: Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() },
                joint: "knee".into(),
                stiffness_n_per_m: sched.leg_stiffness_n_per_m(&tp),
                damping_n_s_per_m: 38.0,
                setpoint_m: 0.0,
                ramp_time_s: 0.0,
            };
            if let Err(e) = k_pub.publish(msg) {
                rt.warn(&format!("leg stiffness for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({
        "stiffness_commands_sent": answered,
        "stances": stances,
        "ground_stiffness_estimate_n_per_m": sched.ground().map(|g| g.stiffness_n_per_m),
        "leg_ratio": sched.leg_ratio(),
        "leg_stiffness_n_per_m": sched.leg_stiffness_n_per_m(&tp),
    }));
    Ok(())
}
