//! Model augmentations of the gap vocabulary (issue 8) for the two bench plants, so a "measured
//! robot" (a plant with hidden effects) and the gap workflow's candidates are simulated by the same
//! code, on top of the unmodified [`crate::sea::SeaPlant`] and [`crate::amasc::AmascPlant`].
//!
//! An effect is an [`EffectSpec`]: a vocabulary name, where it acts, and named unit-bearing
//! parameters. How each bench realises it:
//!
//! * Effects the plant already has are mapped onto its own parameters and integrated inside its
//!   RK4 step (friction laws, damping, force limit, series compliance as cable stiffness or a
//!   second-order load, the AMASC cubic plate and pretension friction).
//! * Effects it lacks enter as an extra force through an existing input, held over one sub-step
//!   (SEA: `ΔF/k_m` added to `u`; AMASC: `−r2 ΔF` as external leg torque): backlash (the spring
//!   sees a dead-zone of the deflection), the SEA cubic spring term.
//! * Signal effects are applied outside the dynamics: `time_delay` shifts the input, `sensor_offset`
//!   adds to an output.
//!
//! See [`sea_bench`] and [`amasc_bench`] for the per-bench tables.

pub mod amasc_bench;
pub mod sea_bench;
pub mod signal;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use amasc_bench::{AmascBench, AmascBenchParams};
pub use sea_bench::{SeaBench, SeaBenchParams};
pub use signal::{Hold, InputSignal};

/// The effect vocabulary of issue 8 with every parameter name it may carry (translational and
/// rotational spellings). These names are a contract with report.json and model files.
/// `smoothing_velocity_m_per_s` (friction laws) is an optional shape parameter beyond the issue's
/// table: the velocity of the tanh that rounds the friction curve at zero speed.
pub const VOCABULARY: &[(&str, &[&str])] = &[
    ("coulomb_friction", &["force_n", "torque_nm", "smoothing_velocity_m_per_s"]),
    (
        "stiction",
        &[
            "static_n",
            "coulomb_n",
            "stribeck_velocity_m_per_s",
            "static_nm",
            "coulomb_nm",
            "stribeck_velocity_rad_per_s",
            "smoothing_velocity_m_per_s",
        ],
    ),
    ("viscous_damping", &["damping_n_s_per_m", "damping_n_m_s_per_rad"]),
    ("backlash", &["width_m", "width_rad"]),
    ("saturation", &["force_limit_n", "torque_limit_nm"]),
    ("time_delay", &["delay_s"]),
    ("series_compliance", &["stiffness_n_per_m", "mass_kg"]),
    ("spring_nonlinearity", &["cubic_n_per_m3"]),
    ("pretension_friction", &["force_per_pretension_n_per_m", "smoothing_velocity_m_per_s"]),
    ("sensor_offset", &["offset"]),
];

/// One effect: vocabulary name, where it acts, parameters (SI, unit in the name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffectSpec {
    /// Vocabulary name, e.g. `coulomb_friction`.
    pub effect: String,
    /// Coordinate or signal it acts on (bench-specific, e.g. `x1`, `deflection`, `f_a`).
    pub acts_on: String,
    /// Parameters by vocabulary name.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// `sensor_offset` only: the signal (equal to `acts_on`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signal: Option<String>,
}

impl EffectSpec {
    /// A spec from a name, target and `(param, value)` pairs.
    pub fn new(effect: &str, acts_on: &str, params: &[(&str, f64)]) -> Self {
        EffectSpec {
            effect: effect.to_string(),
            acts_on: acts_on.to_string(),
            params: params.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            signal: (effect == "sensor_offset").then(|| acts_on.to_string()),
        }
    }

    /// A required parameter.
    pub fn get(&self, name: &'static str) -> Result<f64, EffectError> {
        let v = *self.params.get(name).ok_or_else(|| EffectError::MissingParam { effect: self.effect.clone(), param: name })?;
        if !v.is_finite() {
            return Err(EffectError::BadParam { effect: self.effect.clone(), param: name.to_string(), value: v, reason: "not finite" });
        }
        Ok(v)
    }

