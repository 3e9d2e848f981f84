//! Terrain adaptation (seed 001 §2): keep the series vertical stiffness of leg and ground,
//! `1/K_s = 1/K_leg + 1/k_g`, at its target by changing the leg stiffness — during flight only
//! (the AMASC pretension moves at a limited rate and must not change under load).
//!
//! Ground stiffness is estimated after each stance by least squares of the foot normal force on
//! penetration and penetration rate, `F_n = k_g p + b_g ṗ` (samples with `p > min_penetration_m`),
//! then `K_leg = 1 / (1/K_s* − 1/k̂_g)`, clamped to the leg's range (`K_leg = K_max` when the
//! ground alone is softer than needed).
//!
//! Leg correction (ours, issue 6): the command `K*` is a small-signal stiffness (the AMASC
//! scheduler maps it to the pretension with `K_eff(x3, Δx = 0)`), but the AMASC pulley spring
//! stiffens with deflection — at `x3 ≈ 0.077 m` a 0.09 m stance deflection slackens one cable.
//! Measured in the closed loop: the stance's least-squares leg stiffness `F = K̂_leg Δx` is
//! 1.32 × the small-signal value on rigid ground (`x3 = 0.077 m`) and 1.19 × on soft ground
//! (`x3 = 0.10 m`), so a schedule on the small-signal value misses the series target by 18% and
//! the stance lasts 9% longer on soft ground. With `leg_correction` the schedule fits
//! `K̂_leg` per stance (knee force on knee deflection), keeps `ρ̂ = K̂_leg / K_small` and commands
//! `K* = K_leg / ρ̂` (ρ̂ = 1 for a linear knee or without knee force measurements).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Schedule parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ScheduleParams {
    /// Target series vertical stiffness `K_s*`, N/m (default 1e4: `K_leg` 10.1 kN/m on 1e6 N/m
    /// ground, 15 kN/m on 3e4 N/m, both inside the running AMASC's 7.7–20.8 kN/m).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub target_series_stiffness_n_per_m: f64,
    /// Leg stiffness range `[K_min, K_max]`, N/m (the AMASC's `K_eff(x3)` range).
    #[schemars(extend("x-constraints" = "0 < K_min < K_max"))]
    pub leg_stiffness_range_n_per_m: [f64; 2],
    /// Samples with penetration below this are ignored, m.
    #[schemars(range(min = 0.0))]
    pub min_penetration_m: f64,
    /// Fewest samples for an estimate.
    pub min_samples: u32,
    /// Weight of the newest stance in the running estimate (1 = last stance only).
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0.0))]
    pub update_weight: f64,
    /// Adaptation on (off: `K_leg` stays at its initial value `K_s*`).
    pub enabled: bool,
    /// Correct the small-signal command by the leg stiffness measured in stance, `K* = K_leg / ρ̂`
    /// (module doc). Needs knee force samples ([`StiffnessSchedule::leg_sample`]); else `ρ̂ = 1`.
    pub leg_correction: bool,
    /// `ρ̂` is kept in `[1/r, r]` with this `r` (guards a bad fit).
    #[schemars(range(min = 1.0))]
    pub max_leg_correction_ratio: f64,
}

impl Default for ScheduleParams {
    fn default() -> Self {
        Self {
            target_series_stiffness_n_per_m: 1.0e4,
            leg_stiffness_range_n_per_m: [7.0e3, 2.0e4],
            min_penetration_m: 1.0e-5,
            min_samples: 10,
            update_weight: 1.0,
            enabled: true,
            leg_correction: true,
            max_leg_correction_ratio: 2.0,
        }
    }
}

/// What is wrong with [`ScheduleParams`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScheduleParamsError {
    /// Out of range.
    #[error("{name} = {value} out of range")]
    OutOfRange {
        /// Field.
        name: &'static str,
        /// Value.
        value: f64,
    },
}

