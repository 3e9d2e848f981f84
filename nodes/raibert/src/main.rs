//! Raibert hop control node (issue 6): `state` (`tendon_msgs/msg/HopperState`) →
//! [`raibert::RaibertController`] → `command` (`tendon_msgs/msg/HopperCommand`: hip torque, ideal
//! knee `k`, `s`) and, with the AMASC knee, `knee/impedance` (`tendon_msgs/msg/AmascImpedance`: K*,
//! b*, x2* and the pretension x3* = K_eff⁻¹(K*) for `amasc_setpoint_node`).
//!
//! Desired speed and apex height: the `command.*` parameters (a `param set` applies at the next
//! tick) and the `hop_command` topic (`tendon_msgs/msg/HopCommand`, any publisher; the newer of the
//! two wins). A `hop_command` applies at the first tick t_k ≥ its header stamp (zero stamp = at the
//! next tick), so a script that sends ahead of the stamp gets the same run every time. A command
//! with a non-finite value or an apex not above the leg is refused, logged.
//!
//! Leg stiffness (`stiffness_source`): `internal` = the controller's own terrain schedule
//! (`controller.schedule.*`, `raibert::schedule`); `upstream` = chained lockstep on `leg_stiffness`
//! (`tendon_msgs/msg/StiffnessCommand` stamped t_k from `stiffness_scheduler_node` profile `terrain`):
//! the node waits for it at each tick and applies it in flight only (the latched stance value is kept
//! until lift-off).
//!
//! Lockstep: answers each `state` on its tick grid with outputs stamped the same t_k.

use std::time::Duration;

use raibert::{HopCommand, HopMeasurement, KneeSpringMeasurement, Phase, RaibertController, RaibertParams};
use serde::{Deserialize, Serialize};
use sim_plant::amasc::{PulleyFit, PulleyGeometry, RUNNING_FIBERGLASS_RATE_N_PER_M};
use tendon_msgs::{
    msg::{AmascImpedance, HopCommand as HopCommandMsg, HopperCommand, HopperState, StiffnessCommand},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Due, Inbox, Stamped, TickGrid, Upstream},
    qos, NodeParams, Runtime,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
enum Knee {
    /// The AMASC knee: also publish `knee/impedance` for `amasc_setpoint_node`.
    Amasc,
    /// An ideal spring: `k` and `s` in the hop command only.
    Ideal,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
enum StiffnessSource {
    /// The controller's own schedule (`controller.schedule`).
    Internal,
    /// `leg_stiffness` from the stiffness scheduler, chained lockstep.
    Upstream,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RaibertNodeParams {
    /// Control rate, Hz (1 kHz).
    #[schemars(range(max = tendon_runtime::lockstep::MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0, "readOnly" = true))]
    rate_hz: f64,
    /// Lockstep (reliable QoS, answer every t_k) or real time. The QoS is fixed at start.
    #[schemars(extend("readOnly" = true))]
    lockstep: bool,
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    startup_timeout_s: f64,
    /// Upstream: wait this long (wall) for the t_k leg stiffness, then hold the last, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    upstream_timeout_s: f64,
    /// `amasc` (publish `knee/impedance`) | `ideal`.
    #[schemars(extend("readOnly" = true))]
    knee: Knee,
    /// Where the leg stiffness comes from.
    #[schemars(extend("readOnly" = true))]
    stiffness_source: StiffnessSource,
    /// Desired apex height, speed, pitch (also on `hop_command`).
    command: HopCommand,
    /// The Raibert law (gains, limits, energy, schedule).
    controller: RaibertParams,
    /// `a1` of the AMASC plates for the stiffness → pretension inversion, N/m (§4.3 running: 30 000).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    fiberglass_rate_n_per_m: f64,
    /// Pretension range of the inversion, m.
    #[schemars(extend("x-constraints" = "0 <= min < max"))]
    pretension_range_m: [f64; 2],
}

impl Default for RaibertNodeParams {
    fn default() -> Self {
        RaibertNodeParams {
            rate_hz: 1000.0,
            lockstep: true,
            startup_timeout_s: 30.0,
            upstream_timeout_s: 1.0,
            knee: Knee::Amasc,
            stiffness_source: StiffnessSource::Internal,
            command: HopCommand::default(),
            controller: RaibertParams::default(),
            fiberglass_rate_n_per_m: RUNNING_FIBERGLASS_RATE_N_PER_M,
            pretension_range_m: [0.04, 0.12],
        }
    }
}

fn check_command(c: &HopCommand, p: &RaibertParams) -> Result<(), String> {
    if !(c.apex_height_m.is_finite() && c.forward_speed_m_per_s.is_finite() && c.body_pitch_rad.is_finite()) {
        return Err(format!("command must be finite: {c:?}"));
    }
    if c.apex_height_m <= p.leg_rest_length_m {
        return Err(format!("apex_height_m {} must exceed the leg length {} m", c.apex_height_m, p.leg_rest_length_m));
    }
    Ok(())
}

impl NodeParams for RaibertNodeParams {
    fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        if !(self.upstream_timeout_s.is_finite() && self.upstream_timeout_s > 0.0) {
            return Err(format!("upstream_timeout_s must be finite and > 0, got {}", self.upstream_timeout_s));
        }
        self.controller.validate().map_err(|e| format!("controller: {e}"))?;
        check_command(&self.command, &self.controller)?;
        if !(self.fiberglass_rate_n_per_m.is_finite() && self.fiberglass_rate_n_per_m > 0.0) {
            return Err(format!("fiberglass_rate_n_per_m must be finite and > 0, got {}", self.fiberglass_rate_n_per_m));
        }
        let [lo, hi] = self.pretension_range_m;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi) {
            return Err(format!("pretension_range_m must be 0 <= lo < hi, got {:?}", self.pretension_range_m));
        }
        Ok(())
    }
}

