//! SEA impedance control node: wires `state` → [`sea_control::modes::SeaController`] → `command`.
//!
//! Answers each state whose stamp is on its tick grid (`rate_hz`) with a command stamped the same t_k —
//! the lockstep contract; in real time the same rule runs on wall-clock stamps.
//!
//! Modes (`mode` parameter, or an `impedance_command` message at runtime): `force` (F_ref from the
//! `reference` profile, a `force_command`, or the `excitation`), `stiffness` (robot in charge: render
//! `impedance.stiffness_n_per_m`, `impedance.damping_n_s_per_m` about `impedance.rest_position_m`),
//! `zero_force` (patient in charge) and `open_loop` (u = the excitation in V, or 0). An unknown mode
//! name, a NaN/inf value or an out-of-range one is refused or clamped, with the reason logged.

use std::time::Duration;

use sea_control::{
    force_reference_n,
    impedance::ImpedanceOptions,
    modes::{resolve, ActiveMode, Excitation, ExcitationParams, ExcitationTarget, ModeLimits, ModeRequest, SeaController, SeaReading},
    ForceLoopParams, ReferenceProfile,
};
use serde::{Deserialize, Serialize};
use tendon_msgs::{
    msg::{ForceCommand, ImpedanceCommand, SeaCommand, SeaState},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Due, Inbox, Stamped, TickGrid, Upstream},
    qos, NodeParams, Runtime,
};

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct SeaNodeParams {
    /// Control rate, Hz (1 kHz default, seed 003 ran its loop at 1 kHz... its DAQ at 5 kHz).
    #[schemars(range(max = tendon_runtime::lockstep::MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0, "readOnly" = true))]
    rate_hz: f64,
    /// Joint name, stamped into every command (frame_id).
    joint: String,
    /// `realtime` state QoS is best-effort; `lockstep` is reliable (must match the plant).
    #[schemars(extend("readOnly" = true))]
    lockstep: bool,
    /// |F_ref| above this is clamped with a warning, N: 30 N m peak torque (seed 003 §3) on the 0.047 m disk.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    max_force_n: f64,
    /// Wait this long (wall) for the plant before giving up, s.
    #[schemars(extend("exclusiveMinimum" = 0.0, "readOnly" = true))]
    startup_timeout_s: f64,
    /// `force` | `stiffness` | `zero_force` | `open_loop` (see the module doc). A set to another name is refused.
    #[schemars(extend("enum" = ["force", "stiffness", "zero_force", "open_loop"]))]
    mode: String,
    /// The stiffness mode's rendered impedance and the ranges commands are clamped to.
    impedance: ImpedanceParams,
    /// The §4.3.2 spring-length PID: gains and limits (sea_control::ForceLoopParams).
    force_loop: ForceLoopParams,
    /// F_ref(t) in force mode, N (sea_control::ReferenceProfile: constant, step, sine or a sequence of them).
    reference: ReferenceProfile,
    /// Identification signal: F_ref in force mode (`target: force_reference`) or u in open_loop
    /// (`target: motor_command`); `kind: none` = off.
    excitation: ExcitationParams,
    /// Where F_ref comes from: `profile` (the `reference` parameter; a `force_command` overrides it) or
    /// `upstream` (a chained lockstep node: wait for the `force_command` stamped with the state's t_k).
    #[schemars(extend("readOnly" = true))]
    reference_source: ReferenceSource,
    /// In `upstream` mode: give up waiting for the t_k reference after this long (wall), hold the last, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    upstream_timeout_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct ImpedanceParams {
    /// K_d, N/m, in [0, max_stiffness_n_per_m].
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= max_stiffness_n_per_m"))]
    stiffness_n_per_m: f64,
    /// B_d, N s/m, in [0, max_damping_n_s_per_m].
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= max_damping_n_s_per_m"))]
    damping_n_s_per_m: f64,
    /// x3_0, m.
    rest_position_m: f64,
    /// Topic commands above this are clamped, N/m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = ">= stiffness_n_per_m"))]
    max_stiffness_n_per_m: f64,
    /// Topic commands above this are clamped, N s/m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = ">= damping_n_s_per_m"))]
    max_damping_n_s_per_m: f64,
    /// In stiffness/zero_force, feed the D term x1' − x3' (see `sea_control::impedance`).
    d_term_on_spring_rate: bool,
}

