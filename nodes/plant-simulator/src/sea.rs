//! The SEA plant node (seed 003 Bowden-cable SEA): `sim_plant::SeaPlant` as a message ↔ physics adapter.
//! Publishes `state` (`tendon_msgs/msg/SeaState`), reads `command` (`tendon_msgs/msg/SeaCommand`: the
//! motor voltage u, and the force reference the command tracks, for the tracking-error summary).
//!
//! A non-finite motor command is refused (logged, counted) and the safe command applies
//! (`hold_last`; `zero` = 0 V). `model_file` / `effects` build the plant from a gap model
//! (`sim_plant::effects::SeaBench`, the code `tendon gap` replays with); `imposed_output` moves the
//! output axis for the output-impedance experiment ([`crate::imposed`]).

use anyhow::Context as _;
use serde::{Deserialize, Serialize};
use sim_plant::{SeaParams, SeaPlant, SeaPlantState};
use tendon_contract::plant::{
    Backend, Binder, LockstepParams, LoopParams, Mode, Out, Outbox, Plant, PlantParams, PlantTick, RealtimeLoopParams, SafeCommand,
};
use tendon_msgs::msg::{SeaCommand, SeaState};

use crate::imposed::{ImposedKind, ImposedOutput, ImposedOutputParams};

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct PlantNodeParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    pub mode: Mode,
    /// Integration rate, Hz (RK4 fixed step 1/plant_rate_hz).
    #[schemars(
        range(max = tendon_contract::lockstep::MAX_RATE_HZ),
        extend("exclusiveMinimum" = 0.0, "x-constraints" = "a multiple of publish_rate_hz")
    )]
    pub plant_rate_hz: f64,
    /// State and `/clock` publication rate, Hz; a divisor of plant_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides plant_rate_hz (a whole number of plant steps per state)"))]
    pub publish_rate_hz: f64,
    /// Rate of the command input, Hz; a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    pub command_rate_hz: f64,
    /// `/clock` rate, Hz; a divisor of publish_rate_hz. Lockstep controllers use the state's stamp, so
    /// `/clock` only serves `use_sim_time` observers; at 1 kHz it halved the lockstep speed (every
    /// ros2-client node's spinner wakes for each `/clock` sample).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    pub clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s; 0 = run until stopped.
    #[schemars(range(min = 0.0))]
    pub sim_duration_s: f64,
    /// Joint name, stamped into every state (frame_id).
    pub joint: String,
    /// The SEA model (sim_plant::SeaParams, seed 003 Fig. 5): mass, stiffnesses, damping, motor, load, §4.2 effects.
    pub sea: SeaParams,
    /// Lockstep: the command wait, the safe command and the start barrier.
    pub lockstep: LockstepParams,
    /// Real time: the command watchdog (maximum command age, what applies when a command is too old).
    pub realtime: RealtimeLoopParams,
    /// Output motion x3(t) for `sea.load.kind: imposed` (seed 003 §4.3.3; `kind: off` = none). Read at start.
    pub imposed_output: ImposedOutputParams,
    /// Gap model file (issue 8; the format of `sim-plant/models/sea_bench.yaml`, e.g. the
    /// `model.augmented.yaml` that `tendon gap` writes): the plant becomes that model's SEA bench
    /// (its nominal parameters + its `effects:`, simulated by `sim_plant::effects::SeaBench`, the
    /// code `tendon gap` replays with) and `sea.*` is ignored. Relative paths resolve against the
    /// repository root (e.g. `sim-plant/models/sea_bench.yaml`), else the working directory.
    /// "" = off (the plain `sea.*` plant). Read at start.
    pub model_file: String,
    /// Effects of the gap vocabulary as YAML list text, e.g.
    /// `"[{effect: time_delay, acts_on: u, params: {delay_s: 0.004}}]"`: appended to the model
    /// file's effects, or (no model file) added on top of the `sea.*` plant. "" = none. Read at start.
    pub effects: String,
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
            realtime: RealtimeLoopParams::default(),
            imposed_output: ImposedOutputParams::default(),
            model_file: String::new(),
            effects: String::new(),
        }
    }
}