    /// An optional parameter.
    pub fn get_opt(&self, name: &'static str) -> Result<Option<f64>, EffectError> {
        if self.params.contains_key(name) {
            self.get(name).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Check the params are exactly among `allowed` and `acts_on` among `targets`.
    pub fn check(&self, bench: &'static str, allowed: &[&str], targets: &[&str]) -> Result<(), EffectError> {
        for k in self.params.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(EffectError::UnknownParam { effect: self.effect.clone(), param: k.clone(), allowed: allowed.join(", ") });
            }
        }
        if !targets.contains(&self.acts_on.as_str()) {
            return Err(EffectError::BadActsOn {
                bench,
                effect: self.effect.clone(),
                acts_on: self.acts_on.clone(),
                allowed: targets.join(", "),
            });
        }
        if let Some(s) = &self.signal {
            if s != &self.acts_on {
                return Err(EffectError::BadActsOn {
                    bench,
                    effect: self.effect.clone(),
                    acts_on: format!("signal {s} != acts_on {}", self.acts_on),
                    allowed: targets.join(", "),
                });
            }
        }
        Ok(())
    }

    /// Require `value >= min` for a parameter.
    pub fn at_least(&self, name: &'static str, value: f64, min: f64) -> Result<f64, EffectError> {
        if value < min {
            return Err(EffectError::BadParam {
                effect: self.effect.clone(),
                param: name.to_string(),
                value,
                reason: if min == 0.0 { "must be >= 0" } else { "below its minimum" },
            });
        }
        Ok(value)
    }
}

/// Why an effect list or an augmented simulation was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EffectError {
    #[error("unknown effect `{name}` (vocabulary: {vocabulary})")]
    UnknownEffect { name: String, vocabulary: String },
    #[error("effect `{effect}` does not apply to the {bench} bench")]
    NotApplicable { effect: String, bench: &'static str },
    #[error("effect `{effect}`: unknown parameter `{param}` (allowed: {allowed})")]
    UnknownParam { effect: String, param: String, allowed: String },
    #[error("effect `{effect}`: missing parameter `{param}`")]
    MissingParam { effect: String, param: &'static str },
    #[error("effect `{effect}`: parameter `{param}` = {value} {reason}")]
    BadParam { effect: String, param: String, value: f64, reason: &'static str },
    #[error("{bench} bench: effect `{effect}` cannot act on `{acts_on}` (allowed: {allowed})")]
    BadActsOn { bench: &'static str, effect: String, acts_on: String, allowed: String },
    #[error("{bench} bench: `{effect}` given twice on `{acts_on}`")]
    Duplicate { bench: &'static str, effect: String, acts_on: String },
    #[error("bench parameter `{name}` = {value} must be finite and > 0")]
    BadBenchParam { name: &'static str, value: f64 },
    #[error("input `{name}`: {reason}")]
    BadInput { name: &'static str, reason: String },
    #[error("plant refused at t = {t_s} s: {reason}")]
    Plant { t_s: f64, reason: String },
}

/// Vocabulary list as one string (for errors).
pub fn vocabulary_names() -> String {
    VOCABULARY.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

/// Whether `name` is a vocabulary effect.
pub fn is_vocabulary(name: &str) -> bool {
    VOCABULARY.iter().any(|(n, _)| *n == name)
}

/// Smooth dead-zone of half-width `b`: ≈ `x − b·sign(x)` outside `[−b, b]`, ≈ 0 inside, corners
/// rounded over `eps` (so RK4 sees a smooth right-hand side).
#[inline]
pub fn smooth_deadzone(x: f64, b: f64, eps: f64) -> f64 {
    if b <= 0.0 {
        return x;
    }
    let relu = |y: f64| 0.5 * (y + (y * y + eps * eps).sqrt());
    relu(x - b) - relu(-x - b)
}

/// Reject duplicate (effect, acts_on) pairs.
pub(crate) fn no_duplicates(bench: &'static str, effects: &[EffectSpec]) -> Result<(), EffectError> {
    for (i, a) in effects.iter().enumerate() {
        if effects[..i].iter().any(|b| b.effect == a.effect && b.acts_on == a.acts_on) {
            return Err(EffectError::Duplicate { bench, effect: a.effect.clone(), acts_on: a.acts_on.clone() });
        }
        if !is_vocabulary(&a.effect) {
            return Err(EffectError::UnknownEffect { name: a.effect.clone(), vocabulary: vocabulary_names() });
        }
    }
    Ok(())
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), EffectError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(EffectError::BadBenchParam { name, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadzone_is_odd_and_flat_inside() {
        for x in [-0.01, -0.003, 0.0, 0.0005, 0.004] {
            let y = smooth_deadzone(x, 0.001, 1e-6);
            assert!((y + smooth_deadzone(-x, 0.001, 1e-6)).abs() < 1e-12);
            if x.abs() < 0.0009 {
                assert!(y.abs() < 1e-6, "{x} -> {y}");
            }
            if x.abs() > 0.0011 {
                assert!((y - (x - 0.001 * x.signum())).abs() < 1e-6, "{x} -> {y}");
            }
        }
    }
}
