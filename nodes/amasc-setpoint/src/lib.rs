//! AMASC set-point control (`amasc_setpoint_node`, seed 001 eqs. 6–9): `state` (`AmascState`) +
//! `impedance` (`AmascImpedance` from the stiffness scheduler) → [`amasc_control::SetpointController`]
//! → `command` (`AmascCommand`: τ1, pretension target) and `status` (`AmascStatus`: tuned / adjusting /
//! emulating, K* applied vs K_eff, x1*, corrections).
//!
//! `impedance_source`: `upstream` (chained lockstep: the tick waits for the scheduler's impedance
//! stamped t_k; its policy, `hold_last` by default, applies when it is missing or bad) or `fixed` (the
//! `fixed.*` parameters; no scheduler). Every command field is further sanitised by the law (K* clamped
//! to `[min_stiffness, max_stiffness_ratio K_eff]`, negative damping → 0, pretension clamped to the
//! range); each correction is logged (first time and then at powers of two) and listed in
//! `status.corrections`. Safe output: no torque, pretension held where it is.

use amasc_control::{
    calibration::{self, Calibration},
    AmascMeasurement, Corrections, ImpedanceCommand, SetpointController, SetpointParams, SetpointStatus,
};
use serde::{Deserialize, Serialize};
use tendon_contract::{Backend, Binder, Controller, In, InputSpec, Io, Out, OutputSpec, Policy, RunParams, Tick};
use tendon_msgs::msg::{AmascCommand, AmascImpedance, AmascState, AmascStatus};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ImpedanceSource {
    /// The stiffness scheduler's `impedance`, chained lockstep (stamped t_k).
    Upstream,
    /// The `fixed.*` parameters; no scheduler.
    Fixed,
}

/// Impedance used with `impedance_source: fixed`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FixedImpedance {
    /// `K*`, N/m (0 = `K_eff` at the measured x3: tuned).
    #[schemars(range(min = 0.0))]
    pub stiffness_n_per_m: f64,
    /// `b*`, N s/m (38 = Table 3's b2: no damping added).
    #[schemars(range(min = 0.0))]
    pub damping_n_s_per_m: f64,
    /// `x2*`, m.
    pub setpoint_m: f64,
    /// `x3*`, m.
    pub pretension_target_m: f64,
    /// `stiffness_n_per_m` is a multiple of `K_eff(x3)` (unitless): the Fig. 14 mistuned cases hold
    /// the pretension and ask 2 or 0.5 times what the springs give.
    pub stiffness_relative: bool,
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

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SetpointNodeParams {
    /// Joint name, stamped into every command and status (frame_id).
    pub joint: String,
    /// Where K*, b*, x2*, x3* come from. Its input is declared at start, so it cannot change later.
    #[schemars(extend("readOnly" = true))]
    pub impedance_source: ImpedanceSource,
    /// The impedance with impedance_source fixed.
    pub fixed: FixedImpedance,
    /// Which fits to use (`small_deflection` default; `bench_fit`; `params` = `law.*` as given).
    pub calibration: Calibration,
    /// `a1` of the plant's fiberglass plates for the calibration, N/m.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub fiberglass_rate_n_per_m: f64,
    /// The set-point law (gains, limits, fits, `k_eff_model`).
    pub law: SetpointParams,
}

impl Default for SetpointNodeParams {
    fn default() -> Self {
        SetpointNodeParams {
            joint: "knee".into(),
            impedance_source: ImpedanceSource::Upstream,
            fixed: FixedImpedance::default(),
            calibration: Calibration::SmallDeflection,
            fiberglass_rate_n_per_m: sim_plant::amasc::BENCH_FIBERGLASS_RATE_N_PER_M,
            law: SetpointParams::default(),
        }
    }
}