impl ScheduleParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ScheduleParamsError> {
        let [lo, hi] = self.leg_stiffness_range_n_per_m;
        let checks = [
            ("target_series_stiffness_n_per_m", self.target_series_stiffness_n_per_m, self.target_series_stiffness_n_per_m > 0.0),
            ("leg_stiffness_range_n_per_m[0]", lo, lo > 0.0),
            ("leg_stiffness_range_n_per_m[1]", hi, hi > lo),
            ("min_penetration_m", self.min_penetration_m, self.min_penetration_m >= 0.0),
            ("update_weight", self.update_weight, self.update_weight > 0.0 && self.update_weight <= 1.0),
            ("max_leg_correction_ratio", self.max_leg_correction_ratio, self.max_leg_correction_ratio >= 1.0),
        ];
        for (name, value, ok) in checks {
            if !(value.is_finite() && ok) {
                return Err(ScheduleParamsError::OutOfRange { name, value });
            }
        }
        Ok(())
    }
}

/// One stance's least-squares sums.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundStiffnessEstimator {
    spp: f64,
    spv: f64,
    svv: f64,
    sfp: f64,
    sfv: f64,
    samples: u32,
}

/// Estimated ground properties of one stance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundEstimate {
    /// `k̂_g`, N/m.
    pub stiffness_n_per_m: f64,
    /// `b̂_g`, N s/m.
    pub damping_n_s_per_m: f64,
    /// Samples used.
    pub samples: u32,
}

impl GroundStiffnessEstimator {
    /// Adds a stance sample: normal force `F_n` (N), penetration `p` (m), rate `ṗ` (m/s).
    pub fn add(&mut self, force_n: f64, penetration_m: f64, rate_m_per_s: f64, min_pen_m: f64) {
        if !(force_n.is_finite() && penetration_m.is_finite() && rate_m_per_s.is_finite()) {
            return;
        }
        if penetration_m <= min_pen_m || force_n <= 0.0 {
            return;
        }
        self.spp += penetration_m * penetration_m;
        self.spv += penetration_m * rate_m_per_s;
        self.svv += rate_m_per_s * rate_m_per_s;
        self.sfp += force_n * penetration_m;
        self.sfv += force_n * rate_m_per_s;
        self.samples += 1;
    }

    /// Solves the 2×2 normal equations; `None` if too few samples or singular.
    pub fn estimate(&self, min_samples: u32) -> Option<GroundEstimate> {
        if self.samples < min_samples {
            return None;
        }
        let det = self.spp * self.svv - self.spv * self.spv;
        if det.is_nan() || det.abs() <= 1e-30 * (self.spp * self.svv).max(1e-300) {
            return None;
        }
        let k = (self.sfp * self.svv - self.sfv * self.spv) / det;
        let b = (self.spp * self.sfv - self.spv * self.sfp) / det;
        (k.is_finite() && k > 0.0).then_some(GroundEstimate { stiffness_n_per_m: k, damping_n_s_per_m: b, samples: self.samples })
    }
}

/// One stance's sums for the leg fit `F = K Δx` through the origin (knee force on compression),
/// and the small-signal stiffness in effect, weighted like the fit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegStiffnessEstimator {
    sfx: f64,
    sxx: f64,
    skxx: f64,
    samples: u32,
}

impl LegStiffnessEstimator {
    /// Adds a sample: knee force `F` (N, + = compressed), compression `Δx` (m, + = shorter than
    /// the set-point), small-signal stiffness now (N/m).
    pub fn add(&mut self, force_n: f64, compression_m: f64, small_signal_n_per_m: f64) {
        if !(force_n.is_finite() && compression_m.is_finite() && small_signal_n_per_m.is_finite()) {
            return;
        }
        if force_n <= 0.0 || small_signal_n_per_m <= 0.0 {
            return;
        }
        let xx = compression_m * compression_m;
        self.sfx += force_n * compression_m;
        self.sxx += xx;
        self.skxx += small_signal_n_per_m * xx;
        self.samples += 1;
    }

    /// `(K̂_leg, K_small)` in N/m; `None` with too few samples or a non-positive fit.
    pub fn estimate(&self, min_samples: u32) -> Option<(f64, f64)> {
        if self.samples < min_samples || self.sxx.is_nan() || self.sxx <= 0.0 {
            return None;
        }
        let k = self.sfx / self.sxx;
        let ks = self.skxx / self.sxx;
        (k.is_finite() && k > 0.0 && ks > 0.0).then_some((k, ks))
    }
}

