//! AMASC plant node (seed 001 Fig. 4): `sim_plant::amasc::AmascPlant` on the generic loop
//! [`plant_simulator::run_plant`]. Publishes `state` (`tendon_msgs/msg/AmascState`), reads `command`
//! (`tendon_msgs/msg/AmascCommand`: τ1 and the pretension target).
//!
//! `plant_mode`: `full` (motor torque), `bench` (motor position imposed by `imposed.*`, Fig. 13(b)),
//! `leg_imposed` (leg position imposed by `imposed.*`, Fig. 14), `linear` (Fig. 4(b), `linear_k_eff`).
//! `springs`: `bench` (a1 = 3000 N/m) or `running` (30 000 N/m, §4.3). Effects are off by default.
//! A command with a non-finite field or a pretension outside `pretension_range_m` is refused (logged,
//! counted) and the safe command applies: `hold_last`, or `zero` (τ1 = 0, x3 held where it is).

use anyhow::Context as _;
use plant_simulator::{run_plant, CommandInput, Input, LockstepParams, Mode, Plant, SafeCommand};
use serde::{Deserialize, Serialize};
use sim_plant::amasc::{
    AmascEffects, AmascInput, AmascParams, AmascPlant, AmascState as PlantState, ImposedMotion, PlantMode, SpringLaw, ThreeTermFit,
    BENCH_FIBERGLASS_RATE_N_PER_M, RUNNING_FIBERGLASS_RATE_N_PER_M,
};
use tendon_msgs::{
    msg::{AmascCommand, AmascState},
    std_msgs::msg::Header,
};
use tendon_runtime::{ns_to_time, NodeParams, Pub, Runtime};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
enum PlantModeName {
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
enum Springs {
    /// a1 = 3000 N/m (bench; our choice, the rate is not published).
    Bench,
    /// a1 = 30 000 N/m (§4.3 "ten times stiffer" for running).
    Running,
}

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
struct AmascPlantParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    mode: Mode,
    /// Integration rate, Hz (fixed step 1/plant_rate_hz).
    #[schemars(
        range(max = tendon_runtime::lockstep::MAX_RATE_HZ),
        extend("exclusiveMinimum" = 0.0, "x-constraints" = "a multiple of publish_rate_hz")
    )]
    plant_rate_hz: f64,
    /// State publication rate, Hz: a divisor of plant_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides plant_rate_hz (a whole number of plant steps per state)"))]
    publish_rate_hz: f64,
    /// Rate of the command input, Hz: a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    command_rate_hz: f64,
    /// /clock rate, Hz: a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s. 0 = run until stopped.
    #[schemars(range(min = 0.0))]
    sim_duration_s: f64,
    lockstep: LockstepParams,
    /// Joint name, stamped into every state (frame_id).
    joint: String,
    /// Which model runs (sim_plant::amasc::PlantMode).
    plant_mode: PlantModeName,
    /// Fiberglass plate rate a1 of the spring law.
    springs: Springs,
    /// `K_eff(x3) = a0 + a1 x3 + a2 x3²` of the linear model (default: `ThreeTermFit::BENCH`).
    linear_k_eff: ThreeTermFit,
    /// `x3` at t = 0, m (inside `pretension_range_m`).
    #[schemars(extend("x-constraints" = "inside pretension_range_m"))]
    initial_pretension_m: f64,
    /// `[min, max]` pretension, m (default [0, 0.12]).
    #[schemars(extend("x-constraints" = "0 <= min < max, 2 max below the spiral pulley’s cable domain"))]
    pretension_range_m: [f64; 2],
    /// Constant velocity of the pretension drive (§4.2), m/s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pretension_rate_limit_m_per_s: f64,
    /// Optional "measured robot" effects, all off by default.
    effects: AmascEffects,
    /// Motion imposed on the motor (`bench`) or the leg (`leg_imposed`), cable units.
    imposed: ImposedMotion,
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

plant_simulator::impl_loop_params!(AmascPlantParams);

impl AmascPlantParams {
    fn amasc(&self) -> AmascParams {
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
            *fiberglass_rate_n_per_m = match self.springs {
                Springs::Bench => BENCH_FIBERGLASS_RATE_N_PER_M,
                Springs::Running => RUNNING_FIBERGLASS_RATE_N_PER_M,
            };
        }
        a
    }
}

