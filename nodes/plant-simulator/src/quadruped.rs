//! The quadruped plant node (seed 002): `sim_plant::quadruped::QuadrupedPlant` — the planar 0.396 kg
//! robot on four compliant laminate legs (S1/S2/S3), 8 servos, Coulomb ground μ = 0.39 — as a
//! message ↔ physics adapter. Publishes `state` (`tendon_msgs/msg/QuadrupedState`), reads
//! `joint_command` (`sensor_msgs/msg/JointState`, 8 positions: hips FL FR RL RR then knees FL FR RL
//! RR, by `name` if names are given — see [`JOINT_NAMES`] — else by position).
//!
//! Before t = 0 the robot settles for `settle_s` (simulated) on `initial_joint_commands_rad`, so runs
//! start from a standing robot. A command with a wrong length, an unknown name or a non-finite value
//! is refused (logged, counted) and the safe command applies (`hold_last`; `zero` = all servos to 0).
//! The run ends early if the robot falls (|pitch| > 1.2 rad or hips below 1 cm).
//!
//! Run-time leg change (`leg_variant_source: upstream`): a second lockstep input
//! `leg_variant_command` (`tendon_msgs/msg/LegVariantCommand`, one per tick, e.g. from the
//! stiffness scheduler's `frequency` profile). A new variant is put on one leg at a time, each at
//! its first plant step with that foot off the ground (as a variable-stiffness leg changes stiffness
//! in swing: no loaded spring jumps), or after `leg_change_timeout_s` in contact (a leg that never
//! lifts, e.g. pronking at 1 Hz). `state.leg_variant` reads "mixed" while legs differ.

use serde::{Deserialize, Serialize};
use sim_plant::quadruped::{cost_of_transport, LegVariant, QuadrupedInput, QuadrupedParams, QuadrupedPlant, QuadrupedState as PlantState};
use tendon_contract::{
    plant::{
        Backend, Binder, LockstepParams, LoopParams, Mode, Out, Outbox, Plant, PlantParams, PlantTick, RealtimeLoopParams, SafeCommand,
    },
    LogLine,
};
use tendon_msgs::{
    msg::{LegVariantCommand, QuadrupedState},
    sensor_msgs::msg::JointState,
};

/// Joint names accepted in `JointState.name`, in command order.
pub const JOINT_NAMES: [&str; 8] = ["fl_hip", "fr_hip", "rl_hip", "rr_hip", "fl_knee", "fr_knee", "rl_knee", "rr_knee"];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub enum Variant {
    /// Baseline springs (seed 002 §V-A).
    S1,
    /// Half-width series and parallel springs.
    S2,
    /// Full-thickness series spring, no parallel spring.
    S3,
    /// Use `quadruped.springs` as given.
    #[serde(rename = "custom")]
    Custom,
}

/// Where the leg variant comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum VariantSource {
    /// `leg_variant` for the whole run.
    Fixed,
    /// `leg_variant` at start, then `leg_variant_command` (a lockstep input: the plant waits for it).
    Upstream,
}

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct QuadrupedPlantParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    pub mode: Mode,
    /// Integration rate, Hz; sets `quadruped.time_step_s` (10 kHz: the plant's stiff contacts), so
    /// its range is that of the step, [1e-9, 1e-3] s.
    #[schemars(range(min = 1e3, max = 1e9))]
    pub plant_rate_hz: f64,
    /// State publication rate, Hz: a divisor of plant_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides plant_rate_hz (a whole number of plant steps per state)"))]
    pub publish_rate_hz: f64,
    /// The CPG's rate (seed 002: 100 Hz).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    pub command_rate_hz: f64,
    /// /clock rate, Hz: a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    pub clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s. 0 = run until stopped.
    #[schemars(range(min = 0.0))]
    pub sim_duration_s: f64,
    /// Lockstep: the command wait, the safe command and the start barrier.
    pub lockstep: LockstepParams,
    /// Real time: the command watchdog (maximum command age, what applies when a command is too old).
    pub realtime: RealtimeLoopParams,
    /// S1 | S2 | S3 (seed 002 §V-A springs, `sim_plant::quadruped::LegVariant`) | custom.
    pub leg_variant: Variant,
    /// fixed | upstream (run-time changes from `leg_variant_command`).
    pub leg_variant_source: VariantSource,
    /// Upstream: a leg still in contact this long after a change was asked gets it anyway, s.
    #[schemars(range(min = 0.0, max = 10.0))]
    pub leg_change_timeout_s: f64,
    /// Simulated settling time before t = 0, s, on `initial_joint_commands_rad`.
    #[schemars(range(min = 0.0, max = 60.0))]
    pub settle_s: f64,
    /// 8 servo angles, rad, held while settling (default: Table I trot offsets, knees 0).
    #[schemars(extend("x-constraints" = "8 values: hips FL FR RL RR, then knees"))]
    pub initial_joint_commands_rad: Vec<f64>,
    /// Body, legs, springs (overwritten by `leg_variant` unless `custom`), servos, contact
    /// (`time_step_s` is overwritten by 1/plant_rate_hz).
    pub quadruped: QuadrupedParams,
}

