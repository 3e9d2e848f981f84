//! AMASC set-point law, seed 001 §3.2 eqs. (6)–(9).
//!
//! Units: everything translational at the cable (`x1 = θ1 r1`, `x2 = θ2 r2`, `Δx = x2 − x1`).
//! Damping is linear, `b = B / r2²` (N s/m), so the physical leg damping is `b2 = B2 / r2²`
//! (Table 3: 38 N s/m). Eq. (6), `F_eff + b2 ẋ2 = K*(x2 − x2*) + b* ẋ2`, with
//! `F_eff = K_eff(x3) Δx` (3-term fit, §4.1) solved for `x1`:
//!
//! ```text
//! x1*  = K*/K_eff (x2* − x2) − (b* − b2)/K_eff ẋ2 + x2                                   (7)
//! ẋ1*  = K*/K_eff (ẋ2* − ẋ2) − K* K̇_eff/K_eff² (x2* − x2) − (b* − b2)/K_eff ẍ2
//!        + (b* − b2) K̇_eff/K_eff² ẋ2 + ẋ2                                                (8)
//! F_com = K_P (x1* − x1) + K_D (ẋ1* − ẋ1) − F_eff(x3, Δx),   τ1 = r1 F_com                (9)
//! ```
//!
//! `K̇_eff = (a1 + 2 a2 x3) ẋ3` (or `2 F_z''(x3) ẋ3` with [`KEffModel::PulleySmallSignal`]). `F_eff` in (9) is the eq. (11) fit (the paper: "Equation 11 is used
//! for spring cancellation forces"). Eq. (8) is printed for a constant `x2*`; the `ẋ2*` term is ours
//! (zero by default). With `K* = K_eff`, `b* = b2`: `x1* = x2*`, `ẋ1* = ẋ2*` (the remark after eq. 8).
//!
//! Pretension loop (§3.2 "PID position controller and a spring-cancellation feed-forward"):
//! `F3 = K_P3 e + K_I3 ∫e − K_D3 ẋ3 + F_z(x3+Δx) + F_z(x3−Δx)`, `e = x3* − x3`, the last two terms
//! from the eq. (11) fitted plate. The plant's pretension drive is kinematic (§4.2), so `F3` is an
//! output for a real pretension motor; the target `x3*` is what the plant consumes.
//!
//! Commands are sanitised, never applied raw: non-finite fields keep the last accepted value,
//! `K*` below `min_stiffness_n_per_m` or above `max_stiffness_ratio · K_eff(x3)` is clamped,
//! negative damping becomes 0, a pretension target outside the range is clamped; each such change is
//! reported in [`Corrections`]. Non-finite measurements or `dt_s` are errors (state untouched).

use serde::{Deserialize, Serialize};
use sim_plant::amasc::{PulleyFit, PulleyGeometry, ThreeTermFit, BENCH_FIBERGLASS_RATE_N_PER_M};
use thiserror::Error;

use crate::spring::{self, KEffModel, ModelError};

/// Gains and limits of the pretension PID (§3.2). Not published; defaults are ours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PretensionGains {
    /// `K_P3`, N/m.
    #[schemars(range(min = 0.0))]
    pub position_gain_n_per_m: f64,
    /// `K_I3`, N/(m s).
    #[schemars(range(min = 0.0))]
    pub integral_gain_n_per_m_s: f64,
    /// `K_D3`, N s/m.
    #[schemars(range(min = 0.0))]
    pub velocity_gain_n_s_per_m: f64,
    /// Anti-windup: `|K_I3 ∫e| ≤` this, N.
    #[schemars(range(min = 0.0))]
    pub integral_limit_n: f64,
    /// `|F3| ≤` this, N.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub force_limit_n: f64,
}

impl Default for PretensionGains {
    fn default() -> Self {
        Self {
            position_gain_n_per_m: 2.0e4,
            integral_gain_n_per_m_s: 2.0e4,
            velocity_gain_n_s_per_m: 500.0,
            integral_limit_n: 50.0,
            force_limit_n: 1000.0,
        }
    }
}