fn measurement(s: &HopperState) -> HopMeasurement {
    HopMeasurement {
        body_height_m: s.body_z_m,
        body_velocity_m_per_s: [s.body_vx_m_per_s, s.body_vz_m_per_s],
        body_pitch_rad: s.body_pitch_rad,
        body_pitch_rate_rad_per_s: s.body_pitch_rate_rad_per_s,
        com_height_m: s.com_z_m,
        com_velocity_m_per_s: [s.com_vx_m_per_s, s.com_vz_m_per_s],
        leg_angle_rad: s.leg_angle_rad,
        leg_angle_rate_rad_per_s: s.leg_angle_rate_rad_per_s,
        leg_length_m: s.leg_length_m,
        leg_extension_m: s.leg_extension_m,
        leg_extension_rate_m_per_s: s.leg_extension_rate_m_per_s,
        knee_setpoint_m: s.knee_setpoint_m,
        knee_stiffness_n_per_m: s.knee_stiffness_n_per_m,
        in_contact: s.in_contact,
        foot_normal_force_n: s.foot_normal_force_n,
        foot_penetration_m: s.foot_penetration_m,
        foot_penetration_rate_m_per_s: s.foot_penetration_rate_m_per_s,
    }
}

/// The knee spring's measured force, tangent stiffness and energy (the plant's spring model: exact
/// energy for the nonlinear AMASC pulley spring).
fn knee_spring(s: &HopperState) -> KneeSpringMeasurement {
    KneeSpringMeasurement {
        force_n: s.knee_spring_force_n,
        tangent_stiffness_n_per_m: s.knee_tangent_stiffness_n_per_m,
        energy_j: s.knee_spring_energy_j,
        valid: s.knee_tangent_stiffness_n_per_m > 0.0,
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Flight => "flight",
        Phase::Compression => "compression",
        Phase::Thrust => "thrust",
    }
}

