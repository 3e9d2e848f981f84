//! The AMASC plant node (seed 001 Fig. 4): `sim_plant::amasc::AmascPlant` as a message ↔ physics
//! adapter. Publishes `state` (`tendon_msgs/msg/AmascState`), reads `command`
//! (`tendon_msgs/msg/AmascCommand`: τ1 and the pretension target).
//!
//! `plant_mode`: `full` (motor torque), `bench` (motor position imposed by `imposed.*`, Fig. 13(b)),
//! `leg_imposed` (leg position imposed by `imposed.*`, Fig. 14), `linear` (Fig. 4(b), `linear_k_eff`).
//! `springs`: `bench` (a1 = 3000 N/m) or `running` (30 000 N/m, §4.3). Effects are off by default.
//! A command for another joint, with a non-finite field or a pretension outside `pretension_range_m`
//! is refused (logged, counted) and the safe command applies: `hold_last`, or `zero` (τ1 = 0, x3
//! held where it is).

use serde::{Deserialize, Serialize};
use sim_plant::amasc::{
    AmascEffects, AmascInput, AmascParams, AmascPlant, AmascState as PlantState, ImposedMotion, PlantMode, SpringLaw, ThreeTermFit,
    BENCH_FIBERGLASS_RATE_N_PER_M, RUNNING_FIBERGLASS_RATE_N_PER_M,
};
use tendon_contract::plant::{
    Backend, Binder, LockstepParams, LoopParams, Mode, Out, Outbox, Plant, PlantParams, PlantTick, RealtimeLoopParams, SafeCommand,
};
use tendon_msgs::msg::{AmascCommand, AmascState};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlantModeName {
    /// Motor torque input, nonlinear springs (Fig. 4(a)).
    Full,
    /// Motor position imposed (`imposed`, Fig. 13(b) bench test), leg free.
    Bench,
    /// Leg angle imposed (`imposed`, the impedance experiment of Fig. 14), motor torque input.
    LegImposed,
    /// F_eff = K_eff(x3) Δx with `linear_k_eff` (Fig. 4(b)), motor torque input.
    Linear,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Springs {
    /// a1 = 3000 N/m (bench; our choice, the rate is not published).
    Bench,
    /// a1 = 30 000 N/m (§4.3 "ten times stiffer" for running).
    Running,
}

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct AmascPlantParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    pub mode: Mode,
    /// Integration rate, Hz (fixed step 1/plant_rate_hz).
    #[schemars(
        range(max = tendon_contract::lockstep::MAX_RATE_HZ),
        extend("exclusiveMinimum" = 0.0, "x-constraints" = "a multiple of publish_rate_hz")
    )]
    pub plant_rate_hz: f64,
    /// State publication rate, Hz: a divisor of plant_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides plant_rate_hz (a whole number of plant steps per state)"))]
    pub publish_rate_hz: f64,
    /// Rate of the command input, Hz: a divisor of publish_rate_hz.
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
    /// Joint name, stamped into every state (frame_id).
    pub joint: String,
    /// Which model runs (sim_plant::amasc::PlantMode).
    pub plant_mode: PlantModeName,
    /// Fiberglass plate rate a1 of the spring law.
    pub springs: Springs,
    /// `K_eff(x3) = a0 + a1 x3 + a2 x3²` of the linear model (default: `ThreeTermFit::BENCH`).
    pub linear_k_eff: ThreeTermFit,
    /// `x3` at t = 0, m (inside `pretension_range_m`).
    #[schemars(extend("x-constraints" = "inside pretension_range_m"))]
    pub initial_pretension_m: f64,
    /// `[min, max]` pretension, m (default [0, 0.12]).
    #[schemars(extend("x-constraints" = "0 <= min < max, 2 max below the spiral pulley’s cable domain"))]
    pub pretension_range_m: [f64; 2],
    /// Constant velocity of the pretension drive (§4.2), m/s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub pretension_rate_limit_m_per_s: f64,
    /// Optional "measured robot" effects, all off by default.
    pub effects: AmascEffects,
    /// Motion imposed on the motor (`bench`) or the leg (`leg_imposed`), cable units.
    pub imposed: ImposedMotion,
}

