//! Parameters of the seed 002 quadruped plant and their validation.
//!
//! Numbers the paper states are marked "paper"; numbers from the servos' public datasheet
//! (ROBOTIS XL330-M077-T hip, XL330-M288-T knee, at 5 V) "datasheet"; everything else is
//! chosen here and says why. The paper's stiffness figures (Figs. 7–8) are plots that the text
//! extraction does not carry, so the spring values are chosen to respect what the text says
//! about them (see [`LegVariant`]).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a parameter set was refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum QuadrupedParamsError {
    /// A value is NaN, infinite or outside its accepted range.
    #[error("{name} = {value} is outside [{min}, {max}]")]
    OutOfRange { name: &'static str, value: f64, min: f64, max: f64 },
}

fn check(name: &'static str, value: f64, min: f64, max: f64) -> Result<(), QuadrupedParamsError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(QuadrupedParamsError::OutOfRange { name, value, min, max })
    }
}

/// The rigid body (trunk with everything rigidly attached; the legs' mass is lumped in).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BodyParams {
    /// m, kg. Paper: 0.396 (the COT mass).
    #[schemars(range(min = 1e-6, max = 100.0))]
    pub mass_kg: f64,
    /// Distance between front and rear hip axes, m: one body length. Paper: 0.52 m/s =
    /// 4.4 body lengths/s gives 0.118 m.
    #[schemars(range(min = 1e-6, max = 10.0))]
    pub hip_spacing_m: f64,
    /// Footprint length, m ("similar to an adult hand"; chosen 0.18). Sets the pitch inertia.
    #[schemars(range(min = 1e-6, max = 10.0))]
    pub footprint_length_m: f64,
    /// Footprint width, m (chosen 0.09). Not used by the planar model (no roll); kept so the
    /// footprint is stated in one place.
    #[schemars(range(min = 1e-6, max = 10.0))]
    pub footprint_width_m: f64,
    /// Trunk height, m (two fiberglass sheets around the servos; chosen 0.03).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub height_m: f64,
}

impl Default for BodyParams {
    fn default() -> Self {
        Self { mass_kg: 0.396, hip_spacing_m: 0.118, footprint_length_m: 0.18, footprint_width_m: 0.09, height_m: 0.03 }
    }
}

impl BodyParams {
    /// Pitch inertia of a uniform box over the footprint length and height, kg m².
    pub fn pitch_inertia_kg_m2(&self) -> f64 {
        self.mass_kg * (self.footprint_length_m.powi(2) + self.height_m.powi(2)) / 12.0
    }
}

/// A position servo as §IV models it: inertia (armature) – spring (position gain) – damper
/// (D gain and motor back-EMF), with a torque limit and static friction. Output-side units.
///
/// Torque: τ = τ_stall · clamp((k_p e − k_d ω)/τ_stall, −1, 1) − (τ_stall/ω₀) ω, e = θ_cmd − θ:
/// the saturated term is the PWM duty (voltage) limit, the last term the back-EMF of a DC
/// motor, so the torque–speed line runs from τ_stall at rest to 0 at the no-load speed ω₀.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// N, gearbox ratio (datasheet: 77.4 hip, 288.4 knee).
    #[schemars(range(min = 1.0, max = 1e4), extend("x-constraints" = "the armature J N² counts in the hip and knee inertia checks"))]
    pub gear_ratio: f64,
    /// τ_stall at the output, N m (datasheet at 5 V: 0.228 hip, 0.52 knee).
    #[schemars(range(min = 1e-9, max = 100.0))]
    pub stall_torque_nm: f64,
    /// ω₀ at the output, rad/s (datasheet at 5 V: 383 rpm hip, 103 rpm knee; large values remove
    /// the back-EMF damping, e.g. for a conservative test).
    #[schemars(range(min = 1e-9, max = 1e9))]
    pub no_load_speed_rad_per_s: f64,
    /// Motor rotor inertia, kg m² (chosen 1e-9 for the XL330's 8 mm-class motor; armature
    /// J N² at the output: 6.0e-6 hip, 8.3e-5 knee).
    #[schemars(range(min = 0.0, max = 1.0), extend("x-constraints" = "the armature J N² counts in the hip and knee inertia checks"))]
    pub rotor_inertia_kg_m2: f64,
    /// k_p, the servo's position "spring", N m/rad (chosen so a 0.1 rad error saturates).
    #[schemars(range(min = 0.0, max = 1e4))]
    pub position_gain_nm_per_rad: f64,
    /// k_d, the PID's D term, N m s/rad.
    #[schemars(range(min = 0.0, max = 100.0))]
    pub damping_gain_nm_s_per_rad: f64,
    /// Static (Coulomb) friction at the output, N m (chosen ≈ 3 % of stall).
    #[schemars(range(min = 0.0, max = 100.0))]
    pub static_friction_nm: f64,
}

