//! Raibert hop control (`raibert_node`, issue 6): `state` (`tendon_msgs/msg/HopperState`) →
//! [`raibert::RaibertController`] → `command` (`tendon_msgs/msg/HopperCommand`: hip torque, ideal knee
//! `k`, `s`) and, with the AMASC knee, `knee/impedance` (`tendon_msgs/msg/AmascImpedance`: K*, b*, x2*
//! and the pretension x3* = K_eff⁻¹(K*) for `amasc_setpoint_node`), both stamped with the state's t_k.
//!
//! Desired speed and apex height: the `command.*` parameters (a `param set` applies at the next tick)
//! and the `hop_command` topic (`tendon_msgs/msg/HopCommand`, any publisher; the newer of the two
//! wins). A `hop_command` applies at the first tick t_k ≥ its header stamp (zero stamp = the next
//! tick), so a script that sends ahead of the stamp gets the same run every time. A non-finite command
//! takes the input's policy (`hold_last`: ignored); an apex not above the leg is refused, logged.
//!
//! Leg stiffness (`stiffness_source`): `internal` = the controller's own terrain schedule
//! (`controller.schedule.*`, `raibert::schedule`); `upstream` = chained lockstep on `leg_stiffness`
//! (`tendon_msgs/msg/StiffnessCommand` stamped t_k from `stiffness_scheduler_node` profile `terrain`):
//! the tick waits for it and applies it in flight only (the stance keeps the value latched at
//! touchdown). A non-finite or non-positive one takes the input's policy (`hold_last`).
//!
//! Safe output (a bad state, a refused step): no hip torque, and the knee spring held where the last
//! good step put it (stiffness, damping, set-point), so the leg neither folds nor gets a torque kick.

use raibert::{HopCommand, HopMeasurement, HopOutput, KneeSpringMeasurement, Phase, RaibertController, RaibertParams, StiffnessSchedule};
use serde::{Deserialize, Serialize};
use sim_plant::amasc::{PulleyFit, PulleyGeometry, RUNNING_FIBERGLASS_RATE_N_PER_M};
use tendon_contract::{Backend, Binder, Controller, In, InputSpec, Io, Out, OutputSpec, Policy, RunParams, Stamped, Tick};
use tendon_msgs::msg::{AmascImpedance, HopCommand as HopCommandMsg, HopperCommand, HopperState, StiffnessCommand};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Knee {
    /// The AMASC knee: also publish `knee/impedance` for `amasc_setpoint_node`.
    Amasc,
    /// An ideal spring: `k` and `s` in the hop command only.
    Ideal,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StiffnessSource {
    /// The controller's own schedule (`controller.schedule`).
    Internal,
    /// `leg_stiffness` from the stiffness scheduler, chained lockstep.
    Upstream,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RaibertNodeParams {
    /// `amasc` (publish `knee/impedance`) | `ideal`. Read at start.
    #[schemars(extend("readOnly" = true))]
    pub knee: Knee,
    /// Read at start (it decides the inputs).
    #[schemars(extend("readOnly" = true))]
    pub stiffness_source: StiffnessSource,
    /// Desired apex height, speed, pitch (also on `hop_command`).
    pub command: HopCommand,
    /// The Raibert law (gains, limits, energy, schedule).
    pub controller: RaibertParams,
    /// `a1` of the AMASC plates for the stiffness → pretension inversion, N/m (§4.3 running: 30 000).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub fiberglass_rate_n_per_m: f64,
    /// Pretension range of the inversion, m.
    #[schemars(extend("x-constraints" = "0 <= min < max"))]
    pub pretension_range_m: [f64; 2],
}

impl Default for RaibertNodeParams {
    fn default() -> Self {
        RaibertNodeParams {
            knee: Knee::Amasc,
            stiffness_source: StiffnessSource::Internal,
            command: HopCommand::default(),
            controller: RaibertParams::default(),
            fiberglass_rate_n_per_m: RUNNING_FIBERGLASS_RATE_N_PER_M,
            pretension_range_m: [0.04, 0.12],
        }
    }
}

impl RaibertNodeParams {
    /// The eq. (11) pulley fit with linear plates of rate `fiberglass_rate_n_per_m`.
    fn fit(&self) -> PulleyFit {
        PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, self.fiberglass_rate_n_per_m] }
    }
}