/// Parameters of the set-point law. Defaults: Table 3 bench, `a1 = 3000 N/m`, gains ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SetpointParams {
    /// `r1`, m (Table 3: 0.00474); converts `F_com` to `τ1 = r1 F_com`.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub motor_radius_m: f64,
    /// `r2`, m (Table 3: 0.1); converts `B2` to `b2 = B2 / r2²`.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub leg_radius_m: f64,
    /// `B2`, physical leg damping, N m s/rad (Table 3: 0.38).
    #[schemars(range(min = 0.0))]
    pub leg_damping_n_m_s_per_rad: f64,
    /// Which model gives `K_eff(x3)` in eqs. (7)–(8) (default: the 3-term fit, as the paper).
    pub k_eff_model: KEffModel,
    /// `K_eff(x3) = a0 + a1 x3 + a2 x3²` (§4.1 3-term fit). Default [`ThreeTermFit::BENCH`], fitted
    /// over `Δx = ±0.06 m`: 9–15% above the small-signal stiffness at `x3` = 0.06–0.12 m; calibrate
    /// on small deflections for small-signal work (see the crate README).
    pub k_eff_fit: ThreeTermFit,
    /// Eq. (11) fit, used for the spring cancellation of eq. (9) and the pretension feed-forward.
    pub spring_fit: PulleyFit,
    /// `K_P` on `x1`, N/m.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub position_gain_n_per_m: f64,
    /// `K_D` on `ẋ1`, N s/m.
    #[schemars(range(min = 0.0))]
    pub velocity_gain_n_s_per_m: f64,
    /// `|F_com| ≤` this, N (motor saturation in cable units).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub motor_force_limit_n: f64,
    /// Pretension range `[min, max]` the law accepts, m.
    #[schemars(extend("x-constraints" = "[min, max] with K_eff positive and increasing over it (both fits)"))]
    pub pretension_range_m: [f64; 2],
    /// Smallest `K*` accepted, N/m (> 0: a non-positive stiffness is not a spring).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub min_stiffness_n_per_m: f64,
    /// Largest emulated ratio `K*/K_eff(x3)` (x1 moves `K*/K_eff` times the leg motion).
    #[schemars(range(min = 1.0))]
    pub max_stiffness_ratio: f64,
    /// `|K*/K_eff − 1|` below which the status is [`SetpointStatus::Tuned`].
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub tuned_tolerance: f64,
    /// Cut-off of the first-order filter on the differentiated leg velocity (`ẍ2` for eq. 8 when
    /// no acceleration is measured), Hz.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub leg_acceleration_cutoff_hz: f64,
    /// Pretension PID.
    pub pretension: PretensionGains,
}

impl Default for SetpointParams {
    fn default() -> Self {
        Self {
            motor_radius_m: 0.00474,
            leg_radius_m: 0.1,
            leg_damping_n_m_s_per_rad: 0.38,
            k_eff_model: KEffModel::ThreeTerm,
            k_eff_fit: ThreeTermFit::BENCH,
            spring_fit: PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, BENCH_FIBERGLASS_RATE_N_PER_M] },
            // M1 = 59.6 kg: ω_n = sqrt(K_P/M1) ≈ 2π·10 Hz, ζ ≈ 0.7 with b1 = B1/r1² ≈ 2300 N s/m.
            position_gain_n_per_m: 2.35e5,
            velocity_gain_n_s_per_m: 2940.0,
            motor_force_limit_n: 5000.0,
            pretension_range_m: [0.04, 0.12],
            min_stiffness_n_per_m: 10.0,
            max_stiffness_ratio: 10.0,
            tuned_tolerance: 0.01,
            leg_acceleration_cutoff_hz: 50.0,
            pretension: PretensionGains::default(),
        }
    }
}

