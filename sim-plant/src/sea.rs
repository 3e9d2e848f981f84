//! Ideal physical model (IPM) of the Bowden-cable series elastic actuator, seed 003 §4.1,
//! Fig. 5/6, eqs. (1)–(4), in the translational domain (cable motion on the joint disk).
//!
//! Coordinates: `x1` motor mass, `x2` actuator disk, `x3` output axis, all in m.
//! The Bowden cable (`c_b`) and the SE spring (`c_s`) are massless and in series, so the
//! same force runs through both:
//!
//! ```text
//! F_a = c_tot (x1 − x3),   c_tot = c_b c_s / (c_b + c_s)
//! l   = F_a / c_s          (spring deflection, what the LVDT measures)
//! x2  = x1 − F_a / c_b
//! M x1'' = F_m − d x1' − F_f(x1', F_a) − F_a,   F_m = sat(k_m u)
//! ```
//!
//! The §4.2 nonlinearities (capstan/Stribeck friction F_f, power limit, current-loop lag)
//! are in [`SeaEffects`], all off by default.
//!
//! Loads ([`SeaLoad`]): `Clamped` (x3 ≡ 0; eq. (1), 2nd order), `Imposed` (x3, x3' given per
//! step: the hand of §4.3.3), `SecondOrder` (M_l x3'' = F_a − d_l x3' − c_l x3; 4th order).
//!
//! Defaults are the medium spring of Table 1 with `M` = 14 kg (§4.1, Table 2 caption).
//! Units: SI throughout (m, m/s, N, kg, N/m, N s/m, V).

use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::integrate::rk4_step;

/// Joint disk radius r, m. Table 1 gives angular stiffness = 2 c r² for the two catalogue
/// springs (63.6/14.4e3, 156.0/35.3e3, 393.6/89.1e3 all give r = 0.0470 m).
pub const DISK_RADIUS_M: f64 = 0.047;

/// Peak joint torque of the prototype, N m (§3.2: "approximate peak torque output of 30 Nm").
pub const PEAK_TORQUE_N_M: f64 = 30.0;

/// The three SE spring sets of seed 003 Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SpringSet {
    /// High compliance: catalogue 14.4 kN/m.
    High,
    /// Medium compliance: catalogue 35.3 kN/m (the paper's standard set).
    Medium,
    /// Low compliance: catalogue 89.1 kN/m.
    Low,
}

impl SpringSet {
    /// All three sets, high to low compliance.
    pub const ALL: [SpringSet; 3] = [SpringSet::High, SpringSet::Medium, SpringSet::Low];

    /// Catalogue stiffness of one spring, Table 1, N/m.
    pub fn catalogue_stiffness_n_per_m(self) -> f64 {
        match self {
            SpringSet::High => 14.4e3,
            SpringSet::Medium => 35.3e3,
            SpringSet::Low => 89.1e3,
        }
    }

    /// c_s, N/m: the SE element is two pretensioned compression springs that both act on
    /// the cable (one lengthens while the other shortens), i.e. in parallel: 2 × catalogue.
    /// This is what reproduces Table 1's angular stiffness with one disk radius.
    pub fn stiffness_n_per_m(self) -> f64 {
        2.0 * self.catalogue_stiffness_n_per_m()
    }

    /// Angular stiffness around the joint axis, Table 1, N m/rad.
    pub fn angular_stiffness_n_m_per_rad(self) -> f64 {
        match self {
            SpringSet::High => 63.6,
            SpringSet::Medium => 156.0,
            SpringSet::Low => 393.6,
        }
    }

    /// Model ω_e of Table 2 (last column), rad/s.
    pub fn table2_model_eigenfrequency_rad_per_s(self) -> f64 {
        match self {
            SpringSet::High => 39.0,
            SpringSet::Medium => 55.0,
            SpringSet::Low => 71.0,
        }
    }
}

/// c_s in config: either a Table 1 set by name (`medium`) or a number in N/m (`70600.0`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum SpringStiffness {
    /// One of Table 1's sets.
    Set(SpringSet),
    /// Any stiffness, N/m.
    NPerM(f64),
}

impl SpringStiffness {
    /// c_s, N/m.
    pub fn n_per_m(self) -> f64 {
        match self {
            SpringStiffness::Set(s) => s.stiffness_n_per_m(),
            SpringStiffness::NPerM(c) => c,
        }
    }
}

/// What the output axis x3 is connected to (seed 003 Fig. 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SeaLoad {
    /// x3 ≡ 0: the fixed output of §4.3.2; the plant is eq. (1), 2nd order.
    Clamped,
    /// x3(t) imposed from outside (the hand of §4.3.3). Each [`SeaPlant::step`] gets
    /// `(x3, x3')` at the step start; inside the step x3 moves at that constant velocity.
    Imposed,
    /// A free load with 2nd-order dynamics: M_l x3'' = F_a − d_l x3' − c_l x3 (4th order).
    SecondOrder {
        /// M_l, kg.
        #[schemars(extend("exclusiveMinimum" = 0.0))]
        mass_kg: f64,
        /// d_l, N s/m.
        #[schemars(range(min = 0.0))]
        damping_n_s_per_m: f64,
        /// c_l, N/m (0 = free mass).
        #[schemars(range(min = 0.0))]
        stiffness_n_per_m: f64,
    },
}