impl ServoParams {
    /// XL330-M077-T, the hip servo (low gear ratio, fast).
    pub fn hip_xl330_m077() -> Self {
        Self {
            gear_ratio: 77.4,
            stall_torque_nm: 0.228,
            no_load_speed_rad_per_s: 383.0 * std::f64::consts::TAU / 60.0,
            rotor_inertia_kg_m2: 1.0e-9,
            position_gain_nm_per_rad: 2.5,
            damping_gain_nm_s_per_rad: 0.004,
            static_friction_nm: 0.006,
        }
    }

    /// XL330-M288-T, the knee servo (high gear ratio: it carries most of the weight).
    pub fn knee_xl330_m288() -> Self {
        Self {
            gear_ratio: 288.4,
            stall_torque_nm: 0.52,
            no_load_speed_rad_per_s: 103.0 * std::f64::consts::TAU / 60.0,
            rotor_inertia_kg_m2: 1.0e-9,
            position_gain_nm_per_rad: 5.0,
            damping_gain_nm_s_per_rad: 0.0,
            static_friction_nm: 0.015,
        }
    }

    /// Reflected rotor inertia at the output, J N², kg m².
    pub fn armature_kg_m2(&self) -> f64 {
        self.rotor_inertia_kg_m2 * self.gear_ratio * self.gear_ratio
    }

    /// Back-EMF damping τ_stall/ω₀, N m s/rad.
    pub fn back_emf_damping_nm_s_per_rad(&self) -> f64 {
        self.stall_torque_nm / self.no_load_speed_rad_per_s
    }

    /// Output torque for an angle error and output speed, N m (see the type's doc).
    pub fn torque_nm(&self, error_rad: f64, speed_rad_per_s: f64) -> f64 {
        let demand = self.position_gain_nm_per_rad * error_rad - self.damping_gain_nm_s_per_rad * speed_rad_per_s;
        let duty = (demand / self.stall_torque_nm).clamp(-1.0, 1.0);
        self.stall_torque_nm * duty - self.back_emf_damping_nm_s_per_rad() * speed_rad_per_s
    }

