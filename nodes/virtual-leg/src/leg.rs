//! Virtual-leg stiffness controller (`virtual_leg_node`, seed 004): `state` (VirtualLegState) → TBA /
//! SFA / position law → `command` (VirtualLegCommand, the x_d* set point), stamped with the state's t_k.
//!
//! K_virtual comes from `stiffness.source` (read at start): `schedule` (piecewise-linear in time, the
//! §4.1 20 → 5 → 20 kN/m test), `phase_profile` (touchdown → ramp → stance, triggered by the foot
//! force, §4.2; `stiffness_schedule::phase`) or `upstream` (chained lockstep: the tick waits for the
//! `scheduled_stiffness` StiffnessCommand stamped t_k, e.g. from `stiffness_scheduler_node` profile
//! `phase`; after `upstream_timeout_s` the input policy, `hold_last` by default). A
//! `stiffness_command` (StiffnessCommand) overrides any of them from its stamp on, ramping over its
//! `ramp_time_s`. Non-finite values or a negative ramp take the input policy (`hold_last`: refused,
//! the last stays); stiffnesses outside [min, max] are clamped, with the reason logged.
//!
//! Where the law has no answer (in flight the knee angle is the free one) it holds the measured x_d.
//! Safe output (a bad state): the same, x_d* = the measured x_d (the last sent one if the state is
//! unusable; the position law's set point before any): the actuator is not moved.

use serde::{Deserialize, Serialize};
use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegState as LegState};
use stiffness_schedule::phase::{Phase, PhaseEvent, PhaseProfile, PhaseProfileParams};
use tendon_contract::{Backend, Binder, Controller, In, InputSpec, Io, Out, OutputSpec, Policy, RunParams, Tick};
use tendon_msgs::msg::{StiffnessCommand, VirtualLegCommand, VirtualLegState};
use virtual_leg::{StiffnessLaw, SurfaceFit, TorqueBalance};

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct StiffnessParams {
    /// `schedule`, `phase_profile` (in this node) or `upstream` (`scheduled_stiffness`, chained
    /// lockstep). Read at start.
    #[schemars(extend("enum" = ["schedule", "phase_profile", "upstream"], "readOnly" = true))]
    pub source: String,
    /// Schedule knots, s (increasing); K is linear between knots and held outside.
    #[schemars(extend("x-constraints" = "finite, increasing, same non-zero length as schedule_stiffness_n_per_m"))]
    pub schedule_times_s: Vec<f64>,
    /// Schedule values, N/m (same length as the times).
    #[schemars(extend("x-constraints" = "each in [min_stiffness_n_per_m, max_stiffness_n_per_m]"))]
    pub schedule_stiffness_n_per_m: Vec<f64>,
    /// Commands below this are clamped, N/m (§4: the robot's range is 5–20 kN/m).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "<= max_stiffness_n_per_m"))]
    pub min_stiffness_n_per_m: f64,
    /// Commands above this are clamped, N/m.
    #[schemars(extend("x-constraints" = ">= min_stiffness_n_per_m"))]
    pub max_stiffness_n_per_m: f64,
    /// The landing profile (source `phase_profile`).
    pub phase_profile: PhaseProfileParams,
}

