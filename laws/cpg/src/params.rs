//! CPG parameters (seed 002 eqs. (1)–(6), Table I) and their validation.

use crate::gait::NUM_LEGS;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use thiserror::Error;

/// Highest accepted gait frequency, Hz (paper: 1–4 Hz; 10 Hz still gives 10 samples/cycle at 100 Hz).
pub const MAX_FREQUENCY_HZ: f64 = 10.0;
/// Highest accepted α_φ, 1/s: keeps RK4 on eq. (1) stable (|λ| dt = 4 α_φ dt ≤ 2 at dt ≤ 0.05 s).
pub const MAX_PHASE_COUPLING_GAIN_PER_S: f64 = 10.0;

/// One value per leg, named so a YAML file cannot swap legs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PerLeg {
    /// FL (LF), index 0.
    pub front_left: f64,
    /// FR (RF), index 1.
    pub front_right: f64,
    /// RL (LH), index 2.
    pub rear_left: f64,
    /// RR (RH), index 3.
    pub rear_right: f64,
}

impl PerLeg {
    /// The same value for every leg.
    pub const fn splat(v: f64) -> Self {
        Self { front_left: v, front_right: v, rear_left: v, rear_right: v }
    }

    /// Front legs `front`, rear legs `rear`.
    pub const fn front_rear(front: f64, rear: f64) -> Self {
        Self { front_left: front, front_right: front, rear_left: rear, rear_right: rear }
    }

    /// In leg index order (FL, FR, RL, RR).
    pub const fn to_array(self) -> [f64; NUM_LEGS] {
        [self.front_left, self.front_right, self.rear_left, self.rear_right]
    }

    /// From leg index order (FL, FR, RL, RR).
    pub const fn from_array(a: [f64; NUM_LEGS]) -> Self {
        Self { front_left: a[0], front_right: a[1], rear_left: a[2], rear_right: a[3] }
    }
}

/// The paper's three leg variants (seed 002 §V-A); only the trot o_r of Table I depends on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegVariant {
    /// Baseline springs.
    S1,
    /// Half-width series and parallel springs.
    S2,
    /// Full-thickness series spring, no parallel spring.
    S3,
}

/// Named choices of α_φ (eq. 1's coupling gain); set one with [`CpgParams::with_coupling`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CouplingPreset {
    /// The paper's α_φ = 1 (the default): phase errors decay at 4 /s, so a switch takes 1.0–1.7 s
    /// (within 1.5× its linear prediction) and a random start up to ≈ 3.1 s.
    Paper,
    /// α_φ = 2.55: the smallest α_φ (in 0.05 steps) that meets issue 7's targets: every switch
    /// within 1 s and every random start within 5 cycles at 1–4 Hz (the 4 Hz start binds:
    /// ≈ 12.6 cycles at α_φ = 1, times scale as 1/α_φ, so ≈ 12.6/5 ≈ 2.52).
    FastSwitch,
}

impl CouplingPreset {
    /// Every preset.
    pub const ALL: [CouplingPreset; 2] = [CouplingPreset::Paper, CouplingPreset::FastSwitch];

    /// α_φ of the preset, 1/s.
    pub const fn phase_coupling_gain_per_s(self) -> f64 {
        match self {
            CouplingPreset::Paper => CpgParams::PAPER_PHASE_COUPLING_GAIN_PER_S,
            CouplingPreset::FastSwitch => CpgParams::FAST_SWITCH_PHASE_COUPLING_GAIN_PER_S,
        }
    }

    /// "paper" or "fast_switch" (serde's name too).
    pub const fn name(self) -> &'static str {
        match self {
            CouplingPreset::Paper => "paper",
            CouplingPreset::FastSwitch => "fast_switch",
        }
    }

    /// The preset called `name` (see [`CouplingPreset::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// Parameters of the CPG. Every field except the two gains is a target p_d of eq. (6).
