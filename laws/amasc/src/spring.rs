//! Spring-model helpers shared by the set-point law and the scheduler.
//!
//! `sim_plant::amasc::PulleyFit` keeps its per-cable `F_z` private, so the §3.2 pretension
//! feed-forward `F_z(x3+Δx) + F_z(x3−Δx)` under the fitted plate is evaluated here from the public
//! `PulleyGeometry::g_all` (eq. 5: `F_z = F_y(G) G'`, slack ⇒ 0).

use serde::{Deserialize, Serialize};
use sim_plant::amasc::{PulleyFit, ThreeTermFit};

/// `F_z(z)` of one cable with the eq. (11) fitted plate `F_y(y) = Σ a_n yⁿ`, N (0 when slack).
#[inline]
pub fn fitted_cable_force_n(fit: &PulleyFit, z_m: f64) -> f64 {
    if z_m <= 0.0 {
        return 0.0;
    }
    let (g, g1, _) = fit.pulley.g_all(z_m);
    if g <= 0.0 {
        return 0.0;
    }
    let mut fy = 0.0;
    for a in fit.coefficients.iter().rev() {
        fy = fy * g + a;
    }
    fy * g1
}

/// Force the pretension actuator holds, `F_z(x3+Δx) + F_z(x3−Δx)` (§3.2 feed-forward), N.
#[inline]
pub fn fitted_holding_force_n(fit: &PulleyFit, x3_m: f64, dx_m: f64) -> f64 {
    fitted_cable_force_n(fit, x3_m + dx_m) + fitted_cable_force_n(fit, x3_m - dx_m)
}

/// `dK_eff/dx3 = a1 + 2 a2 x3` of the 3-term fit, N/m².
#[inline]
pub fn k_eff_slope_n_per_m2(fit: &ThreeTermFit, x3_m: f64) -> f64 {
    fit.a1_n_per_m2 + 2.0 * fit.a2_n_per_m3 * x3_m
}

/// Checks shared by both parameter sets: pretension range inside the pulley, 3-term `K_eff`
/// positive and increasing at both ends (its slope is linear, so over all of it), eq. (11) coefficients finite (≤ 6 of them, as `PulleyFit`).
pub(crate) fn check_models(k_eff: &ThreeTermFit, spring: &PulleyFit, range_m: [f64; 2]) -> Result<(), ModelError> {
    let [min_m, max_m] = range_m;
    if !(min_m.is_finite() && max_m.is_finite() && min_m >= 0.0 && min_m < max_m) {
        return Err(ModelError::BadPretensionRange { min_m, max_m });
    }
    if !spring.pulley.is_valid() {
        return Err(ModelError::InvalidPulley);
    }
    let limit_m = spring.pulley.max_cable_extension_m();
    if 2.0 * max_m >= limit_m {
        return Err(ModelError::PretensionBeyondPulley { max_m, limit_m });
    }
    let n = spring.coefficients.len();
    if n == 0 || n > 6 || spring.coefficients.iter().any(|a| !a.is_finite()) {
        return Err(ModelError::BadSpringFit { coefficients: n });
    }
    for x3_m in [min_m, max_m] {
        let k = k_eff.k_eff_n_per_m(x3_m);
        let slope = k_eff_slope_n_per_m2(k_eff, x3_m);
        if !(k.is_finite() && k > 0.0 && slope.is_finite() && slope > 0.0) {
            return Err(ModelError::KEffNotIncreasing { x3_m, k_eff_n_per_m: k, slope_n_per_m2: slope });
        }
    }
    Ok(())
}

