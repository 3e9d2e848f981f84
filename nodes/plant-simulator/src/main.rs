//! Plant simulator node for the Bowden-cable SEA (seed 003): runs `sim_plant::SeaPlant` in the shared
//! plant loop (`plant_simulator::run_plant`: lockstep or real time, timeouts, diagnostics, summary).
//! The physics is `sim_plant`; this file only wires topics and parameters.

use anyhow::Context as _;
use plant_simulator::{run_plant, CommandInput, Input, LockstepParams, Mode, Plant, SafeCommand};
use serde::{Deserialize, Serialize};
use sim_plant::{SeaParams, SeaPlant, SeaPlantState};
use tendon_msgs::{
    msg::{SeaCommand, SeaState},
    std_msgs::msg::Header,
};
use tendon_runtime::{ns_to_time, NodeParams, Pub, Runtime};

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantNodeParams {
    mode: Mode,
    /// Integration rate, Hz (RK4 fixed step 1/plant_rate_hz).
    plant_rate_hz: f64,
    /// State and `/clock` publication rate, Hz; a divisor of plant_rate_hz.
    publish_rate_hz: f64,
    /// Rate of the command input, Hz; a divisor of publish_rate_hz.
    command_rate_hz: f64,
    /// `/clock` rate, Hz; a divisor of publish_rate_hz. Lockstep controllers use the state's stamp, so
    /// `/clock` only serves `use_sim_time` observers; at 1 kHz it halved the lockstep speed (every
    /// ros2-client node's spinner wakes for each `/clock` sample).
    clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s; 0 = run until stopped.
    sim_duration_s: f64,
    joint: String,
    sea: SeaParams,
    lockstep: LockstepParams,
}

impl Default for PlantNodeParams {
    fn default() -> Self {
        PlantNodeParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 5000.0,
            publish_rate_hz: 1000.0,
            command_rate_hz: 1000.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            joint: "knee".into(),
            sea: SeaParams::default(),
            lockstep: LockstepParams::default(),
        }
    }
}

plant_simulator::impl_loop_params!(PlantNodeParams);

impl NodeParams for PlantNodeParams {
    fn validate(&self) -> Result<(), String> {
        self.loop_params().validate()?;
        self.sea.validate().map_err(|e| e.to_string())
    }
}

fn state_msg(joint: &str, t_ns: i64, s: &SeaPlantState, u_v: f64) -> SeaState {
    SeaState {
        header: Header { stamp: ns_to_time(t_ns), frame_id: joint.to_string() },
        joint: joint.to_string(),
        motor_position_m: s.x1_m,
        motor_velocity_m_per_s: s.v1_m_per_s,
        output_position_m: s.x3_m,
        output_velocity_m_per_s: s.v3_m_per_s,
        spring_deflection_m: s.spring_deflection_m,
        force_n: s.force_n,
        motor_force_n: s.motor_force_n,
        motor_command_v: u_v,
    }
}

struct SeaNode {
    plant: SeaPlant,
    joint: String,
    state_pub: Pub<SeaState>,
    u_v: f64,
    err_sq_sum: f64,
    err_max: f64,
    err_n: u64,
}

impl Plant for SeaNode {
    fn publish(&mut self, _t_ns: i64, stamp_ns: i64) -> Result<(), String> {
        let s = self.plant.state();
        self.state_pub.publish(state_msg(&self.joint, stamp_ns, &s, self.u_v)).map_err(|e| e.to_string())
    }
    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        self.plant.step(self.u_v, None, dt_s).map_err(|e| e.to_string())
    }
    fn summary(&self) -> serde_json::Value {
        let rms = if self.err_n > 0 { (self.err_sq_sum / self.err_n as f64).sqrt() } else { f64::NAN };
        serde_json::json!({
            "force_tracking_rms_error_n": rms,
            "force_tracking_max_error_n": self.err_max,
            "control_ticks": self.err_n,
        })
    }
}

impl SeaNode {
    fn apply(&mut self, c: &SeaCommand) -> Result<(), String> {
        if !c.motor_command_v.is_finite() {
            return Err(format!("rejected non-finite motor command {}", c.motor_command_v));
        }
        self.u_v = c.motor_command_v;
        if c.force_reference_n.is_finite() {
            // Tracking error against the force at the tick the command answers.
            let e = c.force_reference_n - self.plant.state().force_n;
            self.err_sq_sum += e * e;
            self.err_max = self.err_max.max(e.abs());
            self.err_n += 1;
        }
        Ok(())
    }
}

fn main() {
    if let Err(e) = run() {
        eprintln!("[fatal] plant_simulator: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<PlantNodeParams>::from_env("plant")?;
    let p = rt.params().get();
    let lp = p.loop_params();
    let plant = SeaPlant::new(p.sea.clone()).context("plant parameters")?;
    let state_pub = rt.publisher::<SeaState>("state", lp.qos().0)?;
    let input = Input::<SeaNode, SeaCommand>::new(
        &mut rt,
        &lp,
        "command",
        |n, c, _| n.apply(c),
        |n, safe| {
            if safe == SafeCommand::Zero {
                n.u_v = 0.0;
            }
        },
    )?;
    rt.info(&format!(
        "SEA plant: mode {:?}, {} Hz integration, {} Hz publish, c_tot {:.0} N/m, f_e {:.2} Hz",
        p.mode, p.plant_rate_hz, p.publish_rate_hz, p.sea.c_tot(), p.sea.eigenfrequency_rad_per_s() / std::f64::consts::TAU
    ));
    let mut node = SeaNode { plant, joint: p.joint.clone(), state_pub, u_v: 0.0, err_sq_sum: 0.0, err_max: 0.0, err_n: 0 };
    let mut inputs: Vec<Box<dyn CommandInput<SeaNode, PlantNodeParams>>> = vec![Box::new(input)];
    run_plant(&mut rt, &lp, &mut node, &mut inputs)
}
