//! Rotational AMASC model, seed 001 Fig. 4(a), Table 1 notation, Table 3 values.
//!
//! `x1 = θ1 r1`, `x2 = θ2 r2`, `Δx = x2 − x1`. The two opposed cable springs store
//! `U = U(x3 + Δx) + U(x3 − Δx)`, so `∂U/∂x2 = F_eff` (eq. 1) and the generalised forces are
//! `−∂U/∂θ2 = −r2 F_eff` on the leg and `−∂U/∂θ1 = +r1 F_eff` on the motor:
//!
//! ```text
//! J1 θ1'' = τ1   − B1 θ1' + r1 (F_eff + F_fric)
//! J2 θ2'' = τext − B2 θ2' − r2 (F_eff + F_fric)
//! ```
//!
//! (the signs follow from Δx's definition: a positive deflection pulls the leg back and the motor
//! forward). `F_fric(Δx')` are the optional spring-side friction effects (off by default).
//!
//! Pretension `x3`: the §4.2 choice — "conservatively approximated by a constant-velocity
//! trajectory to the desired setting" — a kinematic actuator moving at `pretension_rate_limit_m_per_s`
//! toward the command, exactly (piecewise linear in time, integrated exactly by RK4). We pick it over
//! a motor-with-inertia model because the paper's simulation used it, the pretension motor has an
//! electric brake (§5.2), and no inertia/gain of that motor is published. The rate limit is what
//! bounds how fast stiffness can change. The force that actuator holds (feed-forward of §3.2) is
//! `F_z(x3 + Δx) + F_z(x3 − Δx)` ([`AmascPlant::pretension_holding_force_n`]).
//!
//! Table 3 check: its `M` column has the labels swapped — `J1/r1² = 0.00134/0.00474² = 59.6 kg`
//! (printed as `M1 = J2/r2²`) and `J2/r2² = 0.085/0.1² = 8.5 kg` (printed as `M2 = J1/r1²`); the
//! values agree with `M1` = motor and `M2` = leg, as in §3.2 ("the inertia of M1 will limit x1").

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::fit::ThreeTermFit;
use super::pulley::{CableSpring, SpringLaw, RUNNING_FIBERGLASS_RATE_N_PER_M};
use crate::integrate::rk4_step;

/// Which inputs drive the plant and which spring law closes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlantMode {
    /// Motor torque `τ1` input, nonlinear springs (Fig. 4(a)).
    #[default]
    Full,
    /// Motor position `θ1(t)` and velocity imposed (Fig. 13(b) bench test), leg free.
    /// Within a step `θ1` is extrapolated linearly from the input.
    Bench,
    /// Leg angle `θ2(t)` and velocity imposed (the impedance experiment of Fig. 14: "leg position
    /// imposed as a sine"), motor torque input, nonlinear springs. Within a step `θ2` is
    /// extrapolated linearly from the input; the force the leg feels is `F_eff`.
    LegImposed,
    /// Fig. 4(b): `F_eff = K_eff(x3) Δx`, `K_eff` from the 3-term fit; motor torque input.
    Linear {
        /// `K_eff(x3) = a0 + a1 x3 + a2 x3²` (§4.1 3-term fit; default [`ThreeTermFit::BENCH`]).
        #[serde(default)]
        k_eff: ThreeTermFit,
    },
}

/// Pretension-dependent friction (seed 000 Fig. 7 / seed 001 Fig. 11): `|F| = c · x3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PretensionFriction {
    /// Switch (off by default).
    pub enabled: bool,
    /// `c`, friction force per metre of pretension, N/m. Default 75: the loop width `2 c x3`
    /// is 18 N = 10% of a 180 N load at `x3 = 0.12 m` (the paper's "nearly 10%").
    #[schemars(range(min = 0.0))]
    pub force_per_pretension_n_per_m: f64,
}

impl Default for PretensionFriction {
    fn default() -> Self {
        Self { enabled: false, force_per_pretension_n_per_m: 75.0 }
    }
}