/// Nonlinear effects of seed 003 §4.2, all off by default (a config without `effects`, or
/// with any subset of its fields, gets the defaults below for the missing ones).
///
/// **Friction** on the motor side (the Bowden cable sits between motor and disk and moves
/// with x1'), regularised so the right-hand side stays smooth and RK4 keeps its order (a sign
/// function would make every zero crossing an O(h) error and chatter):
///
/// ```text
/// F_C(F_a) = F_c0 + (e^{μθ} − 1)(T_0 + |F_a|)              Coulomb level, N (capstan law)
/// F_S      = r_s · F_C                                     static (break-away) level, r_s ≥ 1
/// F_f(v)   = [F_C + (F_S − F_C) e^{−(v/v_s)²}] · tanh(v / v_ε)   (Stribeck, regularised)
/// ```
///
/// The capstan (Euler–Eytelwein) law says a cable wrapped over a total angle θ with friction
/// coefficient μ needs `T_in = T_out e^{μθ}` to slide, so the friction force is
/// `T_out (e^{μθ} − 1)`; the cable tension is the pretension `T_0` plus the transmitted force.
/// It depends on the wrap angle only, not on the bend radius; the radius of a
/// [`CableCourse`] is recorded for the record but does not enter the law (the paper gives no
/// separate radius effect). With `θ = 0` the capstan term is off and only `F_c0`
/// (`coulomb_friction_n`, the old pure-Coulomb model) remains.
///
/// The regularised slope at v = 0 is `F_S/v_ε`, a stiff real eigenvalue `F_S/(v_ε M)`;
/// [`SeaPlant::step`] refuses steps with `h F_S(|F_a|)/(v_ε M) > 2.5` (RK4's real-axis limit
/// is 2.785), evaluated at the step's starting |F_a|.
///
/// **Motor limits**: |F_m| ≤ `motor_force_limit_n` (in [`SeaParams`]) and, if
/// `motor_power_limit_w` > 0, |F_m x1'| ≤ P_max, i.e. |F_m| ≤ P_max/|x1'| (§4.2: "limited (at
/// higher velocities depending on the actual x1', via a maximal power)"; §2.4: joint powers
/// up to 250 W). The power bound is evaluated inside the RK4 stages (state-dependent).
///
/// **Command → force path**: with `current_loop_time_constant_s` = τ > 0 the motor force
/// lags the saturated command: `τ F_m' = sat(k_m u) − F_m` (§4.2: the current control
/// "has its own dynamics, albeit of high frequency"). Steps must satisfy h ≤ 2.5 τ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SeaEffects {
    /// F_c0, load-independent Coulomb friction level on the motor side, N. 0 = off.
    #[schemars(range(min = 0.0))]
    pub coulomb_friction_n: f64,
    /// v_ε, regularisation velocity of the tanh friction model, m/s.
    #[schemars(extend("x-constraints" = "> 0 when friction is on (coulomb_friction_n > 0 or a capstan term)"))]
    pub coulomb_velocity_scale_m_per_s: f64,
    /// r_s = F_S / F_C, static-to-Coulomb friction ratio, ≥ 1. 1 = no stiction.
    #[serde(default = "one")]
    #[schemars(range(min = 1.0))]
    pub static_friction_ratio: f64,
    /// v_s, Stribeck velocity, m/s (> 0 when r_s > 1).
    #[serde(default = "default_stribeck")]
    #[schemars(extend("x-constraints" = "> 0 when friction is on and static_friction_ratio > 1"))]
    pub stribeck_velocity_m_per_s: f64,
    /// θ, total bend (wrap) angle of the Bowden cable course, rad. 0 = capstan friction off.
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub cable_bend_angle_rad: f64,
    /// μ, inner-cable/liner friction coefficient of the capstan law, per rad of wrap.
    #[serde(default = "default_mu")]
    #[schemars(range(min = 0.0), extend("x-unit" = "1/rad"))]
    pub cable_friction_coefficient: f64,
    /// T_0, cable pretension summed over the push–pull pair, N.
    #[serde(default = "default_pretension")]
    #[schemars(range(min = 0.0))]
    pub cable_pretension_n: f64,
    /// P_max, |F_m x1'| limit, W. 0 = off.
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub motor_power_limit_w: f64,
    /// τ of the first-order current loop between command and motor force, s. 0 = pure gain.
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub current_loop_time_constant_s: f64,
}

fn one() -> f64 {
    1.0
}
fn default_stribeck() -> f64 {
    DEFAULT_STRIBECK_VELOCITY_M_PER_S
}
fn default_mu() -> f64 {
    BOWDEN_FRICTION_COEFFICIENT
}
fn default_pretension() -> f64 {
    BOWDEN_PRETENSION_N
}