    fn validate(&self, names: &[&'static str; 7]) -> Result<(), QuadrupedParamsError> {
        check(names[0], self.gear_ratio, 1.0, 1e4)?;
        check(names[1], self.stall_torque_nm, 1e-9, 100.0)?;
        check(names[2], self.no_load_speed_rad_per_s, 1e-9, 1e9)?;
        check(names[3], self.rotor_inertia_kg_m2, 0.0, 1.0)?;
        check(names[4], self.position_gain_nm_per_rad, 0.0, 1e4)?;
        check(names[5], self.damping_gain_nm_s_per_rad, 0.0, 100.0)?;
        check(names[6], self.static_friction_nm, 0.0, 100.0)
    }
}

const HIP_SERVO_NAMES: [&str; 7] = [
    "hip_servo.gear_ratio",
    "hip_servo.stall_torque_nm",
    "hip_servo.no_load_speed_rad_per_s",
    "hip_servo.rotor_inertia_kg_m2",
    "hip_servo.position_gain_nm_per_rad",
    "hip_servo.damping_gain_nm_s_per_rad",
    "hip_servo.static_friction_nm",
];
const KNEE_SERVO_NAMES: [&str; 7] = [
    "knee_servo.gear_ratio",
    "knee_servo.stall_torque_nm",
    "knee_servo.no_load_speed_rad_per_s",
    "knee_servo.rotor_inertia_kg_m2",
    "knee_servo.position_gain_nm_per_rad",
    "knee_servo.damping_gain_nm_s_per_rad",
    "knee_servo.static_friction_nm",
];

/// Leg geometry and the knee cable (§II-A, §II-B).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LegGeometry {
    /// Hip-to-foot length with the crank at its extended limit, m (chosen 0.09: "finger-length").
    #[schemars(range(min = 1e-6, max = 1.0), extend("x-constraints" = ">= stroke_m"))]
    pub extended_length_m: f64,
    /// Crank travel of the four-bar, rad. Paper: 1.16.
    #[schemars(range(min = 1e-6, max = std::f64::consts::PI))]
    pub crank_travel_rad: f64,
    /// Leg-length change over that travel, m. Paper: 0.06. The four-bar's foot path is "an
    /// approximated straight line", modelled as a prismatic leg with L linear in the crank angle.
    #[schemars(range(min = 1e-6), extend("x-constraints" = "<= extended_length_m"))]
    pub stroke_m: f64,
    /// Knee input angle per knee-servo angle (output pulley ratio of the cable drive). Chosen
    /// 0.75 so Table I's largest knee command span (1.5 rad, pronking) fits the 1.16 rad crank
    /// travel; the paper gives no pulley radii.
    #[schemars(range(min = 1e-6, max = 10.0), extend("x-constraints" = "input + knee armature / cable_ratio² in [1e-9, 1] kg m²"))]
    pub cable_ratio: f64,
    /// Friction of the cable passing the hip pins, at the knee input, N m (chosen; the paper
    /// names this "friction loss" of the cable drive).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub cable_friction_nm: f64,
    /// Knee servo angle at which the crank is at its extended limit, rad (chosen −0.5, Table I's
    /// pronking stance knee offset: the most extended command).
    #[schemars(range(min = -std::f64::consts::PI, max = std::f64::consts::PI))]
    pub knee_extended_servo_rad: f64,
    /// Leg link inertia about the hip, kg m² (15 g leg, paper; its centre ≈ 5 cm from the hip).
    #[schemars(range(min = 0.0, max = 1.0), extend("x-constraints" = "leg + hip armature inertia in [1e-9, 1] kg m²"))]
    pub leg_inertia_kg_m2: f64,
    /// Crank + coupler + foot inertia about the knee, kg m² (chosen from a 5 g foot at r = L'/θ').
    #[schemars(range(min = 1e-9, max = 1.0))]
    pub crank_inertia_kg_m2: f64,
    /// Knee input link + output pulley inertia, kg m² (chosen).
    #[schemars(range(min = 0.0, max = 1.0), extend("x-constraints" = "input + knee armature / cable_ratio² in [1e-9, 1] kg m²"))]
    pub input_inertia_kg_m2: f64,
    /// Stiffness of the joint limits (crank travel ends, one-sided spring ends), N m/rad.
    #[schemars(range(min = 0.0, max = 1e5))]
    pub limit_stiffness_nm_per_rad: f64,
    /// Damping of the joint limits, N m s/rad.
    #[schemars(range(min = 0.0, max = 100.0))]
    pub limit_damping_nm_s_per_rad: f64,
}

impl Default for LegGeometry {
    fn default() -> Self {
        Self {
            extended_length_m: 0.09,
            crank_travel_rad: 1.16,
            stroke_m: 0.06,
            cable_ratio: 0.75,
            cable_friction_nm: 0.003,
            knee_extended_servo_rad: -0.5,
            leg_inertia_kg_m2: 4.0e-5,
            crank_inertia_kg_m2: 2.0e-5,
            input_inertia_kg_m2: 5.0e-6,
            limit_stiffness_nm_per_rad: 20.0,
            limit_damping_nm_s_per_rad: 0.005,
        }
    }
}

impl LegGeometry {
    /// dL/dθ_crank magnitude, m/rad (0.06/1.16 = 0.0517).
    pub fn length_per_crank_rad_m(&self) -> f64 {
        self.stroke_m / self.crank_travel_rad
    }

    /// Knee input (= crank at zero series deflection) angle at the extended limit, rad.
    pub fn extended_input_rad(&self) -> f64 {
        self.cable_ratio * self.knee_extended_servo_rad
    }

    /// Leg length for a crank angle (knee frame: input angle units), m; clamped to the travel.
    pub fn leg_length_m(&self, crank_rad: f64) -> f64 {
        let q0 = self.extended_input_rad();
        let q = crank_rad.clamp(q0, q0 + self.crank_travel_rad);
        self.extended_length_m - self.length_per_crank_rad_m() * (q - q0)
    }
}