impl Default for QuadrupedPlantParams {
    fn default() -> Self {
        QuadrupedPlantParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 10_000.0,
            publish_rate_hz: 100.0,
            command_rate_hz: 100.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            lockstep: LockstepParams::default(),
            realtime: RealtimeLoopParams::default(),
            leg_variant: Variant::S1,
            leg_variant_source: VariantSource::Fixed,
            leg_change_timeout_s: 0.5,
            settle_s: 0.5,
            initial_joint_commands_rad: vec![0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0],
            quadruped: QuadrupedParams::default(),
        }
    }
}

impl QuadrupedPlantParams {
    /// The plant parameters in force: variant springs, time step from `plant_rate_hz`.
    pub fn plant_params(&self) -> QuadrupedParams {
        let mut q = self.quadruped;
        match self.leg_variant {
            Variant::S1 => q.springs = LegVariant::S1.springs(),
            Variant::S2 => q.springs = LegVariant::S2.springs(),
            Variant::S3 => q.springs = LegVariant::S3.springs(),
            Variant::Custom => {}
        }
        q.time_step_s = 1.0 / self.plant_rate_hz;
        q
    }

    /// The 8 settling servo angles, checked.
    pub fn initial_commands(&self) -> Result<[f64; 8], String> {
        let v: [f64; 8] = self
            .initial_joint_commands_rad
            .clone()
            .try_into()
            .map_err(|v: Vec<f64>| format!("initial_joint_commands_rad needs 8 values, got {}", v.len()))?;
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(format!("initial_joint_commands_rad has a non-finite value {x}"));
        }
        Ok(v)
    }
}

impl PlantParams for QuadrupedPlantParams {
    fn loop_params(&self) -> LoopParams {
        tendon_contract::loop_params!(self)
    }
    fn validate(&self) -> Result<(), String> {
        self.plant_params().validate().map_err(|e| e.to_string())?;
        if !(self.leg_change_timeout_s.is_finite() && (0.0..=10.0).contains(&self.leg_change_timeout_s)) {
            return Err(format!("leg_change_timeout_s must be in [0, 10], got {}", self.leg_change_timeout_s));
        }
        if !(self.settle_s.is_finite() && (0.0..=60.0).contains(&self.settle_s)) {
            return Err(format!("settle_s must be in [0, 60], got {}", self.settle_s));
        }
        self.initial_commands().map(|_| ())
    }
}

fn variant_label(v: Variant) -> &'static str {
    match v {
        Variant::S1 => "S1",
        Variant::S2 => "S2",
        Variant::S3 => "S3",
        Variant::Custom => "custom",
    }
}

fn parse_leg_variant(s: &str) -> Result<LegVariant, String> {
    match s {
        "S1" => Ok(LegVariant::S1),
        "S2" => Ok(LegVariant::S2),
        "S3" => Ok(LegVariant::S3),
        _ => Err(format!("unknown leg variant '{s}' (S1 | S2 | S3)")),
    }
}

/// The 8 positions of a JointState in command order (by name if named).
fn commands_of(c: &JointState) -> Result<[f64; 8], String> {
    if c.position.len() != 8 {
        return Err(format!("joint_command needs 8 positions, got {}", c.position.len()));
    }
    let mut out = [0.0; 8];
    if c.name.is_empty() {
        out.copy_from_slice(&c.position);
    } else {
        if c.name.len() != 8 {
            return Err(format!("joint_command has {} names for 8 positions", c.name.len()));
        }
        let mut seen = [false; 8];
        for (n, &x) in c.name.iter().zip(&c.position) {
            let j = JOINT_NAMES.iter().position(|k| k == n).ok_or(format!("unknown joint name '{n}' (known: {JOINT_NAMES:?})"))?;
            out[j] = x;
            seen[j] = true;
        }
        if !seen.iter().all(|&s| s) {
            return Err("joint_command names repeat a joint".into());
        }
    }
    if let Some((j, x)) = out.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(format!("joint {} command {x} is not finite", JOINT_NAMES[j]));
    }
    Ok(out)
}