pub fn check_command(c: &HopCommand, p: &RaibertParams) -> Result<(), String> {
    if !(c.apex_height_m.is_finite() && c.forward_speed_m_per_s.is_finite() && c.body_pitch_rad.is_finite()) {
        return Err(format!("command must be finite: {c:?}"));
    }
    if c.apex_height_m <= p.leg_rest_length_m {
        return Err(format!("apex_height_m {} must exceed the leg length {} m", c.apex_height_m, p.leg_rest_length_m));
    }
    Ok(())
}

fn check_leg_stiffness(k: &StiffnessCommand) -> Result<(), String> {
    if k.stiffness_n_per_m > 0.0 {
        Ok(())
    } else {
        Err(format!("leg stiffness {} N/m must be > 0", k.stiffness_n_per_m))
    }
}

pub fn measurement(s: &HopperState) -> HopMeasurement {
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
pub fn knee_spring(s: &HopperState) -> KneeSpringMeasurement {
    KneeSpringMeasurement {
        force_n: s.knee_spring_force_n,
        tangent_stiffness_n_per_m: s.knee_tangent_stiffness_n_per_m,
        energy_j: s.knee_spring_energy_j,
        valid: s.knee_tangent_stiffness_n_per_m > 0.0,
    }
}

pub fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Flight => "flight",
        Phase::Compression => "compression",
        Phase::Thrust => "thrust",
    }
}

/// The node: the law's state plus what the messages set.
#[derive(Debug)]
pub struct RaibertNode {
    p: RaibertNodeParams,
    ctl: RaibertController,
    /// The command in effect (parameters or `hop_command`).
    cmd: HopCommand,
    fit: PulleyFit,
    hop_in: In<HopCommandMsg>,
    /// `Some` with `stiffness_source: upstream`.
    k_in: Option<In<StiffnessCommand>>,
    command: Out<HopperCommand>,
    /// `Some` with the AMASC knee.
    impedance: Option<Out<AmascImpedance>>,
    pretension_m: f64,
    last_phase: Phase,
    last_out: Option<HopOutput>,
    answered: u64,
    refused_steps: u64,
    refused_hop_commands: u64,
    upstream_missing: u64,
}

impl RaibertNode {
    /// Publishes `out` for this tick (and the AMASC impedance from it).
    fn send(&mut self, tick: &Tick, s: Option<&HopperState>, out: &HopOutput, io: &mut Io<'_>) {
        let c = HopperCommand {
            header: tick.header.clone(),
            hip_torque_n_m: out.hip_torque_n_m,
            ideal_stiffness_n_per_m: out.knee_stiffness_n_per_m.max(0.0),
            ideal_setpoint_m: out.knee_setpoint_m,
            phase: phase_name(out.phase).into(),
            knee_stiffness_n_per_m: out.knee_stiffness_n_per_m,
            knee_setpoint_m: out.knee_setpoint_m,
            leg_angle_target_rad: out.leg_angle_target_rad,
            energy_request_j: out.energy_request_j,
            commanded_speed_m_per_s: self.cmd.forward_speed_m_per_s,
            commanded_apex_height_m: self.cmd.apex_height_m,
            hops: self.ctl.snapshot().hops,
        };
        io.publish(&self.command, c);
        if let Some(imp) = self.impedance {
            // Stiffness → pretension (eq. 11 pulley fit); K* changes in flight only, so x3* does too.
            if let Ok(x3) = self.fit.pretension_for_stiffness(out.knee_stiffness_n_per_m, self.p.pretension_range_m) {
                self.pretension_m = x3;
            }
            let x3 = self.pretension_m;
            io.publish(
                &imp,
                AmascImpedance {
                    header: tick.header.clone(),
                    joint: "knee".into(),
                    stiffness_n_per_m: out.knee_stiffness_n_per_m,
                    damping_n_s_per_m: out.knee_damping_n_s_per_m,
                    setpoint_m: out.knee_setpoint_m,
                    setpoint_velocity_m_per_s: 0.0,
                    pretension_target_m: x3,
                    pretension_goal_m: x3,
                    requested_stiffness_n_per_m: out.knee_stiffness_n_per_m,
                    scheduled_stiffness_n_per_m: self.fit.k_eff_n_per_m(x3),
                    // Without a usable state: NaN = not measured.
                    achieved_stiffness_n_per_m: s.map_or(f64::NAN, |s| s.knee_stiffness_n_per_m),
                    settled: s.is_some_and(|s| (s.pretension_m - x3).abs() < 1e-4),
                    clamped: false,
                    schedule_status: "in_range".into(),
                    profile: "raibert".into(),
                },
            );
        }
        self.answered += 1;
    }