impl Default for AmascPlantParams {
    fn default() -> Self {
        let a = AmascParams::default();
        AmascPlantParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 5000.0,
            publish_rate_hz: 1000.0,
            command_rate_hz: 1000.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            lockstep: LockstepParams::default(),
            realtime: RealtimeLoopParams::default(),
            joint: "knee".into(),
            plant_mode: PlantModeName::Full,
            springs: Springs::Bench,
            linear_k_eff: ThreeTermFit::BENCH,
            initial_pretension_m: 0.08,
            pretension_range_m: a.pretension_range_m,
            pretension_rate_limit_m_per_s: a.pretension_rate_limit_m_per_s,
            effects: AmascEffects::default(),
            imposed: ImposedMotion::default(),
        }
    }
}

impl AmascPlantParams {
    /// The physics parameters these node parameters select.
    pub fn amasc(&self) -> AmascParams {
        let mut a = AmascParams {
            pretension_range_m: self.pretension_range_m,
            pretension_rate_limit_m_per_s: self.pretension_rate_limit_m_per_s,
            effects: self.effects,
            mode: match self.plant_mode {
                PlantModeName::Full => PlantMode::Full,
                PlantModeName::Bench => PlantMode::Bench,
                PlantModeName::LegImposed => PlantMode::LegImposed,
                PlantModeName::Linear => PlantMode::Linear { k_eff: self.linear_k_eff },
            },
            ..AmascParams::default()
        };
        if let SpringLaw::Pulley { fiberglass_rate_n_per_m, .. } = &mut a.spring {
            *fiberglass_rate_n_per_m = self.fiberglass_rate_n_per_m();
        }
        a
    }

    fn fiberglass_rate_n_per_m(&self) -> f64 {
        match self.springs {
            Springs::Bench => BENCH_FIBERGLASS_RATE_N_PER_M,
            Springs::Running => RUNNING_FIBERGLASS_RATE_N_PER_M,
        }
    }
}

impl PlantParams for AmascPlantParams {
    fn loop_params(&self) -> LoopParams {
        tendon_contract::loop_params!(self)
    }
    fn validate(&self) -> Result<(), String> {
        let a = self.amasc();
        a.validate().map_err(|e| e.to_string())?;
        let [lo, hi] = a.pretension_range_m;
        if !(lo..=hi).contains(&self.initial_pretension_m) {
            return Err(format!("initial_pretension_m {} outside [{lo}, {hi}] m", self.initial_pretension_m));
        }
        self.imposed.validate().map_err(|e| format!("imposed: {e}"))
    }
}

/// The AMASC plant node: the plant, the applied command, the imposed motion and the motor work.
#[derive(Debug)]
pub struct AmascPlantNode {
    plant: AmascPlant,
    joint: String,
    mode: PlantModeName,
    imposed: ImposedMotion,
    state: Out<AmascState>,
    /// Simulated time of the next step, s.
    t_s: f64,
    torque_n_m: f64,
    pretension_command_m: f64,
    /// ∫ τ1 dθ1 (net) and ∫ |τ1 dθ1| (gross), J.
    motor_work_j: f64,
    motor_gross_work_j: f64,
    said: String,
}

impl AmascPlantNode {
    fn apply(&mut self, c: &AmascCommand) -> Result<(), String> {
        let joint = &self.joint;
        if c.joint != *joint && !c.joint.is_empty() {
            return Err(format!("command for joint '{}', this plant is '{joint}'", c.joint));
        }
        if !c.motor_torque_n_m.is_finite() {
            return Err(format!("motor_torque_n_m {} is not finite", c.motor_torque_n_m));
        }
        let [lo, hi] = self.plant.params().pretension_range_m;
        if !(c.pretension_command_m.is_finite() && (lo..=hi).contains(&c.pretension_command_m)) {
            return Err(format!("pretension_command_m {} outside [{lo}, {hi}] m", c.pretension_command_m));
        }
        self.torque_n_m = c.motor_torque_n_m;
        self.pretension_command_m = c.pretension_command_m;
        Ok(())
    }