fn state_msg(tick: &PlantTick, label: &str, p: &QuadrupedParams, s: &PlantState) -> QuadrupedState {
    let four = |f: &dyn Fn(usize) -> f64| [0, 1, 2, 3].map(f);
    QuadrupedState {
        header: tick.header("base"),
        leg_variant: label.to_string(),
        body_x_m: s.body_x_m,
        body_z_m: s.body_z_m,
        body_pitch_rad: s.body_pitch_rad,
        body_vx_m_per_s: s.body_vx_m_per_s,
        body_vz_m_per_s: s.body_vz_m_per_s,
        body_pitch_rate_rad_per_s: s.body_pitch_rate_rad_per_s,
        joint_position_rad: s.joint_positions_rad(p),
        joint_velocity_rad_per_s: s.joint_velocities_rad_per_s(p),
        servo_torque_nm: s.servo_torque_nm,
        crank_rad: s.crank_rad,
        series_deflection_rad: four(&|i| s.crank_rad[i] - s.knee_input_rad[i]),
        foot_contact: s.in_contact,
        foot_force_x_n: four(&|i| s.foot_force_n[i][0]),
        foot_force_z_n: four(&|i| s.foot_force_n[i][1]),
        positive_servo_work_j: s.positive_servo_work_j,
    }
}

/// The quadruped plant node: the plant, the servo commands and the run-time leg changes.
#[derive(Debug)]
pub struct QuadrupedPlantNode {
    plant: QuadrupedPlant,
    input: QuadrupedInput,
    label: String,
    state: Out<QuadrupedState>,
    start: PlantState,
    max_height_m: f64,
    /// Per leg: the variant it wears (None = custom springs).
    worn: [Option<LegVariant>; 4],
    /// A requested variant and the plant time it was asked at; legs not yet wearing it get it in swing.
    pending: Option<(LegVariant, f64)>,
    leg_change_timeout_s: f64,
    /// (plant time s, leg, variant, foot in the air) of every swap.
    changes: Vec<(f64, usize, &'static str, bool)>,
    logs: Vec<LogLine>,
    said: String,
}

impl QuadrupedPlantNode {
    fn apply(&mut self, c: &JointState) -> Result<(), String> {
        self.input.joint_commands_rad = commands_of(c)?;
        Ok(())
    }

    fn safe(&mut self, safe: SafeCommand) {
        if safe == SafeCommand::Zero {
            self.input.joint_commands_rad = [0.0; 8];
        }
    }

    fn apply_variant(&mut self, c: &LegVariantCommand) -> Result<(), String> {
        let v = parse_leg_variant(&c.leg_variant)?;
        let target = self.pending.map(|(pv, _)| pv);
        if target != Some(v) && !(target.is_none() && self.worn.iter().all(|w| *w == Some(v))) {
            self.logs.push(LogLine::Info(format!(
                "leg variant {} asked at t = {:.3} s (f = {:.2} Hz, predicted {:.3} m/s): each leg changes in swing",
                v.label(),
                self.plant.state().time_s - self.start.time_s,
                c.frequency_hz,
                c.predicted_speed_m_per_s
            )));
            self.pending = Some((v, self.plant.state().time_s));
        }
        Ok(())
    }

    /// No safe leg change: the legs keep what they wear (and any change under way goes on).
    fn safe_variant(&mut self, _safe: SafeCommand) {}

    /// Puts the pending variant on every leg that is in the air (or has waited too long).
    fn swap_legs(&mut self) -> Result<(), String> {
        let Some((v, asked_s)) = self.pending else { return Ok(()) };
        let s = *self.plant.state();
        let overdue = s.time_s - asked_s >= self.leg_change_timeout_s;
        for leg in 0..4 {
            if self.worn[leg] != Some(v) && (!s.in_contact[leg] || overdue) {
                self.plant.set_leg_springs(leg, v.springs()).map_err(|e| e.to_string())?;
                self.worn[leg] = Some(v);
                self.changes.push((s.time_s - self.start.time_s, leg, v.label(), !s.in_contact[leg]));
            }
        }
        if self.worn.iter().all(|w| *w == Some(v)) {
            self.pending = None;
            self.label = v.label().to_string();
        } else {
            self.label = "mixed".into();
        }
        Ok(())
    }
}

impl Plant for QuadrupedPlantNode {
    type Params = QuadrupedPlantParams;