/// What is wrong with [`SetpointParams`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SetpointParamsError {
    /// A field that must be finite and > 0 is not.
    #[error("{name} must be finite and > 0, got {value}")]
    NotPositive {
        /// Field.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// A field that must be finite and ≥ 0 is not.
    #[error("{name} must be finite and >= 0, got {value}")]
    Negative {
        /// Field.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// `max_stiffness_ratio` must be ≥ 1 (1 = no emulation).
    #[error("max_stiffness_ratio must be >= 1, got {0}")]
    RatioBelowOne(f64),
    /// Spring models / range.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl SetpointParams {
    /// `b2 = B2 / r2²`, N s/m.
    pub fn leg_damping_n_s_per_m(&self) -> f64 {
        self.leg_damping_n_m_s_per_rad / (self.leg_radius_m * self.leg_radius_m)
    }

    /// `K_eff(x3)` of the model in use, N/m.
    #[inline]
    pub fn k_eff_n_per_m(&self, x3_m: f64) -> f64 {
        self.k_eff_model.k_eff_n_per_m(&self.k_eff_fit, &self.spring_fit, x3_m)
    }

    /// `[K_eff(x3_min), K_eff(x3_max)]`: what the mechanism can be tuned to, N/m.
    pub fn stiffness_range_n_per_m(&self) -> [f64; 2] {
        let [lo, hi] = self.pretension_range_m;
        [self.k_eff_n_per_m(lo), self.k_eff_n_per_m(hi)]
    }

    /// Check every field.
    pub fn validate(&self) -> Result<(), SetpointParamsError> {
        let g = &self.pretension;
        for (name, value) in [
            ("motor_radius_m", self.motor_radius_m),
            ("leg_radius_m", self.leg_radius_m),
            ("position_gain_n_per_m", self.position_gain_n_per_m),
            ("motor_force_limit_n", self.motor_force_limit_n),
            ("min_stiffness_n_per_m", self.min_stiffness_n_per_m),
            ("tuned_tolerance", self.tuned_tolerance),
            ("leg_acceleration_cutoff_hz", self.leg_acceleration_cutoff_hz),
            ("pretension.force_limit_n", g.force_limit_n),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SetpointParamsError::NotPositive { name, value });
            }
        }
        for (name, value) in [
            ("leg_damping_n_m_s_per_rad", self.leg_damping_n_m_s_per_rad),
            ("velocity_gain_n_s_per_m", self.velocity_gain_n_s_per_m),
            ("pretension.position_gain_n_per_m", g.position_gain_n_per_m),
            ("pretension.integral_gain_n_per_m_s", g.integral_gain_n_per_m_s),
            ("pretension.velocity_gain_n_s_per_m", g.velocity_gain_n_s_per_m),
            ("pretension.integral_limit_n", g.integral_limit_n),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SetpointParamsError::Negative { name, value });
            }
        }
        if !(self.max_stiffness_ratio.is_finite() && self.max_stiffness_ratio >= 1.0) {
            return Err(SetpointParamsError::RatioBelowOne(self.max_stiffness_ratio));
        }
        spring::check_model_in_use(self.k_eff_model, &self.k_eff_fit, &self.spring_fit, self.pretension_range_m)?;
        Ok(())
    }
}

/// Measured state, cable units (a node converts from `θ`: `x = θ r`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmascMeasurement {
    /// `x1 = θ1 r1`, m.
    pub motor_position_m: f64,
    /// `ẋ1`, m/s.
    pub motor_velocity_m_per_s: f64,
    /// `x2 = θ2 r2`, m.
    pub leg_position_m: f64,
    /// `ẋ2`, m/s.
    pub leg_velocity_m_per_s: f64,
    /// `ẍ2`, m/s², if measured; `None` → filtered difference of `ẋ2`.
    #[serde(default)]
    pub leg_acceleration_m_per_s2: Option<f64>,
    /// `x3`, m.
    pub pretension_m: f64,
    /// `ẋ3`, m/s.
    pub pretension_velocity_m_per_s: f64,
}

impl AmascMeasurement {
    /// From a plant state (`sim_plant::amasc::AmascState`) and its radii.
    pub fn from_plant(s: &sim_plant::amasc::AmascState, p: &sim_plant::amasc::AmascParams) -> Self {
        Self {
            motor_position_m: s.motor_angle_rad * p.motor_radius_m,
            motor_velocity_m_per_s: s.motor_velocity_rad_per_s * p.motor_radius_m,
            leg_position_m: s.leg_angle_rad * p.leg_radius_m,
            leg_velocity_m_per_s: s.leg_velocity_rad_per_s * p.leg_radius_m,
            leg_acceleration_m_per_s2: None,
            pretension_m: s.pretension_m,
            pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
        }
    }
}

/// Desired impedance (Fig. 7 ideal system) and the pretension target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceCommand {
    /// `K*`, N/m.
    pub stiffness_n_per_m: f64,
    /// `b* = B*/r2²`, N s/m (total desired leg damping; `b* = b2` adds none).
    pub damping_n_s_per_m: f64,
    /// `x2*`, m.
    pub setpoint_m: f64,
    /// `ẋ2*`, m/s (0 in the paper's eq. 8).
    #[serde(default)]
    pub setpoint_velocity_m_per_s: f64,
    /// `x3*`, pretension target, m (from the scheduler).
    pub pretension_target_m: f64,
}

/// Why a command field was changed before use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CorrectionReason {
    /// NaN or ±inf: the last accepted value is kept.
    NonFinite,
    /// Below the allowed minimum.
    BelowMinimum,
    /// Above the allowed maximum.
    AboveMaximum,
}

/// One sanitised command field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Correction {
    /// What was asked.
    pub requested: f64,
    /// What was used.
    pub applied: f64,
    /// Why.
    pub reason: CorrectionReason,
}