    fn safe(&mut self, safe: SafeCommand) {
        if safe == SafeCommand::Zero {
            self.torque_n_m = 0.0;
            self.pretension_command_m = self.plant.state().pretension_m;
        }
    }

    fn input(&self) -> AmascInput {
        let p = self.plant.params();
        let (x, v) = self.imposed.at(self.t_s);
        let mut u =
            AmascInput { motor_torque_n_m: self.torque_n_m, pretension_command_m: self.pretension_command_m, ..AmascInput::default() };
        match self.mode {
            PlantModeName::Bench => {
                u.motor_torque_n_m = 0.0;
                u.motor_angle_rad = x / p.motor_radius_m;
                u.motor_velocity_rad_per_s = v / p.motor_radius_m;
            }
            PlantModeName::LegImposed => {
                u.leg_angle_rad = x / p.leg_radius_m;
                u.leg_velocity_rad_per_s = v / p.leg_radius_m;
            }
            PlantModeName::Full | PlantModeName::Linear => {}
        }
        u
    }

    fn message(&self, tick: &PlantTick) -> AmascState {
        let p = *self.plant.params();
        let mut s: PlantState = *self.plant.state();
        // Imposed coordinates are reported at t_k exactly (the integrator extrapolates within a step).
        let (x, v) = self.imposed.at(self.t_s);
        match self.mode {
            PlantModeName::Bench => {
                s.motor_angle_rad = x / p.motor_radius_m;
                s.motor_velocity_rad_per_s = v / p.motor_radius_m;
            }
            PlantModeName::LegImposed => {
                s.leg_angle_rad = x / p.leg_radius_m;
                s.leg_velocity_rad_per_s = v / p.leg_radius_m;
            }
            PlantModeName::Full | PlantModeName::Linear => {}
        }
        let mut view = self.plant.clone();
        let (force, hold) = match view.set_state(s) {
            Ok(()) => (view.spring_force_n(), view.pretension_holding_force_n()),
            Err(_) => (self.plant.spring_force_n(), self.plant.pretension_holding_force_n()),
        };
        let spring = self.plant.cable_spring();
        let k_small = match p.mode {
            PlantMode::Linear { k_eff } => k_eff.k_eff_n_per_m(s.pretension_m),
            _ => spring.k_eff_n_per_m(s.pretension_m, 0.0),
        };
        let k_tangent = match p.mode {
            PlantMode::Linear { .. } => k_small,
            _ => spring.k_eff_n_per_m(s.pretension_m, s.deflection_m(&p)),
        };
        AmascState {
            header: tick.header(&self.joint),
            joint: self.joint.clone(),
            motor_angle_rad: s.motor_angle_rad,
            motor_velocity_rad_per_s: s.motor_velocity_rad_per_s,
            leg_angle_rad: s.leg_angle_rad,
            leg_velocity_rad_per_s: s.leg_velocity_rad_per_s,
            motor_position_m: s.motor_angle_rad * p.motor_radius_m,
            motor_velocity_m_per_s: s.motor_velocity_rad_per_s * p.motor_radius_m,
            leg_position_m: s.leg_angle_rad * p.leg_radius_m,
            leg_velocity_m_per_s: s.leg_velocity_rad_per_s * p.leg_radius_m,
            pretension_m: s.pretension_m,
            pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
            deflection_m: s.deflection_m(&p),
            spring_force_n: force,
            spring_stiffness_n_per_m: k_tangent,
            small_signal_stiffness_n_per_m: k_small,
            pretension_holding_force_n: hold,
            motor_torque_n_m: if self.mode == PlantModeName::Bench { 0.0 } else { self.torque_n_m },
            external_torque_n_m: 0.0,
            pretension_command_m: self.pretension_command_m,
        }
    }
}

impl Plant for AmascPlantNode {
    type Params = AmascPlantParams;