/// Stiction on the fiberglass springs (§4.2's hypothesis), Stribeck curve on `Δx'`:
/// `F = [F_C + (F_S − F_C) e^{−(v/v_S)²}] tanh(v / v_ε)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Stiction {
    /// Switch (off by default).
    pub enabled: bool,
    /// `F_S`, breakaway force, N.
    #[schemars(range(min = 0.0), extend("x-constraints" = ">= coulomb_n"))]
    pub static_n: f64,
    /// `F_C`, sliding (Coulomb) force, N.
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= static_n"))]
    pub coulomb_n: f64,
    /// `v_S`, Stribeck velocity, m/s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub stribeck_velocity_m_per_s: f64,
}

impl Default for Stiction {
    fn default() -> Self {
        Self { enabled: false, static_n: 3.0, coulomb_n: 2.0, stribeck_velocity_m_per_s: 0.01 }
    }
}

/// Cubic term added to the fiberglass plate, `F_y = a1 y + c3 y³`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SpringNonlinearity {
    /// Switch (off by default).
    pub enabled: bool,
    /// `c3`, N/m³.
    #[schemars(range(min = 0.0))]
    pub cubic_n_per_m3: f64,
}

impl Default for SpringNonlinearity {
    fn default() -> Self {
        // 10% stiffer than linear at y = 0.1 m with a1 = 3000: 3 c3 y² = 300.
        Self { enabled: false, cubic_n_per_m3: 1.0e4 }
    }
}

/// Effects of a "measured robot", all off by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AmascEffects {
    /// Friction growing with pretension.
    pub pretension_friction: PretensionFriction,
    /// Stiction on the springs.
    pub stiction: Stiction,
    /// Cubic fiberglass term.
    pub spring_nonlinearity: SpringNonlinearity,
    /// `v_ε`, velocity of the `tanh` that regularises every friction law (so RK4 sees a smooth
    /// right-hand side), m/s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub smoothing_velocity_m_per_s: f64,
}

impl Default for AmascEffects {
    fn default() -> Self {
        Self {
            pretension_friction: PretensionFriction::default(),
            stiction: Stiction::default(),
            spring_nonlinearity: SpringNonlinearity::default(),
            smoothing_velocity_m_per_s: 1.0e-3,
        }
    }
}

impl AmascEffects {
    /// Spring-side friction force at deflection rate `v = Δx'` and pretension `x3`, N (same sign as `v`).
    #[inline]
    pub fn friction_force_n(&self, x3_m: f64, v_m_per_s: f64) -> f64 {
        let mut f = 0.0;
        let s = (v_m_per_s / self.smoothing_velocity_m_per_s).tanh();
        if self.pretension_friction.enabled {
            f += self.pretension_friction.force_per_pretension_n_per_m * x3_m.max(0.0) * s;
        }
        if self.stiction.enabled {
            let st = &self.stiction;
            let r = v_m_per_s / st.stribeck_velocity_m_per_s;
            f += (st.coulomb_n + (st.static_n - st.coulomb_n) * (-r * r).exp()) * s;
        }
        f
    }

    fn any_friction(&self) -> bool {
        self.pretension_friction.enabled || self.stiction.enabled
    }
}

/// AMASC plant parameters; defaults are the Table 3 bench values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmascParams {
    /// `J1`, motor + reducer inertia, kg m² (Table 3: 0.00134).
    pub motor_inertia_kg_m2: f64,
    /// `B1`, motor-side viscous friction, N m s/rad (Table 3: 0.0517).
    pub motor_damping_n_m_s_per_rad: f64,
    /// `r1`, motor radius in cable length, m (Table 3: 0.00474).
    pub motor_radius_m: f64,
    /// `J2`, leg inertia, kg m² (Table 3: 0.085).
    pub leg_inertia_kg_m2: f64,
    /// `B2`, leg viscous friction, N m s/rad (Table 3: 0.38).
    pub leg_damping_n_m_s_per_rad: f64,
    /// `r2`, leg radius in cable length, m (Table 3: 0.1).
    pub leg_radius_m: f64,
    /// Cable spring law `F_z` (default: linear plate, `a1 = 3000 N/m`, Table 2 pulleys).
    pub spring: SpringLaw,
    /// `[min, max]` of the pretension `x3`, m (default [0, 0.12]: seed 000 Fig. 6 range, our reading).
    pub pretension_range_m: [f64; 2],
    /// Constant velocity of the pretension trajectory, m/s (not published; default 0.1).
    pub pretension_rate_limit_m_per_s: f64,
    /// Drive / spring model.
    pub mode: PlantMode,
    /// Optional effects (all off).
    pub effects: AmascEffects,
}

