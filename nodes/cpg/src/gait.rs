//! CPG gait node (`cpg_node`, seed 002 §III): `state` → [`cpg::Cpg`] → `joint_command` + `cpg_state`.
//!
//! Answers each plant state on its tick grid (`rate_hz`, 100 Hz = the paper's rate) with the 8 servo
//! angle commands as `sensor_msgs/msg/JointState` stamped with the state's t_k (names fl_hip … rr_knee,
//! hips then knees) and its phases as `tendon_msgs/msg/CpgState`; then steps the CPG by 1/rate_hz.
//! The CPG is open loop: the state only sets the ticks (its content is not read, so a bad one changes
//! nothing: input policy `hold_last`). The gait and the CPG targets p_d come from the parameters
//! (`gait`, `table_i`, `leg_variant`, `cpg.*`; Table I trot 4 Hz by default), from `gait_command`
//! (`tendon_msgs/msg/GaitCommand`, any time, applied at the next tick) and from the optional scheduled
//! switch (`switch.*`, deterministic in lockstep). Eq. (6) smooths every change, so no command jumps a
//! phase. A command that fails validation is refused with its reason and the targets stay.
//!
//! Safe output (the real-time watchdog, or a state refused under policy `safe`): the present joint
//! commands, without stepping the CPG, so the servos hold their angles and the gait resumes in phase.

use cpg::{CouplingPreset, Cpg, CpgOutput, CpgParams, Gait, GaitCommand as CpgGaitCommand, LegVariant, PerLeg};
use serde::{Deserialize, Serialize};
use tendon_contract::{Backend, Binder, Controller, In, InputSpec, Io, Out, OutputSpec, Policy, RunParams, Tick};
use tendon_msgs::{
    msg::{CpgState, GaitCommand, QuadrupedState},
    sensor_msgs::msg::JointState,
    std_msgs::msg::Header,
};

pub const JOINT_NAMES: [&str; 8] = ["fl_hip", "fr_hip", "rl_hip", "rr_hip", "fl_knee", "fr_knee", "rl_knee", "rr_knee"];

/// A gait switch at a simulated time (lockstep: exact and repeatable).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SwitchParams {
    /// Time of the switch counted from the first state, s; < 0 = no switch.
    pub at_s: f64,
    /// Gait after the switch.
    #[schemars(extend("enum" = ["pronk", "trot", "bound", "pace", "walk"]))]
    pub gait: String,
    /// f after the switch, Hz (with `table_i`, Table I's preset at this f).
    #[schemars(extend("x-constraints" = "at_s >= 0: a valid CPG frequency (with table_i, one of Table I’s)"))]
    pub frequency_hz: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CpgNodeParams {
    /// pronk | trot | bound | pace | walk.
    #[schemars(extend("enum" = ["pronk", "trot", "bound", "pace", "walk"]))]
    pub gait: String,
    /// S1 | S2 | S3 ("" = S1): which leg's Table I trot o_r to use.
    #[schemars(extend("enum" = ["S1", "S2", "S3", ""]))]
    pub leg_variant: String,
    /// true: the targets are Table I's preset for (gait, cpg.frequency_hz, leg_variant) — pronk for
    /// pronk, the trot row for every other gait — with `cpg`'s two gains; false: `cpg.*` as given.
    pub table_i: bool,
    /// eq. (1)–(6) parameters (Table I trot 4 Hz, α_φ = 1, α_p = 10).
    pub cpg: CpgParams,
    /// A shipped coupling preset that sets α_φ (`cpg.phase_coupling_gain_per_s`): `paper` (1) or
    /// `fast_switch` (2.55: every gait switch within 1 s, a random start within 5 cycles at 1–4 Hz);
    /// "" = `cpg.phase_coupling_gain_per_s` as given.
    #[schemars(extend("enum" = ["", "paper", "fast_switch"]))]
    pub coupling: String,
    /// An optional gait switch at a simulated time.
    pub switch: SwitchParams,
}

