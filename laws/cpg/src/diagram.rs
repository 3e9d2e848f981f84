//! Stance/swing intervals per leg (the footfall / gait diagram) from sampled phases.

use crate::cpg::{in_stance, CpgOutput};
use crate::gait::NUM_LEGS;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// One sample of the CPG: time, phases and the duty factor in force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaitSample {
    /// Sample time, s (any origin; strictly increasing along a series).
    pub time_s: f64,
    /// φ_i, rad, in [0, 2π).
    pub phases_rad: [f64; NUM_LEGS],
    /// d at this sample.
    pub duty_factor: f64,
}

impl GaitSample {
    /// The sample a CPG step produced at `time_s`.
    pub fn from_output(time_s: f64, out: &CpgOutput) -> Self {
        Self { time_s, phases_rad: out.phases_rad, duty_factor: out.duty_factor }
    }
}

/// Stance (φ < 2πd, first branch of eq. (3)) or swing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// Foot commanded on the ground.
    Stance,
    /// Foot commanded in the air.
    Swing,
}

/// A maximal run of one contact kind, [start_s, end_s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactInterval {
    /// Stance or swing.
    pub kind: ContactKind,
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
}

/// Intervals per leg, in leg order FL, FR, RL, RR.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GaitDiagram {
    /// Time-ordered, non-overlapping, adjacent intervals of each leg.
    pub legs: [Vec<ContactInterval>; NUM_LEGS],
}

impl GaitDiagram {
    /// Stance time over total time of one leg (0 if the diagram is empty).
    pub fn stance_fraction(&self, leg: usize) -> f64 {
        let Some(intervals) = self.legs.get(leg) else {
            return 0.0;
        };
        let (mut stance, mut total) = (0.0, 0.0);
        for iv in intervals {
            let len = iv.end_s - iv.start_s;
            total += len;
            if iv.kind == ContactKind::Stance {
                stance += len;
            }
        }
        if total > 0.0 {
            stance / total
        } else {
            0.0
        }
    }
}

/// Why [`gait_diagram`] refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum GaitDiagramError {
    /// A sample time is NaN or infinite.
    #[error("sample {index} has non-finite time {time_s}")]
    NonFiniteTime { index: usize, time_s: f64 },
    /// Sample times must increase strictly.
    #[error("sample {index} at {time_s} s is not after the previous one at {previous_s} s")]
    NonIncreasingTime { index: usize, previous_s: f64, time_s: f64 },
    /// A phase is outside [0, 2π).
    #[error("sample {index}, leg {leg}: phase {phase_rad} rad not in [0, 2π)")]
    PhaseOutOfRange { index: usize, leg: usize, phase_rad: f64 },
    /// A duty factor is outside (0, 1).
    #[error("sample {index}: duty factor {duty_factor} not in (0, 1)")]
    InvalidDutyFactor { index: usize, duty_factor: f64 },
}

/// Stance/swing intervals per leg. Each sample's contact holds until the next sample (zero-order
/// hold), so boundaries have the resolution of the sampling (10 ms at the paper's 100 Hz); the
/// last sample only closes the final interval.
pub fn gait_diagram(samples: &[GaitSample]) -> Result<GaitDiagram, GaitDiagramError> {
    for (index, s) in samples.iter().enumerate() {
        if !s.time_s.is_finite() {
            return Err(GaitDiagramError::NonFiniteTime { index, time_s: s.time_s });
        }
        if index > 0 {
            let previous_s = samples[index - 1].time_s;
            if s.time_s <= previous_s {
                return Err(GaitDiagramError::NonIncreasingTime { index, previous_s, time_s: s.time_s });
            }
        }
        if !(s.duty_factor > 0.0 && s.duty_factor < 1.0) {
            return Err(GaitDiagramError::InvalidDutyFactor { index, duty_factor: s.duty_factor });
        }
        for (leg, &p) in s.phases_rad.iter().enumerate() {
            if !(0.0..TAU).contains(&p) {
                return Err(GaitDiagramError::PhaseOutOfRange { index, leg, phase_rad: p });
            }
        }
    }
    let mut diagram = GaitDiagram::default();
    for pair in samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        for (leg, intervals) in diagram.legs.iter_mut().enumerate() {
            let kind = if in_stance(a.phases_rad[leg], a.duty_factor) { ContactKind::Stance } else { ContactKind::Swing };
            match intervals.last_mut() {
                Some(last) if last.kind == kind => last.end_s = b.time_s,
                _ => intervals.push(ContactInterval { kind, start_s: a.time_s, end_s: b.time_s }),
            }
        }
    }
    Ok(diagram)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_follow_the_duty_factor() {
        // One leg's phase ramps at 1 Hz, d = 0.25: stance [0, 0.25), swing [0.25, 1.0).
        let samples: Vec<GaitSample> = (0..=100)
            .map(|k| {
                let t = k as f64 * 0.01;
                let p = crate::cpg::wrap_phase(TAU * t);
                GaitSample { time_s: t, phases_rad: [p; 4], duty_factor: 0.25 }
            })
            .collect();
        let Ok(d) = gait_diagram(&samples) else { panic!("valid samples refused") };
        let iv = &d.legs[0];
        assert_eq!(iv.len(), 2, "{iv:?}");
        assert_eq!(iv[0].kind, ContactKind::Stance);
        assert!((iv[0].end_s - 0.25).abs() < 1e-9, "{iv:?}");
        assert!((d.stance_fraction(0) - 0.25).abs() < 1e-9);
    }

    #[test]
    fn rejects_time_going_back() {
        let s = GaitSample { time_s: 1.0, phases_rad: [0.0; 4], duty_factor: 0.5 };
        let r = gait_diagram(&[s, GaitSample { time_s: 0.5, ..s }]);
        assert_eq!(r, Err(GaitDiagramError::NonIncreasingTime { index: 1, previous_s: 1.0, time_s: 0.5 }));
    }
}