/// Remembered state of the schedule (snapshot / restore).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessScheduleState {
    /// Current stance's sums.
    pub estimator: GroundStiffnessEstimator,
    /// Running ground estimate (`None` before the first stance).
    pub ground: Option<GroundEstimate>,
    /// Leg stiffness wanted from the next flight on, N/m (0 = not yet set).
    pub leg_stiffness_n_per_m: f64,
    /// Current stance's leg-fit sums.
    #[serde(default)]
    pub leg_estimator: LegStiffnessEstimator,
    /// `ρ̂ = K̂_leg / K_small` of the last stance with a fit (0 = none yet, read as 1).
    #[serde(default)]
    pub leg_ratio: f64,
    /// Effective leg stiffness wanted (before the `ρ̂` correction), N/m (0 = not yet set).
    #[serde(default)]
    pub leg_target_n_per_m: f64,
}

/// The schedule: call [`StiffnessSchedule::stance_sample`] in stance, [`StiffnessSchedule::liftoff`]
/// at lift-off; [`StiffnessSchedule::leg_stiffness_n_per_m`] is the command to apply in flight.
#[derive(Debug, Clone, Default)]
pub struct StiffnessSchedule {
    state: StiffnessScheduleState,
}

impl StiffnessSchedule {
    /// Fresh schedule.
    pub fn new() -> Self {
        Self::default()
    }

    /// State.
    pub fn snapshot(&self) -> StiffnessScheduleState {
        self.state
    }

    /// Restore.
    pub fn restore(&mut self, state: StiffnessScheduleState) {
        self.state = state;
    }

    /// Leg stiffness command for flight, N/m (`K_s*` clamped to the range before any estimate).
    pub fn leg_stiffness_n_per_m(&self, p: &ScheduleParams) -> f64 {
        let [lo, hi] = p.leg_stiffness_range_n_per_m;
        if self.state.leg_stiffness_n_per_m > 0.0 {
            self.state.leg_stiffness_n_per_m
        } else {
            p.target_series_stiffness_n_per_m.clamp(lo, hi)
        }
    }

    /// `ρ̂ = K̂_leg / K_small` in use (1 before any leg fit).
    pub fn leg_ratio(&self) -> f64 {
        if self.state.leg_ratio > 0.0 {
            self.state.leg_ratio
        } else {
            1.0
        }
    }

    /// A stance sample of the knee: force (N, + = compressed), compression (m), small-signal
    /// stiffness now (N/m). Feeds the leg correction.
    pub fn leg_sample(&mut self, force_n: f64, compression_m: f64, small_signal_n_per_m: f64) {
        self.state.leg_estimator.add(force_n, compression_m, small_signal_n_per_m);
    }

    /// Latest ground estimate.
    pub fn ground(&self) -> Option<GroundEstimate> {
        self.state.ground
    }

    /// A stance sample.
    pub fn stance_sample(&mut self, p: &ScheduleParams, force_n: f64, pen_m: f64, rate: f64) {
        self.state.estimator.add(force_n, pen_m, rate, p.min_penetration_m);
    }

    /// `K_leg` for ground `k_g` so that the series stiffness is `K_s*` (clamped).
    pub fn leg_for_ground(p: &ScheduleParams, ground_n_per_m: f64) -> f64 {
        let [lo, hi] = p.leg_stiffness_range_n_per_m;
        let inv = 1.0 / p.target_series_stiffness_n_per_m - 1.0 / ground_n_per_m;
        if inv <= 1.0 / hi {
            hi
        } else {
            (1.0 / inv).clamp(lo, hi)
        }
    }