/// Command fields changed this step (`None` = used as given).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Corrections {
    /// `K*`.
    pub stiffness: Option<Correction>,
    /// `b*`.
    pub damping: Option<Correction>,
    /// `x2*`.
    pub setpoint: Option<Correction>,
    /// `ẋ2*`.
    pub setpoint_velocity: Option<Correction>,
    /// `x3*`.
    pub pretension_target: Option<Correction>,
}

impl Corrections {
    /// True when nothing was changed.
    pub fn is_empty(&self) -> bool {
        self.stiffness.is_none()
            && self.damping.is_none()
            && self.setpoint.is_none()
            && self.setpoint_velocity.is_none()
            && self.pretension_target.is_none()
    }
}

/// How the stiffness is produced this step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum SetpointStatus {
    /// `K_eff(x3)` within `tuned_tolerance` of `K*`: the springs do the work.
    Tuned,
    /// `K*` is reachable but `x3` is not there yet; eq. (7) emulates the difference meanwhile.
    Adjusting {
        /// `K_eff(x3)` now, N/m.
        k_eff_n_per_m: f64,
        /// `K*`, N/m.
        requested_n_per_m: f64,
    },
    /// `K*` is outside the mechanism's range; the motor emulates the rest (bandwidth-limited, §3.2).
    Emulating {
        /// Nearest reachable stiffness, N/m.
        achievable_n_per_m: f64,
        /// `K*`, N/m.
        requested_n_per_m: f64,
    },
}

/// Pretension loop output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PretensionOutput {
    /// `x3*` after clamping, m (the plant's pretension command).
    pub target_m: f64,
    /// `F3`, pretension motor force, N (PID + feed-forward, limited).
    pub force_n: f64,
    /// `F_z(x3+Δx) + F_z(x3−Δx)` from the eq. (11) fit, N (§3.2 feed-forward).
    pub holding_feedforward_n: f64,
}

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SetpointOutput {
    /// `x1*`, eq. (7), m.
    pub motor_position_target_m: f64,
    /// `ẋ1*`, eq. (8), m/s.
    pub motor_velocity_target_m_per_s: f64,
    /// `F_com`, eq. (9), after saturation, N.
    pub motor_force_n: f64,
    /// `τ1 = r1 F_com`, N m.
    pub motor_torque_n_m: f64,
    /// True when `F_com` hit `motor_force_limit_n`.
    pub saturated: bool,
    /// Eq. (11) `F_eff(x3, Δx)` used for cancellation, N.
    pub spring_force_estimate_n: f64,
    /// `K_eff(x3)` of the model in use, N/m.
    pub k_eff_n_per_m: f64,
    /// `K*` used after sanitising, N/m.
    pub applied_stiffness_n_per_m: f64,
    /// `ẍ2` used in eq. (8), m/s².
    pub leg_acceleration_m_per_s2: f64,
    /// Stiffness status.
    pub status: SetpointStatus,
    /// Pretension loop.
    pub pretension: PretensionOutput,
    /// Command fields that were changed.
    pub corrections: Corrections,
}

/// Why a step was refused (state untouched).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SetpointError {
    /// `dt_s` not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    BadTimeStep {
        /// Step, s.
        dt_s: f64,
    },
    /// A measurement is NaN/inf.
    #[error("measurement {field} is not finite: {value}")]
    NonFiniteMeasurement {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// A cable would leave the pulley domain at the measured state.
    #[error("cable extension {z_m} m beyond the pulley limit {max_m} m")]
    CableOverTravel {
        /// `x3 + |Δx|`, m.
        z_m: f64,
        /// Limit, m.
        max_m: f64,
    },
    /// `K_eff(x3)` ≤ 0 at the measured pretension (bad fit for that `x3`).
    #[error("K_eff({x3_m} m) = {k_eff_n_per_m} N/m is not positive")]
    KEffNotPositive {
        /// `x3`, m.
        x3_m: f64,
        /// `K_eff`, N/m.
        k_eff_n_per_m: f64,
    },
    /// An output came out non-finite (bad params not caught by `validate`).
    #[error("output {field} is not finite")]
    NonFiniteOutput {
        /// Field.
        field: &'static str,
    },
    /// `restore` got a state with a non-finite field.
    #[error("snapshot field {field} is not finite: {value}")]
    BadSnapshot {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
}

/// Last accepted command (after sanitising).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AcceptedCommand {
    /// `K*`, N/m.
    pub stiffness_n_per_m: f64,
    /// `b*`, N s/m.
    pub damping_n_s_per_m: f64,
    /// `x2*`, m.
    pub setpoint_m: f64,
    /// `x3*`, m.
    pub pretension_target_m: f64,
}