impl Default for AmascParams {
    fn default() -> Self {
        Self {
            motor_inertia_kg_m2: 0.00134,
            motor_damping_n_m_s_per_rad: 0.0517,
            motor_radius_m: 0.00474,
            leg_inertia_kg_m2: 0.085,
            leg_damping_n_m_s_per_rad: 0.38,
            leg_radius_m: 0.1,
            spring: SpringLaw::default(),
            pretension_range_m: [0.0, 0.12],
            pretension_rate_limit_m_per_s: 0.1,
            mode: PlantMode::Full,
            effects: AmascEffects::default(),
        }
    }
}

/// What is wrong with an [`AmascParams`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AmascParamsError {
    /// A quantity that must be finite and > 0 is not.
    #[error("{name} must be finite and > 0, got {value}")]
    NotPositive {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A quantity that must be finite and ≥ 0 is not.
    #[error("{name} must be finite and >= 0, got {value}")]
    Negative {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// The pulley geometry is not a valid spiral pair (needs `0 < A < C`, positive `r`, `k`).
    #[error("invalid pulley geometry {0:?}")]
    InvalidPulley(Box<super::pulley::PulleyGeometry>),
    /// `pretension_range_m` is not an increasing finite pair with `min ≥ 0`.
    #[error("pretension range [{min_m}, {max_m}] m must be finite with 0 <= min < max")]
    BadPretensionRange {
        /// Lower bound, m.
        min_m: f64,
        /// Upper bound, m.
        max_m: f64,
    },
    /// The most stretched cable (`2 x3_max`, reached at `Δx = x3_max`) leaves the pulley domain.
    #[error("pretension max {max_m} m lets the cable reach z = {cable_m} m, beyond the pulley limit {limit_m} m")]
    PretensionBeyondPulley {
        /// `x3_max`, m.
        max_m: f64,
        /// `2 x3_max`, m.
        cable_m: f64,
        /// Pulley domain limit, m.
        limit_m: f64,
    },
    /// Stiction with `F_C > F_S`.
    #[error("stiction coulomb_n {coulomb_n} N exceeds static_n {static_n} N")]
    CoulombAboveStatic {
        /// `F_C`, N.
        coulomb_n: f64,
        /// `F_S`, N.
        static_n: f64,
    },
}

/// Something a plant operation refused; the state is untouched when this is returned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AmascError {
    /// Bad parameters.
    #[error(transparent)]
    Params(#[from] AmascParamsError),
    /// NaN or infinite input.
    #[error("input {field} is not finite: {value}")]
    NonFiniteInput {
        /// Input field name.
        field: &'static str,
        /// Offending value.
        value: f64,
    },
    /// `dt_s` not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    BadTimeStep {
        /// Offending step, s.
        dt_s: f64,
    },
    /// Pretension command or state outside `pretension_range_m`.
    #[error("pretension {requested_m} m outside [{min_m}, {max_m}] m")]
    PretensionOutOfRange {
        /// Requested value, m.
        requested_m: f64,
        /// Lower bound, m.
        min_m: f64,
        /// Upper bound, m.
        max_m: f64,
    },
    /// A cable was asked to extend beyond the spiral pulley's domain.
    #[error("cable extension {z_m} m beyond the pulley limit {max_m} m")]
    CableOverTravel {
        /// Requested extension, m.
        z_m: f64,
        /// Limit, m.
        max_m: f64,
    },
    /// A state field is NaN or infinite (from `set_state` or a diverging step).
    #[error("state {field} is not finite: {value}")]
    NonFiniteState {
        /// State field name.
        field: &'static str,
        /// Offending value.
        value: f64,
    },
}

