//! Frequency-dependent leg choice (seed 002 §VI-C: "the best performing leg in terms of speed or
//! efficiency changes as a function of frequency"), from the sweep table of the `quadruped_sweep`
//! experiment (`sweep_table.json`). Pure: the table is an argument.
//!
//! For a gait frequency f, each variant's metric is interpolated linearly between the two table
//! frequencies that bracket f (held constant beyond the table's ends); the variant with the best
//! interpolated metric wins (highest speed, or lowest COT among runs that move). The stiffness
//! scheduler's `frequency` profile (`stiffness_scheduler_node`, `frequency.rs`) uses this at run time.

use cpg::LegVariant;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The shipped table: `laws/stiffness-schedule/data/sweep_table.json`, written by `tendon experiment
/// quadruped_sweep` (the paper's durations, Table I, S1/S2/S3 × pronk/trot × 1–4 Hz). Trot speeds,
/// m/s — 1 Hz: S3 0.091, S1 0.079, S2 0.037; 2 Hz: S1 0.135, S3 0.129, S2 0.053; 3 Hz: S1 0.430,
/// S2 0.298, S3 0.202; 4 Hz: S3 0.497, S1 0.484, S2 0.329.
pub const DEFAULT_SWEEP_TABLE_JSON: &str = include_str!("../data/sweep_table.json");

/// One trot run of the sweep (extra fields of the table's rows are ignored).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepEntry {
    /// Leg variant.
    pub variant: LegVariant,
    /// f, Hz.
    pub frequency_hz: f64,
    /// Average forward speed, m/s.
    pub average_speed_m_per_s: f64,
    /// COT = P/(m g v); `None` when the run did not move.
    pub cost_of_transport: Option<f64>,
}

/// What "best" means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Highest average speed.
    Speed,
    /// Lowest cost of transport.
    Efficiency,
}

/// The schedule's answer for one frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    /// The variant to use.
    pub variant: LegVariant,
    /// Its interpolated speed, m/s.
    pub predicted_speed_m_per_s: f64,
    /// Its interpolated COT (∞ if unknown).
    pub predicted_cost_of_transport: f64,
}

/// Why a schedule cannot be built or asked.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScheduleError {
    /// No entries.
    #[error("the sweep table is empty")]
    Empty,
    /// A frequency or speed is not finite, or a frequency is ≤ 0.
    #[error("sweep entry {index} has an invalid value (f = {frequency_hz} Hz, v = {speed_m_per_s} m/s)")]
    BadEntry { index: usize, frequency_hz: f64, speed_m_per_s: f64 },
    /// The same (variant, f) twice.
    #[error("sweep entry {index} repeats {variant:?} at {frequency_hz} Hz")]
    Duplicate { index: usize, variant: LegVariant, frequency_hz: f64 },
    /// The asked frequency is not finite or ≤ 0.
    #[error("frequency {frequency_hz} Hz is not finite and > 0")]
    BadFrequency { frequency_hz: f64 },
    /// No variant has a usable metric for this objective.
    #[error("no variant has a finite metric for {objective:?}")]
    NoCandidate { objective: Objective },
    /// The JSON table did not parse.
    #[error("sweep table JSON: {0}")]
    Json(String),
}

/// A validated sweep table.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencySchedule {
    entries: Vec<SweepEntry>,
}

#[derive(Deserialize)]
struct Row {
    variant: LegVariant,
    gait: String,
    frequency_hz: f64,
    average_speed_m_per_s: f64,
    cost_of_transport: Option<f64>,
}

impl FrequencySchedule {
    /// Checks the entries (finite, f > 0, no duplicates).
    pub fn new(entries: Vec<SweepEntry>) -> Result<Self, ScheduleError> {
        if entries.is_empty() {
            return Err(ScheduleError::Empty);
        }
        for (index, e) in entries.iter().enumerate() {
            if !(e.frequency_hz.is_finite() && e.frequency_hz > 0.0 && e.average_speed_m_per_s.is_finite()) {
                return Err(ScheduleError::BadEntry { index, frequency_hz: e.frequency_hz, speed_m_per_s: e.average_speed_m_per_s });
            }
            if entries[..index].iter().any(|o| o.variant == e.variant && o.frequency_hz == e.frequency_hz) {
                return Err(ScheduleError::Duplicate { index, variant: e.variant, frequency_hz: e.frequency_hz });
            }
        }
        Ok(Self { entries })
    }

    /// The trot rows of `quadruped_sweep`'s `sweep_table.json`.
    pub fn from_sweep_json(json: &str) -> Result<Self, ScheduleError> {
        let rows: Vec<Row> = serde_json::from_str(json).map_err(|e| ScheduleError::Json(e.to_string()))?;
        Self::new(
            rows.into_iter()
                .filter(|r| r.gait == "trot")
                .map(|r| SweepEntry {
                    variant: r.variant,
                    frequency_hz: r.frequency_hz,
                    average_speed_m_per_s: r.average_speed_m_per_s,
                    cost_of_transport: r.cost_of_transport,
                })
                .collect(),
        )
    }

    /// The entries.
    pub fn entries(&self) -> &[SweepEntry] {
        &self.entries
    }