impl Default for StiffnessParams {
    fn default() -> Self {
        StiffnessParams {
            source: "schedule".into(),
            schedule_times_s: vec![0.0],
            schedule_stiffness_n_per_m: vec![20e3],
            min_stiffness_n_per_m: 1e3,
            max_stiffness_n_per_m: 60e3,
            phase_profile: PhaseProfileParams::default(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PositionParams {
    /// Position law: hold the actuator at this x_d, m (a rigid, position-controlled actuator:
    /// the leg's only compliance is then the VSEU in series).
    pub actuator_setpoint_m: f64,
}

impl Default for PositionParams {
    fn default() -> Self {
        PositionParams { actuator_setpoint_m: 0.024 }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LegNodeParams {
    /// Leg name, stamped into every command (frame_id).
    pub leg: String,
    /// `tba` (eqs. 4–6), `sfa` (eq. 8) or `position` (no stiffness control; baseline of Fig. 14).
    #[schemars(extend("enum" = ["tba", "sfa", "position"]))]
    pub law: String,
    /// Where K_virtual comes from, and its limits.
    pub stiffness: StiffnessParams,
    /// The position law (law position).
    pub position: PositionParams,
    /// Geometry and VSEU the laws are fitted to (must describe the plant). Read at start (the fits).
    #[schemars(extend("readOnly" = true))]
    pub model: VirtualLegParams,
}

impl Default for LegNodeParams {
    fn default() -> Self {
        LegNodeParams {
            leg: "left".into(),
            law: "tba".into(),
            stiffness: StiffnessParams::default(),
            position: PositionParams::default(),
            model: VirtualLegParams::default(),
        }
    }
}

/// Piecewise-linear K(t), N/m.
pub fn schedule_k(times: &[f64], ks: &[f64], t: f64) -> f64 {
    match times.iter().position(|&x| x > t) {
        None => ks.last().copied().unwrap_or(f64::NAN),
        Some(0) => ks[0],
        Some(i) => {
            let s = (t - times[i - 1]) / (times[i] - times[i - 1]);
            ks[i - 1] + s * (ks[i] - ks[i - 1])
        }
    }
}

/// A topic override: from `from_k` at `start_s` linearly to `to_k` over `ramp_s`.
#[derive(Debug, Clone, Copy)]
struct Override {
    start_s: f64,
    from_k: f64,
    to_k: f64,
    ramp_s: f64,
}

impl Override {
    fn at(&self, t: f64) -> f64 {
        if self.ramp_s <= 0.0 {
            return self.to_k;
        }
        let s = ((t - self.start_s) / self.ramp_s).clamp(0.0, 1.0);
        self.from_k + s * (self.to_k - self.from_k)
    }
}

pub fn leg_state(m: &VirtualLegState) -> LegState {
    LegState {
        hip_height_m: m.hip_height_m,
        hip_velocity_m_per_s: m.hip_velocity_m_per_s,
        actuator_m: m.actuator_m,
        knee_angle_rad: m.knee_angle_rad,
        vseu_length_m: m.vseu_length_m,
        vseu_force_n: m.vseu_force_n,
        foot_force_n: m.foot_force_n,
        k_virtual_n_per_m: m.k_virtual_n_per_m,
        vseu_in_range: true,
        in_contact: m.in_contact,
        ground_force_n: m.ground_force_n,
    }
}

fn check_command(c: &StiffnessCommand) -> Result<(), String> {
    if c.ramp_time_s >= 0.0 {
        Ok(())
    } else {
        Err(format!("negative ramp {} s", c.ramp_time_s))
    }
}

/// The node: the fitted laws, the landing profile's state and what the messages set.
#[derive(Debug)]
pub struct VirtualLegNode {
    p: LegNodeParams,
    tba: TorqueBalance,
    sfa: SurfaceFit,
    profile: PhaseProfile,
    k_cmd_in: In<StiffnessCommand>,
    /// `Some` with `stiffness.source: upstream`.
    up_in: Option<In<StiffnessCommand>>,
    command: Out<VirtualLegCommand>,
    over: Option<Override>,
    last_k: f64,
    last_x_d: Option<f64>,
    answered: u64,
    law_failures: u64,
    clamped_upstream: u64,
    touchdown_s: f64,
    ramp_done_s: f64,
    /// From the inputs' counts (the summary keys of the node before the runtime).
    refused_commands: u64,
    upstream_timeouts: u64,
    upstream_refused: u64,
}

impl VirtualLegNode {
    fn phase_label(&self) -> &'static str {
        match (self.p.stiffness.source.as_str(), self.profile.phase) {
            ("phase_profile", Phase::Flight) => "flight",
            ("phase_profile", Phase::Landing { .. }) => "landing",
            ("phase_profile", Phase::Stance { .. }) => "stance",
            ("upstream", _) => "upstream",
            _ => "none",
        }
    }

    fn send(&mut self, tick: &Tick, io: &mut Io<'_>, x_d: f64, k: f64) {
        io.publish(
            &self.command,
            VirtualLegCommand {
                header: tick.header.clone(),
                leg: self.p.leg.clone(),
                actuator_setpoint_m: x_d,
                stiffness_n_per_m: if self.p.law == "position" { f64::NAN } else { k },
                law: self.p.law.clone(),
                phase: self.phase_label().into(),
            },
        );
        self.last_x_d = Some(x_d);
        self.answered += 1;
    }

    fn count(&mut self, io: &Io<'_>) {
        if let Some(c) = io.counters(&self.k_cmd_in) {
            self.refused_commands = c.non_finite + c.out_of_range;
        }
        if let Some(u) = self.up_in.as_ref().and_then(|h| io.counters(h)).cloned() {
            (self.upstream_timeouts, self.upstream_refused) = (u.missing, u.non_finite);
        }
    }

    /// K from the source, N/m (NaN = none: the law refuses and the measured x_d holds).
    fn base_k(&mut self, t: f64, m: &VirtualLegState, io: &mut Io<'_>) -> f64 {
        let s = &self.p.stiffness;
        if let Some(h) = &self.up_in {
            // Chained lockstep: the scheduler's K for t_k (or what the policy put in its place); none
            // before its first good one.
            if io.latest(h).is_none() {
                return f64::NAN;
            }
            let Some(c) = io.upstream(h) else { return f64::NAN };
            let k = c.stiffness_n_per_m.clamp(s.min_stiffness_n_per_m, s.max_stiffness_n_per_m);
            if k != c.stiffness_n_per_m {
                self.clamped_upstream += 1;
                if self.clamped_upstream == 1 || self.clamped_upstream.is_power_of_two() {
                    io.warn(format!(
                        "scheduled stiffness {} N/m outside [{}, {}]: clamped ({} so far)",
                        c.stiffness_n_per_m, s.min_stiffness_n_per_m, s.max_stiffness_n_per_m, self.clamped_upstream
                    ));
                }
            }
            k
        } else if s.source == "phase_profile" {
            let o = self.profile.step(&s.phase_profile, t, m.ground_force_n);
            if let Some(ev) = o.event {
                io.info(format!("phase event {ev:?} at t = {t:.4} s (GRF {:.1} N), K {:.0} N/m", m.ground_force_n, o.stiffness_n_per_m));
                match ev {
                    PhaseEvent::Touchdown => self.touchdown_s = t,
                    PhaseEvent::StanceReached => self.ramp_done_s = t,
                    PhaseEvent::Liftoff => {}
                }
            }
            o.stiffness_n_per_m
        } else {
            schedule_k(&s.schedule_times_s, &s.schedule_stiffness_n_per_m, t)
        }
    }
}

impl Controller for VirtualLegNode {
    const NAME: &'static str = "leg_controller";
    type Params = LegNodeParams;
    type State = VirtualLegState;

    fn run_defaults() -> RunParams {
        // 1 kHz. A bad state answers the safe output; a bad command or scheduled K is ignored and the
        // last stays (as the node did before the runtime).
        RunParams::at(1000.0).input("stiffness_command", Policy::HoldLast).input("scheduled_stiffness", Policy::HoldLast)
    }

    fn validate(p: &LegNodeParams, _: &RunParams) -> Result<(), String> {
        if !["tba", "sfa", "position"].contains(&p.law.as_str()) {
            return Err(format!("unknown law {:?}; expected tba, sfa or position", p.law));
        }
        let s = &p.stiffness;
        if !["schedule", "phase_profile", "upstream"].contains(&s.source.as_str()) {
            return Err(format!("unknown stiffness.source {:?}; expected schedule, phase_profile or upstream", s.source));
        }
        if !(s.min_stiffness_n_per_m.is_finite()
            && s.min_stiffness_n_per_m > 0.0
            && s.max_stiffness_n_per_m.is_finite()
            && s.max_stiffness_n_per_m >= s.min_stiffness_n_per_m)
        {
            return Err(format!(
                "need 0 < min_stiffness_n_per_m <= max_stiffness_n_per_m, got {} / {}",
                s.min_stiffness_n_per_m, s.max_stiffness_n_per_m
            ));
        }
        if s.schedule_times_s.is_empty() || s.schedule_times_s.len() != s.schedule_stiffness_n_per_m.len() {
            return Err("stiffness.schedule_times_s and schedule_stiffness_n_per_m need the same, non-zero length".into());
        }
        if s.schedule_times_s.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan()) || s.schedule_times_s.iter().any(|t| !t.is_finite()) {
            return Err("stiffness.schedule_times_s must be finite and increasing".into());
        }
        if let Some(k) = s
            .schedule_stiffness_n_per_m
            .iter()
            .find(|k| !(k.is_finite() && **k >= s.min_stiffness_n_per_m && **k <= s.max_stiffness_n_per_m))
        {
            return Err(format!("schedule stiffness {k} N/m outside [{}, {}]", s.min_stiffness_n_per_m, s.max_stiffness_n_per_m));
        }
        s.phase_profile.validate().map_err(|e| e.to_string())?;
        if !p.position.actuator_setpoint_m.is_finite() {
            return Err("position.actuator_setpoint_m must be finite".into());
        }
        p.model.validate().map_err(|e| e.to_string())
    }

    fn new<B: Backend>(p: &LegNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        // The offline fits of §3.2/§3.3, done once at start-up (tens of ms).
        let tba = TorqueBalance::fit(&p.model.geometry, &p.model.vseu).map_err(|e| format!("TBA fit (eqs. 4-5): {e}"))?;
        let sfa = SurfaceFit::fit(&p.model.geometry, &p.model.vseu).map_err(|e| format!("SFA fit (eq. 8): {e}"))?;
        let k_cmd_in = b.input(InputSpec::command_at_stamp("stiffness_command").check(check_command))?;
        let up_in = if p.stiffness.source == "upstream" { Some(b.input(InputSpec::upstream("scheduled_stiffness"))?) } else { None };
        Ok(VirtualLegNode {
            p: p.clone(),
            tba,
            sfa,
            profile: PhaseProfile::default(),
            k_cmd_in,
            up_in,
            command: b.output(OutputSpec::answer("command"))?,
            over: None,
            last_k: f64::NAN,
            last_x_d: None,
            answered: 0,
            law_failures: 0,
            clamped_upstream: 0,
            touchdown_s: f64::NAN,
            ramp_done_s: f64::NAN,
            refused_commands: 0,
            upstream_timeouts: 0,
            upstream_refused: 0,
        })
    }

    fn describe(&self) -> String {
        format!("law {}, stiffness from {}", self.p.law, self.p.stiffness.source)
    }

    fn update(&mut self, tick: &Tick, m: &VirtualLegState, io: &mut Io<'_>) -> Result<(), String> {
        self.count(io);
        let t = tick.elapsed_s;
        let base = self.base_k(t, m, io);
        // Commands due by t_k, in arrival order: each ramps from the K in force now.
        let s = &self.p.stiffness;
        for c in io.take(&self.k_cmd_in) {
            let k = c.stiffness_n_per_m.clamp(s.min_stiffness_n_per_m, s.max_stiffness_n_per_m);
            if k != c.stiffness_n_per_m {
                io.warn(format!(
                    "stiffness command {} N/m outside [{}, {}]: clamped to {k}",
                    c.stiffness_n_per_m, s.min_stiffness_n_per_m, s.max_stiffness_n_per_m
                ));
            }
            let from = self.over.map_or(base, |o| o.at(t));
            self.over = Some(Override { start_s: t, from_k: from, to_k: k, ramp_s: c.ramp_time_s });
            io.info(format!("stiffness command: {from:.0} -> {k:.0} N/m over {} s from t = {t:.4} s", c.ramp_time_s));
        }
        let k = self.over.map_or(base, |o| o.at(t));
        let ls = leg_state(m);
        let x = match self.p.law.as_str() {
            "position" => Ok(self.p.position.actuator_setpoint_m),
            "sfa" => StiffnessLaw::SurfaceFit(&self.sfa).x_d_star_m(k, &ls),
            _ => StiffnessLaw::TorqueBalance(&self.tba).x_d_star_m(k, &ls),
        };
        let x_d = match x {
            Ok(x) => x,
            Err(e) => {
                // In flight the knee angle is the free one; a refused law holds the measured x_d.
                self.law_failures += 1;
                if self.law_failures == 1 || self.law_failures.is_power_of_two() {
                    io.warn(format!(
                        "{} law refused at t = {t:.4} s ({e}); holding x_d = {:.4} m ({} so far)",
                        self.p.law, m.actuator_m, self.law_failures
                    ));
                }
                m.actuator_m
            }
        };
        self.last_k = k;
        self.send(tick, io, x_d, k);
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, m: Option<&VirtualLegState>, io: &mut Io<'_>) {
        // Stiffness commands still due stay pending: they apply at the next computed tick.
        self.count(io);
        let x_d = match (self.p.law.as_str(), m, self.last_x_d) {
            ("position", _, _) => self.p.position.actuator_setpoint_m,
            (_, Some(m), _) => m.actuator_m,
            (_, None, Some(x)) => x,
            (_, None, None) => self.p.position.actuator_setpoint_m,
        };
        self.send(tick, io, x_d, self.last_k);
    }

    fn params_changed(&mut self, p: &LegNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        // The source decides the inputs and the model the fits: both stay as started.
        let fixed = p.stiffness.source != self.p.stiffness.source || p.model != self.p.model;
        let (source, model) = (self.p.stiffness.source.clone(), self.p.model);
        self.p = p.clone();
        (self.p.stiffness.source, self.p.model) = (source, model);
        Ok(Some(format!(
            "parameters updated: law {}, stiffness from {}{}",
            self.p.law,
            self.p.stiffness.source,
            if fixed { " (stiffness.source and model apply at the next start)" } else { "" }
        )))
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "commands_sent": self.answered,
            "law": self.p.law,
            "last_stiffness_n_per_m": self.last_k,
            "refused_stiffness_commands": self.refused_commands,
            "law_failures": self.law_failures,
            "touchdown_s": self.touchdown_s,
            "ramp_done_s": self.ramp_done_s,
            "upstream_timeouts": self.upstream_timeouts,
            "upstream_refused": self.upstream_refused,
        })
    }
}