/// Everything the law remembers (snapshot / restore for replay).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointState {
    /// Last accepted command; `None` before the first step.
    pub last_command: Option<AcceptedCommand>,
    /// `∫ (x3* − x3) dt`, m s.
    pub pretension_error_integral_m_s: f64,
    /// `ẋ2` at the previous step, m/s (`None` before the first step).
    pub previous_leg_velocity_m_per_s: Option<f64>,
    /// Filtered `ẍ2`, m/s².
    pub leg_acceleration_estimate_m_per_s2: f64,
}

/// The set-point law of eqs. (7)–(9) plus the §3.2 pretension loop.
#[derive(Debug, Clone, Default)]
pub struct SetpointController {
    state: SetpointState,
}

fn sanitize(value: f64, fallback: f64, lo: f64, hi: f64, slot: &mut Option<Correction>) -> f64 {
    let (applied, reason) = if !value.is_finite() {
        (fallback, Some(CorrectionReason::NonFinite))
    } else if value < lo {
        (lo, Some(CorrectionReason::BelowMinimum))
    } else if value > hi {
        (hi, Some(CorrectionReason::AboveMaximum))
    } else {
        (value, None)
    };
    if let Some(reason) = reason {
        *slot = Some(Correction { requested: value, applied, reason });
    }
    applied
}

impl SetpointController {
    /// Fresh law (no command yet, integrators at 0).
    pub fn new() -> Self {
        Self::default()
    }

    /// Copy of the internal state.
    pub fn snapshot(&self) -> SetpointState {
        self.state
    }

