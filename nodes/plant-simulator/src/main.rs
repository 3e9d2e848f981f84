//! Plant simulator node for the Bowden-cable SEA (seed 003): runs `sim_plant::SeaPlant` in the shared
//! plant loop (`plant_simulator::run_plant`: lockstep or real time, timeouts, diagnostics, summary).
//! The physics is `sim_plant`; this file only wires topics and parameters.

use anyhow::Context as _;
use plant_simulator::imposed::{ImposedOutput, ImposedOutputParams};
use plant_simulator::{run_plant, CommandInput, Input, LockstepParams, Mode, Plant, SafeCommand};
use serde::{Deserialize, Serialize};
use sim_plant::{SeaParams, SeaPlant, SeaPlantState};
use tendon_msgs::{
    msg::{SeaCommand, SeaState},
    std_msgs::msg::Header,
};
use tendon_runtime::{ns_to_time, NodeParams, Pub, Runtime};

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
struct PlantNodeParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    mode: Mode,
    /// Integration rate, Hz (RK4 fixed step 1/plant_rate_hz).
    #[schemars(
        range(max = tendon_runtime::lockstep::MAX_RATE_HZ),
        extend("exclusiveMinimum" = 0.0, "x-constraints" = "a multiple of publish_rate_hz")
    )]
    plant_rate_hz: f64,
    /// State and `/clock` publication rate, Hz; a divisor of plant_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides plant_rate_hz (a whole number of plant steps per state)"))]
    publish_rate_hz: f64,
    /// Rate of the command input, Hz; a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    command_rate_hz: f64,
    /// `/clock` rate, Hz; a divisor of publish_rate_hz. Lockstep controllers use the state's stamp, so
    /// `/clock` only serves `use_sim_time` observers; at 1 kHz it halved the lockstep speed (every
    /// ros2-client node's spinner wakes for each `/clock` sample).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s; 0 = run until stopped.
    #[schemars(range(min = 0.0))]
    sim_duration_s: f64,
    /// Joint name, stamped into every state (frame_id).
    joint: String,
    /// The SEA model (sim_plant::SeaParams, seed 003 Fig. 5): mass, stiffnesses, damping, motor, load, §4.2 effects.
    sea: SeaParams,
    lockstep: LockstepParams,
    /// Output motion x3(t) for `sea.load.kind: imposed` (seed 003 §4.3.3; `kind: off` = none). Read at start.
    imposed_output: ImposedOutputParams,
    /// Gap model file (issue 8; the format of `sim-plant/models/sea_bench.yaml`, e.g. the
    /// `model.augmented.yaml` that `tendon gap` writes): the plant becomes that model's SEA bench
    /// (its nominal parameters + its `effects:`, simulated by `sim_plant::effects::SeaBench`, the
    /// code `tendon gap` replays with) and `sea.*` is ignored. Relative paths resolve against the
    /// repository root (e.g. `sim-plant/models/sea_bench.yaml`), else the working directory.
    /// "" = off (the plain `sea.*` plant). Read at start.
    model_file: String,
    /// Effects of the gap vocabulary as YAML list text, e.g.
    /// `"[{effect: time_delay, acts_on: u, params: {delay_s: 0.004}}]"`: appended to the model
    /// file's effects, or (no model file) added on top of the `sea.*` plant. "" = none. Read at start.
    effects: String,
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
            imposed_output: ImposedOutputParams::default(),
            model_file: String::new(),
            effects: String::new(),
        }
    }
}

plant_simulator::impl_loop_params!(PlantNodeParams);