/// μ of the presets: 0.12 per rad. Not given in the paper; steel inner cable on a polymer
/// liner is typically 0.05–0.2. Chosen (with [`BOWDEN_PRETENSION_N`]) so that the identified
/// damping ratio rises at small command amplitude and much more with the 180° course (the
/// trend of seed 003 Table 3); see `sim-plant/tests/ident.rs` for the numbers it produces.
pub const BOWDEN_FRICTION_COEFFICIENT: f64 = 0.12;

/// T_0 of the presets: 120 N summed over the pair. The paper pretensions the SE springs "with
/// the maximally desired force" but gives no cable tension; 120 N is a fifth of the 638 N peak.
pub const BOWDEN_PRETENSION_N: f64 = 120.0;

/// r_s of the presets: static friction 1.3 × Coulomb (typical for lubricated steel/polymer).
pub const BOWDEN_STATIC_FRICTION_RATIO: f64 = 1.3;

/// v_s, Stribeck velocity of the presets and the default, m/s.
pub const DEFAULT_STRIBECK_VELOCITY_M_PER_S: f64 = 0.03;

/// v_ε of the presets, m/s: 2 mm/s, well below v_s so the Stribeck peak (≈ 1.29 F_C) shows.
/// RK4 stability (h ≤ 2.5 v_ε M / F_S): at h = 0.2 ms this allows F_S ≤ 350 N, i.e.
/// |F_a| ≤ 1.1 kN on the 90° course and ≤ 390 N on the 180° course; larger loads on the
/// 180° course need a smaller step (the plant refuses rather than going unstable).
pub const BOWDEN_VELOCITY_SCALE_M_PER_S: f64 = 2e-3;

/// τ of [`SeaEffects::with_current_loop`]: 1 ms (a ~160 Hz current loop, well above the
/// 0.1–30 Hz measurement range as §4.2 says, but not negligible at the 1 kHz control rate).
pub const CURRENT_LOOP_TIME_CONSTANT_S: f64 = 1e-3;

/// Joint power limit of §2.4, W ("Joint powers range up to 250 Watt per joint").
pub const JOINT_POWER_LIMIT_W: f64 = 250.0;

/// A Bowden cable course: total bend angle and bend radius (seed 003 §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableCourse {
    /// Total bend angle θ, rad.
    pub bend_angle_rad: f64,
    /// Bend radius, m (recorded; the capstan law does not use it).
    pub bend_radius_m: f64,
}

impl CableCourse {
    /// The standard course of §4.3: 90° over a 0.8 m radius.
    pub const STANDARD: CableCourse = CableCourse { bend_angle_rad: std::f64::consts::FRAC_PI_2, bend_radius_m: 0.8 };
    /// The excessive course of §4.3.2 / Table 3: 180° over a 0.4 m radius.
    pub const EXCESSIVE: CableCourse = CableCourse { bend_angle_rad: std::f64::consts::PI, bend_radius_m: 0.4 };
}

impl Default for SeaEffects {
    fn default() -> Self {
        SeaEffects {
            coulomb_friction_n: 0.0,
            coulomb_velocity_scale_m_per_s: 5e-3,
            static_friction_ratio: 1.0,
            stribeck_velocity_m_per_s: DEFAULT_STRIBECK_VELOCITY_M_PER_S,
            cable_bend_angle_rad: 0.0,
            cable_friction_coefficient: BOWDEN_FRICTION_COEFFICIENT,
            cable_pretension_n: BOWDEN_PRETENSION_N,
            motor_power_limit_w: 0.0,
            current_loop_time_constant_s: 0.0,
        }
    }
}

impl SeaEffects {
    /// Capstan + stiction friction for a cable course, with the preset μ, T_0, r_s
    /// (no extra load-independent Coulomb term), v_ε = 2 mm/s, v_s = 30 mm/s.
    /// With μ = 0.12, T_0 = 120 N:
    /// 90° → e^{μθ} − 1 = 0.207, F_C = 24.9 N + 0.207 |F_a|;
    /// 180° → 0.458, F_C = 55.0 N + 0.458 |F_a|; F_S = 1.3 F_C.
    pub fn bowden(course: CableCourse) -> Self {
        SeaEffects {
            static_friction_ratio: BOWDEN_STATIC_FRICTION_RATIO,
            coulomb_velocity_scale_m_per_s: BOWDEN_VELOCITY_SCALE_M_PER_S,
            cable_bend_angle_rad: course.bend_angle_rad,
            ..SeaEffects::default()
        }
    }

    /// [`Self::bowden`] for the standard 90° / 0.8 m course.
    pub fn bowden_standard_course() -> Self {
        Self::bowden(CableCourse::STANDARD)
    }

    /// [`Self::bowden`] for the excessive 180° / 0.4 m course.
    pub fn bowden_excessive_course() -> Self {
        Self::bowden(CableCourse::EXCESSIVE)
    }

    /// The same effects with the motor power limited to `p_max_w` (e.g. [`JOINT_POWER_LIMIT_W`]).
    pub fn with_power_limit(self, p_max_w: f64) -> Self {
        SeaEffects { motor_power_limit_w: p_max_w, ..self }
    }