impl Default for ImpedanceParams {
    fn default() -> Self {
        let l = ModeLimits::default();
        ImpedanceParams {
            stiffness_n_per_m: 10e3,
            damping_n_s_per_m: 50.0,
            rest_position_m: 0.0,
            max_stiffness_n_per_m: l.max_stiffness_n_per_m,
            max_damping_n_s_per_m: l.max_damping_n_s_per_m,
            d_term_on_spring_rate: ImpedanceOptions::default().d_term_on_spring_rate,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
enum ReferenceSource {
    /// The `reference` parameter; a `force_command` overrides it.
    Profile,
    /// A chained lockstep node: wait for the `force_command` stamped with the state's t_k.
    Upstream,
}

impl Default for SeaNodeParams {
    fn default() -> Self {
        SeaNodeParams {
            rate_hz: 1000.0,
            joint: "knee".into(),
            lockstep: true,
            max_force_n: 638.0,
            startup_timeout_s: 30.0,
            mode: "force".into(),
            impedance: ImpedanceParams::default(),
            force_loop: sea_control::default_gains_medium_spring(),
            reference: ReferenceProfile::default_run(),
            excitation: ExcitationParams::default(),
            reference_source: ReferenceSource::Profile,
            upstream_timeout_s: 1.0,
        }
    }
}

impl SeaNodeParams {
    fn limits(&self) -> ModeLimits {
        ModeLimits {
            max_stiffness_n_per_m: self.impedance.max_stiffness_n_per_m,
            max_damping_n_s_per_m: self.impedance.max_damping_n_s_per_m,
            max_force_n: self.max_force_n,
        }
    }

    /// The mode the parameters ask for; as a parameter, out-of-range values are refused (not clamped).
    fn param_mode(&self) -> Result<ActiveMode, String> {
        let req = ModeRequest {
            mode: &self.mode,
            stiffness_n_per_m: self.impedance.stiffness_n_per_m,
            damping_n_s_per_m: self.impedance.damping_n_s_per_m,
            rest_position_m: self.impedance.rest_position_m,
        };
        let (m, clamps) = resolve(&req, &self.limits()).map_err(|e| e.to_string())?;
        if let Some(c) = clamps.first() {
            let max =
                if c.field == "stiffness_n_per_m" { self.impedance.max_stiffness_n_per_m } else { self.impedance.max_damping_n_s_per_m };
            return Err(format!("impedance.{} = {} outside [0, {max}]", c.field, c.requested));
        }
        Ok(m)
    }
}

impl NodeParams for SeaNodeParams {
    fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        if !(self.max_force_n.is_finite() && self.max_force_n > 0.0) {
            return Err(format!("max_force_n must be finite and > 0, got {}", self.max_force_n));
        }
        if !(self.upstream_timeout_s.is_finite() && self.upstream_timeout_s > 0.0) {
            return Err(format!("upstream_timeout_s must be finite and > 0, got {}", self.upstream_timeout_s));
        }
        self.param_mode()?;
        self.excitation.build()?;
        self.force_loop.validate().map_err(|e| e.to_string())
    }
}

fn main() {
    tendon_runtime::run_main("sea_impedance_node", run);
}

fn stamp_of(h: &Header) -> i64 {
    i64::from(h.stamp.sec) * 1_000_000_000 + i64::from(h.stamp.nanosec)
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<SeaNodeParams>::from_env("sea_controller")?;
    let mut p = rt.params().get();
    let mut seen_version = rt.params().version();
    let q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let cmd_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<SeaState>("state", q)?;
    let upstream = p.reference_source == ReferenceSource::Upstream;
    let force_q = if upstream { qos::lockstep() } else { qos::command() };
    let force_sub = rt.subscription::<ForceCommand>("force_command", force_q)?;
    let mode_sub = rt.subscription::<ImpedanceCommand>("impedance_command", qos::command())?;
    let mut force_inbox = Inbox::<ForceCommand>::default();
    let cmd_pub = rt.publisher::<SeaCommand>("command", cmd_q)?;
    let mut excitation: Option<Excitation> = p.excitation.build().map_err(anyhow::Error::msg)?;
    let mut ctrl = SeaController::new(p.param_mode().map_err(anyhow::Error::msg)?);
    rt.info(&format!(
        "SEA controller at {} Hz on {} -> {}, mode {}: kp {:.4e} V/m, ki {:.4e} V/(m s), kd {:.4e} V s/m",
        p.rate_hz,
        state_sub.topic(),
        cmd_pub.topic(),
        ctrl.mode.name(),
        p.force_loop.kp_v_per_m,
        p.force_loop.ki_v_per_m_s,
        p.force_loop.kd_v_s_per_m
    ));

    // Ready for lockstep once we see the plant's state writer and the plant reads our commands.
    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && cmd_pub.subscription_count(rt) >= 1 && (!upstream || force_sub.publisher_count(rt) >= 1),
        || format!("no plant on {} / {}", state_sub.topic(), cmd_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let mut override_n: Option<f64> = None;
    let mut pending_modes = Due::<ActiveMode>::default();
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let mut answered: u64 = 0;
    let (mut switches, mut refused_modes, mut clamped_forces) = (0u64, 0u64, 0u64);
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        if rt.params().version() != seen_version {
            seen_version = rt.params().version();
            let old_mode = (p.mode.clone(), p.impedance.stiffness_n_per_m, p.impedance.damping_n_s_per_m, p.impedance.rest_position_m);
            p = rt.params().get();
            match p.excitation.build() {
                Ok(e) => excitation = e,
                Err(e) => rt.warn(&format!("excitation not changed: {e}")),
            }
            let new_mode = (p.mode.clone(), p.impedance.stiffness_n_per_m, p.impedance.damping_n_s_per_m, p.impedance.rest_position_m);
            if new_mode != old_mode {
                // Validated by the parameter server already; a refused set never reaches here.
                if let Ok(m) = p.param_mode() {
                    pending_modes.push(0, m);
                }
            }
            rt.info(&format!(
                "parameters updated: mode {}, kp {:.4e}, ki {:.4e}, kd {:.4e}",
                p.mode, p.force_loop.kp_v_per_m, p.force_loop.ki_v_per_m_s, p.force_loop.kd_v_s_per_m
            ));
        }
        while let Some(mc) = mode_sub.take() {
            let req = ModeRequest {
                mode: &mc.mode,
                stiffness_n_per_m: mc.stiffness_n_per_m,
                damping_n_s_per_m: mc.damping_n_s_per_m,
                rest_position_m: mc.rest_position_m,
            };
            match resolve(&req, &p.limits()) {
                Ok((m, clamps)) => {
                    for c in clamps {
                        rt.warn(&format!("impedance command {} = {} outside its range: clamped to {}", c.field, c.requested, c.applied));
                    }
                    pending_modes.push(stamp_of(&mc.header), m);
                }
                Err(e) => {
                    refused_modes += 1;
                    rt.warn(&format!("refused impedance command (mode {:?}): {e}; keeping mode {}", mc.mode, ctrl.mode.name()));
                }
            }
        }
        while let Some(fc) = if upstream { None } else { force_sub.take() } {
            if !fc.force_n.is_finite() {
                rt.warn(&format!("ignored force command {} N for joint '{}': not finite", fc.force_n, fc.joint));
                continue;
            }
            let clamped = fc.force_n.clamp(-p.max_force_n, p.max_force_n);
            if clamped != fc.force_n {
                rt.warn(&format!("force command {} N outside ±{} N: clamped to {clamped} N", fc.force_n, p.max_force_n));
            }
            override_n = Some(clamped);
        }
        // `rate_hz` may have been set since the last spin.
        grid.period_ns = period_ns(p.rate_hz).unwrap_or(1_000_000);
        grid.lockstep = p.lockstep;
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            // On the tick grid counted from the first state (t = 0 in lockstep).
            let Some(dt_s) = grid.accept(t_ns) else { continue };
            // Mode commands due at this tick, in arrival order.
            for (_, m) in pending_modes.take_due(t_ns) {
                if m != ctrl.mode {
                    rt.info(&format!("mode {} -> {} at t = {:.6} s", ctrl.mode.name(), m.name(), t_ns as f64 / 1e9));
                    switches += 1;
                }
                ctrl.mode = m;
            }
            let t_rel_s = grid.elapsed_s(t_ns);
            let exc = |target: ExcitationTarget| excitation.as_ref().filter(|e| e.target == target).map(|e| e.at(t_rel_s));
            let reference = match ctrl.mode {
                ActiveMode::OpenLoop => exc(ExcitationTarget::MotorCommand).unwrap_or(0.0),
                ActiveMode::Impedance(_) => 0.0,
                ActiveMode::Force if upstream => {
                    // Chained lockstep: answer t_k only with the upstream's reference for t_k.
                    match rt.wait_for_stamped(&force_sub, &mut force_inbox, t_ns, Duration::from_secs_f64(p.upstream_timeout_s)) {
                        Upstream::Got(fc) if fc.force_n.is_finite() => fc.force_n.clamp(-p.max_force_n, p.max_force_n),
                        Upstream::Shutdown => break,
                        Upstream::Got(_) | Upstream::Missing => {
                            let held = force_inbox.last.as_ref().map_or(0.0, |f| f.force_n);
                            rt.warn(&format!("no usable upstream force reference for t = {:.6} s; holding {held} N", t_ns as f64 / 1e9));
                            if held.is_finite() {
                                held
                            } else {
                                0.0
                            }
                        }
                    }
                }
                ActiveMode::Force => {
                    exc(ExcitationTarget::ForceReference).or(override_n).unwrap_or_else(|| force_reference_n(&p.reference, t_rel_s))
                }
            };
            let reading = SeaReading {
                spring_deflection_m: s.spring_deflection_m,
                motor_velocity_m_per_s: s.motor_velocity_m_per_s,
                output_position_m: s.output_position_m,
                output_velocity_m_per_s: s.output_velocity_m_per_s,
            };
            let opts = ImpedanceOptions { d_term_on_spring_rate: p.impedance.d_term_on_spring_rate };
            let (u, f_ref, l_ref) = match ctrl.step(&reading, reference, &p.force_loop, &opts, p.max_force_n, dt_s) {
                Ok(o) => {
                    if o.force_clamped {
                        clamped_forces += 1;
                        if clamped_forces == 1 || clamped_forces.is_power_of_two() {
                            rt.warn(&format!(
                                "force reference clamped to ±{} N at t = {:.6} s ({clamped_forces} ticks so far)",
                                p.max_force_n,
                                t_ns as f64 / 1e9
                            ));
                        }
                    }
                    (o.motor_command_v, o.force_reference_n, o.spring_length_reference_m)
                }
                Err(e) => {
                    // Still answer the tick (the plant is waiting), with the safe command.
                    rt.warn(&format!("control step at t = {:.6} s refused ({e}); sending 0 V", t_ns as f64 / 1e9));
                    let f = if reference.is_finite() && ctrl.mode == ActiveMode::Force { reference } else { 0.0 };
                    (0.0, f, f / p.force_loop.spring_stiffness_n_per_m)
                }
            };
            // A reader that cannot keep up makes a reliable publish fail: warn and go on (the plant's
            // timeout path covers the missing answer).
            if let Err(e) = cmd_pub.publish(SeaCommand {
                header: Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() },
                joint: p.joint.clone(),
                motor_command_v: u,
                force_reference_n: f_ref,
                spring_length_reference_m: l_ref,
            }) {
                rt.warn(&format!("command for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({
        "commands_sent": answered,
        "mode": ctrl.mode.name(),
        "mode_switches": switches,
        "refused_mode_commands": refused_modes,
        "clamped_force_ticks": clamped_forces,
    }));
    Ok(())
}