impl NodeParams for PlantNodeParams {
    fn validate(&self) -> Result<(), String> {
        self.loop_params().validate()?;
        self.imposed_output.validate(self.plant_rate_hz)?;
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
    /// Set by `model_file` / `effects`: the plant is stepped and read through the gap bench.
    bench: Option<BenchDrive>,
    joint: String,
    state_pub: Pub<SeaState>,
    u_v: f64,
    err_sq_sum: f64,
    err_max: f64,
    err_n: u64,
    imposed: ImposedOutput,
}

impl Plant for SeaNode {
    fn publish(&mut self, _t_ns: i64, stamp_ns: i64) -> Result<(), String> {
        let s = self.measured_state();
        self.state_pub.publish(state_msg(&self.joint, stamp_ns, &s, self.u_v)).map_err(|e| e.to_string())
    }
    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        if let Some(b) = &mut self.bench {
            return b.step(&mut self.plant, self.u_v, dt_s);
        }
        let imposed = self.imposed.at(self.plant.time_s(), dt_s);
        self.plant.step(self.u_v, imposed, dt_s).map_err(|e| e.to_string())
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
            let e = c.force_reference_n - self.measured_state().force_n;
            self.err_sq_sum += e * e;
            self.err_max = self.err_max.max(e.abs());
            self.err_n += 1;
        }
        Ok(())
    }
}

fn main() {
    tendon_runtime::run_main("plant_simulator", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<PlantNodeParams>::from_env("plant")?;
    let p = rt.params().get();
    let lp = p.loop_params();
    let bench = BenchDrive::from_params(&p)?;
    let plant = match &bench {
        Some(b) => b.plant()?,
        None => SeaPlant::new(p.sea).context("plant parameters")?,
    };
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
        p.mode,
        p.plant_rate_hz,
        p.publish_rate_hz,
        p.sea.c_tot(),
        p.sea.eigenfrequency_rad_per_s() / std::f64::consts::TAU
    ));
    let imposed =
        ImposedOutput::build(&p.imposed_output, plant.params(), p.plant_rate_hz).map_err(anyhow::Error::msg).context("imposed_output")?;
    if let Some(b) = &bench {
        if p.imposed_output.kind != plant_simulator::imposed::ImposedKind::Off {
            anyhow::bail!("imposed_output is not supported with model_file/effects (the gap bench's output is clamped)");
        }
        rt.info(&format!("SEA plant from the gap model {}", b.origin));
    }
    let mut node = SeaNode { plant, bench, joint: p.joint.clone(), state_pub, u_v: 0.0, err_sq_sum: 0.0, err_max: 0.0, err_n: 0, imposed };
    let mut inputs: Vec<Box<dyn CommandInput<SeaNode, PlantNodeParams>>> = vec![Box::new(input)];
    run_plant(&mut rt, &lp, &mut node, &mut inputs)
}

// ---------------------------------------------------------------------------------------------
// Gap models (issue 8): `model_file` / `effects` build the plant with `sim_plant::effects::SeaBench`,
// the code `tendon gap` replays with, so a "measured robot" (hidden effects on) and an augmented
// model (`model.augmented.yaml`) both run in the stack.
// ---------------------------------------------------------------------------------------------

/// The plant driven through a gap bench: the bench's sub-stepping and force corrections, the
/// command history for `time_delay`, and its outputs (backlash/cubic spring force, sensor offsets).
struct BenchDrive {
    bench: sim_plant::effects::SeaBench,
    /// The model file (or `effects` parameter) it came from, for the log.
    origin: String,
    /// Commands applied so far, (plant time s, u V), strictly increasing times; only kept with a delay.
    hist_t: Vec<f64>,
    hist_u: Vec<f64>,
}

/// `model_file` as a path: absolute as is; relative against the repository root (compiled in),
/// else the working directory.
fn resolve_model_path(name: &str) -> std::path::PathBuf {
    let p = std::path::Path::new(name);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let in_repo = repo.join(p);
    if in_repo.is_file() || !p.is_file() {
        std::fs::canonicalize(&in_repo).unwrap_or(in_repo)
    } else {
        p.to_path_buf()
    }
}