    /// The same effects with the first-order current loop of time constant `tau_s`.
    pub fn with_current_loop(self, tau_s: f64) -> Self {
        SeaEffects { current_loop_time_constant_s: tau_s, ..self }
    }

    /// e^{μθ} − 1 (0 when the capstan term is off).
    pub fn capstan_factor(&self) -> f64 {
        if self.cable_bend_angle_rad > 0.0 {
            (self.cable_friction_coefficient * self.cable_bend_angle_rad).exp_m1()
        } else {
            0.0
        }
    }

    /// F_C(F_a), Coulomb friction level at transmitted force `f_a_n`, N.
    pub fn coulomb_level_n(&self, f_a_n: f64) -> f64 {
        let g = self.capstan_factor();
        if g > 0.0 {
            // |F_a| smoothed over 1 N so the RHS stays differentiable at F_a = 0.
            let abs_fa = (f_a_n * f_a_n + 1.0).sqrt();
            self.coulomb_friction_n + g * (self.cable_pretension_n + abs_fa)
        } else {
            self.coulomb_friction_n
        }
    }

    /// F_f(v, F_a), the friction force opposing motor motion at velocity `v_m_per_s`, N.
    pub fn friction_force_n(&self, v_m_per_s: f64, f_a_n: f64) -> f64 {
        let fc = self.coulomb_level_n(f_a_n);
        if fc <= 0.0 {
            return 0.0;
        }
        let reg = (v_m_per_s / self.coulomb_velocity_scale_m_per_s).tanh();
        if self.static_friction_ratio > 1.0 {
            let z = v_m_per_s / self.stribeck_velocity_m_per_s;
            fc * (1.0 + (self.static_friction_ratio - 1.0) * (-z * z).exp()) * reg
        } else {
            fc * reg
        }
    }

    /// Whether any friction term is on.
    pub fn friction_on(&self) -> bool {
        self.coulomb_friction_n > 0.0 || self.capstan_factor() > 0.0
    }
}

/// Parameters of the SEA IPM (seed 003 Fig. 5). Defaults: medium spring, clamped output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SeaParams {
    /// M, reflected motor mass, kg. 14 kg (seed 003 §5.1 / Table 2 caption).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub mass_kg: f64,
    /// c_b, Bowden cable stiffness, N/m. The paper gives no value. 100 kN/m puts
    /// sqrt(c_tot/M) at 40.0/54.4/67.6 rad/s for the high/medium/low sets: within 5 % of both
    /// Table 2's model (39/55/71) and identified (41/55/66) ω_e, medium within 1.1 %.
    /// (80 kN/m would give 38.9/51.8/62.8: 11.5 % low for the low-compliance set.)
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub cable_stiffness_n_per_m: f64,
    /// c_s, SE spring stiffness: a Table 1 set name or N/m. See [`SpringSet::stiffness_n_per_m`].
    pub spring_stiffness_n_per_m: SpringStiffness,
    /// d, viscous damping on the motor side (mostly cable friction), N s/m. 680 N s/m gives
    /// ζ = d / (2 sqrt(c_tot M)) = 0.45 for the medium set (Table 2 identified 0.47).
    #[schemars(range(min = 0.0))]
    pub damping_n_s_per_m: f64,
    /// k_m, gain from control command u to motor force F_m, N/V.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub motor_gain_n_per_v: f64,
    /// |F_m| limit, N: 30 N m peak torque / r = 0.047 m ≈ 638 N.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub motor_force_limit_n: f64,
    /// Output-side connection.
    pub load: SeaLoad,
    /// §4.2 nonlinearities, off by default.
    pub effects: SeaEffects,
}

impl Default for SeaParams {
    fn default() -> Self {
        SeaParams {
            mass_kg: 14.0,
            cable_stiffness_n_per_m: 100e3,
            spring_stiffness_n_per_m: SpringStiffness::Set(SpringSet::Medium),
            damping_n_s_per_m: 680.0,
            motor_gain_n_per_v: 60.0,
            motor_force_limit_n: PEAK_TORQUE_N_M / DISK_RADIUS_M,
            load: SeaLoad::Clamped,
            effects: SeaEffects::default(),
        }
    }
}