/// Default: Table I trotting at 4 Hz (the paper's fastest trot; o_r = 0 for all leg variants).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CpgParams {
    /// f in eq. (1), Hz.
    #[schemars(
        range(min = 0.0, max = MAX_FREQUENCY_HZ),
        extend("x-constraints" = "Table I presets exist only at 1, 2, 3 and 4 Hz for trotting (cpg_node with table_i)")
    )]
    pub frequency_hz: f64,
    /// d in eqs. (3), (5): stance fraction of a cycle.
    #[schemars(range(min = 0.01, max = 0.99))]
    pub duty_factor: f64,
    /// o_r in eq. (5): knee retraction starts this fraction of the swing (flight) duration
    /// after lift-off; 1 = never retract.
    #[schemars(range(min = 0.0, max = 1.0))]
    pub knee_retraction_timing_fraction: f64,
    /// a^h_i in eq. (2), rad; negative swaps the stance direction.
    #[schemars(schema_with = "per_leg_within_half_pi")]
    pub hip_amplitude_rad: PerLeg,
    /// o^h_i in eq. (2), rad (positive = forward).
    #[schemars(schema_with = "per_leg_within_half_pi")]
    pub hip_offset_rad: PerLeg,
    /// a^k_i in eq. (4), rad (positive = retract).
    #[schemars(schema_with = "per_leg_within_pi")]
    pub knee_amplitude_rad: PerLeg,
    /// o^k_i in eq. (4), rad.
    #[schemars(schema_with = "per_leg_within_pi")]
    pub knee_offset_rad: PerLeg,
    /// α_φ in eq. (1), 1/s: coupling gain. Paper: 1.
    #[schemars(range(min = 0.0, max = MAX_PHASE_COUPLING_GAIN_PER_S))]
    pub phase_coupling_gain_per_s: f64,
    /// α_p in eq. (6), 1/s: smoothing rate of every p (and, beyond the paper, of ψ).
    /// Paper: 10; 1e6 is in effect a step.
    #[schemars(range(min = 1e-3, max = 1e6))]
    pub smoothing_rate_per_s: f64,
}

/// The schema of a [`PerLeg`] whose four values are each in `[lo, hi]` (the range depends on the
/// field, so it is set here, not on `PerLeg`).
fn per_leg_within(generator: &mut schemars::SchemaGenerator, lo: f64, hi: f64) -> schemars::Schema {
    use schemars::JsonSchema;
    let mut s = PerLeg::json_schema(generator);
    if let Some(props) = s.get_mut("properties").and_then(|p| p.as_object_mut()) {
        for p in props.values_mut().filter_map(|p| p.as_object_mut()) {
            p.insert("minimum".into(), lo.into());
            p.insert("maximum".into(), hi.into());
        }
    }
    s
}

fn per_leg_within_half_pi(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
    per_leg_within(generator, -FRAC_PI_2, FRAC_PI_2)
}

fn per_leg_within_pi(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
    per_leg_within(generator, -PI, PI)
}

/// Why [`CpgParams::validate`] refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ParamsError {
    /// A value is NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFinite { name: &'static str, value: f64 },
    /// A value is outside its accepted range.
    #[error("{name} = {value} is outside [{min}, {max}]")]
    OutOfRange { name: &'static str, value: f64, min: f64, max: f64 },
}

/// Why a Table I preset does not exist.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TableIError {
    /// Table I lists trotting o_r only at 1, 2, 3 and 4 Hz.
    #[error("Table I has no trotting o_r at {frequency_hz} Hz (only 1, 2, 3, 4 Hz)")]
    FrequencyNotInTable { frequency_hz: f64 },
}

impl Default for CpgParams {
    fn default() -> Self {
        // o_r at 4 Hz is 0 for S1, S2 and S3, so this needs no leg choice.
        Self::trot_table(4.0, 0.0)
    }
}

impl CpgParams {
    /// α_φ of the paper, 1/s.
    pub const PAPER_PHASE_COUPLING_GAIN_PER_S: f64 = 1.0;
    /// α_p of the paper, 1/s.
    pub const PAPER_SMOOTHING_RATE_PER_S: f64 = 10.0;
    /// α_φ of [`CouplingPreset::FastSwitch`], 1/s.
    pub const FAST_SWITCH_PHASE_COUPLING_GAIN_PER_S: f64 = 2.55;