impl AmascParams {
    /// Bench values with the §4.3 running springs (`a1` ten times stiffer).
    pub fn running() -> Self {
        let mut p = Self::default();
        if let SpringLaw::Pulley { fiberglass_rate_n_per_m, .. } = &mut p.spring {
            *fiberglass_rate_n_per_m = RUNNING_FIBERGLASS_RATE_N_PER_M;
        }
        p
    }

    /// `M1 = J1 / r1²`, motor inertia seen in cable length, kg (Table 3: 59.6).
    pub fn motor_mass_kg(&self) -> f64 {
        self.motor_inertia_kg_m2 / (self.motor_radius_m * self.motor_radius_m)
    }

    /// `M2 = J2 / r2²`, leg inertia seen at `x2`, kg (Table 3: 8.5).
    pub fn leg_mass_kg(&self) -> f64 {
        self.leg_inertia_kg_m2 / (self.leg_radius_m * self.leg_radius_m)
    }

    /// The cable spring evaluator these params describe (cubic term included when enabled).
    pub fn cable_spring(&self) -> CableSpring {
        let nl = self.effects.spring_nonlinearity;
        CableSpring { law: self.spring, cubic_n_per_m3: if nl.enabled { nl.cubic_n_per_m3 } else { 0.0 } }
    }

    /// Check every field; says which one is wrong and by how much.
    pub fn validate(&self) -> Result<(), AmascParamsError> {
        let positive = [
            ("motor_inertia_kg_m2", self.motor_inertia_kg_m2),
            ("motor_radius_m", self.motor_radius_m),
            ("leg_inertia_kg_m2", self.leg_inertia_kg_m2),
            ("leg_radius_m", self.leg_radius_m),
            ("pretension_rate_limit_m_per_s", self.pretension_rate_limit_m_per_s),
            ("effects.smoothing_velocity_m_per_s", self.effects.smoothing_velocity_m_per_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(AmascParamsError::NotPositive { name, value });
            }
        }
        let st = self.effects.stiction;
        let fr = self.effects.pretension_friction;
        let nl = self.effects.spring_nonlinearity;
        let non_negative = [
            ("motor_damping_n_m_s_per_rad", self.motor_damping_n_m_s_per_rad),
            ("leg_damping_n_m_s_per_rad", self.leg_damping_n_m_s_per_rad),
            ("pretension_friction.force_per_pretension_n_per_m", fr.force_per_pretension_n_per_m),
            ("stiction.static_n", st.static_n),
            ("stiction.coulomb_n", st.coulomb_n),
            ("spring_nonlinearity.cubic_n_per_m3", nl.cubic_n_per_m3),
        ];
        for (name, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(AmascParamsError::Negative { name, value });
            }
        }
        if !(st.stribeck_velocity_m_per_s.is_finite() && st.stribeck_velocity_m_per_s > 0.0) {
            return Err(AmascParamsError::NotPositive { name: "stiction.stribeck_velocity_m_per_s", value: st.stribeck_velocity_m_per_s });
        }
        if st.coulomb_n > st.static_n {
            return Err(AmascParamsError::CoulombAboveStatic { coulomb_n: st.coulomb_n, static_n: st.static_n });
        }
        match self.spring {
            SpringLaw::Pulley { pulley, fiberglass_rate_n_per_m } => {
                if !pulley.is_valid() {
                    return Err(AmascParamsError::InvalidPulley(Box::new(pulley)));
                }
                if !(fiberglass_rate_n_per_m.is_finite() && fiberglass_rate_n_per_m > 0.0) {
                    return Err(AmascParamsError::NotPositive { name: "spring.fiberglass_rate_n_per_m", value: fiberglass_rate_n_per_m });
                }
            }
            SpringLaw::Quadratic { k_n_per_m2 } => {
                if !(k_n_per_m2.is_finite() && k_n_per_m2 > 0.0) {
                    return Err(AmascParamsError::NotPositive { name: "spring.k_n_per_m2", value: k_n_per_m2 });
                }
            }
        }
        if let PlantMode::Linear { k_eff } = self.mode {
            for (name, value) in [
                ("mode.k_eff.a0_n_per_m", k_eff.a0_n_per_m),
                ("mode.k_eff.a1_n_per_m2", k_eff.a1_n_per_m2),
                ("mode.k_eff.a2_n_per_m3", k_eff.a2_n_per_m3),
            ] {
                if !value.is_finite() {
                    return Err(AmascParamsError::Negative { name, value });
                }
            }
        }
        let [min_m, max_m] = self.pretension_range_m;
        if !(min_m.is_finite() && max_m.is_finite() && min_m >= 0.0 && min_m < max_m) {
            return Err(AmascParamsError::BadPretensionRange { min_m, max_m });
        }
        let limit_m = self.cable_spring().max_cable_extension_m();
        if 2.0 * max_m >= limit_m {
            return Err(AmascParamsError::PretensionBeyondPulley { max_m, cable_m: 2.0 * max_m, limit_m });
        }
        Ok(())
    }
}