/// Why a [`SeaParams`] is invalid.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum SeaParamsError {
    /// A parameter is NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFinite { name: &'static str, value: f64 },
    /// A mass, stiffness, gain or limit is not strictly positive.
    #[error("{name} must be > 0, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    /// A damping, friction or load stiffness is negative.
    #[error("{name} must be >= 0, got {value}")]
    Negative { name: &'static str, value: f64 },
    /// A ratio that must be ≥ 1 (static/Coulomb friction) is below 1.
    #[error("{name} must be >= 1, got {value}")]
    BelowOne { name: &'static str, value: f64 },
}

/// Why [`SeaPlant::new`] or [`SeaPlant::step`] refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum SeaError {
    /// The parameters do not validate.
    #[error("invalid SEA parameters: {0}")]
    InvalidParams(#[from] SeaParamsError),
    /// The motor command is NaN or infinite; the state was not touched.
    #[error("motor command must be finite, got {u_v} V")]
    NonFiniteCommand { u_v: f64 },
    /// The step size is not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    InvalidTimeStep { dt_s: f64 },
    /// The load is `Imposed` but no output motion was given.
    #[error("load is Imposed but step() got no imposed (x3, x3')")]
    MissingImposedMotion,
    /// The imposed output motion is NaN or infinite.
    #[error("imposed output motion must be finite, got x3 = {x3_m} m, x3' = {v3_m_per_s} m/s")]
    NonFiniteImposedMotion { x3_m: f64, v3_m_per_s: f64 },
    /// The regularised Coulomb friction is too stiff for this explicit step.
    #[error("time step {dt_s} s too large for the friction regularisation; use <= {max_dt_s} s")]
    FrictionTooStiffForStep { dt_s: f64, max_dt_s: f64 },
    /// The current-loop lag is too fast for this explicit step (h > 2.5 τ).
    #[error("time step {dt_s} s too large for the current-loop lag; use <= {max_dt_s} s")]
    CurrentLoopTooFastForStep { dt_s: f64, max_dt_s: f64 },
    /// Integration produced a non-finite state (e.g. an absurd step); the state was not touched.
    #[error("integration diverged at t = {t_s} s (step {dt_s} s)")]
    Diverged { t_s: f64, dt_s: f64 },
}

fn finite(name: &'static str, value: f64) -> Result<(), SeaParamsError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SeaParamsError::NonFinite { name, value })
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), SeaParamsError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(SeaParamsError::NotPositive { name, value })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<(), SeaParamsError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(SeaParamsError::Negative { name, value })
    }
}

impl SeaParams {
    /// Defaults with another Table 1 spring set.
    pub fn with_spring(spring: SpringSet) -> Self {
        SeaParams { spring_stiffness_n_per_m: SpringStiffness::Set(spring), ..SeaParams::default() }
    }

    /// Check every field: finite, masses/stiffnesses/gains/limits > 0, dampings ≥ 0.
    pub fn validate(&self) -> Result<(), SeaParamsError> {
        positive("mass_kg", self.mass_kg)?;
        positive("cable_stiffness_n_per_m", self.cable_stiffness_n_per_m)?;
        positive("spring_stiffness_n_per_m", self.c_s())?;
        non_negative("damping_n_s_per_m", self.damping_n_s_per_m)?;
        positive("motor_gain_n_per_v", self.motor_gain_n_per_v)?;
        positive("motor_force_limit_n", self.motor_force_limit_n)?;
        if let SeaLoad::SecondOrder { mass_kg, damping_n_s_per_m, stiffness_n_per_m } = self.load {
            positive("load.mass_kg", mass_kg)?;
            non_negative("load.damping_n_s_per_m", damping_n_s_per_m)?;
            non_negative("load.stiffness_n_per_m", stiffness_n_per_m)?;
        }
        let e = &self.effects;
        non_negative("effects.coulomb_friction_n", e.coulomb_friction_n)?;
        non_negative("effects.cable_bend_angle_rad", e.cable_bend_angle_rad)?;
        non_negative("effects.cable_friction_coefficient", e.cable_friction_coefficient)?;
        non_negative("effects.cable_pretension_n", e.cable_pretension_n)?;
        finite("effects.static_friction_ratio", e.static_friction_ratio)?;
        if e.static_friction_ratio < 1.0 {
            return Err(SeaParamsError::BelowOne { name: "effects.static_friction_ratio", value: e.static_friction_ratio });
        }
        if e.friction_on() {
            positive("effects.coulomb_velocity_scale_m_per_s", e.coulomb_velocity_scale_m_per_s)?;
            if e.static_friction_ratio > 1.0 {
                positive("effects.stribeck_velocity_m_per_s", e.stribeck_velocity_m_per_s)?;
            }
        }
        non_negative("effects.motor_power_limit_w", e.motor_power_limit_w)?;
        non_negative("effects.current_loop_time_constant_s", e.current_loop_time_constant_s)?;
        Ok(())
    }

    /// c_s, N/m.
    pub fn c_s(&self) -> f64 {
        self.spring_stiffness_n_per_m.n_per_m()
    }

    /// c_tot = c_b c_s / (c_b + c_s), N/m (seed 003 §4.1).
    pub fn c_tot(&self) -> f64 {
        let (cb, cs) = (self.cable_stiffness_n_per_m, self.c_s());
        cb * cs / (cb + cs)
    }

    /// ω_e = sqrt(c_tot / M), rad/s: eigenfrequency of eq. (1) (clamped output).
    pub fn eigenfrequency_rad_per_s(&self) -> f64 {
        (self.c_tot() / self.mass_kg).sqrt()
    }

    /// ζ = d / (2 sqrt(c_tot M)) of eq. (1).
    pub fn damping_ratio(&self) -> f64 {
        self.damping_n_s_per_m / (2.0 * (self.c_tot() * self.mass_kg).sqrt())
    }