/// The knee springs of one leg variant (§II-A2, §V-A; Figs. 7–8).
///
/// Series spring: between the knee input link and the crank, torque k_s δ_s (+ c_s δ̇_s) for
/// δ_s = θ_crank − θ_input ≥ 0 (the foot load retracts the crank); for δ_s < 0 the joint limit.
/// Parallel spring: between the input link and the ground link (body), torque
/// k_lo δ_p + (k_hi − k_lo) δ₀ tanh(δ_p/δ₀) (+ c_p δ̇_p) for δ_p = θ_input − θ_extended ≥ 0, "initially
/// stiffer at smaller deflections" (k_hi below ≈ δ₀, k_lo beyond); for δ_p < 0 the joint limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LegSprings {
    /// k_s, N m/rad ("nearly linear", Fig. 7).
    #[schemars(range(min = 0.0, max = 1e3))]
    pub series_stiffness_nm_per_rad: f64,
    /// c_s, N m s/rad: unknown in the paper (fitted by DE, §V-D).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub series_damping_nm_s_per_rad: f64,
    /// k_hi, parallel stiffness at small deflection, N m/rad (Fig. 8).
    #[schemars(range(min = 0.0, max = 1e3))]
    pub parallel_initial_stiffness_nm_per_rad: f64,
    /// k_lo, parallel stiffness at large deflection, N m/rad.
    #[schemars(range(min = 0.0, max = 1e3))]
    pub parallel_final_stiffness_nm_per_rad: f64,
    /// δ₀, deflection where the parallel spring softens, rad.
    #[schemars(range(min = 1e-6, max = std::f64::consts::PI))]
    pub parallel_transition_rad: f64,
    /// c_p, N m s/rad: unknown in the paper.
    #[schemars(range(min = 0.0, max = 10.0))]
    pub parallel_damping_nm_s_per_rad: f64,
}

impl LegSprings {
    /// Series spring torque for a deflection and its rate (≥ 0 side only), N m.
    pub fn series_torque_nm(&self, deflection_rad: f64, rate_rad_per_s: f64) -> f64 {
        self.series_stiffness_nm_per_rad * deflection_rad + self.series_damping_nm_s_per_rad * rate_rad_per_s
    }

    /// Parallel spring elastic torque (≥ 0 side only), N m.
    pub fn parallel_elastic_torque_nm(&self, deflection_rad: f64) -> f64 {
        let (hi, lo, d0) =
            (self.parallel_initial_stiffness_nm_per_rad, self.parallel_final_stiffness_nm_per_rad, self.parallel_transition_rad);
        lo * deflection_rad + (hi - lo) * d0 * (deflection_rad / d0).tanh()
    }

    /// Parallel spring elastic energy (≥ 0 side only), J.
    pub fn parallel_energy_j(&self, deflection_rad: f64) -> f64 {
        let (hi, lo, d0) =
            (self.parallel_initial_stiffness_nm_per_rad, self.parallel_final_stiffness_nm_per_rad, self.parallel_transition_rad);
        0.5 * lo * deflection_rad * deflection_rad + (hi - lo) * d0 * d0 * (deflection_rad / d0).cosh().ln()
    }

    fn validate(&self) -> Result<(), QuadrupedParamsError> {
        check("springs.series_stiffness_nm_per_rad", self.series_stiffness_nm_per_rad, 0.0, 1e3)?;
        check("springs.series_damping_nm_s_per_rad", self.series_damping_nm_s_per_rad, 0.0, 10.0)?;
        check("springs.parallel_initial_stiffness_nm_per_rad", self.parallel_initial_stiffness_nm_per_rad, 0.0, 1e3)?;
        check("springs.parallel_final_stiffness_nm_per_rad", self.parallel_final_stiffness_nm_per_rad, 0.0, 1e3)?;
        check("springs.parallel_transition_rad", self.parallel_transition_rad, 1e-6, std::f64::consts::PI)?;
        check("springs.parallel_damping_nm_s_per_rad", self.parallel_damping_nm_s_per_rad, 0.0, 10.0)
    }
}