    /// Interpolated (speed, COT) of one variant at f; `None` if the variant is not in the table.
    pub fn predict(&self, variant: LegVariant, frequency_hz: f64) -> Option<(f64, f64)> {
        let mut rows: Vec<&SweepEntry> = self.entries.iter().filter(|e| e.variant == variant).collect();
        if rows.is_empty() {
            return None;
        }
        rows.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        let cot = |e: &SweepEntry| e.cost_of_transport.filter(|c| c.is_finite()).unwrap_or(f64::INFINITY);
        let (first, last) = (rows[0], rows[rows.len() - 1]);
        if frequency_hz <= first.frequency_hz {
            return Some((first.average_speed_m_per_s, cot(first)));
        }
        if frequency_hz >= last.frequency_hz {
            return Some((last.average_speed_m_per_s, cot(last)));
        }
        for w in rows.windows(2) {
            let (a, b) = (w[0], w[1]);
            if frequency_hz <= b.frequency_hz {
                let u = (frequency_hz - a.frequency_hz) / (b.frequency_hz - a.frequency_hz);
                let lerp = |x: f64, y: f64| x + u * (y - x);
                return Some((lerp(a.average_speed_m_per_s, b.average_speed_m_per_s), lerp(cot(a), cot(b))));
            }
        }
        None
    }

    /// The best variant at f for `objective`.
    pub fn choose(&self, frequency_hz: f64, objective: Objective) -> Result<Choice, ScheduleError> {
        if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
            return Err(ScheduleError::BadFrequency { frequency_hz });
        }
        let mut best: Option<Choice> = None;
        for v in [LegVariant::S1, LegVariant::S2, LegVariant::S3] {
            let Some((speed, cot)) = self.predict(v, frequency_hz) else { continue };
            let c = Choice { variant: v, predicted_speed_m_per_s: speed, predicted_cost_of_transport: cot };
            let better = match (objective, &best) {
                (_, None) => objective == Objective::Speed || cot.is_finite(),
                (Objective::Speed, Some(b)) => speed > b.predicted_speed_m_per_s,
                (Objective::Efficiency, Some(b)) => cot < b.predicted_cost_of_transport,
            };
            if better {
                best = Some(c);
            }
        }
        best.ok_or(ScheduleError::NoCandidate { objective })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use LegVariant::*;

    fn e(variant: LegVariant, f: f64, v: f64, cot: f64) -> SweepEntry {
        SweepEntry { variant, frequency_hz: f, average_speed_m_per_s: v, cost_of_transport: Some(cot) }
    }

    #[test]
    fn best_variant_changes_with_frequency_and_interpolates() {
        // S3 fastest at 1 Hz, S1 at 3 Hz (shape of the measured sweep).
        let Ok(s) = FrequencySchedule::new(vec![
            e(S1, 1.0, 0.08, 2.2),
            e(S1, 3.0, 0.43, 1.3),
            e(S2, 1.0, 0.04, 3.7),
            e(S2, 3.0, 0.30, 1.5),
            e(S3, 1.0, 0.09, 1.4),
            e(S3, 3.0, 0.23, 2.1),
        ]) else {
            panic!("valid table refused")
        };
        assert!(matches!(s.choose(1.0, Objective::Speed), Ok(Choice { variant: S3, .. })));
        assert!(matches!(s.choose(3.0, Objective::Speed), Ok(Choice { variant: S1, .. })));
        assert!(matches!(s.choose(1.0, Objective::Efficiency), Ok(Choice { variant: S3, .. })));
        assert!(matches!(s.choose(3.0, Objective::Efficiency), Ok(Choice { variant: S1, .. })));
        // Halfway: S1 (0.08 + 0.43)/2 = 0.255 > S3 0.16.
        let Some((v, c)) = s.predict(S1, 2.0) else { panic!("S1 missing") };
        assert!((v - 0.255).abs() < 1e-12 && (c - 1.75).abs() < 1e-12);
        // Beyond the table: held.
        assert_eq!(s.predict(S2, 10.0), Some((0.30, 1.5)));
        assert!(matches!(s.choose(f64::NAN, Objective::Speed), Err(ScheduleError::BadFrequency { .. })));
    }

    #[test]
    fn shipped_table_parses_and_the_best_variant_changes_with_frequency() {
        let Ok(s) = FrequencySchedule::from_sweep_json(DEFAULT_SWEEP_TABLE_JSON) else { panic!("shipped table refused") };
        assert_eq!(s.entries().len(), 12);
        let best: Vec<LegVariant> =
            [1.0, 2.0, 3.0, 4.0].iter().filter_map(|&f| s.choose(f, Objective::Speed).ok().map(|c| c.variant)).collect();
        assert_eq!(best, vec![S3, S1, S1, S3]);
    }

    #[test]
    fn refuses_bad_tables_and_reads_the_sweep_json() {
        assert_eq!(FrequencySchedule::new(vec![]), Err(ScheduleError::Empty));
        assert!(matches!(
            FrequencySchedule::new(vec![e(S1, 1.0, 0.1, 1.0), e(S1, 1.0, 0.2, 1.0)]),
            Err(ScheduleError::Duplicate { index: 1, .. })
        ));
        let json = r#"[{"variant":"S1","gait":"pronk","frequency_hz":1.0,"duration_s":20.0,"average_speed_m_per_s":0.0,"mean_peak_height_m":0.09,"standing_height_m":0.085,"average_positive_power_w":1.0,"cost_of_transport":null},
                       {"variant":"S2","gait":"trot","frequency_hz":4.0,"duration_s":5.0,"average_speed_m_per_s":0.33,"mean_peak_height_m":0.06,"standing_height_m":0.055,"average_positive_power_w":2.5,"cost_of_transport":2.0}]"#;
        let Ok(s) = FrequencySchedule::from_sweep_json(json) else { panic!("table refused") };
        assert_eq!(s.entries().len(), 1);
        assert!(matches!(s.choose(4.0, Objective::Efficiency), Ok(Choice { variant: S2, .. })));
    }
}