    /// Largest step for which RK4 stays stable on the friction regularisation at zero
    /// transmitted force (∞ if off). See [`Self::max_friction_step_at_force_s`].
    pub fn max_friction_step_s(&self) -> f64 {
        self.max_friction_step_at_force_s(0.0)
    }

    /// Largest stable step at transmitted force `f_a_n`: 2.5 v_ε M / F_S(|F_a|) (∞ if off).
    pub fn max_friction_step_at_force_s(&self, f_a_n: f64) -> f64 {
        let fs = self.effects.coulomb_level_n(f_a_n) * self.effects.static_friction_ratio.max(1.0);
        if fs > 0.0 {
            2.5 * self.effects.coulomb_velocity_scale_m_per_s * self.mass_kg / fs
        } else {
            f64::INFINITY
        }
    }

    /// Largest stable step for the current-loop lag: 2.5 τ (∞ if off).
    pub fn max_current_loop_step_s(&self) -> f64 {
        let tau = self.effects.current_loop_time_constant_s;
        if tau > 0.0 {
            2.5 * tau
        } else {
            f64::INFINITY
        }
    }

    /// |F_m| bound at motor velocity `v1_m_per_s`: min(F_max, P_max/|x1'|), N.
    pub fn motor_force_bound_n(&self, v1_m_per_s: f64) -> f64 {
        let lim = self.motor_force_limit_n;
        let p = self.effects.motor_power_limit_w;
        if p > 0.0 {
            let v = v1_m_per_s.abs();
            if v * lim > p {
                return p / v;
            }
        }
        lim
    }
}

/// Snapshot of the plant's physical state and the outputs of Fig. 6.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeaPlantState {
    /// x1, motor-mass position, m.
    pub x1_m: f64,
    /// x1', motor-mass velocity (the encoder velocity), m/s.
    pub v1_m_per_s: f64,
    /// x2, actuator-disk position, m (derived: x1 − F_a/c_b).
    pub x2_m: f64,
    /// x3, output-axis position, m.
    pub x3_m: f64,
    /// x3', output-axis velocity, m/s.
    pub v3_m_per_s: f64,
    /// l = F_a / c_s, SE spring deflection, m (derived).
    pub spring_deflection_m: f64,
    /// F_a = c_tot (x1 − x3), actuator output force, N (derived).
    pub force_n: f64,
    /// F_m applied at the end of the last step (after force saturation, and the current-loop
    /// lag and power bound when on; with both off it is sat(k_m u), constant over the step), N.
    pub motor_force_n: f64,
}

/// Integrated state: [x1, v1, x3, v3, input work, dissipated energy, F_m before the power
/// limit (the current-loop state; held at sat(k_m u) when the lag is off)].
type X = SVector<f64, 7>;

/// The SEA plant: parameters, state and time, advanced by [`SeaPlant::step`].
#[derive(Debug, Clone)]
pub struct SeaPlant {
    params: SeaParams,
    c_tot: f64,
    c_s: f64,
    x: X,
    motor_force_n: f64,
    /// sat(k_m u) of the last step (the current loop's input).
    f_cmd_n: f64,
    t_s: f64,
}

/// F_m applied at state `x`: the current-loop state clamped by the power bound.
#[inline]
fn applied_motor_force(p: &SeaParams, x: &X) -> f64 {
    let b = p.motor_force_bound_n(x[1]);
    x[6].max(-b).min(b)
}

/// Right-hand side of the IPM. Pure; `f_cmd` is sat(k_m u).
#[inline]
fn rhs(p: &SeaParams, c_tot: f64, f_cmd: f64, x: &X) -> X {
    let (x1, v1, x3, v3) = (x[0], x[1], x[2], x[3]);
    let fa = c_tot * (x1 - x3);
    let f_m = applied_motor_force(p, x);
    let tau = p.effects.current_loop_time_constant_s;
    let df_m = if tau > 0.0 { (f_cmd - x[6]) / tau } else { 0.0 };
    let f_fric = p.effects.friction_force_n(v1, fa);
    let a1 = (f_m - p.damping_n_s_per_m * v1 - f_fric - fa) / p.mass_kg;
    let motor_diss = p.damping_n_s_per_m * v1 * v1 + f_fric * v1;
    let mut dx = match p.load {
        SeaLoad::Clamped => X::from([v1, a1, 0.0, 0.0, f_m * v1, motor_diss, 0.0]),
        // x3' is constant over the step, so x3 = x3(t_k) + x3' τ exactly under RK4.
        SeaLoad::Imposed => X::from([v1, a1, v3, 0.0, f_m * v1 - fa * v3, motor_diss, 0.0]),
        SeaLoad::SecondOrder { mass_kg, damping_n_s_per_m, stiffness_n_per_m } => {
            let a3 = (fa - damping_n_s_per_m * v3 - stiffness_n_per_m * x3) / mass_kg;
            X::from([v1, a1, v3, a3, f_m * v1, motor_diss + damping_n_s_per_m * v3 * v3, 0.0])
        }
    };
    dx[6] = df_m;
    dx
}