    fn new<B: Backend>(p: &QuadrupedPlantParams, b: &mut Binder<'_, Self, B>) -> Result<Self, String> {
        let qp = p.plant_params();
        let initial = p.initial_commands()?;
        let plant = QuadrupedPlant::settled(qp, &initial, p.settle_s).map_err(|e| format!("quadruped plant settling: {e}"))?;
        let s0 = *plant.state();
        let label = variant_label(p.leg_variant).to_string();
        let said = format!(
            "quadruped plant: legs {label} (k_s {} N m/rad), {} kg, settled {} s to hip height {:.4} m, {} Hz integration, {} Hz commands",
            qp.springs.series_stiffness_nm_per_rad, qp.body.mass_kg, p.settle_s, s0.body_z_m, p.plant_rate_hz, p.command_rate_hz
        );
        let state = b.output::<QuadrupedState>("state")?;
        let worn = [match p.leg_variant {
            Variant::S1 => Some(LegVariant::S1),
            Variant::S2 => Some(LegVariant::S2),
            Variant::S3 => Some(LegVariant::S3),
            Variant::Custom => None,
        }; 4];
        b.command::<JointState>("joint_command", Self::apply, Self::safe)?;
        if p.leg_variant_source == VariantSource::Upstream {
            b.command::<LegVariantCommand>("leg_variant_command", Self::apply_variant, Self::safe_variant)?;
        }
        Ok(QuadrupedPlantNode {
            plant,
            input: QuadrupedInput { joint_commands_rad: initial, external_force_n: [0.0; 2] },
            label,
            state,
            start: s0,
            max_height_m: s0.body_z_m,
            worn,
            pending: None,
            leg_change_timeout_s: p.leg_change_timeout_s,
            changes: Vec::new(),
            logs: Vec::new(),
            said,
        })
    }

    fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String> {
        let s = *self.plant.state();
        self.max_height_m = self.max_height_m.max(s.body_z_m);
        out.publish(&self.state, state_msg(tick, &self.label, self.plant.params(), &s));
        Ok(())
    }

    fn step(&mut self, _dt_s: f64) -> Result<(), String> {
        // dt is the plant's own time_step_s (= 1/plant_rate_hz, set at start).
        self.swap_legs()?;
        self.plant.step(&self.input).map_err(|e| e.to_string())
    }

    fn finished(&self) -> Option<String> {
        let s = self.plant.state();
        if s.body_pitch_rad.abs() > 1.2 || s.body_z_m < 0.01 {
            Some(format!("robot fell (pitch {:.3} rad, hip height {:.4} m)", s.body_pitch_rad, s.body_z_m))
        } else {
            None
        }
    }

    fn describe(&self) -> String {
        self.said.clone()
    }

    fn summary(&self) -> serde_json::Value {
        let (s, p) = (self.plant.state(), self.plant.params());
        let t = s.time_s - self.start.time_s;
        let v = if t > 0.0 { (s.body_x_m - self.start.body_x_m) / t } else { 0.0 };
        let pw = if t > 0.0 { (s.positive_servo_work_j - self.start.positive_servo_work_j) / t } else { 0.0 };
        serde_json::json!({
            "leg_variant": self.label,
            "distance_m": s.body_x_m - self.start.body_x_m,
            "average_speed_m_per_s": v,
            "average_positive_servo_power_w": pw,
            "cost_of_transport": cost_of_transport(pw, p.body.mass_kg, p.gravity_m_per_s2, v),
            "max_hip_height_m": self.max_height_m,
            "standing_hip_height_m": self.start.body_z_m,
            "leg_changes": self.changes.iter().map(|(t, leg, v, air)| serde_json::json!({"t_s": t, "leg": leg, "variant": v, "in_air": air})).collect::<Vec<_>>(),
        })
    }