    /// These parameters with the preset's α_φ (everything else kept).
    pub fn with_coupling(self, preset: CouplingPreset) -> Self {
        Self { phase_coupling_gain_per_s: preset.phase_coupling_gain_per_s(), ..self }
    }

    /// Table I, pronking: d = 0.3, o_r = 0, a^h = 0, o^h = ±0.1 (front/rear), a^k = 1.5,
    /// o^k = −0.5. The paper ran f ∈ {1, 2, 3, 4} Hz; any f is accepted here.
    pub fn table_i_pronk(frequency_hz: f64) -> Self {
        Self {
            frequency_hz,
            duty_factor: 0.3,
            knee_retraction_timing_fraction: 0.0,
            hip_amplitude_rad: PerLeg::splat(0.0),
            hip_offset_rad: PerLeg::front_rear(0.1, -0.1),
            knee_amplitude_rad: PerLeg::splat(1.5),
            knee_offset_rad: PerLeg::splat(-0.5),
            phase_coupling_gain_per_s: Self::PAPER_PHASE_COUPLING_GAIN_PER_S,
            smoothing_rate_per_s: Self::PAPER_SMOOTHING_RATE_PER_S,
        }
    }

    /// Table I, trotting: d = 0.6, a^h = 0.5, o^h = ±0.1, a^k = 1, o^k = 0, and o_r by
    /// frequency and leg: 1 Hz 0.6; 2 Hz S1 0.5, S2/S3 0.7; 3 Hz S1/S2 0, S3 0.5; 4 Hz 0.
    pub fn table_i_trot(frequency_hz: f64, legs: LegVariant) -> Result<Self, TableIError> {
        use LegVariant::*;
        // Exact match on the table's frequencies; anything else is not in the table.
        let o_r = match (frequency_hz, legs) {
            (1.0, _) => 0.6,
            (2.0, S1) => 0.5,
            (2.0, S2 | S3) => 0.7,
            (3.0, S1 | S2) => 0.0,
            (3.0, S3) => 0.5,
            (4.0, _) => 0.0,
            _ => return Err(TableIError::FrequencyNotInTable { frequency_hz }),
        };
        Ok(Self::trot_table(frequency_hz, o_r))
    }

    fn trot_table(frequency_hz: f64, o_r: f64) -> Self {
        Self {
            frequency_hz,
            duty_factor: 0.6,
            knee_retraction_timing_fraction: o_r,
            hip_amplitude_rad: PerLeg::splat(0.5),
            hip_offset_rad: PerLeg::front_rear(0.1, -0.1),
            knee_amplitude_rad: PerLeg::splat(1.0),
            knee_offset_rad: PerLeg::splat(0.0),
            phase_coupling_gain_per_s: Self::PAPER_PHASE_COUPLING_GAIN_PER_S,
            smoothing_rate_per_s: Self::PAPER_SMOOTHING_RATE_PER_S,
        }
    }

    /// Checks every field against the range in its doc comment.
    pub fn validate(&self) -> Result<(), ParamsError> {
        check("frequency_hz", self.frequency_hz, 0.0, MAX_FREQUENCY_HZ)?;
        check("duty_factor", self.duty_factor, 0.01, 0.99)?;
        check("knee_retraction_timing_fraction", self.knee_retraction_timing_fraction, 0.0, 1.0)?;
        check_legs("hip_amplitude_rad", &self.hip_amplitude_rad, -FRAC_PI_2, FRAC_PI_2)?;
        check_legs("hip_offset_rad", &self.hip_offset_rad, -FRAC_PI_2, FRAC_PI_2)?;
        check_legs("knee_amplitude_rad", &self.knee_amplitude_rad, -PI, PI)?;
        check_legs("knee_offset_rad", &self.knee_offset_rad, -PI, PI)?;
        check("phase_coupling_gain_per_s", self.phase_coupling_gain_per_s, 0.0, MAX_PHASE_COUPLING_GAIN_PER_S)?;
        check("smoothing_rate_per_s", self.smoothing_rate_per_s, 1e-3, 1e6)
    }
}