/// Plant state (SI, Table 1 symbols).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmascState {
    /// `θ1`, rad.
    pub motor_angle_rad: f64,
    /// `θ1'`, rad/s.
    pub motor_velocity_rad_per_s: f64,
    /// `θ2`, rad.
    pub leg_angle_rad: f64,
    /// `θ2'`, rad/s.
    pub leg_velocity_rad_per_s: f64,
    /// `x3`, m.
    pub pretension_m: f64,
    /// `x3'` over the last step, m/s (output only; the trajectory is kinematic).
    pub pretension_velocity_m_per_s: f64,
}

impl AmascState {
    /// `Δx = θ2 r2 − θ1 r1`, m.
    pub fn deflection_m(&self, p: &AmascParams) -> f64 {
        self.leg_angle_rad * p.leg_radius_m - self.motor_angle_rad * p.motor_radius_m
    }
}

/// One step's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmascInput {
    /// `τ1`, motor torque (Full, Linear), N m.
    pub motor_torque_n_m: f64,
    /// `θ1`, imposed motor angle (Bench), rad.
    pub motor_angle_rad: f64,
    /// `θ1'`, imposed motor velocity (Bench), rad/s.
    pub motor_velocity_rad_per_s: f64,
    /// `x3*`, pretension set point, m (must lie in `pretension_range_m`).
    pub pretension_command_m: f64,
    /// `τext`, external torque on the leg, N m.
    pub external_torque_n_m: f64,
    /// `θ2`, imposed leg angle (LegImposed), rad.
    pub leg_angle_rad: f64,
    /// `θ2'`, imposed leg velocity (LegImposed), rad/s.
    pub leg_velocity_rad_per_s: f64,
}

/// AMASC plant, fixed-step RK4.
#[derive(Debug, Clone)]
pub struct AmascPlant {
    params: AmascParams,
    spring: CableSpring,
    state: AmascState,
}

type Vec5 = [f64; 5];

/// Per-step constants of the right-hand side.
#[derive(Clone, Copy)]
struct Drive {
    motor_torque_n_m: f64,
    external_torque_n_m: f64,
    pretension_velocity_m_per_s: f64,
}

impl AmascPlant {
    /// Validates the params; starts at rest with `x3` at the range minimum.
    pub fn new(params: AmascParams) -> Result<Self, AmascError> {
        params.validate()?;
        let state = AmascState { pretension_m: params.pretension_range_m[0], ..AmascState::default() };
        Ok(Self { spring: params.cable_spring(), params, state })
    }

    /// Parameters in use.
    pub fn params(&self) -> &AmascParams {
        &self.params
    }