    /// End of stance: update the estimates and the leg stiffness for the coming flight.
    pub fn liftoff(&mut self, p: &ScheduleParams) {
        if let Some((k_leg, k_small)) = self.state.leg_estimator.estimate(p.min_samples) {
            let r = p.max_leg_correction_ratio;
            self.state.leg_ratio = (k_leg / k_small).clamp(1.0 / r, r);
        }
        self.state.leg_estimator = LegStiffnessEstimator::default();
        if let Some(new) = self.state.estimator.estimate(p.min_samples) {
            let w = p.update_weight;
            let merged = match self.state.ground {
                Some(old) => GroundEstimate {
                    stiffness_n_per_m: old.stiffness_n_per_m + w * (new.stiffness_n_per_m - old.stiffness_n_per_m),
                    damping_n_s_per_m: old.damping_n_s_per_m + w * (new.damping_n_s_per_m - old.damping_n_s_per_m),
                    samples: new.samples,
                },
                None => new,
            };
            self.state.ground = Some(merged);
            if p.enabled {
                // Effective target, clamped later (after the ρ̂ correction) to the command range.
                let hi = p.leg_stiffness_range_n_per_m[1] * p.max_leg_correction_ratio;
                let inv = 1.0 / p.target_series_stiffness_n_per_m - 1.0 / merged.stiffness_n_per_m;
                self.state.leg_target_n_per_m = if inv <= 1.0 / hi { hi } else { 1.0 / inv };
            }
        }
        self.state.estimator = GroundStiffnessEstimator::default();
        if p.enabled && self.state.leg_target_n_per_m > 0.0 {
            let [lo, hi] = p.leg_stiffness_range_n_per_m;
            let rho = if p.leg_correction { self.leg_ratio() } else { 1.0 };
            self.state.leg_stiffness_n_per_m = (self.state.leg_target_n_per_m / rho).clamp(lo, hi);
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_spring_damper() {
        let mut e = GroundStiffnessEstimator::default();
        for i in 0..200 {
            let t = i as f64 * 1e-3;
            let p = 0.01 * (20.0 * t).sin().abs();
            let v = 0.2 * (20.0 * t).cos();
            e.add(3.0e4 * p + 300.0 * v, p, v, 1e-5);
        }
        let g = e.estimate(10).unwrap();
        assert!((g.stiffness_n_per_m - 3.0e4).abs() < 1e-6 * 3.0e4, "{g:?}");
        assert!((g.damping_n_s_per_m - 300.0).abs() < 1e-3, "{g:?}");
    }

    #[test]
    fn series_target_is_kept() {
        let p = ScheduleParams::default();
        let rigid = StiffnessSchedule::leg_for_ground(&p, 1.0e6);
        let soft = StiffnessSchedule::leg_for_ground(&p, 3.0e4);
        assert!((rigid - 10101.0).abs() < 1.0, "{rigid}");
        assert!((soft - 15000.0).abs() < 1.0, "{soft}");
        // Ground softer than the target: the stiffest leg.
        assert_eq!(StiffnessSchedule::leg_for_ground(&p, 5.0e3), 2.0e4);
        p.validate().unwrap();
    }

    #[test]
    fn leg_correction_divides_by_measured_ratio() {
        // Leg measured 1.3× its small-signal stiffness: the command is the target / 1.3.
        let p = ScheduleParams::default();
        let mut s = StiffnessSchedule::new();
        for i in 1..=100 {
            let x = 1e-3 * i as f64;
            s.leg_sample(1.3 * 1.0e4 * x, x, 1.0e4);
            let pen = 1e-4 * i as f64;
            let rate = 0.01 * ((i % 7) as f64 - 3.0);
            s.stance_sample(&p, 3.0e4 * pen + 300.0 * rate, pen, rate);
        }
        s.liftoff(&p);
        assert!((s.leg_ratio() - 1.3).abs() < 1e-12, "{}", s.leg_ratio());
        let k = s.leg_stiffness_n_per_m(&p);
        assert!((k - 15000.0 / 1.3).abs() < 1e-6, "{k}");
        // Off: the plain series formula.
        let off = ScheduleParams { leg_correction: false, ..p };
        let mut s2 = s.clone();
        s2.liftoff(&off);
        assert_eq!(s2.leg_stiffness_n_per_m(&off), 15000.0);
    }
}
