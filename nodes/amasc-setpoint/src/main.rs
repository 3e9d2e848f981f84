//! AMASC set-point control node (seed 001 eqs. 6–9): `state` (`AmascState`) + `impedance`
//! (`AmascImpedance` from the stiffness scheduler) → [`amasc_control::SetpointController`] →
//! `command` (`AmascCommand`: τ1, pretension target) and `status` (`AmascStatus`: tuned / adjusting /
//! emulating, K* applied vs K_eff, x1*, corrections).
//!
//! `impedance_source`: `upstream` (chained lockstep: wait for the scheduler's impedance stamped t_k,
//! hold the last one after `upstream_timeout_s`) or `fixed` (the `fixed.*` parameters; no scheduler).
//! Every command field is sanitised by the law (NaN/inf → last accepted value, K* clamped to
//! `[min_stiffness, max_stiffness_ratio K_eff]`, negative damping → 0, pretension clamped to the range);
//! each correction is logged (first time and then at powers of two) and listed in `status.corrections`.

use std::time::Duration;

use amasc_control::{
    calibration::{self, Calibration},
    AmascMeasurement, Corrections, ImpedanceCommand, SetpointController, SetpointParams, SetpointStatus,
};
use anyhow::Context as _;
use serde::{Deserialize, Serialize};
use tendon_msgs::{
    msg::{AmascCommand, AmascImpedance, AmascState, AmascStatus},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Inbox, Stamped, TickGrid, Upstream},
    qos, NodeParams, Runtime,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
enum ImpedanceSource {
    /// The stiffness scheduler's `impedance`, chained lockstep (stamped t_k).
    Upstream,
    /// The `fixed.*` parameters; no scheduler.
    Fixed,
}

/// Impedance used with `impedance_source: fixed`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct FixedImpedance {
    /// `K*`, N/m (0 = `K_eff` at the measured x3: tuned).
    #[schemars(range(min = 0.0))]
    stiffness_n_per_m: f64,
    /// `b*`, N s/m (38 = Table 3's b2: no damping added).
    #[schemars(range(min = 0.0))]
    damping_n_s_per_m: f64,
    /// `x2*`, m.
    setpoint_m: f64,
    /// `x3*`, m.
    pretension_target_m: f64,
    /// `stiffness_n_per_m` is a multiple of `K_eff(x3)` (unitless): the Fig. 14 mistuned cases hold
    /// the pretension and ask 2 or 0.5 times what the springs give.
    stiffness_relative: bool,
}

impl Default for FixedImpedance {
    fn default() -> Self {
        FixedImpedance {
            stiffness_n_per_m: 0.0,
            damping_n_s_per_m: 38.0,
            setpoint_m: 0.0,
            pretension_target_m: 0.08,
            stiffness_relative: false,
        }
    }
}

/// The node reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
struct SetpointNodeParams {
    /// Control rate, Hz (1 kHz default).
    #[schemars(range(max = tendon_runtime::lockstep::MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0))]
    rate_hz: f64,
    /// Joint name, stamped into every command and status (frame_id).
    joint: String,
    /// Lockstep (reliable QoS, wait for the impedance stamped t_k) or real time. The QoS is fixed at start.
    lockstep: bool,
    /// Wait this long (wall) for the plant, the scheduler and the readers before giving up, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    startup_timeout_s: f64,
    /// Upstream: give up waiting for the t_k impedance after this long (wall), hold the last, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    upstream_timeout_s: f64,
    /// Where K*, b*, x2*, x3* come from.
    impedance_source: ImpedanceSource,
    /// The impedance with impedance_source fixed.
    fixed: FixedImpedance,
    /// Which fits to use (`small_deflection` default; `bench_fit`; `params` = `law.*` as given).
    calibration: Calibration,
    /// `a1` of the plant's fiberglass plates for the calibration, N/m.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    fiberglass_rate_n_per_m: f64,
    /// The set-point law (gains, limits, fits, `k_eff_model`).
    law: SetpointParams,
}

impl Default for SetpointNodeParams {
    fn default() -> Self {
        SetpointNodeParams {
            rate_hz: 1000.0,
            joint: "knee".into(),
            lockstep: true,
            startup_timeout_s: 30.0,
            upstream_timeout_s: 1.0,
            impedance_source: ImpedanceSource::Upstream,
            fixed: FixedImpedance::default(),
            calibration: Calibration::SmallDeflection,
            fiberglass_rate_n_per_m: sim_plant::amasc::BENCH_FIBERGLASS_RATE_N_PER_M,
            law: SetpointParams::default(),
        }
    }
}

impl SetpointNodeParams {
    fn law(&self) -> Result<SetpointParams, String> {
        let mut s = self.law.clone();
        if let Some((three, plate)) =
            calibration::fits(self.calibration, self.fiberglass_rate_n_per_m, s.pretension_range_m).map_err(|e| e.to_string())?
        {
            s.k_eff_fit = three;
            s.spring_fit = plate;
        }
        Ok(s)
    }
}