/// What is wrong with the spring models or the pretension range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Range not finite / not `0 <= min < max`.
    #[error("pretension range [{min_m}, {max_m}] m must be finite with 0 <= min < max")]
    BadPretensionRange {
        /// Lower bound, m.
        min_m: f64,
        /// Upper bound, m.
        max_m: f64,
    },
    /// The pulley of the eq. (11) fit is not a valid spiral pair.
    #[error("eq. (11) fit has an invalid pulley geometry")]
    InvalidPulley,
    /// `2 x3_max` reaches the end of the spiral.
    #[error("pretension max {max_m} m: cable 2·x3 reaches the pulley limit {limit_m} m")]
    PretensionBeyondPulley {
        /// `x3_max`, m.
        max_m: f64,
        /// Pulley limit, m.
        limit_m: f64,
    },
    /// Eq. (11) coefficients empty, more than 6 or not finite.
    #[error("eq. (11) fit needs 1..=6 finite coefficients, got {coefficients}")]
    BadSpringFit {
        /// Number of coefficients.
        coefficients: usize,
    },
    /// A `K_eff(x3)` model is not positive and increasing over the range (needed to divide by
    /// it in eq. 7 and to invert it in closed form).
    #[error("K_eff at x3 = {x3_m} m is {k_eff_n_per_m} N/m with slope {slope_n_per_m2} N/m²; must be > 0 and increasing")]
    KEffNotIncreasing {
        /// Where, m.
        x3_m: f64,
        /// `K_eff`, N/m.
        k_eff_n_per_m: f64,
        /// `dK_eff/dx3`, N/m².
        slope_n_per_m2: f64,
    },
}

/// Which stiffness model `K_eff(x3)` the set-point law divides by (eq. 7) and the scheduler inverts.
/// Keep the two consistent ([`crate::InversionMethod::k_eff_model`]): if the scheduler realises `K*`
/// by one model and the set-point law measures it by another, the law "emulates" their difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum KEffModel {
    /// `a0 + a1 x3 + a2 x3²` (§4.1 3-term fit; the paper's choice for eqs. 7–8).
    #[default]
    ThreeTerm,
    /// Small-signal stiffness of the eq. (11) fit, `2 F_z'(x3)` (numerically inverted).
    PulleySmallSignal,
}

impl KEffModel {
    /// `K_eff(x3)`, N/m.
    #[inline]
    pub fn k_eff_n_per_m(self, three: &ThreeTermFit, pulley: &PulleyFit, x3_m: f64) -> f64 {
        match self {
            Self::ThreeTerm => three.k_eff_n_per_m(x3_m),
            Self::PulleySmallSignal => pulley.k_eff_n_per_m(x3_m),
        }
    }

    /// `dK_eff/dx3`, N/m² (central difference, h = 1 µm, for the eq. (11) model).
    #[inline]
    pub fn slope_n_per_m2(self, three: &ThreeTermFit, pulley: &PulleyFit, x3_m: f64) -> f64 {
        match self {
            Self::ThreeTerm => k_eff_slope_n_per_m2(three, x3_m),
            Self::PulleySmallSignal => {
                let h = 1e-6;
                (pulley.k_eff_n_per_m(x3_m + h) - pulley.k_eff_n_per_m(x3_m - h)) / (2.0 * h)
            }
        }
    }
}

/// Both models positive and increasing at the range ends (the 3-term one is checked by
/// [`check_models`]; this adds the eq. (11) one when it is in use).
pub(crate) fn check_model_in_use(model: KEffModel, three: &ThreeTermFit, pulley: &PulleyFit, range_m: [f64; 2]) -> Result<(), ModelError> {
    check_models(three, pulley, range_m)?;
    if model == KEffModel::PulleySmallSignal {
        for x3_m in range_m {
            let k = model.k_eff_n_per_m(three, pulley, x3_m);
            let slope = model.slope_n_per_m2(three, pulley, x3_m);
            if !(k.is_finite() && k > 0.0 && slope.is_finite() && slope > 0.0) {
                return Err(ModelError::KEffNotIncreasing { x3_m, k_eff_n_per_m: k, slope_n_per_m2: slope });
            }
        }
    }
    Ok(())
}
