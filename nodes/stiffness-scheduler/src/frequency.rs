//! The gait-frequency part of the scheduler (profile `frequency`, seed 002 §VI-C: "the best
//! performing leg ... changes as a function of frequency"): `cpg_state` (`CpgState`, the CPG's
//! smoothed f) → the pure sweep-table choice ([`stiffness_schedule::frequency`]) → `leg_variant_command`
//! (`LegVariantCommand`, to the quadruped plant) and, on a change, one `gait_command`
//! (`GaitCommand`: Table I's preset for the new legs at that f, to the CPG).
//!
//! Chained lockstep: every `cpg_state` t_k is answered with a `LegVariantCommand` stamped t_k (the
//! plant with `leg_variant_source: upstream` waits for it). A choice is made once f has been steady
//! (max − min over `settle_window_s` ≤ `settle_tolerance_hz`), so a frequency ramp of eq. (6) does
//! not flip legs on its way. The plant puts the new springs on each leg in its swing.
//! Safe output: the current leg variant (no change on a bad state).

use std::collections::VecDeque;

use cpg::LegVariant;
use serde::{Deserialize, Serialize};
use stiffness_schedule::frequency::{FrequencySchedule, Objective, DEFAULT_SWEEP_TABLE_JSON};
use tendon_contract::{Backend, Binder, Controller, Io, Out, OutputSpec, RunParams, Tick};
use tendon_msgs::msg::{CpgState, GaitCommand, LegVariantCommand};

use crate::SchedulerNodeParams;

/// `frequency.*` parameters (e.g. `launch-configs/quadruped_schedule.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FrequencyParams {
    /// Sweep table (`sweep_table.json` of `tendon experiment quadruped_sweep`); "" = the shipped
    /// `laws/stiffness-schedule/data/sweep_table.json` (compiled in).
    pub table_path: String,
    /// speed (highest average trot speed) | efficiency (lowest COT).
    pub objective: Objective,
    /// The variant the plant starts with (its `leg_variant`): S1 | S2 | S3.
    #[schemars(extend("enum" = ["S1", "S2", "S3"]))]
    pub initial_variant: String,
    /// f must stay within `settle_tolerance_hz` this long before a choice, s.
    #[schemars(range(min = 0.01, max = 10.0))]
    pub settle_window_s: f64,
    /// Settled: max − min of f over `settle_window_s` is at most this, Hz.
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0.0))]
    pub settle_tolerance_hz: f64,
    /// Also send the CPG Table I's preset for the chosen legs (o_r depends on the variant).
    pub send_gait_command: bool,
}

impl Default for FrequencyParams {
    fn default() -> Self {
        FrequencyParams {
            table_path: String::new(),
            objective: Objective::Speed,
            initial_variant: "S1".into(),
            settle_window_s: 0.3,
            settle_tolerance_hz: 0.01,
            send_gait_command: true,
        }
    }
}

fn parse_variant(s: &str) -> Result<LegVariant, String> {
    match s {
        "S1" => Ok(LegVariant::S1),
        "S2" => Ok(LegVariant::S2),
        "S3" => Ok(LegVariant::S3),
        _ => Err(format!("unknown leg variant '{s}' (S1 | S2 | S3)")),
    }
}

fn label(v: LegVariant) -> &'static str {
    match v {
        LegVariant::S1 => "S1",
        LegVariant::S2 => "S2",
        LegVariant::S3 => "S3",
    }
}

impl FrequencyParams {
    /// Ranges; the table itself is read (and checked) at start.
    pub fn validate(&self) -> Result<(), String> {
        parse_variant(&self.initial_variant).map_err(|e| format!("frequency.initial_variant: {e}"))?;
        if !(self.settle_window_s.is_finite() && (0.01..=10.0).contains(&self.settle_window_s)) {
            return Err(format!("frequency.settle_window_s must be in [0.01, 10], got {}", self.settle_window_s));
        }
        if !(self.settle_tolerance_hz.is_finite() && self.settle_tolerance_hz > 0.0 && self.settle_tolerance_hz <= 1.0) {
            return Err(format!("frequency.settle_tolerance_hz must be in (0, 1], got {}", self.settle_tolerance_hz));
        }
        Ok(())
    }

    fn schedule(&self) -> Result<FrequencySchedule, String> {
        let json = if self.table_path.is_empty() {
            DEFAULT_SWEEP_TABLE_JSON.to_string()
        } else {
            std::fs::read_to_string(&self.table_path).map_err(|e| format!("frequency.table_path {}: {e}", self.table_path))?
        };
        FrequencySchedule::from_sweep_json(&json).map_err(|e| format!("sweep table: {e}"))
    }
}

#[derive(Debug)]
pub struct FrequencyScheduler {
    fp: FrequencyParams,
    schedule: FrequencySchedule,
    current: LegVariant,
    leg: Out<LegVariantCommand>,
    gait: Out<GaitCommand>,
    recent: VecDeque<(i64, f64)>,
    last_f: f64,
    last_speed: f64,
    chosen_for: Option<f64>,
    changes: Vec<serde_json::Value>,
    answered: u64,
}

impl FrequencyScheduler {
    fn send(&mut self, tick: &Tick, io: &mut Io<'_>) {
        io.publish(
            &self.leg,
            LegVariantCommand {
                header: tick.header.clone(),
                leg_variant: label(self.current).into(),
                frequency_hz: self.last_f,
                predicted_speed_m_per_s: self.last_speed,
            },
        );
        self.answered += 1;
    }