impl Default for CpgNodeParams {
    fn default() -> Self {
        CpgNodeParams {
            gait: "trot".into(),
            leg_variant: "S1".into(),
            table_i: true,
            cpg: CpgParams::default(),
            coupling: String::new(),
            switch: SwitchParams { at_s: -1.0, gait: "trot".into(), frequency_hz: 4.0 },
        }
    }
}

pub fn parse_gait(s: &str) -> Result<Gait, String> {
    match s {
        "pronk" => Ok(Gait::Pronk),
        "trot" => Ok(Gait::Trot),
        "bound" => Ok(Gait::Bound),
        "pace" => Ok(Gait::Pace),
        "walk" => Ok(Gait::Walk),
        _ => Err(format!("unknown gait '{s}' (pronk | trot | bound | pace | walk)")),
    }
}

pub fn gait_name(g: Gait) -> &'static str {
    match g {
        Gait::Pronk => "pronk",
        Gait::Trot => "trot",
        Gait::Bound => "bound",
        Gait::Pace => "pace",
        Gait::Walk => "walk",
    }
}

fn parse_variant(s: &str) -> Result<LegVariant, String> {
    match s {
        "S1" | "" => Ok(LegVariant::S1),
        "S2" => Ok(LegVariant::S2),
        "S3" => Ok(LegVariant::S3),
        _ => Err(format!("unknown leg variant '{s}' (S1 | S2 | S3)")),
    }
}

/// Table I's preset for a gait at f, keeping the gains of `gains`.
pub fn table_i(gait: Gait, f_hz: f64, legs: LegVariant, gains: &CpgParams) -> Result<CpgParams, String> {
    let mut p = match gait {
        Gait::Pronk => CpgParams::table_i_pronk(f_hz),
        _ => CpgParams::table_i_trot(f_hz, legs).map_err(|e| e.to_string())?,
    };
    p.phase_coupling_gain_per_s = gains.phase_coupling_gain_per_s;
    p.smoothing_rate_per_s = gains.smoothing_rate_per_s;
    Ok(p)
}

/// `coupling` as a preset; "" = none.
fn parse_coupling(s: &str) -> Result<Option<CouplingPreset>, String> {
    match s {
        "" => Ok(None),
        _ => CouplingPreset::ALL.into_iter().find(|c| c.name() == s).map(Some).ok_or_else(|| {
            let names: Vec<&str> = CouplingPreset::ALL.iter().map(|c| c.name()).collect();
            format!("unknown coupling preset '{s}' ({} or \"\")", names.join(" | "))
        }),
    }
}

impl CpgNodeParams {
    /// `cpg` with the coupling preset applied.
    fn gains(&self) -> Result<CpgParams, String> {
        Ok(match parse_coupling(&self.coupling)? {
            Some(preset) => self.cpg.with_coupling(preset),
            None => self.cpg,
        })
    }

    /// The gait and targets these parameters ask for.
    pub fn targets(&self) -> Result<(Gait, CpgParams), String> {
        let gait = parse_gait(&self.gait)?;
        let legs = parse_variant(&self.leg_variant)?;
        let gains = self.gains()?;
        let p = if self.table_i { table_i(gait, gains.frequency_hz, legs, &gains)? } else { gains };
        p.validate().map_err(|e| e.to_string())?;
        Ok((gait, p))
    }

    pub fn switch_targets(&self) -> Result<Option<(f64, Gait, CpgParams)>, String> {
        if self.switch.at_s < 0.0 {
            return Ok(None);
        }
        let gait = parse_gait(&self.switch.gait)?;
        let legs = parse_variant(&self.leg_variant)?;
        let gains = self.gains()?;
        let p = if self.table_i {
            table_i(gait, self.switch.frequency_hz, legs, &gains)?
        } else {
            CpgParams { frequency_hz: self.switch.frequency_hz, ..gains }
        };
        p.validate().map_err(|e| e.to_string())?;
        Ok(Some((self.switch.at_s, gait, p)))
    }
}

