//! Virtual-leg plant node (seed 004): `sim_plant::virtual_leg::VirtualLegPlant` — a body on the hip
//! carried by massless legs with the knee VSEU and a position-servoed hydraulic actuator x_d — on the
//! generic loop [`plant_simulator::run_plant`]. Publishes `state` (`tendon_msgs/msg/VirtualLegState`),
//! reads `command` (`tendon_msgs/msg/VirtualLegCommand`: the x_d* set point).
//!
//! `scenario`: `standing` (static equilibrium at `actuator_start_m`, §4.1) or `drop` (at rest with the
//! feet `drop_clearance_m` above the ground, §4.2; the feet leave no force in flight). A set point that is
//! not finite is refused (logged, counted) and the safe command applies (`hold_last`; `zero` = hold the
//! measured x_d). Set points outside the stroke are clamped by the plant (the servo's end stops).

use anyhow::Context as _;
use plant_simulator::{run_plant, CommandInput, Input, LockstepParams, Mode, Plant, SafeCommand};
use serde::{Deserialize, Serialize};
use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegPlant};
use tendon_msgs::{
    msg::{VirtualLegCommand, VirtualLegState},
    std_msgs::msg::Header,
};
use tendon_runtime::{ns_to_time, NodeParams, Pub, Runtime};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
enum Scenario {
    /// Static equilibrium at `actuator_start_m`, feet on the ground (§4.1).
    Standing,
    /// At rest with the feet `drop_clearance_m` above the ground (§4.2).
    Drop,
}

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
struct LegPlantParams {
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
    /// Leg name, stamped into every state (frame_id).
    leg_name: String,
    /// How the run starts.
    scenario: Scenario,
    /// x_d at t = 0, m (inside the stroke, 0–0.06 m).
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= leg.geometry.actuator_stroke_m"))]
    actuator_start_m: f64,
    /// `drop`: foot height above the ground at t = 0, m.
    #[schemars(range(min = 0.0))]
    drop_clearance_m: f64,
    /// Body, legs, knee geometry, VSEU, servo (seed 004 Table 2; `sim_plant::virtual_leg`).
    leg: VirtualLegParams,
}

impl Default for LegPlantParams {
    fn default() -> Self {
        LegPlantParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 5000.0,
            publish_rate_hz: 1000.0,
            command_rate_hz: 1000.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            lockstep: LockstepParams::default(),
            leg_name: "left".into(),
            scenario: Scenario::Standing,
            actuator_start_m: 0.024,
            drop_clearance_m: 0.03,
            leg: VirtualLegParams::default(),
        }
    }
}

plant_simulator::impl_loop_params!(LegPlantParams);

impl NodeParams for LegPlantParams {
    fn validate(&self) -> Result<(), String> {
        self.loop_params().validate()?;
        self.leg.validate().map_err(|e| e.to_string())?;
        let stroke = self.leg.geometry.actuator_stroke_m;
        if !(self.actuator_start_m.is_finite() && (0.0..=stroke).contains(&self.actuator_start_m)) {
            return Err(format!("actuator_start_m {} outside the stroke [0, {stroke}] m", self.actuator_start_m));
        }
        if !(self.drop_clearance_m.is_finite() && self.drop_clearance_m >= 0.0) {
            return Err(format!("drop_clearance_m must be finite and >= 0, got {}", self.drop_clearance_m));
        }
        Ok(())
    }
}

struct Node {
    plant: VirtualLegPlant,
    name: String,
    state_pub: Pub<VirtualLegState>,
    x_d_ref_m: f64,
    peak_grf_n: f64,
    max_grf_rate_n_per_s: f64,
    last_grf: Option<(i64, f64)>,
}