    /// Current state.
    pub fn state(&self) -> &AmascState {
        &self.state
    }

    /// Cable spring evaluator in use.
    pub fn cable_spring(&self) -> &CableSpring {
        &self.spring
    }

    /// Replace the state (checked: finite, `x3` in range, cables inside the pulley domain).
    pub fn set_state(&mut self, state: AmascState) -> Result<(), AmascError> {
        let fields = [
            ("motor_angle_rad", state.motor_angle_rad),
            ("motor_velocity_rad_per_s", state.motor_velocity_rad_per_s),
            ("leg_angle_rad", state.leg_angle_rad),
            ("leg_velocity_rad_per_s", state.leg_velocity_rad_per_s),
            ("pretension_m", state.pretension_m),
            ("pretension_velocity_m_per_s", state.pretension_velocity_m_per_s),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(AmascError::NonFiniteState { field, value });
            }
        }
        self.check_pretension(state.pretension_m)?;
        self.check_cables(state.pretension_m, state.deflection_m(&self.params))?;
        self.state = state;
        Ok(())
    }

    fn check_pretension(&self, x3_m: f64) -> Result<(), AmascError> {
        let [min_m, max_m] = self.params.pretension_range_m;
        if !(min_m..=max_m).contains(&x3_m) {
            return Err(AmascError::PretensionOutOfRange { requested_m: x3_m, min_m, max_m });
        }
        Ok(())
    }

    fn check_cables(&self, x3_m: f64, dx_m: f64) -> Result<(), AmascError> {
        if matches!(self.params.mode, PlantMode::Linear { .. }) {
            return Ok(());
        }
        let max_m = self.spring.max_cable_extension_m();
        let z_m = x3_m + dx_m.abs();
        if z_m >= max_m {
            return Err(AmascError::CableOverTravel { z_m, max_m });
        }
        Ok(())
    }

    /// `F_eff` at the current state for the active mode, N.
    pub fn spring_force_n(&self) -> f64 {
        self.f_eff(self.state.pretension_m, self.state.deflection_m(&self.params))
    }

    /// Force the pretension actuator must hold now, `F_z(x3+Δx) + F_z(x3−Δx)`, N.
    pub fn pretension_holding_force_n(&self) -> f64 {
        self.spring.holding_force_n(self.state.pretension_m, self.state.deflection_m(&self.params))
    }

    /// Kinetic energy of motor and leg plus the potential of both springs, J.
    /// Potential: `U(x3+Δx) + U(x3−Δx)`, `U = ½ a1 G(z)²` for the linear plate
    /// (`½ K_eff(x3) Δx²` in Linear mode).
    pub fn energy_j(&self) -> f64 {
        let p = &self.params;
        let s = &self.state;
        let kin = 0.5 * p.motor_inertia_kg_m2 * s.motor_velocity_rad_per_s * s.motor_velocity_rad_per_s
            + 0.5 * p.leg_inertia_kg_m2 * s.leg_velocity_rad_per_s * s.leg_velocity_rad_per_s;
        let dx = s.deflection_m(p);
        let pot = match p.mode {
            PlantMode::Linear { k_eff } => 0.5 * k_eff.k_eff_n_per_m(s.pretension_m) * dx * dx,
            PlantMode::Full | PlantMode::Bench | PlantMode::LegImposed => self.spring.pair_energy_j(s.pretension_m, dx),
        };
        kin + pot
    }

    #[inline]
    fn f_eff(&self, x3_m: f64, dx_m: f64) -> f64 {
        match self.params.mode {
            PlantMode::Linear { k_eff } => k_eff.k_eff_n_per_m(x3_m) * dx_m,
            PlantMode::Full | PlantMode::Bench | PlantMode::LegImposed => self.spring.f_eff_n(x3_m, dx_m),
        }
    }

    /// Right-hand side on `[θ1, ω1, θ2, ω2, x3]`.
    #[inline]
    fn deriv(&self, y: &Vec5, d: &Drive) -> Vec5 {
        let p = &self.params;
        let (th1, w1, th2, w2, x3) = (y[0], y[1], y[2], y[3], y[4]);
        let dx = th2 * p.leg_radius_m - th1 * p.motor_radius_m;
        let mut f = self.f_eff(x3, dx);
        if p.effects.any_friction() {
            let v = w2 * p.leg_radius_m - w1 * p.motor_radius_m;
            f += p.effects.friction_force_n(x3, v);
        }
        let a2 = match p.mode {
            PlantMode::LegImposed => 0.0,
            _ => (d.external_torque_n_m - p.leg_damping_n_m_s_per_rad * w2 - p.leg_radius_m * f) / p.leg_inertia_kg_m2,
        };
        let a1 = match p.mode {
            PlantMode::Bench => 0.0,
            PlantMode::Full | PlantMode::Linear { .. } | PlantMode::LegImposed => {
                (d.motor_torque_n_m - p.motor_damping_n_m_s_per_rad * w1 + p.motor_radius_m * f) / p.motor_inertia_kg_m2
            }
        };
        [w1, a1, w2, a2, d.pretension_velocity_m_per_s]
    }

    /// Advance by `dt_s` with one RK4 step. Inputs are held over the step (Bench: `θ1` moves at the
    /// input velocity from the input angle). On error the state is untouched.
    pub fn step(&mut self, input: &AmascInput, dt_s: f64) -> Result<(), AmascError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(AmascError::BadTimeStep { dt_s });
        }
        let fields = [
            ("motor_torque_n_m", input.motor_torque_n_m),
            ("motor_angle_rad", input.motor_angle_rad),
            ("motor_velocity_rad_per_s", input.motor_velocity_rad_per_s),
            ("pretension_command_m", input.pretension_command_m),
            ("external_torque_n_m", input.external_torque_n_m),
            ("leg_angle_rad", input.leg_angle_rad),
            ("leg_velocity_rad_per_s", input.leg_velocity_rad_per_s),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(AmascError::NonFiniteInput { field, value });
            }
        }
        self.check_pretension(input.pretension_command_m)?;

        let s = self.state;
        let max_move = self.params.pretension_rate_limit_m_per_s * dt_s;
        let move_m = (input.pretension_command_m - s.pretension_m).clamp(-max_move, max_move);
        let drive = Drive {
            motor_torque_n_m: input.motor_torque_n_m,
            external_torque_n_m: input.external_torque_n_m,
            pretension_velocity_m_per_s: move_m / dt_s,
        };
        let (th1, w1) = match self.params.mode {
            PlantMode::Bench => (input.motor_angle_rad, input.motor_velocity_rad_per_s),
            PlantMode::Full | PlantMode::Linear { .. } | PlantMode::LegImposed => (s.motor_angle_rad, s.motor_velocity_rad_per_s),
        };
        let (th2, w2) = match self.params.mode {
            PlantMode::LegImposed => (input.leg_angle_rad, input.leg_velocity_rad_per_s),
            _ => (s.leg_angle_rad, s.leg_velocity_rad_per_s),
        };
        let y0 = [th1, w1, th2, w2, s.pretension_m];
        self.check_cables(y0[4], y0[2] * self.params.leg_radius_m - y0[0] * self.params.motor_radius_m)?;

        let mut y = rk4_step(|_, y| self.deriv(y, &drive), 0.0, &y0, dt_s);
        // The pretension trajectory is exact; keep it free of rounding so it stays in range.
        y[4] = s.pretension_m + move_m;

        let names = ["motor_angle_rad", "motor_velocity_rad_per_s", "leg_angle_rad", "leg_velocity_rad_per_s", "pretension_m"];
        for (field, value) in names.into_iter().zip(y) {
            if !value.is_finite() {
                return Err(AmascError::NonFiniteState { field, value });
            }
        }
        self.check_cables(y[4], y[2] * self.params.leg_radius_m - y[0] * self.params.motor_radius_m)?;
        self.state = AmascState {
            motor_angle_rad: y[0],
            motor_velocity_rad_per_s: y[1],
            leg_angle_rad: y[2],
            leg_velocity_rad_per_s: y[3],
            pretension_m: y[4],
            pretension_velocity_m_per_s: drive.pretension_velocity_m_per_s,
        };
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn table3_masses() {
        let p = AmascParams::default();
        assert!((p.motor_mass_kg() - 59.6).abs() < 0.05, "M1 = {}", p.motor_mass_kg());
        assert!((p.leg_mass_kg() - 8.5).abs() < 1e-9, "M2 = {}", p.leg_mass_kg());
        p.validate().unwrap();
        AmascParams::running().validate().unwrap();
    }

    #[test]
    fn validate_reports_numbers() {
        let p = AmascParams { pretension_range_m: [0.0, 0.2], ..AmascParams::default() };
        match p.validate() {
            Err(AmascParamsError::PretensionBeyondPulley { cable_m, limit_m, .. }) => {
                assert!((cable_m - 0.4).abs() < 1e-12 && limit_m < 0.36);
            }
            other => panic!("{other:?}"),
        }
        let p = AmascParams { leg_inertia_kg_m2: -1.0, ..AmascParams::default() };
        assert_eq!(p.validate(), Err(AmascParamsError::NotPositive { name: "leg_inertia_kg_m2", value: -1.0 }));
    }

    #[test]
    fn nan_input_and_bad_pretension_leave_state_untouched() {
        let mut plant = AmascPlant::new(AmascParams::default()).unwrap();
        let before = *plant.state();
        let bad = AmascInput { motor_torque_n_m: f64::NAN, ..AmascInput::default() };
        assert!(matches!(plant.step(&bad, 1e-3), Err(AmascError::NonFiniteInput { field: "motor_torque_n_m", .. })));
        let far = AmascInput { pretension_command_m: 0.5, ..AmascInput::default() };
        assert_eq!(plant.step(&far, 1e-3), Err(AmascError::PretensionOutOfRange { requested_m: 0.5, min_m: 0.0, max_m: 0.12 }));
        assert!(matches!(plant.step(&AmascInput::default(), 0.0), Err(AmascError::BadTimeStep { .. })));
        assert_eq!(*plant.state(), before);
    }

    #[test]
    fn params_roundtrip_json_and_reject_unknown() {
        let p = AmascParams {
            mode: PlantMode::Linear { k_eff: ThreeTermFit { a0_n_per_m: 1.0, a1_n_per_m2: 2.0, a2_n_per_m3: 3.0 } },
            ..AmascParams::default()
        };
        let text = serde_json::to_string(&p).unwrap();
        let back: AmascParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
        let bad = r#"{"effects": {"stiction": {"static_n": 1.0, "typo": 2.0}}}"#;
        assert!(serde_json::from_str::<AmascParams>(bad).is_err());
        let ok = r#"{"effects": {"pretension_friction": {"enabled": true, "force_per_pretension_n_per_m": 80.0}}}"#;
        let q: AmascParams = serde_json::from_str(ok).unwrap();
        assert!(q.effects.pretension_friction.enabled);
        assert_eq!(q.effects.pretension_friction.force_per_pretension_n_per_m, 80.0);
    }

    #[test]
    fn friction_dissipates_energy() {
        let mut params = AmascParams { motor_damping_n_m_s_per_rad: 0.0, leg_damping_n_m_s_per_rad: 0.0, ..AmascParams::default() };
        params.effects.stiction.enabled = true;
        let mut plant = AmascPlant::new(params).unwrap();
        plant.set_state(AmascState { leg_angle_rad: 0.2, pretension_m: 0.06, ..AmascState::default() }).unwrap();
        let e0 = plant.energy_j();
        let input = AmascInput { pretension_command_m: 0.06, ..AmascInput::default() };
        for _ in 0..2000 {
            plant.step(&input, 1e-3).unwrap();
        }
        let e1 = plant.energy_j();
        assert!(e1 < 0.9 * e0, "stiction must dissipate: {e0} -> {e1}");
    }
}