impl NodeParams for SetpointNodeParams {
    fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        if !(self.upstream_timeout_s.is_finite() && self.upstream_timeout_s > 0.0) {
            return Err(format!("upstream_timeout_s must be finite and > 0, got {}", self.upstream_timeout_s));
        }
        if !(self.fiberglass_rate_n_per_m.is_finite() && self.fiberglass_rate_n_per_m > 0.0) {
            return Err(format!("fiberglass_rate_n_per_m must be finite and > 0, got {}", self.fiberglass_rate_n_per_m));
        }
        let f = &self.fixed;
        if ![f.stiffness_n_per_m, f.damping_n_s_per_m, f.setpoint_m, f.pretension_target_m].iter().all(|v| v.is_finite())
            || f.stiffness_n_per_m < 0.0
            || f.damping_n_s_per_m < 0.0
        {
            return Err(format!("fixed impedance must be finite with stiffness, damping >= 0: {f:?}"));
        }
        self.law()?.validate().map_err(|e| e.to_string())
    }
}

fn corrections_text(c: &Corrections) -> String {
    let mut parts = Vec::new();
    for (name, v) in [
        ("stiffness_n_per_m", c.stiffness),
        ("damping_n_s_per_m", c.damping),
        ("setpoint_m", c.setpoint),
        ("setpoint_velocity_m_per_s", c.setpoint_velocity),
        ("pretension_target_m", c.pretension_target),
    ] {
        if let Some(v) = v {
            parts.push(format!("{name} {} -> {} ({:?})", v.requested, v.applied, v.reason));
        }
    }
    parts.join("; ")
}