    fn drain_logs(&mut self) -> Vec<LogLine> {
        std::mem::take(&mut self.logs)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking
mod tests {
    use super::*;
    use crate::testing::{stamped, Rig};
    use std::any::Any;
    use tendon_contract::plant::Recorded;

    type Make = Box<dyn FnOnce(i64) -> Box<dyn Any + Send>>;
    fn on<C: tendon_contract::Msg>(idx: usize, c: C) -> (usize, Make) {
        (idx, Box::new(move |t| Box::new(stamped(c, t)) as Box<dyn Any + Send>))
    }
    fn joints(q: [f64; 8]) -> JointState {
        JointState { position: q.to_vec(), ..JointState::default() }
    }
    const TROT: [f64; 8] = [0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0];

    #[test]
    fn joint_commands_by_position_or_by_name() {
        let q = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        assert_eq!(commands_of(&joints(q)), Ok(q));
        let mut named = joints(q);
        named.name = JOINT_NAMES.iter().rev().map(|s| s.to_string()).collect();
        assert_eq!(commands_of(&named), Ok([8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]), "names reorder");
        let bad = |c: JointState| commands_of(&c).unwrap_err();
        assert_eq!(bad(JointState { position: vec![0.0; 7], ..JointState::default() }), "joint_command needs 8 positions, got 7");
        let mut c = named.clone();
        c.name[0] = "tail".into();
        assert!(bad(c).starts_with("unknown joint name 'tail'"));
        let mut c = named.clone();
        c.name[0] = c.name[1].clone();
        assert_eq!(bad(c), "joint_command names repeat a joint");
        let mut c = joints(q);
        c.position[5] = f64::NAN;
        assert_eq!(bad(c), "joint fr_knee command NaN is not finite");
    }

    #[test]
    fn the_state_message_is_the_physics_state_and_zero_drops_every_servo_to_0() {
        let p = QuadrupedPlantParams {
            lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() },
            ..QuadrupedPlantParams::default()
        };
        let mut r = Rig::<QuadrupedPlantNode>::new(&p);
        r.tick(Some(joints(TROT)));
        let m = r.peek::<QuadrupedState>(0).remove(0);
        let n = r.engine.plant();
        let s = *n.plant.state();
        assert_eq!(
            [m.body_x_m, m.body_z_m, m.body_pitch_rad, m.body_vx_m_per_s],
            [s.body_x_m, s.body_z_m, s.body_pitch_rad, s.body_vx_m_per_s]
        );
        assert_eq!(m.joint_position_rad, s.joint_positions_rad(n.plant.params()));
        assert_eq!(m.foot_contact, s.in_contact);
        assert_eq!(m.leg_variant, "S1");
        assert_eq!(tendon_msgs::time_to_ns(&m.header.stamp), 10_000_000, "100 Hz publish");
        assert_eq!(n.input.joint_commands_rad, TROT);
        let logs = r.tick(Some(JointState { position: vec![0.0; 3], ..JointState::default() }));
        assert!(format!("{logs:?}").contains("joint_command needs 8 positions, got 3"));
        assert_eq!(r.engine.plant().input.joint_commands_rad, [0.0; 8]);
    }

    /// A standing robot never lifts a foot, so an asked variant goes on every leg once
    /// `leg_change_timeout_s` has passed in contact.
    #[test]
    fn an_upstream_leg_variant_goes_on_each_leg_in_swing_or_after_the_timeout() {
        let p = QuadrupedPlantParams {
            leg_variant_source: VariantSource::Upstream,
            leg_change_timeout_s: 0.02,
            ..QuadrupedPlantParams::default()
        };
        let mut rec = Recorded::default();
        tendon_contract::plant::PlantEngine::<QuadrupedPlantNode>::new(&p, &mut rec).expect("engine");
        assert_eq!(rec.inputs, ["joint_command", "leg_variant_command"]);
        let mut r = Rig::<QuadrupedPlantNode>::new(&p);
        let ask = |v: &str| LegVariantCommand { leg_variant: v.into(), frequency_hz: 3.0, ..LegVariantCommand::default() };
        let logs = r.tick_inputs(vec![on(0, joints(TROT)), on(1, ask("S3"))]);
        assert_eq!(
            logs,
            [LogLine::Info("leg variant S3 asked at t = 0.000 s (f = 3.00 Hz, predicted 0.000 m/s): each leg changes in swing".into())]
        );
        assert_eq!(r.peek::<QuadrupedState>(0)[0].leg_variant, "mixed", "asked, not yet on every leg");
        for _ in 0..3 {
            let logs = r.tick_inputs(vec![on(0, joints(TROT)), on(1, ask("S3"))]);
            assert!(logs.is_empty(), "asking again says nothing: {logs:?}");
        }
        assert_eq!(r.peek::<QuadrupedState>(0)[0].leg_variant, "S3");
        let s = r.engine.summary(serde_json::Map::new());
        let changes = s["leg_changes"].as_array().cloned().unwrap_or_default();
        assert_eq!(changes.len(), 4);
        for c in &changes {
            assert_eq!((c["variant"].as_str(), c["in_air"].as_bool()), (Some("S3"), Some(false)));
            let t = c["t_s"].as_f64().unwrap_or(0.0);
            assert!((t - 0.02).abs() < 1.5e-4, "changed at the timeout, t = {t}");
        }
        let logs = r.tick_inputs(vec![on(0, joints(TROT)), on(1, ask("S7"))]);
        assert!(format!("{logs:?}").contains("unknown leg variant 'S7' (S1 | S2 | S3)"));
        assert_eq!(r.engine.counters().rejected, 1);
    }
}