impl SetpointNodeParams {
    pub fn law(&self) -> Result<SetpointParams, String> {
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

/// Does the law's parameter set (after calibration) validate, and are the node's own values sane?
fn validate_node(p: &SetpointNodeParams) -> Result<(), String> {
    if !(p.fiberglass_rate_n_per_m.is_finite() && p.fiberglass_rate_n_per_m > 0.0) {
        return Err(format!("fiberglass_rate_n_per_m must be finite and > 0, got {}", p.fiberglass_rate_n_per_m));
    }
    let f = &p.fixed;
    if ![f.stiffness_n_per_m, f.damping_n_s_per_m, f.setpoint_m, f.pretension_target_m].iter().all(|v| v.is_finite())
        || f.stiffness_n_per_m < 0.0
        || f.damping_n_s_per_m < 0.0
    {
        return Err(format!("fixed impedance must be finite with stiffness, damping >= 0: {f:?}"));
    }
    p.law()?.validate().map_err(|e| e.to_string())
}

#[derive(Debug)]
pub struct AmascSetpoint {
    p: SetpointNodeParams,
    law: SetpointParams,
    ctrl: SetpointController,
    impedance: Option<In<AmascImpedance>>,
    command: Out<AmascCommand>,
    status: Out<AmascStatus>,
    last_status: String,
    /// The law's refusal of this tick, for the safe output's status.
    refusal: Option<String>,
    answered: u64,
    corrected: u64,
    refused: u64,
    emulating_ticks: u64,
}

impl AmascSetpoint {
    /// The impedance for this tick: the upstream's, the fixed parameters', or (before any) "hold the
    /// leg where it is, tuned, pretension where it is" (NaN fields: the law's hold request).
    fn impedance_for(&self, s: &AmascState, io: &Io<'_>) -> ImpedanceCommand {
        let cmd = match &self.impedance {
            Some(h) => io.upstream(h).map(|i| ImpedanceCommand {
                stiffness_n_per_m: i.stiffness_n_per_m,
                damping_n_s_per_m: i.damping_n_s_per_m,
                setpoint_m: i.setpoint_m,
                setpoint_velocity_m_per_s: i.setpoint_velocity_m_per_s,
                pretension_target_m: i.pretension_target_m,
            }),
            None => {
                let (f, law) = (&self.p.fixed, &self.law);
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
            }
        };
        cmd.unwrap_or(ImpedanceCommand {
            stiffness_n_per_m: f64::NAN,
            damping_n_s_per_m: f64::NAN,
            setpoint_m: f64::NAN,
            setpoint_velocity_m_per_s: 0.0,
            pretension_target_m: f64::NAN,
        })
    }
}

impl Controller for AmascSetpoint {
    const NAME: &'static str = "setpoint_controller";
    type Params = SetpointNodeParams;
    type State = AmascState;

    fn run_defaults() -> RunParams {
        RunParams::at(1000.0).input("impedance", Policy::HoldLast)
    }

    fn validate(p: &SetpointNodeParams, _: &RunParams) -> Result<(), String> {
        validate_node(p)
    }

    fn new<B: Backend>(p: &SetpointNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        let impedance = match p.impedance_source {
            ImpedanceSource::Upstream => Some(b.input(InputSpec::upstream("impedance"))?),
            ImpedanceSource::Fixed => None,
        };
        Ok(AmascSetpoint {
            law: p.law()?,
            p: p.clone(),
            ctrl: SetpointController::new(),
            impedance,
            command: b.output(OutputSpec::answer("command"))?,
            status: b.output(OutputSpec::status("status"))?,
            last_status: String::new(),
            refusal: None,
            answered: 0,
            corrected: 0,
            refused: 0,
            emulating_ticks: 0,
        })
    }

    fn describe(&self) -> String {
        let law = &self.law;
        let [k_lo, k_hi] = law.stiffness_range_n_per_m();
        format!(
            "impedance {:?}, K_eff model {:?} (calibration {:?}: {:.1} + {:.1} x3 + {:.1} x3^2, range {k_lo:.1}..{k_hi:.1} N/m), K_P {:.3e} N/m, K_D {:.3e} N s/m",
            self.p.impedance_source,
            law.k_eff_model,
            self.p.calibration,
            law.k_eff_fit.a0_n_per_m,
            law.k_eff_fit.a1_n_per_m2,
            law.k_eff_fit.a2_n_per_m3,
            law.position_gain_n_per_m,
            law.velocity_gain_n_s_per_m
        )
    }

    fn update(&mut self, tick: &Tick, s: &AmascState, io: &mut Io<'_>) -> Result<(), String> {
        let m = AmascMeasurement {
            motor_position_m: s.motor_position_m,
            motor_velocity_m_per_s: s.motor_velocity_m_per_s,
            leg_position_m: s.leg_position_m,
            leg_velocity_m_per_s: s.leg_velocity_m_per_s,
            leg_acceleration_m_per_s2: None,
            pretension_m: s.pretension_m,
            pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
        };
        let cmd = self.impedance_for(s, io);
        let o = match self.ctrl.step(&m, &cmd, &self.law, tick.dt_s) {
            Ok(o) => o,
            Err(e) => {
                self.refused += 1;
                self.refusal = Some(e.to_string());
                return Err(e.to_string());
            }
        };
        let (name, achievable) = match o.status {
            SetpointStatus::Tuned => ("tuned", o.k_eff_n_per_m),
            SetpointStatus::Adjusting { k_eff_n_per_m, .. } => ("adjusting", k_eff_n_per_m),
            SetpointStatus::Emulating { achievable_n_per_m, .. } => ("emulating", achievable_n_per_m),
        };
        if name != self.last_status {
            let msg = format!(
                "t = {:.3} s: {name} (K* {:.1} N/m, K_eff {:.1} N/m, springs can give {achievable:.1} N/m)",
                tick.t_s(),
                o.applied_stiffness_n_per_m,
                o.k_eff_n_per_m
            );
            if name == "emulating" {
                io.warn(msg)
            } else {
                io.info(msg)
            }
            self.last_status = name.into();
        }
        if name == "emulating" {
            self.emulating_ticks += 1;
        }
        if !o.corrections.is_empty() {
            self.corrected += 1;
            if self.corrected == 1 || self.corrected.is_power_of_two() {
                io.warn(format!(
                    "t = {:.6} s: command sanitised: {} (count {})",
                    tick.t_s(),
                    corrections_text(&o.corrections),
                    self.corrected
                ));
            }
        }
        let status = AmascStatus {
            header: tick.header.clone(),
            joint: self.p.joint.clone(),
            requested_stiffness_n_per_m: cmd.stiffness_n_per_m,
            emulation_status: name.into(),
            emulating: name == "emulating",
            applied_stiffness_n_per_m: o.applied_stiffness_n_per_m,
            achievable_stiffness_n_per_m: achievable,
            k_eff_n_per_m: o.k_eff_n_per_m,
            motor_position_target_m: o.motor_position_target_m,
            motor_velocity_target_m_per_s: o.motor_velocity_target_m_per_s,
            motor_force_n: o.motor_force_n,
            spring_force_estimate_n: o.spring_force_estimate_n,
            saturated: o.saturated,
            corrections: corrections_text(&o.corrections),
        };
        io.publish(
            &self.command,
            AmascCommand {
                header: tick.header.clone(),
                joint: self.p.joint.clone(),
                motor_torque_n_m: o.motor_torque_n_m,
                pretension_command_m: o.pretension.target_m,
                pretension_force_n: o.pretension.force_n,
            },
        );
        io.publish(&self.status, status);
        self.answered += 1;
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, s: Option<&AmascState>, io: &mut Io<'_>) {
        // No torque; the pretension stays where it is (the plant is waiting for an answer).
        let [lo, hi] = self.law.pretension_range_m;
        let x3 = s.map(|s| s.pretension_m).filter(|x| x.is_finite()).map_or(lo, |x| x.clamp(lo, hi));
        let why = self.refusal.take();
        io.publish(
            &self.command,
            AmascCommand {
                header: tick.header.clone(),
                joint: self.p.joint.clone(),
                motor_torque_n_m: 0.0,
                pretension_command_m: x3,
                pretension_force_n: 0.0,
            },
        );
        io.publish(
            &self.status,
            AmascStatus {
                header: tick.header.clone(),
                joint: self.p.joint.clone(),
                emulation_status: if why.is_some() { "refused".into() } else { "safe".into() },
                corrections: why.unwrap_or_default(),
                ..AmascStatus::default()
            },
        );
        self.answered += 1;
    }

    fn params_changed(&mut self, p: &SetpointNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        // The input set is fixed at start; the law's gains, limits and fits change from the next tick.
        if p.impedance_source != self.p.impedance_source {
            return Err("impedance_source cannot change at run time (its input is declared at start)".into());
        }
        self.law = p.law()?;
        self.p = p.clone();
        Ok(Some(format!(
            "parameters updated: K_P {:.3e} N/m, K_D {:.3e} N s/m",
            self.law.position_gain_n_per_m, self.law.velocity_gain_n_s_per_m
        )))
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "commands_sent": self.answered,
            "sanitised_commands": self.corrected,
            "refused_steps": self.refused,
            "emulating_ticks": self.emulating_ticks,
        })
    }
}