fn check(name: &'static str, value: f64, min: f64, max: f64) -> Result<(), ParamsError> {
    if !value.is_finite() {
        return Err(ParamsError::NonFinite { name, value });
    }
    if value < min || value > max {
        return Err(ParamsError::OutOfRange { name, value, min, max });
    }
    Ok(())
}

fn check_legs(name: &'static str, v: &PerLeg, min: f64, max: f64) -> Result<(), ParamsError> {
    v.to_array().into_iter().try_for_each(|x| check(name, x, min, max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_i_presets_validate_and_default_is_4hz_trot() {
        for f in [1.0, 2.0, 3.0, 4.0] {
            assert_eq!(CpgParams::table_i_pronk(f).validate(), Ok(()));
            for legs in [LegVariant::S1, LegVariant::S2, LegVariant::S3] {
                let p = CpgParams::table_i_trot(f, legs);
                assert!(matches!(p, Ok(ref q) if q.validate().is_ok()), "{f} {legs:?}");
            }
        }
        let d = CpgParams::default();
        assert_eq!(d.frequency_hz, 4.0);
        assert_eq!(d.duty_factor, 0.6);
        assert_eq!(d.knee_retraction_timing_fraction, 0.0);
        assert_eq!(d.hip_offset_rad.to_array(), [0.1, 0.1, -0.1, -0.1]);
        let o_r = |f, l| CpgParams::table_i_trot(f, l).map(|p| p.knee_retraction_timing_fraction);
        assert_eq!(o_r(2.0, LegVariant::S1), Ok(0.5));
        assert_eq!(o_r(2.0, LegVariant::S3), Ok(0.7));
        assert_eq!(o_r(3.0, LegVariant::S3), Ok(0.5));
        assert_eq!(o_r(2.5, LegVariant::S1), Err(TableIError::FrequencyNotInTable { frequency_hz: 2.5 }));
    }

    #[test]
    fn validate_names_the_bad_field() {
        let p = CpgParams { duty_factor: 1.0, ..CpgParams::default() };
        assert_eq!(p.validate(), Err(ParamsError::OutOfRange { name: "duty_factor", value: 1.0, min: 0.01, max: 0.99 }));
        let mut p = CpgParams::default();
        p.knee_offset_rad.rear_left = f64::NAN;
        assert!(matches!(p.validate(), Err(ParamsError::NonFinite { name: "knee_offset_rad", .. })));
    }

    #[test]
    fn coupling_presets_set_only_alpha_phi_and_round_trip_by_name() {
        let base = CpgParams::table_i_pronk(2.0);
        let fast = base.with_coupling(CouplingPreset::FastSwitch);
        assert_eq!(fast.phase_coupling_gain_per_s, 2.55);
        assert_eq!(fast.validate(), Ok(()));
        assert_eq!(CpgParams { phase_coupling_gain_per_s: base.phase_coupling_gain_per_s, ..fast }, base);
        assert_eq!(fast.with_coupling(CouplingPreset::Paper), base);
        for p in CouplingPreset::ALL {
            assert_eq!(CouplingPreset::from_name(p.name()), Some(p));
            let json = serde_json::to_string(&p).unwrap_or_default();
            assert_eq!(json, format!("\"{}\"", p.name()));
        }
        assert_eq!(CouplingPreset::from_name("fast"), None);
    }

    #[test]
    fn serde_rejects_unknown_fields_and_round_trips() {
        let p = CpgParams::table_i_pronk(3.0);
        let s = serde_json::to_string(&p).unwrap_or_default();
        assert_eq!(serde_json::from_str::<CpgParams>(&s).ok(), Some(p));
        let bad = s.replacen("\"duty_factor\"", "\"duty\"", 1);
        assert!(serde_json::from_str::<CpgParams>(&bad).is_err());
    }
}