impl SeaPlant {
    /// A plant at rest (all positions and velocities 0, t = 0) after validating `params`.
    pub fn new(params: SeaParams) -> Result<Self, SeaError> {
        params.validate()?;
        Ok(SeaPlant { c_tot: params.c_tot(), c_s: params.c_s(), params, x: X::zeros(), motor_force_n: 0.0, f_cmd_n: 0.0, t_s: 0.0 })
    }

    /// The parameters the plant runs with.
    pub fn params(&self) -> &SeaParams {
        &self.params
    }

    /// sat(k_m u) of the last step, N: the current loop's input (equals the applied F_m
    /// when the lag and the power limit are off).
    pub fn commanded_motor_force_n(&self) -> f64 {
        self.f_cmd_n
    }

    /// Plant time, s (sum of the steps taken since `new`).
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Current state and derived outputs (F_a, l, x2).
    pub fn state(&self) -> SeaPlantState {
        let (x1, v1, x3, v3) = (self.x[0], self.x[1], self.x[2], self.x[3]);
        let fa = self.c_tot * (x1 - x3);
        SeaPlantState {
            x1_m: x1,
            v1_m_per_s: v1,
            x2_m: x1 - fa / self.params.cable_stiffness_n_per_m,
            x3_m: x3,
            v3_m_per_s: v3,
            spring_deflection_m: fa / self.c_s,
            force_n: fa,
            motor_force_n: self.motor_force_n,
        }
    }

    /// Set x1, x1', x3, x3' (and the recorded F_m) from `s`; derived fields of `s` are ignored
    /// and recomputed. With a `Clamped` load x3, x3' are forced to 0. Resets the energy
    /// accounting ([`Self::input_work_j`], [`Self::dissipated_energy_j`]) to 0.
    pub fn set_state(&mut self, s: SeaPlantState) {
        let (x3, v3) = match self.params.load {
            SeaLoad::Clamped => (0.0, 0.0),
            _ => (s.x3_m, s.v3_m_per_s),
        };
        self.x = X::from([s.x1_m, s.v1_m_per_s, x3, v3, 0.0, 0.0, s.motor_force_n]);
        self.motor_force_n = s.motor_force_n;
        self.f_cmd_n = s.motor_force_n;
    }

    /// Integrate one fixed step `dt_s` with command `u_v` held (zero-order hold), one RK4 step.
    ///
    /// F_m = clamp(k_m u, ±motor_force_limit_n) (then the current-loop lag and the power bound
    /// of [`SeaEffects`] if on); the F_m applied at the step's end state is recorded in
    /// [`SeaPlantState::motor_force_n`].
    /// `imposed` = (x3, x3') at the step start for the `Imposed` load, ignored otherwise.
    /// On any error the state is unchanged.
    pub fn step(&mut self, u_v: f64, imposed: Option<(f64, f64)>, dt_s: f64) -> Result<(), SeaError> {
        if !u_v.is_finite() {
            return Err(SeaError::NonFiniteCommand { u_v });
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(SeaError::InvalidTimeStep { dt_s });
        }
        let f_a_now = self.c_tot * (self.x[0] - self.x[2]);
        let max_dt_s = self.params.max_friction_step_at_force_s(f_a_now);
        if dt_s > max_dt_s {
            return Err(SeaError::FrictionTooStiffForStep { dt_s, max_dt_s });
        }
        let max_dt_s = self.params.max_current_loop_step_s();
        if dt_s > max_dt_s {
            return Err(SeaError::CurrentLoopTooFastForStep { dt_s, max_dt_s });
        }
        let mut x0 = self.x;
        if let SeaLoad::Imposed = self.params.load {
            let (x3, v3) = imposed.ok_or(SeaError::MissingImposedMotion)?;
            if !(x3.is_finite() && v3.is_finite()) {
                return Err(SeaError::NonFiniteImposedMotion { x3_m: x3, v3_m_per_s: v3 });
            }
            // A jump of x3 between steps is work done by the outside on the spring at once.
            let c = self.c_tot;
            let (before, after) = (x0[0] - x0[2], x0[0] - x3);
            x0[4] += 0.5 * c * (after * after - before * before);
            x0[2] = x3;
            x0[3] = v3;
        }
        let lim = self.params.motor_force_limit_n;
        let f_cmd = (self.params.motor_gain_n_per_v * u_v).max(-lim).min(lim);
        if self.params.effects.current_loop_time_constant_s <= 0.0 {
            x0[6] = f_cmd;
        }
        let (p, c_tot) = (&self.params, self.c_tot);
        let x1 = rk4_step(|_, x| rhs(p, c_tot, f_cmd, x), self.t_s, &x0, dt_s);
        if !x1.iter().all(|v| v.is_finite()) {
            return Err(SeaError::Diverged { t_s: self.t_s, dt_s });
        }
        self.x = x1;
        self.motor_force_n = applied_motor_force(&self.params, &x1);
        self.f_cmd_n = f_cmd;
        self.t_s += dt_s;
        Ok(())
    }