/// Applies a `GaitCommand` to the current targets; the result is validated as a whole. A field below
/// 0 keeps the current target (NaN never gets here: the input policy refuses non-finite commands).
pub fn apply_gait_command(c: &GaitCommand, gait: Gait, current: &CpgParams) -> Result<(Gait, CpgParams), String> {
    let gait = if c.gait.is_empty() { gait } else { parse_gait(&c.gait)? };
    let legs = parse_variant(&c.leg_variant)?;
    let keep = |x: f64| x.is_nan() || x < 0.0;
    let mut p = *current;
    if c.use_table_i {
        let f = if keep(c.frequency_hz) { current.frequency_hz } else { c.frequency_hz };
        p = table_i(gait, f, legs, current)?;
    }
    if !keep(c.frequency_hz) {
        p.frequency_hz = c.frequency_hz;
    }
    if !keep(c.duty_factor) {
        p.duty_factor = c.duty_factor;
    }
    if !keep(c.knee_retraction_timing_fraction) {
        p.knee_retraction_timing_fraction = c.knee_retraction_timing_fraction;
    }
    if c.set_joint_shape {
        p.hip_amplitude_rad = PerLeg::from_array(c.hip_amplitude_rad);
        p.hip_offset_rad = PerLeg::from_array(c.hip_offset_rad);
        p.knee_amplitude_rad = PerLeg::from_array(c.knee_amplitude_rad);
        p.knee_offset_rad = PerLeg::from_array(c.knee_offset_rad);
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok((gait, p))
}

pub fn cpg_state_msg(stamp: &Header, gait: Gait, cpg: &Cpg, out: &CpgOutput) -> CpgState {
    let s = cpg.smoothed();
    CpgState {
        header: stamp.clone(),
        gait: gait_name(gait).into(),
        phases_rad: out.phases_rad,
        stance: out.stance,
        phase_offsets_rad: s.phase_offsets_rad,
        frequency_hz: s.frequency_hz,
        duty_factor: s.duty_factor,
        knee_retraction_timing_fraction: s.knee_retraction_timing_fraction,
        joint_commands_rad: out.joint_commands_rad(),
    }
}

/// The node: the oscillator, its targets and what the messages set.
#[derive(Debug)]
pub struct CpgNode {
    cpg: Cpg,
    gait: Gait,
    target: CpgParams,
    switch: Option<(f64, Gait, CpgParams)>,
    /// The CPG's step, ns: 1/rate_hz in both modes (the paper's fixed-rate oscillator).
    period_ns: i64,
    gait_in: In<GaitCommand>,
    joints: Out<JointState>,
    status: Out<CpgState>,
    answered: u64,
    switches: u64,
    refused: u64,
    refused_steps: u64,
}

impl CpgNode {
    fn set_targets(&mut self, g: Gait, t: CpgParams) {
        if g != self.gait {
            self.switches += 1;
        }
        (self.gait, self.target) = (g, t);
    }

    /// The commands for [t_k, t_k+1): the CPG's output at t_k.
    fn send(&mut self, tick: &Tick, io: &mut Io<'_>) {
        let out = self.cpg.output();
        let js = JointState {
            header: tick.header.clone(),
            name: JOINT_NAMES.iter().map(|n| n.to_string()).collect(),
            position: out.joint_commands_rad().to_vec(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        io.publish(&self.joints, js);
        io.publish(&self.status, cpg_state_msg(&tick.header, self.gait, &self.cpg, &out));
        self.answered += 1;
    }
}

impl Controller for CpgNode {
    const NAME: &'static str = "cpg";
    type Params = CpgNodeParams;
    type State = QuadrupedState;

    fn run_defaults() -> RunParams {
        // 100 Hz: the paper's microcontroller rate. The state only ticks the open-loop CPG, so a bad
        // one is no reason to stop it (hold_last); a bad gait command is ignored, the targets stay.
        RunParams::at(cpg::PAPER_RATE_HZ).input("state", Policy::HoldLast).input("gait_command", Policy::HoldLast)
    }

    /// rate_hz: at least 1 / MAX_DT_S (the CPG's longest step), as `validate` says.
    fn run_schema() -> Vec<(&'static str, serde_json::Value)> {
        vec![("rate_hz", serde_json::json!({ "minimum": 1.0 / cpg::MAX_DT_S }))]
    }

    fn validate(p: &CpgNodeParams, run: &RunParams) -> Result<(), String> {
        let period = run.period_ns()?;
        if period as f64 * 1e-9 > cpg::MAX_DT_S {
            return Err(format!("rate_hz {} is below {} Hz (the CPG's longest step)", run.rate_hz, 1.0 / cpg::MAX_DT_S));
        }
        if !p.switch.at_s.is_finite() {
            return Err(format!("switch.at_s must be finite, got {}", p.switch.at_s));
        }
        p.targets()?;
        p.switch_targets()?;
        Ok(())
    }

    fn new<B: Backend>(p: &CpgNodeParams, run: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        let (gait, target) = p.targets()?;
        Ok(CpgNode {
            cpg: Cpg::new(&target, &CpgGaitCommand { gait }).map_err(|e| e.to_string())?,
            gait,
            target,
            switch: p.switch_targets()?,
            period_ns: run.period_ns()?,
            gait_in: b.input(InputSpec::command("gait_command"))?,
            joints: b.output(OutputSpec::answer("joint_command"))?,
            // Beside the answer, for the scheduler and the bag; the start does not wait for a reader.
            status: b.output(OutputSpec::status("cpg_state"))?,
            answered: 0,
            switches: 0,
            refused: 0,
            refused_steps: 0,
        })
    }

    fn describe(&self) -> String {
        let t = &self.target;
        format!(
            "{} f = {} Hz d = {} o_r = {} (α_φ = {}, α_p = {})",
            gait_name(self.gait),
            t.frequency_hz,
            t.duty_factor,
            t.knee_retraction_timing_fraction,
            t.phase_coupling_gain_per_s,
            t.smoothing_rate_per_s
        )
    }

    fn update(&mut self, tick: &Tick, _: &QuadrupedState, io: &mut Io<'_>) -> Result<(), String> {
        for c in io.take(&self.gait_in) {
            match apply_gait_command(&c, self.gait, &self.target) {
                Ok((g, t)) => {
                    io.info(format!(
                        "gait command: {} -> {}, f {} -> {} Hz",
                        gait_name(self.gait),
                        gait_name(g),
                        self.target.frequency_hz,
                        t.frequency_hz
                    ));
                    self.set_targets(g, t);
                }
                Err(e) => {
                    self.refused += 1;
                    io.warn(format!("refused gait command (gait '{}'): {e}; keeping {}", c.gait, gait_name(self.gait)));
                }
            }
        }
        if let Some((at_s, g, t)) = self.switch {
            if tick.elapsed_s >= at_s - 1e-9 {
                io.info(format!(
                    "scheduled switch at t = {:.3} s: {} -> {} f = {} Hz",
                    at_s,
                    gait_name(self.gait),
                    gait_name(g),
                    t.frequency_hz
                ));
                self.set_targets(g, t);
                self.switch = None;
            }
        }
        self.send(tick, io);
        // Then advance to t_k+1 (a refused step keeps the phases: the next tick repeats this output).
        if let Err(e) = self.cpg.try_step(&self.target, &CpgGaitCommand { gait: self.gait }, self.period_ns as f64 * 1e-9) {
            self.refused_steps += 1;
            io.warn(format!("CPG step at t = {:.6} s refused: {e} ({} so far)", tick.t_s(), self.refused_steps));
        }
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, _: Option<&QuadrupedState>, io: &mut Io<'_>) {
        self.send(tick, io);
    }

    fn params_changed(&mut self, p: &CpgNodeParams, run: &RunParams) -> Result<Option<String>, String> {
        // Validated by the parameter server already.
        if let Ok((g, t)) = p.targets() {
            self.set_targets(g, t);
        }
        self.switch = p.switch_targets().unwrap_or(None);
        self.period_ns = run.period_ns().unwrap_or(self.period_ns);
        Ok(Some(format!("parameters updated: {} f = {} Hz", gait_name(self.gait), self.target.frequency_hz)))
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "commands_sent": self.answered,
            "gait": gait_name(self.gait),
            "gait_switches": self.switches,
            "refused_gait_commands": self.refused,
            "refused_steps": self.refused_steps,
            "final_phases_rad": self.cpg.phases_rad(),
            "final_frequency_hz": self.cpg.smoothed().frequency_hz,
        })
    }
}