impl NodeParams for AmascPlantParams {
    fn validate(&self) -> Result<(), String> {
        self.loop_params().validate()?;
        let a = self.amasc();
        a.validate().map_err(|e| e.to_string())?;
        let [lo, hi] = a.pretension_range_m;
        if !(lo..=hi).contains(&self.initial_pretension_m) {
            return Err(format!("initial_pretension_m {} outside [{lo}, {hi}] m", self.initial_pretension_m));
        }
        self.imposed.validate().map_err(|e| format!("imposed: {e}"))
    }
}

struct Node {
    plant: AmascPlant,
    joint: String,
    mode: PlantModeName,
    imposed: ImposedMotion,
    state_pub: Pub<AmascState>,
    /// Simulated time of the next step, s.
    t_s: f64,
    torque_n_m: f64,
    pretension_command_m: f64,
    /// ∫ τ1 dθ1 (net) and ∫ |τ1 dθ1| (gross), J.
    motor_work_j: f64,
    motor_gross_work_j: f64,
}

impl Node {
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

    fn message(&self, stamp_ns: i64) -> AmascState {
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
            header: Header { stamp: ns_to_time(stamp_ns), frame_id: self.joint.clone() },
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

impl Plant for Node {
    fn publish(&mut self, t_ns: i64, stamp_ns: i64) -> Result<(), String> {
        self.t_s = t_ns as f64 * 1e-9;
        self.state_pub.publish(self.message(stamp_ns)).map_err(|e| e.to_string())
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

fn main() {
    tendon_runtime::run_main("amasc_plant", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<AmascPlantParams>::from_env("plant")?;
    let p = rt.params().get();
    let lp = p.loop_params();
    let amasc = p.amasc();
    let mut plant = AmascPlant::new(amasc).context("AMASC plant parameters")?;
    let start = PlantState { pretension_m: p.initial_pretension_m, ..PlantState::default() };
    plant.set_state(start).context("initial state")?;
    let state_pub = rt.publisher::<AmascState>("state", lp.qos().0)?;
    let a1 = match p.springs {
        Springs::Bench => BENCH_FIBERGLASS_RATE_N_PER_M,
        Springs::Running => RUNNING_FIBERGLASS_RATE_N_PER_M,
    };
    rt.info(&format!(
        "AMASC plant: {:?} mode, springs {:?} (a1 = {a1} N/m), x3(0) = {} m, K_eff(x3, 0) = {:.1} N/m, imposed {:?}, {} Hz integration",
        p.plant_mode,
        p.springs,
        p.initial_pretension_m,
        plant.cable_spring().k_eff_n_per_m(p.initial_pretension_m, 0.0),
        p.imposed.kind,
        p.plant_rate_hz
    ));
    let mut node = Node {
        plant,
        joint: p.joint.clone(),
        mode: p.plant_mode,
        imposed: p.imposed,
        state_pub,
        t_s: 0.0,
        torque_n_m: 0.0,
        pretension_command_m: p.initial_pretension_m,
        motor_work_j: 0.0,
        motor_gross_work_j: 0.0,
    };
    let [lo, hi] = p.pretension_range_m;
    let joint = p.joint.clone();
    let cmd = Input::<Node, AmascCommand>::new(
        &mut rt,
        &lp,
        "command",
        move |n: &mut Node, c: &AmascCommand, _t| {
            if c.joint != joint && !c.joint.is_empty() {
                return Err(format!("command for joint '{}', this plant is '{joint}'", c.joint));
            }
            if !c.motor_torque_n_m.is_finite() {
                return Err(format!("motor_torque_n_m {} is not finite", c.motor_torque_n_m));
            }
            if !(c.pretension_command_m.is_finite() && (lo..=hi).contains(&c.pretension_command_m)) {
                return Err(format!("pretension_command_m {} outside [{lo}, {hi}] m", c.pretension_command_m));
            }
            n.torque_n_m = c.motor_torque_n_m;
            n.pretension_command_m = c.pretension_command_m;
            Ok(())
        },
        |n: &mut Node, safe| {
            if safe == SafeCommand::Zero {
                n.torque_n_m = 0.0;
                n.pretension_command_m = n.plant.state().pretension_m;
            }
        },
    )?;
    let mut inputs: Vec<Box<dyn CommandInput<Node, AmascPlantParams>>> = vec![Box::new(cmd)];
    run_plant(&mut rt, &lp, &mut node, &mut inputs)
}