    /// Stored energy, J: ½ M x1'² + ½ c_tot (x1 − x3)², plus ½ M_l x3'² + ½ c_l x3² for a
    /// `SecondOrder` load.
    pub fn energy_j(&self) -> f64 {
        let (x1, v1, x3, v3) = (self.x[0], self.x[1], self.x[2], self.x[3]);
        let dx = x1 - x3;
        let mut e = 0.5 * self.params.mass_kg * v1 * v1 + 0.5 * self.c_tot * dx * dx;
        if let SeaLoad::SecondOrder { mass_kg, stiffness_n_per_m, .. } = self.params.load {
            e += 0.5 * mass_kg * v3 * v3 + 0.5 * stiffness_n_per_m * x3 * x3;
        }
        e
    }

    /// ∫ (F_m x1' − F_a x3'_imposed) dt since `new`/`set_state`, J: work done on the plant
    /// by the motor and (for `Imposed`) by whatever moves the output, including the spring
    /// energy change of an x3 jump between steps. Integrated by the same RK4 steps as the state.
    pub fn input_work_j(&self) -> f64 {
        self.x[4]
    }

    /// ∫ (d x1'² + F_c(x1') x1' + d_l x3'²) dt since `new`/`set_state`, J.
    pub fn dissipated_energy_j(&self) -> f64 {
        self.x[5]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table1_angular_stiffness_matches_two_springs_at_disk_radius() {
        for s in SpringSet::ALL {
            let k = s.stiffness_n_per_m() * DISK_RADIUS_M * DISK_RADIUS_M;
            let rel = k / s.angular_stiffness_n_m_per_rad() - 1.0;
            assert!(rel.abs() < 0.005, "{s:?}: c_s r² = {k} vs Table 1 {}", s.angular_stiffness_n_m_per_rad());
        }
    }

    #[test]
    fn default_eigenfrequencies_within_5_percent_of_table2_model() {
        for s in SpringSet::ALL {
            let w = SeaParams::with_spring(s).eigenfrequency_rad_per_s();
            let rel = w / s.table2_model_eigenfrequency_rad_per_s() - 1.0;
            assert!(rel.abs() < 0.05, "{s:?}: ω_e = {w} rad/s");
        }
    }

    #[test]
    fn validate_rejects_bad_numbers_with_the_value() {
        let p = SeaParams { mass_kg: -1.0, ..SeaParams::default() };
        assert_eq!(p.validate(), Err(SeaParamsError::NotPositive { name: "mass_kg", value: -1.0 }));
        let p = SeaParams { damping_n_s_per_m: -3.0, ..SeaParams::default() };
        assert_eq!(p.validate(), Err(SeaParamsError::Negative { name: "damping_n_s_per_m", value: -3.0 }));
        let p = SeaParams { cable_stiffness_n_per_m: f64::INFINITY, ..SeaParams::default() };
        assert!(matches!(p.validate(), Err(SeaParamsError::NonFinite { .. })));
        let p = SeaParams { spring_stiffness_n_per_m: SpringStiffness::NPerM(0.0), ..SeaParams::default() };
        assert!(matches!(p.validate(), Err(SeaParamsError::NotPositive { name: "spring_stiffness_n_per_m", .. })));
        assert_eq!(SeaParams::default().validate(), Ok(()));
    }

    #[test]
    fn non_finite_command_is_rejected_and_state_untouched() {
        let mut plant = SeaPlant::new(SeaParams::default()).unwrap_or_else(|e| panic!("{e}"));
        plant.step(1.0, None, 1e-3).unwrap_or_else(|e| panic!("{e}"));
        let before = plant.state();
        for u in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(plant.step(u, None, 1e-3), Err(SeaError::NonFiniteCommand { .. })));
            assert_eq!(plant.state(), before);
        }
    }

    #[test]
    fn imposed_load_requires_motion() {
        let p = SeaParams { load: SeaLoad::Imposed, ..SeaParams::default() };
        let mut plant = SeaPlant::new(p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(plant.step(0.0, None, 1e-3), Err(SeaError::MissingImposedMotion));
        plant.step(0.0, Some((0.01, 0.1)), 1e-3).unwrap_or_else(|e| panic!("{e}"));
        let s = plant.state();
        assert!((s.x3_m - 0.0101).abs() < 1e-15 && s.v3_m_per_s == 0.1, "{s:?}");
    }

    #[test]
    fn config_picks_spring_by_name_or_number() {
        let p: SeaParams = serde_json::from_str(r#"{"spring_stiffness_n_per_m": "low"}"#).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.c_s(), 178.2e3);
        let p: SeaParams = serde_json::from_str(r#"{"spring_stiffness_n_per_m": 50000.0, "load": {"kind": "second_order", "mass_kg": 2.0, "damping_n_s_per_m": 1.0, "stiffness_n_per_m": 0.0}}"#)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.c_s(), 50e3);
        assert!(serde_json::from_str::<SeaParams>(r#"{"mass": 3.0}"#).is_err(), "unknown field accepted");
    }
}