impl PlantParams for PlantNodeParams {
    fn loop_params(&self) -> LoopParams {
        tendon_contract::loop_params!(self)
    }
    fn validate(&self) -> Result<(), String> {
        self.imposed_output.validate(self.plant_rate_hz)?;
        self.sea.validate().map_err(|e| e.to_string())
    }
}

fn state_msg(tick: &PlantTick, joint: &str, s: &SeaPlantState, u_v: f64) -> SeaState {
    SeaState {
        header: tick.header(joint),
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

/// The SEA plant node: the plant, the applied command and the force-tracking figures.
#[derive(Debug)]
pub struct SeaPlantNode {
    plant: SeaPlant,
    /// Set by `model_file` / `effects`: the plant is stepped and read through the gap bench.
    bench: Option<BenchDrive>,
    joint: String,
    state: Out<SeaState>,
    u_v: f64,
    err_sq_sum: f64,
    err_max: f64,
    err_n: u64,
    imposed: ImposedOutput,
    said: String,
}

impl SeaPlantNode {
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

    fn safe(&mut self, safe: SafeCommand) {
        if safe == SafeCommand::Zero {
            self.u_v = 0.0;
        }
    }

    /// What the node publishes: the plant state, through the gap bench's outputs when one is set.
    fn measured_state(&self) -> SeaPlantState {
        match &self.bench {
            Some(b) => b.measured(&self.plant),
            None => self.plant.state(),
        }
    }
}

impl Plant for SeaPlantNode {
    type Params = PlantNodeParams;

    fn new<B: Backend>(p: &PlantNodeParams, b: &mut Binder<'_, Self, B>) -> Result<Self, String> {
        let bench = BenchDrive::from_params(p).map_err(|e| format!("{e:#}"))?;
        let plant = match &bench {
            Some(b) => b.plant().map_err(|e| format!("{e:#}"))?,
            None => SeaPlant::new(p.sea).map_err(|e| format!("plant parameters: {e}"))?,
        };
        let state = b.output::<SeaState>("state")?;
        b.command::<SeaCommand>("command", Self::apply, Self::safe)?;
        let mut said = format!(
            "SEA plant: mode {:?}, {} Hz integration, {} Hz publish, c_tot {:.0} N/m, f_e {:.2} Hz",
            p.mode,
            p.plant_rate_hz,
            p.publish_rate_hz,
            p.sea.c_tot(),
            p.sea.eigenfrequency_rad_per_s() / std::f64::consts::TAU
        );
        let imposed =
            ImposedOutput::build(&p.imposed_output, plant.params(), p.plant_rate_hz).map_err(|e| format!("imposed_output: {e}"))?;
        if let Some(b) = &bench {
            if p.imposed_output.kind != ImposedKind::Off {
                return Err("imposed_output is not supported with model_file/effects (the gap bench's output is clamped)".into());
            }
            said += &format!("; SEA plant from the gap model {}", b.origin);
        }
        Ok(SeaPlantNode { plant, bench, joint: p.joint.clone(), state, u_v: 0.0, err_sq_sum: 0.0, err_max: 0.0, err_n: 0, imposed, said })
    }

    fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String> {
        out.publish(&self.state, state_msg(tick, &self.joint, &self.measured_state(), self.u_v));
        Ok(())
    }

    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        if let Some(b) = &mut self.bench {
            return b.step(&mut self.plant, self.u_v, dt_s);
        }
        let imposed = self.imposed.at(self.plant.time_s(), dt_s);
        self.plant.step(self.u_v, imposed, dt_s).map_err(|e| e.to_string())
    }

    fn describe(&self) -> String {
        self.said.clone()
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

// ---------------------------------------------------------------------------------------------
// Gap models (issue 8): `model_file` / `effects` build the plant with `sim_plant::effects::SeaBench`,
// the code `tendon gap` replays with, so a "measured robot" (hidden effects on) and an augmented
// model (`model.augmented.yaml`) both run in the stack.
// ---------------------------------------------------------------------------------------------

/// The plant driven through a gap bench: the bench's sub-stepping and force corrections, the
/// command history for `time_delay`, and its outputs (backlash/cubic spring force, sensor offsets).
#[derive(Debug)]
struct BenchDrive {
    bench: sim_plant::effects::SeaBench,
    /// The model file (or `effects` parameter) it came from, for the log.
    origin: String,
    /// Commands applied so far, (plant time s, u V), strictly increasing times; only kept with a delay.
    hist_t: Vec<f64>,
    hist_u: Vec<f64>,
}

/// `model_file` as a path: absolute as is; relative as a source-tree path in the share folder
/// (`tendon_share`: an install maps `sim-plant/models/x` to its models folder), else the working directory.
fn resolve_model_path(name: &str) -> std::path::PathBuf {
    let p = std::path::Path::new(name);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    let Ok(share) = tendon_share::Share::locate() else {
        return p.to_path_buf();
    };
    let in_repo = share.resolve(p);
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking
mod tests {
    use super::*;
    use crate::testing::{run_ticks, Rig};
    use tendon_contract::plant::Recorded;

    fn rig(p: PlantNodeParams) -> Rig<SeaPlantNode> {
        Rig::new(&p)
    }

    fn command(u_v: f64, f_ref_n: f64) -> SeaCommand {
        SeaCommand { motor_command_v: u_v, force_reference_n: f_ref_n, ..SeaCommand::default() }
    }

    #[test]
    fn declares_state_and_command() {
        let mut rec = Recorded::default();
        tendon_contract::plant::PlantEngine::<SeaPlantNode>::new(&PlantNodeParams::default(), &mut rec).expect("engine");
        assert_eq!(rec.outputs, ["state"]);
        assert_eq!(rec.inputs, ["command"]);
    }

    /// 1 V on the clamped bench for 5 ms: F_m = k_m u = 60 N on M x'' + b x' + c_tot x = F_m from
    /// rest, whose closed form (underdamped step response) the published x1 and F_a follow.
    #[test]
    fn a_voltage_step_moves_the_motor_mass_as_the_closed_form_step_response() {
        let p = PlantNodeParams::default();
        let (m, b, c) = (p.sea.mass_kg, p.sea.damping_n_s_per_m, p.sea.c_tot());
        let mut r = rig(p);
        let states: Vec<SeaState> = run_ticks(&mut r, 6, |_| Some(command(1.0, f64::NAN)));
        let f = 60.0;
        let wn = (c / m).sqrt();
        let zeta = b / (2.0 * (c * m).sqrt());
        assert!(zeta < 1.0, "the bench is underdamped (ζ = {zeta})");
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let x = |t: f64| f / c * (1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
        for (k, s) in states.iter().enumerate() {
            let t = k as f64 * 1e-3;
            assert!((s.motor_position_m - x(t)).abs() < 1e-9 * f / c, "t = {t}: x1 {} vs {}", s.motor_position_m, x(t));
            assert!((s.force_n - c * s.motor_position_m).abs() < 1e-9, "F_a = c_tot x1 (clamped output)");
            assert_eq!(s.output_position_m, 0.0);
            assert_eq!(s.motor_command_v, if k == 0 { 0.0 } else { 1.0 }, "the state reports the command applied so far");
            assert_eq!(s.motor_force_n, if k == 0 { 0.0 } else { f });
            assert_eq!(tendon_msgs::time_to_ns(&s.header.stamp), k as i64 * 1_000_000);
            assert_eq!(s.header.frame_id, "knee");
        }
    }

    #[test]
    fn the_state_message_is_the_physics_state() {
        let mut r = rig(PlantNodeParams::default());
        let _: Vec<SeaState> = run_ticks(&mut r, 3, |k| Some(command(0.5 * k as f64, f64::NAN)));
        let want = r.engine.plant().plant.state();
        let s = r.peek::<SeaState>(0).remove(0);
        assert_eq!(
            [
                s.motor_position_m,
                s.motor_velocity_m_per_s,
                s.output_position_m,
                s.output_velocity_m_per_s,
                s.spring_deflection_m,
                s.force_n,
                s.motor_force_n
            ],
            [want.x1_m, want.v1_m_per_s, want.x3_m, want.v3_m_per_s, want.spring_deflection_m, want.force_n, want.motor_force_n]
        );
        assert_eq!(s.joint, "knee");
    }

    #[test]
    fn a_nan_command_is_refused_and_zero_drives_0_v() {
        let p = PlantNodeParams {
            lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() },
            ..PlantNodeParams::default()
        };
        let mut r = rig(p);
        r.tick(Some(command(2.0, f64::NAN)));
        assert_eq!(r.engine.plant().u_v, 2.0);
        let logs = r.tick(Some(command(f64::NAN, f64::NAN)));
        assert_eq!(r.engine.plant().u_v, 0.0);
        assert_eq!(r.engine.counters().rejected, 1);
        assert!(format!("{logs:?}").contains("rejected non-finite motor command NaN"), "{logs:?}");
        // hold_last keeps the last good voltage instead.
        let mut r = rig(PlantNodeParams::default());
        r.tick(Some(command(2.0, f64::NAN)));
        r.tick(Some(command(f64::INFINITY, f64::NAN)));
        assert_eq!(r.engine.plant().u_v, 2.0);
        // A missing command (timeout) takes the same path.
        let p = PlantNodeParams {
            lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() },
            ..PlantNodeParams::default()
        };
        let mut r = rig(p);
        r.tick(Some(command(2.0, f64::NAN)));
        r.tick::<SeaCommand>(None);
        assert_eq!(r.engine.plant().u_v, 0.0);
        assert_eq!(r.engine.counters().timeouts, 1);
    }

    #[test]
    fn tracking_error_is_against_the_force_at_the_answered_tick() {
        let mut r = rig(PlantNodeParams::default());
        r.tick(Some(command(1.0, 10.0))); // F_a(0) = 0: error 10 N
        let f1 = r.engine.plant().plant.state().force_n;
        r.tick(Some(command(1.0, 0.0))); // error −F_a(1 ms)
        let s = r.engine.summary(serde_json::Map::new());
        assert_eq!(s["control_ticks"], 2);
        assert!((s["force_tracking_max_error_n"].as_f64().unwrap_or(0.0) - 10.0_f64.max(f1.abs())).abs() < 1e-12);
        let rms = ((100.0 + f1 * f1) / 2.0).sqrt();
        assert!((s["force_tracking_rms_error_n"].as_f64().unwrap_or(0.0) - rms).abs() < 1e-12);
    }

    #[test]
    fn imposed_output_needs_the_plain_plant_and_an_imposed_load() {
        let mut p = PlantNodeParams::default();
        p.imposed_output.kind = ImposedKind::Sine;
        let e = Rig::<SeaPlantNode>::try_new(&p).map(|_| ()).unwrap_err();
        assert!(e.starts_with("imposed_output: imposed_output.kind sine needs sea.load.kind: imposed"), "{e}");
        p.sea.load = sim_plant::SeaLoad::Imposed;
        p.effects = "[{effect: time_delay, acts_on: u, params: {delay_s: 0.004}}]".into();
        let e = Rig::<SeaPlantNode>::try_new(&p).map(|_| ()).unwrap_err();
        assert!(e.starts_with("imposed_output is not supported with model_file/effects"), "{e}");
    }
}