/// The paper's three leg variants (§V-A, Fig. 5).
///
/// Chosen values (N m/rad) and the text they follow:
/// - S1 baseline: k_s = 0.60; parallel k_hi = 0.30 → k_lo = 0.12 beyond δ₀ = 0.15 rad.
/// - S2 "width of both the series and parallel springs reduced by half": a plate's bending
///   stiffness is linear in its width, so every stiffness halves: k_s = 0.30, k_hi = 0.15, k_lo = 0.06.
/// - S3 "parallel spring completely removed", series spring of full laminate thickness: the
///   text says S3's profile is "relatively similar to the other two" because the thin laminate
///   links themselves are compliant, so k_s = 0.90 (1.5 × S1, not the ~10 × a cube-law of the
///   thickness would give) and the residual parallel stiffness of the flexure joints k = 0.03.
///
/// Damping: 0.002 N m s/rad on both springs (laminate: lightly damped; the DE experiment treats it
/// as the unknown).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LegVariant {
    /// Baseline springs.
    S1,
    /// Half-width series and parallel springs.
    S2,
    /// Full-thickness series spring, no parallel spring.
    S3,
}

impl LegVariant {
    /// All three.
    pub const ALL: [LegVariant; 3] = [LegVariant::S1, LegVariant::S2, LegVariant::S3];

    /// The springs of this variant (see the type's doc for the sources).
    pub fn springs(self) -> LegSprings {
        let damping = 0.002;
        match self {
            LegVariant::S1 => LegSprings {
                series_stiffness_nm_per_rad: 0.60,
                series_damping_nm_s_per_rad: damping,
                parallel_initial_stiffness_nm_per_rad: 0.30,
                parallel_final_stiffness_nm_per_rad: 0.12,
                parallel_transition_rad: 0.15,
                parallel_damping_nm_s_per_rad: damping,
            },
            LegVariant::S2 => LegSprings {
                series_stiffness_nm_per_rad: 0.30,
                series_damping_nm_s_per_rad: damping,
                parallel_initial_stiffness_nm_per_rad: 0.15,
                parallel_final_stiffness_nm_per_rad: 0.06,
                parallel_transition_rad: 0.15,
                parallel_damping_nm_s_per_rad: damping,
            },
            LegVariant::S3 => LegSprings {
                series_stiffness_nm_per_rad: 0.90,
                series_damping_nm_s_per_rad: damping,
                parallel_initial_stiffness_nm_per_rad: 0.03,
                parallel_final_stiffness_nm_per_rad: 0.03,
                parallel_transition_rad: 0.15,
                parallel_damping_nm_s_per_rad: damping,
            },
        }
    }

    /// "S1", "S2", "S3".
    pub fn label(self) -> &'static str {
        match self {
            LegVariant::S1 => "S1",
            LegVariant::S2 => "S2",
            LegVariant::S3 => "S3",
        }
    }
}

/// Foot–ground contact: penalty normal force, stick–slip tangential force bounded by Coulomb.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// μ, Coulomb friction coefficient. Paper §V-D: 0.39 (dragging the robot with a force gauge).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub friction_coefficient: f64,
    /// Normal penalty stiffness, N/m (chosen: 0.2 mm sink under the robot's weight on one foot).
    #[schemars(range(min = 1e-6, max = 1e7))]
    pub normal_stiffness_n_per_m: f64,
    /// Normal penalty damping, N s/m (chosen: near-critical for the foot).
    #[schemars(range(min = 0.0, max = 1e4))]
    pub normal_damping_n_s_per_m: f64,
    /// Tangential stick stiffness, N/m (spring to the touchdown anchor while sticking).
    #[schemars(range(min = 1e-6, max = 1e7))]
    pub tangential_stiffness_n_per_m: f64,
    /// Tangential stick damping, N s/m.
    #[schemars(range(min = 0.0, max = 1e4))]
    pub tangential_damping_n_s_per_m: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            friction_coefficient: 0.39,
            normal_stiffness_n_per_m: 5000.0,
            normal_damping_n_s_per_m: 10.0,
            tangential_stiffness_n_per_m: 5000.0,
            tangential_damping_n_s_per_m: 10.0,
        }
    }
}