    /// Due `hop_command`s, in arrival order (the contract hands over those stamped ≤ t_k).
    fn apply_hop_commands(&mut self, tick: &Tick, io: &mut Io<'_>) {
        for h in io.take(&self.hop_in) {
            let c = HopCommand {
                apex_height_m: h.apex_height_m,
                forward_speed_m_per_s: h.forward_speed_m_per_s,
                body_pitch_rad: self.cmd.body_pitch_rad,
            };
            match check_command(&c, &self.p.controller) {
                Ok(()) => {
                    io.info(format!(
                        "t = {:.3} s: hop_command (stamped {:.3} s) applied: speed {} m/s, apex {} m",
                        tick.t_s(),
                        h.stamp_ns() as f64 / 1e9,
                        c.forward_speed_m_per_s,
                        c.apex_height_m
                    ));
                    self.cmd = c;
                }
                Err(why) => {
                    self.refused_hop_commands += 1;
                    io.warn(format!("hop_command refused: {why}"));
                }
            }
        }
    }
}

impl Controller for RaibertNode {
    const NAME: &'static str = "raibert";
    type Params = RaibertNodeParams;
    type State = HopperState;

    fn run_defaults() -> RunParams {
        // 1 kHz, the hopper's control rate. A bad state answers the safe output; a bad hop command or
        // leg stiffness is ignored and the last stays (as the node did before the runtime).
        RunParams::at(1000.0).input("hop_command", Policy::HoldLast).input("leg_stiffness", Policy::HoldLast)
    }

