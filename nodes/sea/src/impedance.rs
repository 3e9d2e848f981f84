//! SEA impedance control (`sea_impedance_node`): `state` → [`sea_control::modes::SeaController`] →
//! `command`, one command per tick stamped with the state's t_k.
//!
//! Modes (`mode` parameter, or an `impedance_command` at runtime, applied at its header stamp): `force`
//! (F_ref from the `reference` profile, a `force_command`, or the `excitation`), `stiffness` (robot in
//! charge: render `impedance.stiffness_n_per_m`, `impedance.damping_n_s_per_m` about
//! `impedance.rest_position_m`), `zero_force` (patient in charge) and `open_loop` (u = the excitation
//! in V, or 0). An unknown mode name is refused; an out-of-range stiffness or damping in a command is
//! clamped, with the reason logged. With `reference_source: upstream` the force reference is a chained
//! lockstep input: the tick waits for the `force_command` stamped t_k. Safe output: 0 V.

use sea_control::{
    force_reference_n,
    impedance::ImpedanceOptions,
    modes::{resolve, ActiveMode, Excitation, ExcitationParams, ExcitationTarget, ModeLimits, ModeRequest, SeaController, SeaReading},
    ForceLoopParams, ReferenceProfile,
};
use serde::{Deserialize, Serialize};
use tendon_contract::{lockstep::Due, Backend, Binder, Controller, In, InputSpec, Io, Out, OutputSpec, Policy, RunParams, Stamped, Tick};
use tendon_msgs::msg::{ForceCommand, ImpedanceCommand, SeaCommand, SeaState};

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SeaNodeParams {
    /// Joint name, stamped into every command (frame_id).
    pub joint: String,
    /// |F_ref| above this is clamped with a warning, N: 30 N m peak torque (seed 003 §3) on the 0.047 m disk.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub max_force_n: f64,
    /// `force` | `stiffness` | `zero_force` | `open_loop` (see the module doc). A set to another name is refused.
    #[schemars(extend("enum" = ["force", "stiffness", "zero_force", "open_loop"]))]
    pub mode: String,
    /// The stiffness mode's rendered impedance and the ranges commands are clamped to.
    pub impedance: ImpedanceParams,
    /// The §4.3.2 spring-length PID: gains and limits (sea_control::ForceLoopParams).
    pub force_loop: ForceLoopParams,
    /// F_ref(t) in force mode, N (sea_control::ReferenceProfile: constant, step, sine or a sequence of them).
    pub reference: ReferenceProfile,
    /// Identification signal: F_ref in force mode (`target: force_reference`) or u in open_loop
    /// (`target: motor_command`); `kind: none` = off.
    pub excitation: ExcitationParams,
    /// Where F_ref comes from: `profile` (the `reference` parameter; a `force_command` overrides it) or
    /// `upstream` (a chained lockstep node: wait for the `force_command` stamped with the state's t_k).
    #[schemars(extend("readOnly" = true))]
    pub reference_source: ReferenceSource,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ImpedanceParams {
    /// K_d, N/m, in [0, max_stiffness_n_per_m].
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= max_stiffness_n_per_m"))]
    pub stiffness_n_per_m: f64,
    /// B_d, N s/m, in [0, max_damping_n_s_per_m].
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= max_damping_n_s_per_m"))]
    pub damping_n_s_per_m: f64,
    /// x3_0, m.
    pub rest_position_m: f64,
    /// Topic commands above this are clamped, N/m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = ">= stiffness_n_per_m"))]
    pub max_stiffness_n_per_m: f64,
    /// Topic commands above this are clamped, N s/m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = ">= damping_n_s_per_m"))]
    pub max_damping_n_s_per_m: f64,
    /// In stiffness/zero_force, feed the D term x1' − x3' (see `sea_control::impedance`).
    pub d_term_on_spring_rate: bool,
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
pub enum ReferenceSource {
    /// The `reference` parameter; a `force_command` overrides it.
    Profile,
    /// A chained lockstep node: wait for the `force_command` stamped with the state's t_k.
    Upstream,
}

impl Default for SeaNodeParams {
    fn default() -> Self {
        SeaNodeParams {
            joint: "knee".into(),
            max_force_n: 638.0,
            mode: "force".into(),
            impedance: ImpedanceParams::default(),
            force_loop: sea_control::default_gains_medium_spring(),
            reference: ReferenceProfile::default_run(),
            excitation: ExcitationParams::default(),
            reference_source: ReferenceSource::Profile,
        }
    }
}

impl SeaNodeParams {
    pub fn limits(&self) -> ModeLimits {
        ModeLimits {
            max_stiffness_n_per_m: self.impedance.max_stiffness_n_per_m,
            max_damping_n_s_per_m: self.impedance.max_damping_n_s_per_m,
            max_force_n: self.max_force_n,
        }
    }

    /// The mode the parameters ask for; as a parameter, out-of-range values are refused (not clamped).
    pub fn param_mode(&self) -> Result<ActiveMode, String> {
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

/// The node: the law's state plus what the messages set.
#[derive(Debug)]
pub struct SeaImpedance {
    p: SeaNodeParams,
    ctrl: SeaController,
    excitation: Option<Excitation>,
    force: In<ForceCommand>,
    upstream: bool,
    modes_in: In<ImpedanceCommand>,
    command: Out<SeaCommand>,
    /// Mode changes (commands at their stamps, parameter sets at the next tick), in arrival order.
    pending_modes: Due<ActiveMode>,
    override_n: Option<f64>,
    answered: u64,
    switches: u64,
    refused_modes: u64,
    clamped_forces: u64,
}

impl SeaImpedance {
    fn send(&mut self, tick: &Tick, io: &mut Io<'_>, motor_command_v: f64, force_reference_n: f64, spring_length_reference_m: f64) {
        io.publish(
            &self.command,
            SeaCommand {
                header: tick.header.clone(),
                joint: self.p.joint.clone(),
                motor_command_v,
                force_reference_n,
                spring_length_reference_m,
            },
        );
        self.answered += 1;
    }

    fn clamp_force(&mut self, f: f64, io: &mut Io<'_>) -> f64 {
        let c = f.clamp(-self.p.max_force_n, self.p.max_force_n);
        if c != f {
            io.warn(format!("force command {f} N outside ±{} N: clamped to {c} N", self.p.max_force_n));
        }
        c
    }
}

impl Controller for SeaImpedance {
    const NAME: &'static str = "sea_controller";
    type Params = SeaNodeParams;
    type State = SeaState;

    fn run_defaults() -> RunParams {
        // 1 kHz: seed 003 ran its loop at 1 kHz. A bad state answers 0 V; a bad command is ignored.
        RunParams::at(1000.0).input("force_command", Policy::HoldLast).input("impedance_command", Policy::HoldLast)
    }

    fn validate(p: &SeaNodeParams, _: &RunParams) -> Result<(), String> {
        if !(p.max_force_n.is_finite() && p.max_force_n > 0.0) {
            return Err(format!("max_force_n must be finite and > 0, got {}", p.max_force_n));
        }
        p.param_mode()?;
        p.excitation.build()?;
        p.force_loop.validate().map_err(|e| e.to_string())
    }

    fn new<B: Backend>(p: &SeaNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        let upstream = p.reference_source == ReferenceSource::Upstream;
        let spec = if upstream { InputSpec::upstream("force_command") } else { InputSpec::command("force_command") };
        Ok(SeaImpedance {
            ctrl: SeaController::new(p.param_mode()?),
            excitation: p.excitation.build()?,
            force: b.input(spec)?,
            upstream,
            modes_in: b.input(InputSpec::command("impedance_command"))?,
            command: b.output(OutputSpec::answer("command"))?,
            p: p.clone(),
            pending_modes: Due::default(),
            override_n: None,
            answered: 0,
            switches: 0,
            refused_modes: 0,
            clamped_forces: 0,
        })
    }

    fn describe(&self) -> String {
        let g = &self.p.force_loop;
        format!(
            "mode {}: kp {:.4e} V/m, ki {:.4e} V/(m s), kd {:.4e} V s/m",
            self.ctrl.mode.name(),
            g.kp_v_per_m,
            g.ki_v_per_m_s,
            g.kd_v_s_per_m
        )
    }

    fn update(&mut self, tick: &Tick, s: &SeaState, io: &mut Io<'_>) -> Result<(), String> {
        let t_ns = tick.t_ns;
        for mc in io.take(&self.modes_in) {
            let req = ModeRequest {
                mode: &mc.mode,
                stiffness_n_per_m: mc.stiffness_n_per_m,
                damping_n_s_per_m: mc.damping_n_s_per_m,
                rest_position_m: mc.rest_position_m,
            };
            match resolve(&req, &self.p.limits()) {
                Ok((m, clamps)) => {
                    for c in clamps {
                        io.warn(format!("impedance command {} = {} outside its range: clamped to {}", c.field, c.requested, c.applied));
                    }
                    self.pending_modes.push(mc.stamp_ns(), m);
                }
                Err(e) => {
                    self.refused_modes += 1;
                    io.warn(format!("refused impedance command (mode {:?}): {e}; keeping mode {}", mc.mode, self.ctrl.mode.name()));
                }
            }
        }
        if !self.upstream {
            for fc in io.take(&self.force) {
                self.override_n = Some(self.clamp_force(fc.force_n, io));
            }
        }
        // Mode commands due at this tick, in arrival order.
        for (_, m) in self.pending_modes.take_due(t_ns) {
            if m != self.ctrl.mode {
                io.info(format!("mode {} -> {} at t = {:.6} s", self.ctrl.mode.name(), m.name(), tick.t_s()));
                self.switches += 1;
            }
            self.ctrl.mode = m;
        }
        let t_rel_s = tick.elapsed_s;
        let exc = |target: ExcitationTarget| self.excitation.as_ref().filter(|e| e.target == target).map(|e| e.at(t_rel_s));
        let reference = match self.ctrl.mode {
            ActiveMode::OpenLoop => exc(ExcitationTarget::MotorCommand).unwrap_or(0.0),
            ActiveMode::Impedance(_) => 0.0,
            // Chained lockstep: the reference stamped t_k (or what its policy put in its place).
            ActiveMode::Force if self.upstream => {
                let f = io.upstream(&self.force).map_or(0.0, |fc| fc.force_n);
                f.clamp(-self.p.max_force_n, self.p.max_force_n)
            }
            ActiveMode::Force => {
                exc(ExcitationTarget::ForceReference).or(self.override_n).unwrap_or_else(|| force_reference_n(&self.p.reference, t_rel_s))
            }
        };
        let reading = SeaReading {
            spring_deflection_m: s.spring_deflection_m,
            motor_velocity_m_per_s: s.motor_velocity_m_per_s,
            output_position_m: s.output_position_m,
            output_velocity_m_per_s: s.output_velocity_m_per_s,
        };
        let opts = ImpedanceOptions { d_term_on_spring_rate: self.p.impedance.d_term_on_spring_rate };
        let o = self.ctrl.step(&reading, reference, &self.p.force_loop, &opts, self.p.max_force_n, tick.dt_s).map_err(|e| e.to_string())?;
        if o.force_clamped {
            self.clamped_forces += 1;
            if self.clamped_forces == 1 || self.clamped_forces.is_power_of_two() {
                io.warn(format!(
                    "force reference clamped to ±{} N at t = {:.6} s ({} ticks so far)",
                    self.p.max_force_n,
                    tick.t_s(),
                    self.clamped_forces
                ));
            }
        }
        self.send(tick, io, o.motor_command_v, o.force_reference_n, o.spring_length_reference_m);
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, _: Option<&SeaState>, io: &mut Io<'_>) {
        // 0 V: the motor stops driving the spring.
        self.send(tick, io, 0.0, 0.0, 0.0);
    }

    fn params_changed(&mut self, p: &SeaNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        let old =
            (self.p.mode.clone(), self.p.impedance.stiffness_n_per_m, self.p.impedance.damping_n_s_per_m, self.p.impedance.rest_position_m);
        self.p = p.clone();
        let msg = match p.excitation.build() {
            Ok(e) => {
                self.excitation = e;
                String::new()
            }
            Err(e) => format!("; excitation not changed: {e}"),
        };
        let new = (p.mode.clone(), p.impedance.stiffness_n_per_m, p.impedance.damping_n_s_per_m, p.impedance.rest_position_m);
        if new != old {
            // Validated by the parameter server already: a refused set never reaches here.
            self.pending_modes.push(0, p.param_mode()?);
        }
        let g = &p.force_loop;
        Ok(Some(format!(
            "parameters updated: mode {}, kp {:.4e}, ki {:.4e}, kd {:.4e}{msg}",
            p.mode, g.kp_v_per_m, g.ki_v_per_m_s, g.kd_v_s_per_m
        )))
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "commands_sent": self.answered,
            "mode": self.ctrl.mode.name(),
            "mode_switches": self.switches,
            "refused_mode_commands": self.refused_modes,
            "clamped_force_ticks": self.clamped_forces,
        })
    }
}