    /// Replace the internal state (checked finite).
    pub fn restore(&mut self, state: SetpointState) -> Result<(), SetpointError> {
        let mut fields = vec![
            ("pretension_error_integral_m_s", state.pretension_error_integral_m_s),
            ("leg_acceleration_estimate_m_per_s2", state.leg_acceleration_estimate_m_per_s2),
        ];
        if let Some(v) = state.previous_leg_velocity_m_per_s {
            fields.push(("previous_leg_velocity_m_per_s", v));
        }
        if let Some(c) = state.last_command {
            fields.extend([
                ("last_command.stiffness_n_per_m", c.stiffness_n_per_m),
                ("last_command.damping_n_s_per_m", c.damping_n_s_per_m),
                ("last_command.setpoint_m", c.setpoint_m),
                ("last_command.pretension_target_m", c.pretension_target_m),
            ]);
        }
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(SetpointError::BadSnapshot { field, value });
            }
        }
        self.state = state;
        Ok(())
    }

    /// One control step. `dt_s` is the time since the previous step.
    pub fn step(
        &mut self,
        m: &AmascMeasurement,
        cmd: &ImpedanceCommand,
        p: &SetpointParams,
        dt_s: f64,
    ) -> Result<SetpointOutput, SetpointError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(SetpointError::BadTimeStep { dt_s });
        }
        for (field, value) in [
            ("motor_position_m", m.motor_position_m),
            ("motor_velocity_m_per_s", m.motor_velocity_m_per_s),
            ("leg_position_m", m.leg_position_m),
            ("leg_velocity_m_per_s", m.leg_velocity_m_per_s),
            ("leg_acceleration_m_per_s2", m.leg_acceleration_m_per_s2.unwrap_or(0.0)),
            ("pretension_m", m.pretension_m),
            ("pretension_velocity_m_per_s", m.pretension_velocity_m_per_s),
        ] {
            if !value.is_finite() {
                return Err(SetpointError::NonFiniteMeasurement { field, value });
            }
        }
        let (x1, v1, x2, v2, x3, v3) = (
            m.motor_position_m,
            m.motor_velocity_m_per_s,
            m.leg_position_m,
            m.leg_velocity_m_per_s,
            m.pretension_m,
            m.pretension_velocity_m_per_s,
        );
        let dx = x2 - x1;
        let max_m = p.spring_fit.pulley.max_cable_extension_m();
        let z_m = x3 + dx.abs();
        if z_m >= max_m {
            return Err(SetpointError::CableOverTravel { z_m, max_m });
        }
        let [x3_lo, x3_hi] = p.pretension_range_m;
        // K_eff from the fit at the measured x3, kept inside the fitted range.
        let x3_fit = x3.clamp(x3_lo, x3_hi);
        let k_eff = p.k_eff_n_per_m(x3_fit);
        if !(k_eff.is_finite() && k_eff > 0.0) {
            return Err(SetpointError::KEffNotPositive { x3_m: x3, k_eff_n_per_m: k_eff });
        }
        let k_eff_dot = if x3 > x3_lo && x3 < x3_hi { p.k_eff_model.slope_n_per_m2(&p.k_eff_fit, &p.spring_fit, x3) * v3 } else { 0.0 };
        let b2 = p.leg_damping_n_s_per_m();

        // Sanitise the command (fallback before any accepted command: tuned, no extra damping,
        // hold the leg where it is, keep x3).
        let last = self.state.last_command.unwrap_or(AcceptedCommand {
            stiffness_n_per_m: k_eff,
            damping_n_s_per_m: b2,
            setpoint_m: x2,
            pretension_target_m: x3_fit,
        });
        let mut corr = Corrections::default();
        let k_req = sanitize(cmd.stiffness_n_per_m, last.stiffness_n_per_m, p.min_stiffness_n_per_m, f64::INFINITY, &mut corr.stiffness);
        // The ratio cap is relative to the stiffness the springs have now.
        let k_star = sanitize(k_req, k_req, f64::NEG_INFINITY, p.max_stiffness_ratio * k_eff, &mut corr.stiffness);
        if let Some(c) = corr.stiffness.as_mut() {
            c.requested = cmd.stiffness_n_per_m;
        }
        let b_star = sanitize(cmd.damping_n_s_per_m, last.damping_n_s_per_m, 0.0, f64::INFINITY, &mut corr.damping);
        let x2_star = sanitize(cmd.setpoint_m, last.setpoint_m, f64::NEG_INFINITY, f64::INFINITY, &mut corr.setpoint);
        let v2_star = sanitize(cmd.setpoint_velocity_m_per_s, 0.0, f64::NEG_INFINITY, f64::INFINITY, &mut corr.setpoint_velocity);
        let x3_star = sanitize(cmd.pretension_target_m, last.pretension_target_m, x3_lo, x3_hi, &mut corr.pretension_target);

        // ẍ2: measured, or first-order filtered difference of ẋ2.
        let a2 = match (m.leg_acceleration_m_per_s2, self.state.previous_leg_velocity_m_per_s) {
            (Some(a), _) => a,
            (None, Some(prev)) => {
                let tau_s = 1.0 / (std::f64::consts::TAU * p.leg_acceleration_cutoff_hz);
                let alpha = dt_s / (dt_s + tau_s);
                let raw = (v2 - prev) / dt_s;
                let a_prev = self.state.leg_acceleration_estimate_m_per_s2;
                a_prev + alpha * (raw - a_prev)
            }
            (None, None) => 0.0,
        };

        // Eqs. (7), (8).
        let ratio = k_star / k_eff;
        let db = b_star - b2;
        let e2 = x2_star - x2;
        let x1_star = ratio * e2 - db / k_eff * v2 + x2;
        let v1_star =
            ratio * (v2_star - v2) - ratio * k_eff_dot / k_eff * e2 - db / k_eff * a2 + db * k_eff_dot / (k_eff * k_eff) * v2 + v2;

        // Eq. (9) with the eq. (11) spring cancellation.
        let f_eff = p.spring_fit.force_n(x3, dx);
        let f_raw = p.position_gain_n_per_m * (x1_star - x1) + p.velocity_gain_n_s_per_m * (v1_star - v1) - f_eff;
        let f_com = f_raw.clamp(-p.motor_force_limit_n, p.motor_force_limit_n);

        // Pretension PID + holding feed-forward.
        let g = &p.pretension;
        let e3 = x3_star - x3;
        let mut integral = self.state.pretension_error_integral_m_s + e3 * dt_s;
        if g.integral_gain_n_per_m_s > 0.0 {
            let cap = g.integral_limit_n / g.integral_gain_n_per_m_s;
            integral = integral.clamp(-cap, cap);
        }
        let hold = spring::fitted_holding_force_n(&p.spring_fit, x3, dx);
        let f3 = (g.position_gain_n_per_m * e3 + g.integral_gain_n_per_m_s * integral - g.velocity_gain_n_s_per_m * v3 + hold)
            .clamp(-g.force_limit_n, g.force_limit_n);

        let [k_lo, k_hi] = p.stiffness_range_n_per_m();
        let status = if k_req < k_lo || k_req > k_hi {
            SetpointStatus::Emulating { achievable_n_per_m: k_req.clamp(k_lo, k_hi), requested_n_per_m: k_req }
        } else if (ratio - 1.0).abs() > p.tuned_tolerance {
            SetpointStatus::Adjusting { k_eff_n_per_m: k_eff, requested_n_per_m: k_req }
        } else {
            SetpointStatus::Tuned
        };

        let out = SetpointOutput {
            motor_position_target_m: x1_star,
            motor_velocity_target_m_per_s: v1_star,
            motor_force_n: f_com,
            motor_torque_n_m: p.motor_radius_m * f_com,
            saturated: f_raw != f_com,
            spring_force_estimate_n: f_eff,
            k_eff_n_per_m: k_eff,
            applied_stiffness_n_per_m: k_star,
            leg_acceleration_m_per_s2: a2,
            status,
            pretension: PretensionOutput { target_m: x3_star, force_n: f3, holding_feedforward_n: hold },
            corrections: corr,
        };
        for (field, value) in [
            ("motor_position_target_m", out.motor_position_target_m),
            ("motor_velocity_target_m_per_s", out.motor_velocity_target_m_per_s),
            ("motor_force_n", out.motor_force_n),
            ("motor_torque_n_m", out.motor_torque_n_m),
            ("spring_force_estimate_n", out.spring_force_estimate_n),
            ("pretension.force_n", out.pretension.force_n),
        ] {
            if !value.is_finite() {
                return Err(SetpointError::NonFiniteOutput { field });
            }
        }
        self.state = SetpointState {
            last_command: Some(AcceptedCommand {
                stiffness_n_per_m: k_req,
                damping_n_s_per_m: b_star,
                setpoint_m: x2_star,
                pretension_target_m: x3_star,
            }),
            pretension_error_integral_m_s: integral,
            previous_leg_velocity_m_per_s: Some(v2),
            leg_acceleration_estimate_m_per_s2: a2,
        };
        Ok(out)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn meas(x3: f64) -> AmascMeasurement {
        AmascMeasurement { pretension_m: x3, ..AmascMeasurement::default() }
    }

    #[test]
    fn tuned_command_gives_x1_star_equal_setpoint() {
        let p = SetpointParams::default();
        p.validate().unwrap();
        let mut c = SetpointController::new();
        let x3 = 0.08;
        let m = AmascMeasurement { leg_position_m: 0.013, leg_velocity_m_per_s: 0.2, ..meas(x3) };
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: p.k_eff_n_per_m(x3),
            damping_n_s_per_m: p.leg_damping_n_s_per_m(),
            setpoint_m: 0.02,
            setpoint_velocity_m_per_s: 0.0,
            pretension_target_m: x3,
        };
        let out = c.step(&m, &cmd, &p, 1e-3).unwrap();
        assert!((out.motor_position_target_m - 0.02).abs() < 1e-15);
        assert!(out.motor_velocity_target_m_per_s.abs() < 1e-15);
        assert_eq!(out.status, SetpointStatus::Tuned);
        assert!(out.corrections.is_empty());
    }

    #[test]
    fn bad_commands_are_corrected_with_reasons() {
        let p = SetpointParams::default();
        let mut c = SetpointController::new();
        let x3 = 0.06;
        let k_eff = p.k_eff_n_per_m(x3);
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: f64::NAN,
            damping_n_s_per_m: -5.0,
            setpoint_m: f64::INFINITY,
            setpoint_velocity_m_per_s: 0.0,
            pretension_target_m: 0.5,
        };
        let out = c.step(&meas(x3), &cmd, &p, 1e-3).unwrap();
        let k = out.corrections.stiffness.unwrap();
        assert_eq!(k.reason, CorrectionReason::NonFinite);
        assert!((k.applied - k_eff).abs() < 1e-12, "fallback = tuned");
        assert_eq!(out.corrections.damping.unwrap().applied, 0.0);
        assert_eq!(out.corrections.setpoint.unwrap().applied, 0.0);
        let x3c = out.corrections.pretension_target.unwrap();
        assert_eq!((x3c.applied, x3c.reason), (0.12, CorrectionReason::AboveMaximum));
        assert_eq!(out.pretension.target_m, 0.12);
        // Huge K*: clamped to max_stiffness_ratio · K_eff and reported as emulation.
        let out = c.step(&meas(x3), &ImpedanceCommand { stiffness_n_per_m: 1e9, ..cmd }, &p, 1e-3).unwrap();
        assert!((out.applied_stiffness_n_per_m - 10.0 * k_eff).abs() < 1e-9);
        assert!(matches!(out.status, SetpointStatus::Emulating { requested_n_per_m, .. } if requested_n_per_m == 1e9));
        // Negative K*: clamped to the minimum.
        let out = c.step(&meas(x3), &ImpedanceCommand { stiffness_n_per_m: -100.0, ..cmd }, &p, 1e-3).unwrap();
        assert_eq!(out.applied_stiffness_n_per_m, p.min_stiffness_n_per_m);
        assert_eq!(out.corrections.stiffness.unwrap().reason, CorrectionReason::BelowMinimum);
    }

    #[test]
    fn nan_measurement_is_refused_and_state_kept() {
        let p = SetpointParams::default();
        let mut c = SetpointController::new();
        let before = c.snapshot();
        let m = AmascMeasurement { leg_velocity_m_per_s: f64::NAN, ..meas(0.05) };
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: 1000.0,
            damping_n_s_per_m: 0.0,
            setpoint_m: 0.0,
            setpoint_velocity_m_per_s: 0.0,
            pretension_target_m: 0.05,
        };
        assert!(matches!(c.step(&m, &cmd, &p, 1e-3), Err(SetpointError::NonFiniteMeasurement { field: "leg_velocity_m_per_s", .. })));
        assert!(matches!(c.step(&meas(0.05), &cmd, &p, 0.0), Err(SetpointError::BadTimeStep { .. })));
        assert_eq!(c.snapshot(), before);
    }

    #[test]
    fn snapshot_restore_reproduces_outputs() {
        let p = SetpointParams::default();
        let mut a = SetpointController::new();
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: 1500.0,
            damping_n_s_per_m: 10.0,
            setpoint_m: 0.01,
            setpoint_velocity_m_per_s: 0.0,
            pretension_target_m: 0.1,
        };
        let mut m = meas(0.07);
        for k in 0..50 {
            m.leg_velocity_m_per_s = 0.01 * (k as f64).sin();
            a.step(&m, &cmd, &p, 1e-3).unwrap();
        }
        let snap = a.snapshot();
        let json = serde_json::to_string(&snap).unwrap();
        let parsed: SetpointState = serde_json::from_str(&json).unwrap();
        assert!(parsed.last_command.is_some());
        let mut b = SetpointController::new();
        b.restore(snap).unwrap();
        m.leg_velocity_m_per_s = 0.3;
        assert_eq!(a.step(&m, &cmd, &p, 1e-3).unwrap(), b.step(&m, &cmd, &p, 1e-3).unwrap());
        let bad = SetpointState { pretension_error_integral_m_s: f64::NAN, ..snap };
        assert!(b.restore(bad).is_err());
    }

    /// Eq. (8) is the time derivative of eq. (7): check against a central difference along a
    /// trajectory with `b* ≠ b2`, moving `x2*`, and a pretension ramp (`K̇_eff ≠ 0`), both models.
    #[test]
    fn eq8_is_the_derivative_of_eq7() {
        for model in [KEffModel::ThreeTerm, KEffModel::PulleySmallSignal] {
            let p = SetpointParams { k_eff_model: model, ..SetpointParams::default() };
            let w = 7.0;
            let at = |t: f64| {
                let m = AmascMeasurement {
                    leg_position_m: 0.01 * (w * t).sin(),
                    leg_velocity_m_per_s: 0.01 * w * (w * t).cos(),
                    leg_acceleration_m_per_s2: Some(-0.01 * w * w * (w * t).sin()),
                    pretension_m: 0.07 + 0.05 * t,
                    pretension_velocity_m_per_s: 0.05,
                    ..AmascMeasurement::default()
                };
                let cmd = ImpedanceCommand {
                    stiffness_n_per_m: 1500.0,
                    damping_n_s_per_m: 90.0,
                    setpoint_m: 0.02 + 0.03 * t,
                    setpoint_velocity_m_per_s: 0.03,
                    pretension_target_m: 0.1,
                };
                SetpointController::new().step(&m, &cmd, &p, 1e-3).unwrap()
            };
            let (t, h) = (0.3, 1e-5);
            let fd = (at(t + h).motor_position_target_m - at(t - h).motor_position_target_m) / (2.0 * h);
            let v = at(t).motor_velocity_target_m_per_s;
            assert!((fd - v).abs() < 1e-6 * (1.0 + v.abs()), "{model:?}: {fd} vs {v}");
        }
    }

    #[test]
    fn params_reject_unknown_fields_and_bad_values() {
        let text = serde_json::to_string(&SetpointParams::default()).unwrap();
        let back: SetpointParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, SetpointParams::default());
        assert!(serde_json::from_str::<SetpointParams>(r#"{"kp": 1.0}"#).is_err());
        let p = SetpointParams { pretension_range_m: [0.0, 0.2], ..SetpointParams::default() };
        assert!(matches!(p.validate(), Err(SetpointParamsError::Model(ModelError::PretensionBeyondPulley { .. }))));
        let p = SetpointParams { max_stiffness_ratio: 0.5, ..SetpointParams::default() };
        assert_eq!(p.validate(), Err(SetpointParamsError::RatioBelowOne(0.5)));
    }
}