    fn new<B: Backend>(p: &AmascPlantParams, b: &mut Binder<'_, Self, B>) -> Result<Self, String> {
        let mut plant = AmascPlant::new(p.amasc()).map_err(|e| format!("AMASC plant parameters: {e}"))?;
        let start = PlantState { pretension_m: p.initial_pretension_m, ..PlantState::default() };
        plant.set_state(start).map_err(|e| format!("initial state: {e}"))?;
        let state = b.output::<AmascState>("state")?;
        let said = format!(
            "AMASC plant: {:?} mode, springs {:?} (a1 = {} N/m), x3(0) = {} m, K_eff(x3, 0) = {:.1} N/m, imposed {:?}, {} Hz integration",
            p.plant_mode,
            p.springs,
            p.fiberglass_rate_n_per_m(),
            p.initial_pretension_m,
            plant.cable_spring().k_eff_n_per_m(p.initial_pretension_m, 0.0),
            p.imposed.kind,
            p.plant_rate_hz
        );
        b.command::<AmascCommand>("command", Self::apply, Self::safe)?;
        Ok(AmascPlantNode {
            plant,
            joint: p.joint.clone(),
            mode: p.plant_mode,
            imposed: p.imposed,
            state,
            t_s: 0.0,
            torque_n_m: 0.0,
            pretension_command_m: p.initial_pretension_m,
            motor_work_j: 0.0,
            motor_gross_work_j: 0.0,
            said,
        })
    }

    fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String> {
        self.t_s = tick.t_s();
        out.publish(&self.state, self.message(tick));
        Ok(())
    }

    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        let u = self.input();
        let th1 = self.plant.state().motor_angle_rad;
        self.plant.step(&u, dt_s).map_err(|e| e.to_string())?;
        if self.mode != PlantModeName::Bench {
            let dw = u.motor_torque_n_m * (self.plant.state().motor_angle_rad - th1);
            self.motor_work_j += dw;
            self.motor_gross_work_j += dw.abs();
        }
        self.t_s += dt_s;
        Ok(())
    }

    fn describe(&self) -> String {
        self.said.clone()
    }

    fn summary(&self) -> serde_json::Value {
        let s = self.plant.state();
        serde_json::json!({
            "plant_mode": self.mode,
            "final_pretension_m": s.pretension_m,
            "motor_work_j": self.motor_work_j,
            "motor_gross_work_j": self.motor_gross_work_j,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking
mod tests {
    use super::*;
    use crate::testing::Rig;

    fn command(tau: f64, x3: f64) -> AmascCommand {
        AmascCommand { joint: "knee".into(), motor_torque_n_m: tau, pretension_command_m: x3, ..AmascCommand::default() }
    }

    fn zero_safe() -> AmascPlantParams {
        AmascPlantParams {
            lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() },
            ..AmascPlantParams::default()
        }
    }

    #[test]
    fn the_state_message_is_the_physics_state_in_angle_and_cable_units() {
        let mut r = Rig::<AmascPlantNode>::new(&AmascPlantParams::default());
        for _ in 0..5 {
            r.tick(Some(command(0.2, 0.09)));
        }
        let m = r.peek::<AmascState>(0).remove(0);
        let (s, p) = (*r.engine.plant().plant.state(), *r.engine.plant().plant.params());
        assert_eq!(
            [m.motor_angle_rad, m.motor_velocity_rad_per_s, m.leg_angle_rad, m.leg_velocity_rad_per_s],
            [s.motor_angle_rad, s.motor_velocity_rad_per_s, s.leg_angle_rad, s.leg_velocity_rad_per_s]
        );
        assert_eq!(m.motor_position_m, s.motor_angle_rad * p.motor_radius_m);
        assert_eq!(m.leg_position_m, s.leg_angle_rad * p.leg_radius_m);
        assert_eq!(m.deflection_m, s.leg_angle_rad * p.leg_radius_m - s.motor_angle_rad * p.motor_radius_m);
        assert_eq!(m.pretension_m, s.pretension_m);
        assert_eq!(m.spring_force_n, r.engine.plant().plant.spring_force_n());
        assert_eq!((m.motor_torque_n_m, m.pretension_command_m), (0.2, 0.09));
        assert_eq!(tendon_msgs::time_to_ns(&m.header.stamp), 5_000_000);
    }

    /// The pretension drive moves at its rate limit toward the command (§4.2): 5 ms at the
    /// default limit from 0.08 m toward 0.12 m.
    #[test]
    fn a_pretension_command_moves_x3_at_the_rate_limit() {
        let p = AmascPlantParams::default();
        let rate = p.pretension_rate_limit_m_per_s;
        let mut r = Rig::<AmascPlantNode>::new(&p);
        for _ in 0..5 {
            r.tick(Some(command(0.0, 0.12)));
        }
        let x3 = r.engine.plant().plant.state().pretension_m;
        let want = (0.08 + rate * 5e-3).min(0.12);
        assert!((x3 - want).abs() < 1e-12, "x3 {x3} vs {want}");
    }

    /// Constant τ1: the net motor work is τ1 Δθ1 (every step's τ1 dθ1 summed).
    #[test]
    fn motor_work_is_torque_times_motor_rotation() {
        let mut r = Rig::<AmascPlantNode>::new(&AmascPlantParams::default());
        for _ in 0..20 {
            r.tick(Some(command(0.3, 0.08)));
        }
        let th = r.engine.plant().plant.state().motor_angle_rad;
        assert!(th > 0.0, "the motor turned ({th} rad)");
        let s = r.engine.summary(serde_json::Map::new());
        let w = s["motor_work_j"].as_f64().unwrap_or(f64::NAN);
        assert!((w - 0.3 * th).abs() < 1e-12 * (0.3 * th).abs().max(1e-12), "W {w} vs τΔθ {}", 0.3 * th);
        assert_eq!(s["plant_mode"], "full");
    }

    #[test]
    fn bad_commands_are_refused_and_zero_holds_x3_with_no_torque() {
        // One rig per case: refusals are logged at 1, 2, 4, … (all counted), so each is the first.
        for (c, why) in [
            (command(f64::NAN, 0.1), "motor_torque_n_m NaN is not finite"),
            (command(0.2, 0.5), "pretension_command_m 0.5 outside [0, 0.12] m"),
            (AmascCommand { joint: "hip".into(), ..command(0.2, 0.1) }, "command for joint 'hip', this plant is 'knee'"),
        ] {
            let mut r = Rig::<AmascPlantNode>::new(&zero_safe());
            r.tick(Some(command(0.2, 0.1)));
            r.tick(Some(command(0.2, 0.1)));
            let logs = r.tick(Some(c));
            assert!(format!("{logs:?}").contains(why), "{logs:?}");
            let n = r.engine.plant();
            assert_eq!(n.torque_n_m, 0.0);
            assert_eq!(n.pretension_command_m, n.plant.state().pretension_m);
            assert_eq!(r.engine.counters().rejected, 1);
        }
        // An empty joint name is any joint.
        let mut r = Rig::<AmascPlantNode>::new(&zero_safe());
        r.tick(Some(AmascCommand { joint: String::new(), ..command(0.1, 0.1) }));
        assert_eq!(r.engine.plant().torque_n_m, 0.1);
    }

    #[test]
    fn bench_mode_reports_the_imposed_motor_motion_at_t_k() {
        let mut p = AmascPlantParams { plant_mode: PlantModeName::Bench, ..AmascPlantParams::default() };
        p.imposed.kind = sim_plant::amasc::ImposedKind::Sine;
        p.imposed.amplitude_m = 0.01;
        p.imposed.frequency_hz = 2.0;
        let mut r = Rig::<AmascPlantNode>::new(&p);
        for _ in 0..7 {
            r.tick(Some(command(0.5, 0.08)));
        }
        let m = r.peek::<AmascState>(0).remove(0);
        let t = 7e-3;
        let w = std::f64::consts::TAU * 2.0;
        assert!((m.motor_position_m - (0.01 * (w * t).sin() + p.imposed.offset_m)).abs() < 1e-12, "{}", m.motor_position_m);
        assert_eq!(m.motor_torque_n_m, 0.0, "bench: the motor is position-driven");
    }

    #[test]
    fn initial_pretension_outside_the_range_is_refused() {
        let p = AmascPlantParams { initial_pretension_m: 0.2, ..AmascPlantParams::default() };
        let e = Rig::<AmascPlantNode>::try_new(&p).map(|_| ()).unwrap_err();
        assert_eq!(e, "initial_pretension_m 0.2 outside [0, 0.12] m");
    }
}