fn main() {
    tendon_runtime::run_main("raibert_node", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<RaibertNodeParams>::from_env("raibert")?;
    let mut p = rt.params().get();
    let mut seen_version = rt.params().version();
    let upstream = p.stiffness_source == StiffnessSource::Upstream;
    let amasc = p.knee == Knee::Amasc;
    let q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<HopperState>("state", q.clone())?;
    let hop_sub = rt.subscription::<HopCommandMsg>("hop_command", qos::command())?;
    let k_sub = rt.subscription::<StiffnessCommand>("leg_stiffness", if p.lockstep { qos::lockstep() } else { qos::command() })?;
    let cmd_pub = rt.publisher::<HopperCommand>("command", out_q.clone())?;
    let imp_pub = if amasc { Some(rt.publisher::<AmascImpedance>("knee/impedance", out_q)?) } else { None };
    let fit = PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, p.fiberglass_rate_n_per_m] };
    rt.info(&format!(
        "Raibert hop control at {} Hz, knee {:?}, leg stiffness {:?}, apex {} m, speed {} m/s; {} -> {}{}",
        p.rate_hz,
        p.knee,
        p.stiffness_source,
        p.command.apex_height_m,
        p.command.forward_speed_m_per_s,
        state_sub.topic(),
        cmd_pub.topic(),
        imp_pub.as_ref().map(|i| format!(" + {}", i.topic())).unwrap_or_default()
    ));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| {
            state_sub.publisher_count(rt) >= 1
                && cmd_pub.subscription_count(rt) >= 1
                && imp_pub.as_ref().is_none_or(|i| i.subscription_count(rt) >= 1)
                && (!upstream || k_sub.publisher_count(rt) >= 1)
        },
        || format!("no plant on {} / {} (or no set-point law / scheduler)", state_sub.topic(), cmd_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let mut ctl = RaibertController::new();
    let mut cmd = p.command;
    let mut pending = Due::<HopCommand>::default();
    let mut inbox = Inbox::<StiffnessCommand>::default();
    let mut k_upstream: Option<f64> = None;
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let mut pretension_m = p.pretension_range_m[0].max(0.08).min(p.pretension_range_m[1]);
    let (mut answered, mut refused, mut upstream_missing) = (0u64, 0u64, 0u64);
    let mut last_phase = Phase::Flight;
    let mut last_out = None;
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        if rt.params().version() != seen_version {
            seen_version = rt.params().version();
            let np = rt.params().get();
            if np.command != p.command {
                rt.info(&format!("command from parameters: {:?}", np.command));
                cmd = np.command;
            }
            p = np;
            grid.lockstep = p.lockstep;
        }
        while let Some(h) = hop_sub.take() {
            let c = HopCommand {
                apex_height_m: h.apex_height_m,
                forward_speed_m_per_s: h.forward_speed_m_per_s,
                body_pitch_rad: cmd.body_pitch_rad,
            };
            match check_command(&c, &p.controller) {
                Ok(()) => pending.push(h.stamp_ns(), c),
                Err(why) => rt.warn(&format!("hop_command refused: {why}")),
            }
        }
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            let Some(dt_s) = grid.accept(t_ns) else { continue };
            // Commands due by this tick (stamp ≤ t_k; a zero stamp = "now"), in arrival order: a
            // command sent ahead of its stamp lands on the same tick in every run.
            for (due_ns, c) in pending.take_due(t_ns) {
                rt.info(&format!(
                    "t = {:.3} s: hop_command (stamped {:.3} s) applied: speed {} m/s, apex {} m",
                    t_ns as f64 / 1e9,
                    due_ns as f64 / 1e9,
                    c.forward_speed_m_per_s,
                    c.apex_height_m
                ));
                cmd = c;
            }
            if upstream {
                match rt.wait_for_stamped(&k_sub, &mut inbox, t_ns, Duration::from_secs_f64(p.upstream_timeout_s)) {
                    Upstream::Shutdown => break,
                    Upstream::Got(k) if k.stiffness_n_per_m.is_finite() && k.stiffness_n_per_m > 0.0 => {
                        k_upstream = Some(k.stiffness_n_per_m)
                    }
                    Upstream::Got(k) => rt.warn(&format!("leg_stiffness {} N/m refused; holding the last", k.stiffness_n_per_m)),
                    Upstream::Missing => {
                        upstream_missing += 1;
                        if upstream_missing.is_power_of_two() {
                            rt.warn(&format!(
                                "no leg_stiffness stamped t = {:.6} s; holding the last (count {upstream_missing})",
                                t_ns as f64 / 1e9
                            ));
                        }
                    }
                }
            }
            let m = measurement(&s);
            let header = Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() };
            let mut params = p.controller;
            if upstream {
                // The scheduler decides K_leg; the controller's own schedule must not change it.
                params.schedule.enabled = false;
            }
            let out = match ctl.step_with_knee(&m, &knee_spring(&s), &cmd, &params, dt_s) {
                Ok(mut o) => {
                    if let (Some(k), Phase::Flight) = (k_upstream, o.phase) {
                        // Flight only: the stance keeps the stiffness latched at touchdown.
                        let mut st = ctl.snapshot();
                        st.stiffness_n_per_m = k;
                        ctl.restore(st);
                        o.knee_stiffness_n_per_m = k;
                    }
                    if o.phase != last_phase {
                        if o.phase == Phase::Flight && last_phase == Phase::Thrust {
                            let st = ctl.snapshot();
                            if st.hops <= 3 || st.hops.is_power_of_two() {
                                rt.info(&format!(
                                    "t = {:.3} s: lift-off {} (stance {:.3} s, last apex {:.3} m, K {:.0} N/m, ground est {:?})",
                                    t_ns as f64 / 1e9,
                                    st.hops,
                                    st.stance_duration_s,
                                    st.last_apex_height_m,
                                    o.knee_stiffness_n_per_m,
                                    ctl.ground_stiffness_estimate_n_per_m()
                                ));
                            }
                        }
                        last_phase = o.phase;
                    }
                    last_out = Some(o);
                    o
                }
                Err(e) => {
                    refused += 1;
                    if refused.is_power_of_two() {
                        rt.warn(&format!(
                            "control step at t = {:.6} s refused ({e}); holding the last output (count {refused})",
                            t_ns as f64 / 1e9
                        ));
                    }
                    last_out.unwrap_or_default()
                }
            };
            let st = ctl.snapshot();
            let c = HopperCommand {
                header: header.clone(),
                hip_torque_n_m: out.hip_torque_n_m,
                ideal_stiffness_n_per_m: out.knee_stiffness_n_per_m.max(0.0),
                ideal_setpoint_m: out.knee_setpoint_m,
                phase: phase_name(out.phase).into(),
                knee_stiffness_n_per_m: out.knee_stiffness_n_per_m,
                knee_setpoint_m: out.knee_setpoint_m,
                leg_angle_target_rad: out.leg_angle_target_rad,
                energy_request_j: out.energy_request_j,
                commanded_speed_m_per_s: cmd.forward_speed_m_per_s,
                commanded_apex_height_m: cmd.apex_height_m,
                hops: st.hops,
            };
            if let Err(e) = cmd_pub.publish(c) {
                rt.warn(&format!("command for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
            }
            if let Some(ip) = &imp_pub {
                // Stiffness → pretension (eq. 11 pulley fit); K* changes in flight only, so x3* does too.
                if let Ok(x3) = fit.pretension_for_stiffness(out.knee_stiffness_n_per_m, p.pretension_range_m) {
                    pretension_m = x3;
                }
                let imp = AmascImpedance {
                    header,
                    joint: "knee".into(),
                    stiffness_n_per_m: out.knee_stiffness_n_per_m,
                    damping_n_s_per_m: out.knee_damping_n_s_per_m,
                    setpoint_m: out.knee_setpoint_m,
                    setpoint_velocity_m_per_s: 0.0,
                    pretension_target_m: pretension_m,
                    pretension_goal_m: pretension_m,
                    requested_stiffness_n_per_m: out.knee_stiffness_n_per_m,
                    scheduled_stiffness_n_per_m: fit.k_eff_n_per_m(pretension_m),
                    achieved_stiffness_n_per_m: s.knee_stiffness_n_per_m,
                    settled: (s.pretension_m - pretension_m).abs() < 1e-4,
                    clamped: false,
                    schedule_status: "in_range".into(),
                    profile: "raibert".into(),
                };
                if let Err(e) = ip.publish(imp) {
                    rt.warn(&format!("impedance for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
                }
            }
            answered += 1;
        }
    }
    let st = ctl.snapshot();
    rt.summary(&serde_json::json!({
        "answered": answered,
        "refused_steps": refused,
        "upstream_missing": upstream_missing,
        "hops": st.hops,
        "last_apex_height_m": st.last_apex_height_m,
        "last_stance_duration_s": st.stance_duration_s,
        "loss_estimate_j": st.loss_estimate_j,
        "leg_stiffness_n_per_m": st.stiffness_n_per_m,
        "ground_stiffness_estimate_n_per_m": ctl.ground_stiffness_estimate_n_per_m(),
    }));
    Ok(())
}