    /// Once f has been steady: the sweep table's choice, and Table I's preset to the CPG on a change.
    fn choose(&mut self, tick: &Tick, s: &CpgState, io: &mut Io<'_>) {
        let fp = &self.fp;
        match self.schedule.choose(s.frequency_hz, fp.objective) {
            Ok(c) => {
                self.last_f = s.frequency_hz;
                self.last_speed = c.predicted_speed_m_per_s;
                let t = tick.elapsed_s;
                if c.variant == self.current {
                    return;
                }
                io.info(format!(
                    "t = {t:.3} s: f = {:.3} Hz steady; {} -> {} (predicted {:.3} m/s, COT {:.2})",
                    s.frequency_hz,
                    label(self.current),
                    label(c.variant),
                    c.predicted_speed_m_per_s,
                    c.predicted_cost_of_transport
                ));
                self.changes.push(serde_json::json!({"t_s": t, "frequency_hz": s.frequency_hz, "from": label(self.current), "to": label(c.variant), "predicted_speed_m_per_s": c.predicted_speed_m_per_s}));
                self.current = c.variant;
                if !fp.send_gait_command {
                    return;
                }
                // Table I lists f = 1, 2, 3, 4 Hz only; elsewhere keep the CPG's o_r.
                let f_table = s.frequency_hz.round();
                if (s.frequency_hz - f_table).abs() <= fp.settle_tolerance_hz && (1.0..=4.0).contains(&f_table) {
                    let mut header = tick.header.clone();
                    header.frame_id = String::new();
                    io.publish(
                        &self.gait,
                        GaitCommand {
                            header,
                            gait: String::new(),
                            use_table_i: true,
                            leg_variant: label(self.current).into(),
                            frequency_hz: f_table,
                            duty_factor: -1.0,
                            knee_retraction_timing_fraction: -1.0,
                            set_joint_shape: false,
                            hip_amplitude_rad: [0.0; 4],
                            hip_offset_rad: [0.0; 4],
                            knee_amplitude_rad: [0.0; 4],
                            knee_offset_rad: [0.0; 4],
                        },
                    );
                } else {
                    io.info(format!("f = {:.3} Hz is not a Table I frequency: the CPG keeps its o_r", s.frequency_hz));
                }
            }
            Err(e) => io.warn(format!("no choice at f = {:.3} Hz: {e}; keeping {}", s.frequency_hz, label(self.current))),
        }
    }
}

impl Controller for FrequencyScheduler {
    const NAME: &'static str = crate::NODE_NAME;
    const STATE_TOPIC: &'static str = "cpg_state";
    type Params = SchedulerNodeParams;
    type State = CpgState;

    fn run_defaults() -> RunParams {
        // The tick grid must not skip CPG states (100 Hz): 1 kHz answers every one of them.
        RunParams::at(1000.0)
    }
    fn validate(p: &SchedulerNodeParams, run: &RunParams) -> Result<(), String> {
        crate::validate(p, run)
    }
    fn new<B: Backend>(p: &SchedulerNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        let fp = p.frequency.clone();
        let leg = b.output(OutputSpec::answer("leg_variant_command"))?;
        let gait = b.output(OutputSpec::event("gait_command").wait_for_reader(fp.send_gait_command))?;
        Ok(FrequencyScheduler {
            schedule: fp.schedule()?,
            current: parse_variant(&fp.initial_variant)?,
            fp,
            leg,
            gait,
            recent: VecDeque::new(),
            last_f: f64::NAN,
            last_speed: f64::NAN,
            chosen_for: None,
            changes: Vec::new(),
            answered: 0,
        })
    }
    fn describe(&self) -> String {
        let fp = &self.fp;
        format!(
            "profile frequency: {} table ({} trot rows), objective {:?}, start {}; choose once f is steady ({} Hz over {} s)",
            if fp.table_path.is_empty() { "shipped" } else { fp.table_path.as_str() },
            self.schedule.entries().len(),
            fp.objective,
            label(self.current),
            fp.settle_tolerance_hz,
            fp.settle_window_s
        )
    }

    fn update(&mut self, tick: &Tick, s: &CpgState, io: &mut Io<'_>) -> Result<(), String> {
        let t_ns = tick.t_ns;
        let window_ns = (self.fp.settle_window_s * 1e9).round() as i64;
        self.recent.push_back((t_ns, s.frequency_hz));
        while self.recent.front().is_some_and(|(t, _)| t_ns - t > window_ns) {
            self.recent.pop_front();
        }
        let full = self.recent.front().is_some_and(|(t, _)| t_ns - t >= window_ns - 1);
        let (lo, hi) = self.recent.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, f)| (a.min(*f), b.max(*f)));
        let steady = full && hi - lo <= self.fp.settle_tolerance_hz;
        // Decide once per steady frequency (a new steady f after a change decides again).
        if steady && self.chosen_for.is_none_or(|f| (f - s.frequency_hz).abs() > self.fp.settle_tolerance_hz) {
            self.chosen_for = Some(s.frequency_hz);
            self.choose(tick, s, io);
        }
        self.send(tick, io);
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, _: Option<&CpgState>, io: &mut Io<'_>) {
        self.send(tick, io);
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "profile": "frequency",
            "leg_variant_commands_sent": self.answered,
            "final_variant": label(self.current),
            "changes": self.changes,
        })
    }
}