fn main() {
    tendon_runtime::run_main("amasc_setpoint_node", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<SetpointNodeParams>::from_env("setpoint_controller")?;
    let p = rt.params().get();
    let law = p.law().map_err(anyhow::Error::msg).context("set-point law parameters")?;
    let upstream = p.impedance_source == ImpedanceSource::Upstream;
    let q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<AmascState>("state", q)?;
    let imp_sub = rt.subscription::<AmascImpedance>("impedance", if p.lockstep { qos::lockstep() } else { qos::command() })?;
    let cmd_pub = rt.publisher::<AmascCommand>("command", out_q.clone())?;
    let status_pub = rt.publisher::<AmascStatus>("status", out_q)?;
    let [k_lo, k_hi] = law.stiffness_range_n_per_m();
    rt.info(&format!(
        "AMASC set-point law at {} Hz, impedance {:?}, K_eff model {:?} (calibration {:?}: {:.1} + {:.1} x3 + {:.1} x3^2, range {k_lo:.1}..{k_hi:.1} N/m), \
         K_P {:.3e} N/m, K_D {:.3e} N s/m; {} -> {}",
        p.rate_hz,
        p.impedance_source,
        law.k_eff_model,
        p.calibration,
        law.k_eff_fit.a0_n_per_m,
        law.k_eff_fit.a1_n_per_m2,
        law.k_eff_fit.a2_n_per_m3,
        law.position_gain_n_per_m,
        law.velocity_gain_n_s_per_m,
        state_sub.topic(),
        cmd_pub.topic()
    ));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && cmd_pub.subscription_count(rt) >= 1 && (!upstream || imp_sub.publisher_count(rt) >= 1),
        || format!("no plant on {} / {} (or no scheduler on {})", state_sub.topic(), cmd_pub.topic(), imp_sub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let mut ctrl = SetpointController::new();
    let mut inbox = Inbox::<AmascImpedance>::default();
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let mut last_status = String::new();
    let (mut answered, mut corrected, mut refused, mut emulating_ticks) = (0u64, 0u64, 0u64, 0u64);
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            let Some(dt_s) = grid.accept(t_ns) else { continue };
            let m = AmascMeasurement {
                motor_position_m: s.motor_position_m,
                motor_velocity_m_per_s: s.motor_velocity_m_per_s,
                leg_position_m: s.leg_position_m,
                leg_velocity_m_per_s: s.leg_velocity_m_per_s,
                leg_acceleration_m_per_s2: None,
                pretension_m: s.pretension_m,
                pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
            };
            let cmd = if upstream {
                let imp = match rt.wait_for_stamped(&imp_sub, &mut inbox, t_ns, Duration::from_secs_f64(p.upstream_timeout_s)) {
                    Upstream::Shutdown => break,
                    Upstream::Got(i) => Some(i),
                    Upstream::Missing => {
                        rt.warn(&format!("no impedance stamped t = {:.6} s from {}; holding the last", t_ns as f64 / 1e9, imp_sub.topic()));
                        inbox.last.clone()
                    }
                };
                imp.map(|i| ImpedanceCommand {
                    stiffness_n_per_m: i.stiffness_n_per_m,
                    damping_n_s_per_m: i.damping_n_s_per_m,
                    setpoint_m: i.setpoint_m,
                    setpoint_velocity_m_per_s: i.setpoint_velocity_m_per_s,
                    pretension_target_m: i.pretension_target_m,
                })
            } else {
                let f = &p.fixed;
                let x3 = if s.pretension_m.is_finite() {
                    s.pretension_m.clamp(law.pretension_range_m[0], law.pretension_range_m[1])
                } else {
                    f.pretension_target_m
                };
                Some(ImpedanceCommand {
                    stiffness_n_per_m: if f.stiffness_relative {
                        f.stiffness_n_per_m * law.k_eff_n_per_m(x3)
                    } else if f.stiffness_n_per_m == 0.0 {
                        law.k_eff_n_per_m(x3)
                    } else {
                        f.stiffness_n_per_m
                    },
                    damping_n_s_per_m: f.damping_n_s_per_m,
                    setpoint_m: f.setpoint_m,
                    setpoint_velocity_m_per_s: 0.0,
                    pretension_target_m: f.pretension_target_m,
                })
            };
            // Before any impedance: hold the leg where it is, tuned, pretension where it is.
            let cmd = cmd.unwrap_or(ImpedanceCommand {
                stiffness_n_per_m: f64::NAN,
                damping_n_s_per_m: f64::NAN,
                setpoint_m: f64::NAN,
                setpoint_velocity_m_per_s: 0.0,
                pretension_target_m: f64::NAN,
            });
            let header = Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() };
            let mut status = AmascStatus {
                header: header.clone(),
                joint: p.joint.clone(),
                requested_stiffness_n_per_m: cmd.stiffness_n_per_m,
                ..AmascStatus::default()
            };
            let command = match ctrl.step(&m, &cmd, &law, dt_s) {
                Ok(o) => {
                    let (name, achievable) = match o.status {
                        SetpointStatus::Tuned => ("tuned", o.k_eff_n_per_m),
                        SetpointStatus::Adjusting { k_eff_n_per_m, .. } => ("adjusting", k_eff_n_per_m),
                        SetpointStatus::Emulating { achievable_n_per_m, .. } => ("emulating", achievable_n_per_m),
                    };
                    if name != last_status {
                        let msg = format!(
                            "t = {:.3} s: {name} (K* {:.1} N/m, K_eff {:.1} N/m, springs can give {achievable:.1} N/m)",
                            t_ns as f64 / 1e9,
                            o.applied_stiffness_n_per_m,
                            o.k_eff_n_per_m
                        );
                        if name == "emulating" {
                            rt.warn(&msg)
                        } else {
                            rt.info(&msg)
                        }
                        last_status = name.into();
                    }
                    if name == "emulating" {
                        emulating_ticks += 1;
                    }
                    if !o.corrections.is_empty() {
                        corrected += 1;
                        if corrected == 1 || corrected.is_power_of_two() {
                            rt.warn(&format!(
                                "t = {:.6} s: command sanitised: {} (count {corrected})",
                                t_ns as f64 / 1e9,
                                corrections_text(&o.corrections)
                            ));
                        }
                    }
                    status.emulation_status = name.into();
                    status.emulating = name == "emulating";
                    status.applied_stiffness_n_per_m = o.applied_stiffness_n_per_m;
                    status.achievable_stiffness_n_per_m = achievable;
                    status.k_eff_n_per_m = o.k_eff_n_per_m;
                    status.motor_position_target_m = o.motor_position_target_m;
                    status.motor_velocity_target_m_per_s = o.motor_velocity_target_m_per_s;
                    status.motor_force_n = o.motor_force_n;
                    status.spring_force_estimate_n = o.spring_force_estimate_n;
                    status.saturated = o.saturated;
                    status.corrections = corrections_text(&o.corrections);
                    AmascCommand {
                        header,
                        joint: p.joint.clone(),
                        motor_torque_n_m: o.motor_torque_n_m,
                        pretension_command_m: o.pretension.target_m,
                        pretension_force_n: o.pretension.force_n,
                    }
                }
                Err(e) => {
                    // Still answer the tick (the plant is waiting): no torque, pretension held.
                    refused += 1;
                    if refused == 1 || refused.is_power_of_two() {
                        rt.warn(&format!(
                            "control step at t = {:.6} s refused ({e}); sending 0 N m, holding x3 (count {refused})",
                            t_ns as f64 / 1e9
                        ));
                    }
                    status.emulation_status = "refused".into();
                    status.corrections = e.to_string();
                    let [lo, hi] = law.pretension_range_m;
                    AmascCommand {
                        header,
                        joint: p.joint.clone(),
                        motor_torque_n_m: 0.0,
                        pretension_command_m: if s.pretension_m.is_finite() { s.pretension_m.clamp(lo, hi) } else { lo },
                        pretension_force_n: 0.0,
                    }
                }
            };
            if let Err(e) = cmd_pub.publish(command) {
                rt.warn(&format!("command for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
            }
            if let Err(e) = status_pub.publish(status) {
                rt.warn(&format!("status for t = {:.6} s not published: {e}", t_ns as f64 / 1e9));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({
        "commands_sent": answered,
        "sanitised_commands": corrected,
        "refused_steps": refused,
        "emulating_ticks": emulating_ticks,
    }));
    Ok(())
}
