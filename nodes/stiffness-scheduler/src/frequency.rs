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

use std::collections::VecDeque;
use std::time::Duration;

use anyhow::Context as _;
use cpg::LegVariant;
use serde::{Deserialize, Serialize};
use stiffness_schedule::frequency::{FrequencySchedule, Objective, DEFAULT_SWEEP_TABLE_JSON};
use tendon_msgs::{
    msg::{CpgState, GaitCommand, LegVariantCommand},
    std_msgs::msg::Header,
};
use tendon_runtime::{lockstep::Stamped, qos, Runtime};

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

    fn schedule(&self) -> anyhow::Result<FrequencySchedule> {
        let json = if self.table_path.is_empty() {
            DEFAULT_SWEEP_TABLE_JSON.to_string()
        } else {
            std::fs::read_to_string(&self.table_path).with_context(|| format!("frequency.table_path {}", self.table_path))?
        };
        FrequencySchedule::from_sweep_json(&json).map_err(|e| anyhow::anyhow!("sweep table: {e}"))
    }
}

/// The `frequency` profile: CPG state in, leg variant out (chained lockstep), Table I preset to the CPG.
pub fn run(mut rt: Runtime<SchedulerNodeParams>) -> anyhow::Result<()> {
    let p = rt.params().get();
    let fp = p.frequency.clone();
    let schedule = fp.schedule()?;
    let mut current = parse_variant(&fp.initial_variant).map_err(anyhow::Error::msg)?;
    let state_q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<CpgState>("cpg_state", state_q)?;
    let leg_pub = rt.publisher::<LegVariantCommand>("leg_variant_command", out_q)?;
    let gait_pub = rt.publisher::<GaitCommand>("gait_command", qos::command())?;
    rt.info(&format!(
        "stiffness scheduler, profile frequency: {} table ({} trot rows), objective {:?}, start {}; choose once f is steady \
         ({} Hz over {} s); {} -> {} + {}",
        if fp.table_path.is_empty() { "shipped" } else { fp.table_path.as_str() },
        schedule.entries().len(),
        fp.objective,
        label(current),
        fp.settle_tolerance_hz,
        fp.settle_window_s,
        state_sub.topic(),
        leg_pub.topic(),
        gait_pub.topic()
    ));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| {
            state_sub.publisher_count(rt) >= 1
                && leg_pub.subscription_count(rt) >= 1
                && (!fp.send_gait_command || gait_pub.subscription_count(rt) >= 1)
        },
        || format!("no CPG on {} or no plant on {} / CPG on {}", state_sub.topic(), leg_pub.topic(), gait_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let window_ns = (fp.settle_window_s * 1e9).round() as i64;
    let mut recent: VecDeque<(i64, f64)> = VecDeque::new();
    let mut t0_ns: Option<i64> = None;
    let (mut last_f, mut last_speed) = (f64::NAN, f64::NAN);
    let mut chosen_for: Option<f64> = None;
    let mut changes: Vec<serde_json::Value> = Vec::new();
    let mut answered = 0u64;
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            let t0 = *t0_ns.get_or_insert(t_ns);
            recent.push_back((t_ns, s.frequency_hz));
            while recent.front().is_some_and(|(t, _)| t_ns - t > window_ns) {
                recent.pop_front();
            }
            let full = recent.front().is_some_and(|(t, _)| t_ns - t >= window_ns - 1);
            let (lo, hi) = recent.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, f)| (a.min(*f), b.max(*f)));
            let steady = full && hi - lo <= fp.settle_tolerance_hz;
            // Decide once per steady frequency (a new steady f after a change decides again).
            if steady && chosen_for.is_none_or(|f| (f - s.frequency_hz).abs() > fp.settle_tolerance_hz) {
                chosen_for = Some(s.frequency_hz);
                match schedule.choose(s.frequency_hz, fp.objective) {
                    Ok(c) => {
                        last_f = s.frequency_hz;
                        last_speed = c.predicted_speed_m_per_s;
                        let t = (t_ns - t0) as f64 * 1e-9;
                        if c.variant != current {
                            rt.info(&format!(
                                "t = {t:.3} s: f = {:.3} Hz steady; {} -> {} (predicted {:.3} m/s, COT {:.2})",
                                s.frequency_hz,
                                label(current),
                                label(c.variant),
                                c.predicted_speed_m_per_s,
                                c.predicted_cost_of_transport
                            ));
                            changes.push(serde_json::json!({"t_s": t, "frequency_hz": s.frequency_hz, "from": label(current), "to": label(c.variant), "predicted_speed_m_per_s": c.predicted_speed_m_per_s}));
                            current = c.variant;
                            if fp.send_gait_command {
                                // Table I lists f = 1, 2, 3, 4 Hz only; elsewhere keep the CPG's o_r.
                                let f_table = s.frequency_hz.round();
                                if (s.frequency_hz - f_table).abs() <= fp.settle_tolerance_hz && (1.0..=4.0).contains(&f_table) {
                                    let g = GaitCommand {
                                        header: Header { stamp: s.header.stamp.clone(), frame_id: String::new() },
                                        gait: String::new(),
                                        use_table_i: true,
                                        leg_variant: label(current).into(),
                                        frequency_hz: f_table,
                                        duty_factor: -1.0,
                                        knee_retraction_timing_fraction: -1.0,
                                        set_joint_shape: false,
                                        hip_amplitude_rad: [0.0; 4],
                                        hip_offset_rad: [0.0; 4],
                                        knee_amplitude_rad: [0.0; 4],
                                        knee_offset_rad: [0.0; 4],
                                    };
                                    if let Err(e) = gait_pub.publish(g) {
                                        rt.warn(&format!("Table I preset for {} not sent to the CPG: {e}", label(current)));
                                    }
                                } else {
                                    rt.info(&format!("f = {:.3} Hz is not a Table I frequency: the CPG keeps its o_r", s.frequency_hz));
                                }
                            }
                        }
                    }
                    Err(e) => rt.warn(&format!("no choice at f = {:.3} Hz: {e}; keeping {}", s.frequency_hz, label(current))),
                }
            }
            let msg = LegVariantCommand {
                header: Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() },
                leg_variant: label(current).into(),
                frequency_hz: last_f,
                predicted_speed_m_per_s: last_speed,
            };
            if let Err(e) = leg_pub.publish(msg) {
                rt.warn(&format!("leg variant for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({
        "profile": "frequency",
        "leg_variant_commands_sent": answered,
        "final_variant": label(current),
        "changes": changes,
    }));
    Ok(())
}
