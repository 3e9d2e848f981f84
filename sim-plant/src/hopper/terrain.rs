//! Ground along x: piecewise-constant contact properties (`Terrain` segments).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One ground segment, valid from `x_start_m` to the next segment's start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainSegment {
    /// Where the segment begins, m (the first segment extends to −∞).
    pub x_start_m: f64,
    /// Normal stiffness `k_g`, N/m (> 0; rigid floor ≥ 1e6, soft ground ≈ 3e4).
    pub stiffness_n_per_m: f64,
    /// Normal damping `b_g`, N s/m (≥ 0).
    pub damping_n_s_per_m: f64,
    /// Coulomb friction coefficient `μ` (≥ 0).
    pub friction: f64,
}

/// Flat ground at z = 0 whose properties change along x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terrain {
    /// Segments sorted by `x_start_m` (strictly increasing), at least one.
    pub segments: Vec<TerrainSegment>,
}

/// What is wrong with a [`Terrain`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TerrainError {
    /// No segment.
    #[error("terrain needs at least one segment")]
    Empty,
    /// A field out of range.
    #[error("segment {index}: {field} = {value} out of range")]
    BadField {
        /// Segment index.
        index: usize,
        /// Field name.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// Segments not in increasing `x_start_m`.
    #[error("segment {index} starts at {x_start_m} m, not after the previous one")]
    NotSorted {
        /// Segment index.
        index: usize,
        /// Its start, m.
        x_start_m: f64,
    },
}

impl TerrainSegment {
    /// Rigid laboratory floor: 1e6 N/m, 2000 N s/m (ζ = 1 on the 1 kg foot: no foot rebound), μ = 0.8.
    pub const RIGID: Self = Self { x_start_m: f64::NEG_INFINITY, stiffness_n_per_m: 1.0e6, damping_n_s_per_m: 2000.0, friction: 0.8 };
    /// Soft ground: 3e4 N/m, 350 N s/m (ζ ≈ 1 on the 1 kg foot), μ = 0.8.
    pub const SOFT: Self = Self { x_start_m: f64::NEG_INFINITY, stiffness_n_per_m: 3.0e4, damping_n_s_per_m: 350.0, friction: 0.8 };
}

impl Default for Terrain {
    fn default() -> Self {
        Self::uniform(TerrainSegment::RIGID)
    }
}

impl Terrain {
    /// One segment everywhere.
    pub fn uniform(segment: TerrainSegment) -> Self {
        Self { segments: vec![TerrainSegment { x_start_m: f64::NEG_INFINITY, ..segment }] }
    }

    /// `first` up to `x_change_m`, `second` after.
    pub fn step_change(first: TerrainSegment, x_change_m: f64, second: TerrainSegment) -> Self {
        Self {
            segments: vec![TerrainSegment { x_start_m: f64::NEG_INFINITY, ..first }, TerrainSegment { x_start_m: x_change_m, ..second }],
        }
    }

    /// Checks every segment.
    pub fn validate(&self) -> Result<(), TerrainError> {
        if self.segments.is_empty() {
            return Err(TerrainError::Empty);
        }
        for (index, s) in self.segments.iter().enumerate() {
            let checks = [
                ("stiffness_n_per_m", s.stiffness_n_per_m, s.stiffness_n_per_m > 0.0),
                ("damping_n_s_per_m", s.damping_n_s_per_m, s.damping_n_s_per_m >= 0.0),
                ("friction", s.friction, s.friction >= 0.0),
            ];
            for (field, value, ok) in checks {
                if !(value.is_finite() && ok) {
                    return Err(TerrainError::BadField { index, field, value });
                }
            }
            if s.x_start_m.is_nan() || (index > 0 && s.x_start_m == f64::NEG_INFINITY) {
                return Err(TerrainError::BadField { index, field: "x_start_m", value: s.x_start_m });
            }
            if index > 0 && s.x_start_m <= self.segments[index - 1].x_start_m {
                return Err(TerrainError::NotSorted { index, x_start_m: s.x_start_m });
            }
        }
        Ok(())
    }

    /// Segment under `x_m` (the first segment also covers everything before its start).
    pub fn at(&self, x_m: f64) -> TerrainSegment {
        let mut found = self.segments.first().copied().unwrap_or(TerrainSegment::RIGID);
        for s in &self.segments {
            if x_m >= s.x_start_m {
                found = *s;
            } else {
                break;
            }
        }
        found
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn lookup_and_validate() {
        let t = Terrain::step_change(TerrainSegment::RIGID, 3.0, TerrainSegment::SOFT);
        t.validate().unwrap();
        assert_eq!(t.at(-10.0).stiffness_n_per_m, 1.0e6);
        assert_eq!(t.at(2.999).stiffness_n_per_m, 1.0e6);
        assert_eq!(t.at(3.0).stiffness_n_per_m, 3.0e4);
        let mut bad = t.clone();
        bad.segments[1].x_start_m = -1.0e9;
        bad.segments[0].x_start_m = 0.0;
        assert!(matches!(bad.validate(), Err(TerrainError::NotSorted { .. })));
        let mut neg = t;
        neg.segments[1].stiffness_n_per_m = -1.0;
        assert!(matches!(neg.validate(), Err(TerrainError::BadField { .. })));
    }
}