impl Plant for Node {
    fn publish(&mut self, t_ns: i64, stamp_ns: i64) -> Result<(), String> {
        let s = self.plant.state().map_err(|e| e.to_string())?;
        self.peak_grf_n = self.peak_grf_n.max(s.ground_force_n);
        if let Some((t0, f0)) = self.last_grf {
            if t_ns > t0 {
                self.max_grf_rate_n_per_s = self.max_grf_rate_n_per_s.max((s.ground_force_n - f0) / ((t_ns - t0) as f64 * 1e-9));
            }
        }
        self.last_grf = Some((t_ns, s.ground_force_n));
        self.state_pub
            .publish(VirtualLegState {
                header: Header { stamp: ns_to_time(stamp_ns), frame_id: self.name.clone() },
                leg: self.name.clone(),
                hip_height_m: s.hip_height_m,
                hip_velocity_m_per_s: s.hip_velocity_m_per_s,
                actuator_m: s.actuator_m,
                actuator_command_m: self.x_d_ref_m,
                knee_angle_rad: s.knee_angle_rad,
                vseu_length_m: s.vseu_length_m,
                vseu_force_n: s.vseu_force_n,
                foot_force_n: s.foot_force_n,
                ground_force_n: s.ground_force_n,
                k_virtual_n_per_m: s.k_virtual_n_per_m,
                in_contact: s.in_contact,
            })
            .map_err(|e| e.to_string())
    }

    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        self.plant.step(self.x_d_ref_m, dt_s).map_err(|e| e.to_string())
    }

    fn summary(&self) -> serde_json::Value {
        let s = self.plant.state().ok();
        serde_json::json!({
            "peak_ground_force_n": self.peak_grf_n,
            "max_ground_force_rate_n_per_s": self.max_grf_rate_n_per_s,
            "final_k_virtual_n_per_m": s.map(|s| s.k_virtual_n_per_m),
            "final_hip_height_m": s.map(|s| s.hip_height_m),
        })
    }
}

fn main() {
    tendon_runtime::run_main("virtual_leg_plant", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<LegPlantParams>::from_env("plant")?;
    let p = rt.params().get();
    let lp = p.loop_params();
    let plant = match p.scenario {
        Scenario::Standing => VirtualLegPlant::new_at_rest(p.leg, p.actuator_start_m),
        Scenario::Drop => VirtualLegPlant::new_dropped(p.leg, p.actuator_start_m, p.drop_clearance_m),
    }
    .context("virtual leg initial state")?;
    let s = plant.state().context("virtual leg state")?;
    rt.info(&format!(
        "virtual leg plant: {:?}, {} kg on {} legs, x_d(0) = {} m, hip {:.4} m, l_0 {:.4} m, {} Hz integration",
        p.scenario,
        p.leg.body_mass_kg,
        p.leg.legs,
        p.actuator_start_m,
        s.hip_height_m,
        p.leg.geometry.rest_leg_length_m(),
        p.plant_rate_hz
    ));
    let state_pub = rt.publisher::<VirtualLegState>("state", lp.qos().0)?;
    let mut node = Node {
        plant,
        name: p.leg_name.clone(),
        state_pub,
        x_d_ref_m: p.actuator_start_m,
        peak_grf_n: 0.0,
        max_grf_rate_n_per_s: 0.0,
        last_grf: None,
    };
    let cmd = Input::<Node, VirtualLegCommand>::new(
        &mut rt,
        &lp,
        "command",
        |n: &mut Node, c: &VirtualLegCommand, _t| {
            if !c.actuator_setpoint_m.is_finite() {
                return Err(format!("actuator_setpoint_m {} is not finite", c.actuator_setpoint_m));
            }
            n.x_d_ref_m = c.actuator_setpoint_m;
            Ok(())
        },
        |n: &mut Node, safe| {
            if safe == SafeCommand::Zero {
                if let Ok(s) = n.plant.state() {
                    n.x_d_ref_m = s.actuator_m;
                }
            }
        },
    )?;
    let mut inputs: Vec<Box<dyn CommandInput<Node, LegPlantParams>>> = vec![Box::new(cmd)];
    run_plant(&mut rt, &lp, &mut node, &mut inputs)
}