impl BenchDrive {
    /// `None` when neither `model_file` nor `effects` is set (the plain `sea.*` plant).
    fn from_params(p: &PlantNodeParams) -> anyhow::Result<Option<Self>> {
        use sim_plant::effects::{EffectSpec, SeaBench};
        let inline: Vec<EffectSpec> = if p.effects.trim().is_empty() {
            Vec::new()
        } else {
            serde_yaml_ng::from_str(&p.effects).with_context(|| {
                format!("parameter `effects` is not a YAML list of effects ({{effect, acts_on, params}}): {:?}", p.effects)
            })?
        };
        let (bench, origin) = if !p.model_file.trim().is_empty() {
            let path = resolve_model_path(p.model_file.trim());
            let model = tendon_gap::ModelFile::load(&path).map_err(|e| anyhow::anyhow!("parameter `model_file`: {e}"))?;
            let tendon_gap::model::PlantSpec::Sea(bp) = &model.plant else {
                anyhow::bail!(
                    "parameter `model_file` {}: the model is a `{}` bench; plant_simulator runs the `sea` bench",
                    path.display(),
                    model.plant.kind()
                );
            };
            let mut effects = model.effects.clone();
            effects.extend(inline);
            let bench = SeaBench::new(bp, &effects).map_err(|e| anyhow::anyhow!("model_file {}: {e}", path.display()))?;
            let names: Vec<&str> = effects.iter().map(|e| e.effect.as_str()).collect();
            let origin =
                format!("{} (effects: [{}]; sea.* ignored), c_tot {:.0} N/m", path.display(), names.join(", "), bench.plant_params.c_tot());
            (bench, origin)
        } else if !inline.is_empty() {
            let bench = SeaBench::on_plant(p.sea, 1e-3, &inline).map_err(|e| anyhow::anyhow!("parameter `effects`: {e}"))?;
            (bench, format!("sea.* + effects {}", p.effects.trim()))
        } else {
            return Ok(None);
        };
        Ok(Some(BenchDrive { bench, origin, hist_t: Vec::new(), hist_u: Vec::new() }))
    }

    fn plant(&self) -> anyhow::Result<SeaPlant> {
        self.bench.plant(0.0, 0.0).map_err(|e| anyhow::anyhow!("gap model plant: {e}"))
    }

    /// One plant step with `u_v` applied now (the bench delays it if the model has a delay).
    fn step(&mut self, plant: &mut SeaPlant, u_v: f64, dt_s: f64) -> Result<(), String> {
        let t = plant.time_s();
        let d = self.bench.delay_s;
        if d > 0.0 {
            // ZOH history: a sample where u changes (the loop changes it only at command ticks).
            if self.hist_u.last() != Some(&u_v) {
                if self.hist_t.last().is_some_and(|&tl| tl >= t) {
                    self.hist_u.pop();
                    self.hist_t.pop();
                }
                self.hist_t.push(t);
                self.hist_u.push(u_v);
            }
            // Forget what no query can reach any more (keep the sample holding at t − d).
            if self.hist_t.len() > 8192 {
                let k = self.hist_t.partition_point(|&tk| tk <= t - d - 1.0).saturating_sub(1);
                self.hist_t.drain(..k);
                self.hist_u.drain(..k);
            }
            let sig = sim_plant::effects::InputSignal { t: &self.hist_t, v: &self.hist_u, hold: sim_plant::effects::Hold::Zoh };
            self.bench.advance(plant, t, dt_s, &|a, b| sig.mean(a - d, b - d)).map_err(|e| e.to_string())
        } else {
            self.bench.advance(plant, t, dt_s, &|_, _| u_v).map_err(|e| e.to_string())
        }
    }

    /// The plant state as the sensors see it: x1 and F_a from the bench outputs.
    fn measured(&self, plant: &SeaPlant) -> SeaPlantState {
        let s = plant.state();
        let [x1_m, force_n] = self.bench.outputs(plant.params().c_tot(), &s);
        SeaPlantState { x1_m, force_n, ..s }
    }
}

impl SeaNode {
    /// What the node publishes: the plant state, through the gap bench's outputs when one is set.
    fn measured_state(&self) -> SeaPlantState {
        match &self.bench {
            Some(b) => b.measured(&self.plant),
            None => self.plant.state(),
        }
    }
}