    fn validate(p: &RaibertNodeParams, _: &RunParams) -> Result<(), String> {
        p.controller.validate().map_err(|e| format!("controller: {e}"))?;
        check_command(&p.command, &p.controller)?;
        if !(p.fiberglass_rate_n_per_m.is_finite() && p.fiberglass_rate_n_per_m > 0.0) {
            return Err(format!("fiberglass_rate_n_per_m must be finite and > 0, got {}", p.fiberglass_rate_n_per_m));
        }
        let [lo, hi] = p.pretension_range_m;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi) {
            return Err(format!("pretension_range_m must be 0 <= lo < hi, got {:?}", p.pretension_range_m));
        }
        Ok(())
    }

    fn new<B: Backend>(p: &RaibertNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        let hop_in = b.input(InputSpec::command_at_stamp("hop_command"))?;
        let k_in = match p.stiffness_source {
            StiffnessSource::Upstream => Some(b.input(InputSpec::upstream("leg_stiffness").check(check_leg_stiffness))?),
            StiffnessSource::Internal => None,
        };
        let command = b.output(OutputSpec::answer("command"))?;
        let impedance = match p.knee {
            Knee::Amasc => Some(b.output(OutputSpec::answer("knee/impedance"))?),
            Knee::Ideal => None,
        };
        Ok(RaibertNode {
            ctl: RaibertController::new(),
            cmd: p.command,
            fit: p.fit(),
            hop_in,
            k_in,
            command,
            impedance,
            pretension_m: p.pretension_range_m[0].max(0.08).min(p.pretension_range_m[1]),
            last_phase: Phase::Flight,
            last_out: None,
            answered: 0,
            refused_steps: 0,
            refused_hop_commands: 0,
            upstream_missing: 0,
            p: p.clone(),
        })
    }

    fn describe(&self) -> String {
        format!(
            "knee {:?}, leg stiffness {:?}, apex {} m, speed {} m/s",
            self.p.knee, self.p.stiffness_source, self.cmd.apex_height_m, self.cmd.forward_speed_m_per_s
        )
    }

    fn update(&mut self, tick: &Tick, s: &HopperState, io: &mut Io<'_>) -> Result<(), String> {
        self.apply_hop_commands(tick, io);
        // Chained lockstep: the scheduler's K for t_k, or what the policy put in its place; the zero
        // message (no good one yet, or policy `zero`) means none: the controller keeps its own.
        let k_upstream = self.k_in.as_ref().and_then(|h| {
            self.upstream_missing = io.counters(h).map_or(0, |c| c.missing);
            io.upstream(h).map(|k| k.stiffness_n_per_m).filter(|k| *k > 0.0)
        });
        let mut params = self.p.controller;
        if self.k_in.is_some() {
            // The scheduler decides K_leg; the controller's own schedule must not change it.
            params.schedule.enabled = false;
        }
        let mut o = match self.ctl.step_with_knee(&measurement(s), &knee_spring(s), &self.cmd, &params, tick.dt_s) {
            Ok(o) => o,
            Err(e) => {
                self.refused_steps += 1;
                return Err(format!("control step refused: {e} ({} so far)", self.refused_steps));
            }
        };
        if let (Some(k), Phase::Flight) = (k_upstream, o.phase) {
            // Flight only: the stance keeps the stiffness latched at touchdown.
            let mut st = self.ctl.snapshot();
            st.stiffness_n_per_m = k;
            self.ctl.restore(st);
            o.knee_stiffness_n_per_m = k;
        }
        if o.phase != self.last_phase {
            if o.phase == Phase::Flight && self.last_phase == Phase::Thrust {
                let st = self.ctl.snapshot();
                if st.hops <= 3 || st.hops.is_power_of_two() {
                    io.info(format!(
                        "t = {:.3} s: lift-off {} (stance {:.3} s, last apex {:.3} m, K {:.0} N/m, ground est {:?})",
                        tick.t_s(),
                        st.hops,
                        st.stance_duration_s,
                        st.last_apex_height_m,
                        o.knee_stiffness_n_per_m,
                        self.ctl.ground_stiffness_estimate_n_per_m()
                    ));
                }
            }
            self.last_phase = o.phase;
        }
        self.last_out = Some(o);
        self.send(tick, Some(s), &o, io);
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, s: Option<&HopperState>, io: &mut Io<'_>) {
        // Commands still apply at their tick, and the counts stay current, whatever this tick's state.
        self.apply_hop_commands(tick, io);
        if let Some(h) = &self.k_in {
            self.upstream_missing = io.counters(h).map_or(0, |c| c.missing);
        }
        // No hip torque; the knee spring held (before any step: the stiffness the first step would
        // latch, the measured set-point).
        let out = match self.last_out {
            Some(o) => HopOutput { hip_torque_n_m: 0.0, ..o },
            None => HopOutput {
                knee_stiffness_n_per_m: StiffnessSchedule::default().leg_stiffness_n_per_m(&self.p.controller.schedule),
                knee_damping_n_s_per_m: self.p.controller.knee_damping_n_s_per_m,
                knee_setpoint_m: s.map_or(0.0, |s| s.knee_setpoint_m),
                ..HopOutput::default()
            },
        };
        self.send(tick, s, &out, io);
    }

    fn params_changed(&mut self, p: &RaibertNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        let mut said = Vec::new();
        if p.command != self.p.command {
            said.push(format!("command from parameters: {:?}", p.command));
            self.cmd = p.command;
        }
        if (p.knee, p.stiffness_source) != (self.p.knee, self.p.stiffness_source) {
            said.push(format!(
                "knee / stiffness_source apply at the next start (running with {:?} / {:?})",
                self.p.knee, self.p.stiffness_source
            ));
        }
        let (knee, source) = (self.p.knee, self.p.stiffness_source);
        self.p = p.clone();
        (self.p.knee, self.p.stiffness_source) = (knee, source);
        self.fit = p.fit();
        Ok((!said.is_empty()).then(|| said.join("; ")))
    }

    fn summary(&self) -> serde_json::Value {
        let st = self.ctl.snapshot();
        serde_json::json!({
            "answered": self.answered,
            "refused_steps": self.refused_steps,
            "refused_hop_commands": self.refused_hop_commands,
            "upstream_missing": self.upstream_missing,
            "hops": st.hops,
            "last_apex_height_m": st.last_apex_height_m,
            "last_stance_duration_s": st.stance_duration_s,
            "loss_estimate_j": st.loss_estimate_j,
            "leg_stiffness_n_per_m": st.stiffness_n_per_m,
            "ground_stiffness_estimate_n_per_m": self.ctl.ground_stiffness_estimate_n_per_m(),
        })
    }
}