/// Everything the quadruped plant needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct QuadrupedParams {
    /// Trunk.
    pub body: BodyParams,
    /// Leg geometry and knee cable (all four legs alike).
    pub leg: LegGeometry,
    /// Knee springs (all four legs carry the same variant, as in the paper).
    pub springs: LegSprings,
    /// Hip servos.
    pub hip_servo: ServoParams,
    /// Knee servos.
    pub knee_servo: ServoParams,
    /// Ground contact.
    pub contact: ContactParams,
    /// g, m/s². Paper: 9.81.
    #[schemars(range(min = 0.0, max = 100.0))]
    pub gravity_m_per_s2: f64,
    /// Semi-implicit Euler step, s (MuJoCo's default integrator; chosen 1e-4 for the stiff
    /// joint limits and contacts, ωdt ≤ 0.1).
    #[schemars(range(min = 1e-9, max = 1e-3))]
    pub time_step_s: f64,
}

impl Default for QuadrupedParams {
    fn default() -> Self {
        Self::with_variant(LegVariant::S1)
    }
}

impl QuadrupedParams {
    /// Defaults with the springs of `variant`.
    pub fn with_variant(variant: LegVariant) -> Self {
        Self {
            body: BodyParams::default(),
            leg: LegGeometry::default(),
            springs: variant.springs(),
            hip_servo: ServoParams::hip_xl330_m077(),
            knee_servo: ServoParams::knee_xl330_m288(),
            contact: ContactParams::default(),
            gravity_m_per_s2: 9.81,
            time_step_s: 1e-4,
        }
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), QuadrupedParamsError> {
        let b = &self.body;
        check("body.mass_kg", b.mass_kg, 1e-6, 100.0)?;
        check("body.hip_spacing_m", b.hip_spacing_m, 1e-6, 10.0)?;
        check("body.footprint_length_m", b.footprint_length_m, 1e-6, 10.0)?;
        check("body.footprint_width_m", b.footprint_width_m, 1e-6, 10.0)?;
        check("body.height_m", b.height_m, 0.0, 10.0)?;
        let l = &self.leg;
        check("leg.extended_length_m", l.extended_length_m, 1e-6, 1.0)?;
        check("leg.crank_travel_rad", l.crank_travel_rad, 1e-6, std::f64::consts::PI)?;
        check("leg.stroke_m", l.stroke_m, 1e-6, l.extended_length_m)?;
        check("leg.cable_ratio", l.cable_ratio, 1e-6, 10.0)?;
        check("leg.cable_friction_nm", l.cable_friction_nm, 0.0, 10.0)?;
        check("leg.knee_extended_servo_rad", l.knee_extended_servo_rad, -std::f64::consts::PI, std::f64::consts::PI)?;
        check("leg.leg_inertia_kg_m2", l.leg_inertia_kg_m2, 0.0, 1.0)?;
        check("leg.crank_inertia_kg_m2", l.crank_inertia_kg_m2, 1e-9, 1.0)?;
        check("leg.input_inertia_kg_m2", l.input_inertia_kg_m2, 0.0, 1.0)?;
        check("leg.limit_stiffness_nm_per_rad", l.limit_stiffness_nm_per_rad, 0.0, 1e5)?;
        check("leg.limit_damping_nm_s_per_rad", l.limit_damping_nm_s_per_rad, 0.0, 100.0)?;
        self.springs.validate()?;
        self.hip_servo.validate(&HIP_SERVO_NAMES)?;
        self.knee_servo.validate(&KNEE_SERVO_NAMES)?;
        // The hip DOF needs some inertia.
        check("hip inertia (leg + armature)", l.leg_inertia_kg_m2 + self.hip_servo.armature_kg_m2(), 1e-9, 1.0)?;
        check(
            "knee input inertia (input + armature / ratio²)",
            l.input_inertia_kg_m2 + self.knee_servo.armature_kg_m2() / (l.cable_ratio * l.cable_ratio),
            1e-9,
            1.0,
        )?;
        let c = &self.contact;
        check("contact.friction_coefficient", c.friction_coefficient, 0.0, 10.0)?;
        check("contact.normal_stiffness_n_per_m", c.normal_stiffness_n_per_m, 1e-6, 1e7)?;
        check("contact.normal_damping_n_s_per_m", c.normal_damping_n_s_per_m, 0.0, 1e4)?;
        check("contact.tangential_stiffness_n_per_m", c.tangential_stiffness_n_per_m, 1e-6, 1e7)?;
        check("contact.tangential_damping_n_s_per_m", c.tangential_damping_n_s_per_m, 0.0, 1e4)?;
        check("gravity_m_per_s2", self.gravity_m_per_s2, 0.0, 100.0)?;
        check("time_step_s", self.time_step_s, 1e-9, 1e-3)
    }
}
