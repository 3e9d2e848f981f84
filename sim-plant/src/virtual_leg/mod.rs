//! Virtual spring leg of seed 004 (Luo et al., variable stiffness control of SEA biped
//! locomotion): the knee mechanism of Fig. 1b/3b with its Appendix 1–2 kinematics, the
//! variable series elasticity unit (VSEU, Table 2, eq. 1) and a quasi-static body on two
//! such legs. Pure geometry and physics; the control laws (TBA, SFA) live in
//! `virtual_leg`.
//!
//! Points (Fig. 1b): F hip, G knee, I foot (FG = GI), AF the thigh extension above the hip
//! with the actuator base B offset BA from it (right angle at A), BD the hydraulic actuator
//! (length BC + x_d), DFE a rigid triangle turning about F, EH the VSEU, H on a lever fixed
//! to the shank (∠HGI constant). Angles, as in the Appendix:
//!
//! ```text
//! ∠BFA = asin(BA/BF)                           ∠DFB = acos((DF² + BF² − BD²)/(2 DF BF))
//! ∠EFG = π − ∠BFA − ∠DFB − ∠EFD                EG² = EF² + FG² − 2 EF FG cos ∠EFG
//! ∠EGF = acos((EG² + FG² − EF²)/(2 EG FG))     ∠EGH = π − α − ∠EGF − ∠HGI
//! x_l = EH = sqrt(EG² + HG² − 2 EG HG cos ∠EGH)   (Appendix 1; inverted in Appendix 2)
//! β = ∠EHG = acos((EH² + HG² − EG²)/(2 EH HG))
//! T_sea = F_sea(x_l) · HG · sin β              (eq. 3)
//! ε = α/2,  l = FI = 2 GI cos ε,  T_des = F_virtual · GI · sin ε   (eq. 3)
//! K_virtual = F_virtual / (l_0 − l)            (eq. 2)
//! ```
//!
//! α is the knee *flexion* angle (0 = straight leg), so the interior angle FGI is π − α and
//! the isosceles triangle FGI has base angle ε = α/2 at I. The paper writes `l = GI sin ε`
//! in §3.2 and `l = 2 GI sin ε` in Appendix 2; with α = flexion neither is a leg length
//! (l → 0 for a straight leg), so here l = 2 GI cos ε, the length that makes eq. (3)'s
//! torque the virtual work of F_virtual (checked in `tests/virtual_leg.rs`).
//! x_l is the VSEU length EH as in eq. (1) (Appendix 2 writes EH = x_l0 + x_l with x_l a
//! deflection; same thing, different origin).
//!
//! Link lengths: the paper gives only the VSEU (Table 2: 345 mm free, 310–380 mm, springs
//! 35–100 N/mm) and the joint ranges (Table 1). The rest are chosen here ([`KneeGeometry`]
//! defaults) so that a 70 kg body on two legs stands with the VSEU inside 310–380 mm and the
//! actuator inside its stroke for K_virtual = 5–20 kN/m with the knee between 10° and 60°.
//! Units: SI (m, rad, N, N m, kg).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::integrate::rk4_step;

/// Standard gravity, m/s².
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Why a geometry or plant computation failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum VirtualLegError {
    /// A triangle of the mechanism cannot close (acos/asin argument outside [−1, 1]).
    #[error("mechanism cannot close at {what}: cos/sin argument {arg}")]
    CannotClose { what: &'static str, arg: f64 },
    /// An input is NaN/inf or outside its range.
    #[error("{name} = {value} is out of range")]
    OutOfRange { name: &'static str, value: f64 },
    /// A parameter is invalid.
    #[error("parameter {name} = {value} is invalid (must be finite and > 0)")]
    InvalidParam { name: &'static str, value: f64 },
}

fn acos_checked(what: &'static str, arg: f64) -> Result<f64, VirtualLegError> {
    if arg.is_finite() && (-1.0..=1.0).contains(&arg) {
        Ok(arg.acos())
    } else {
        Err(VirtualLegError::CannotClose { what, arg })
    }
}

/// Link lengths and fixed angles of the knee mechanism (Fig. 1b / 3b, Appendix 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct KneeGeometry {
    /// FG, thigh, m (= GI). 0.40 m (chosen).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub thigh_m: f64,
    /// GI, shank, m. 0.40 m (chosen; the Appendix needs FG = GI).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub shank_m: f64,
    /// AF, thigh extension above the hip, m. 0.15 m (chosen).
    pub af_m: f64,
    /// BA, actuator base offset from the thigh axis, m. 0.05 m (chosen).
    pub ba_m: f64,
    /// BC, actuator length at x_d = 0, m. 0.09 m (chosen).
    pub actuator_base_m: f64,
    /// x_d stroke, m: 0 … 0.06 m (chosen).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = ">= actuator_start_m (virtual_leg_plant)"))]
    pub actuator_stroke_m: f64,
    /// DF, triangle arm to the actuator, m. 0.08 m (chosen).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub df_m: f64,
    /// EF, triangle arm to the VSEU, m. 0.12 m (chosen).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub ef_m: f64,
    /// ∠EFD, rad. 60° (chosen).
    pub angle_efd_rad: f64,
    /// HG, shank lever to the VSEU, m. 0.08 m (chosen).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub hg_m: f64,
    /// ∠HGI, rad. 60° (chosen).
    pub angle_hgi_rad: f64,
    /// Knee angle at which the virtual leg has its rest length l_0 (§3.3: 10°), rad.
    pub equivalence_knee_angle_rad: f64,
}

impl Default for KneeGeometry {
    fn default() -> Self {
        KneeGeometry {
            thigh_m: 0.40,
            shank_m: 0.40,
            af_m: 0.15,
            ba_m: 0.05,
            actuator_base_m: 0.09,
            actuator_stroke_m: 0.06,
            df_m: 0.08,
            ef_m: 0.12,
            angle_efd_rad: 60f64.to_radians(),
            hg_m: 0.08,
            angle_hgi_rad: 60f64.to_radians(),
            equivalence_knee_angle_rad: 10f64.to_radians(),
        }
    }
}

/// The variable series elasticity unit (seed 004 §2.2, Table 2): two precompressed springs
/// of different stiffness; spring B (soft) takes compression (knee bending), spring A
/// (stiff) extension. `F_sea = k (x_l0 − x_l)`, eq. (1), with k = k_B for x_l ≤ x_l0 and
/// k_A above.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Vseu {
    /// x_l0, free length, m (Table 2: 345 mm).
    pub rest_length_m: f64,
    /// Shortest length, m (Table 2: 310 mm).
    pub min_length_m: f64,
    /// Longest length, m (Table 2: 380 mm).
    pub max_length_m: f64,
    /// k_B, spring B (compression), N/m (Table 2 range 35–100 N/mm: 35 N/mm).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub compression_stiffness_n_per_m: f64,
    /// k_A, spring A (extension), N/m (100 N/mm).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub extension_stiffness_n_per_m: f64,
}

impl Default for Vseu {
    fn default() -> Self {
        Vseu {
            rest_length_m: 0.345,
            min_length_m: 0.310,
            max_length_m: 0.380,
            compression_stiffness_n_per_m: 35e3,
            extension_stiffness_n_per_m: 100e3,
        }
    }
}

impl Vseu {
    /// F_sea(x_l), N, eq. (1): > 0 in compression (pushes the knee to extend).
    pub fn force_n(&self, length_m: f64) -> f64 {
        let d = self.rest_length_m - length_m;
        if d >= 0.0 {
            self.compression_stiffness_n_per_m * d
        } else {
            self.extension_stiffness_n_per_m * d
        }
    }

    /// Inverse of [`Self::force_n`]: the length carrying `force_n`.
    pub fn length_for_force_m(&self, force_n: f64) -> f64 {
        if force_n >= 0.0 {
            self.rest_length_m - force_n / self.compression_stiffness_n_per_m
        } else {
            self.rest_length_m - force_n / self.extension_stiffness_n_per_m
        }
    }

    /// Whether `length_m` is inside Table 2's 310–380 mm.
    pub fn in_range(&self, length_m: f64) -> bool {
        (self.min_length_m..=self.max_length_m).contains(&length_m)
    }
}

/// Thigh-side quantities that depend on x_d only (Appendix 2, first half).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThighSide {
    /// EG, m.
    pub eg_m: f64,
    /// ∠EGF, rad.
    pub angle_egf_rad: f64,
    /// ∠EFG, rad.
    pub angle_efg_rad: f64,
}

impl KneeGeometry {
    /// BF, m.
    pub fn bf_m(&self) -> f64 {
        self.af_m.hypot(self.ba_m)
    }

    /// EG and ∠EGF from the actuator displacement x_d (Appendix 2).
    pub fn thigh_side(&self, x_d_m: f64) -> Result<ThighSide, VirtualLegError> {
        if !x_d_m.is_finite() {
            return Err(VirtualLegError::OutOfRange { name: "x_d_m", value: x_d_m });
        }
        let bf = self.bf_m();
        let bfa = (self.ba_m / bf).asin();
        let bd = self.actuator_base_m + x_d_m;
        let dfb = acos_checked("triangle BDF", (self.df_m * self.df_m + bf * bf - bd * bd) / (2.0 * self.df_m * bf))?;
        let efg = std::f64::consts::PI - bfa - dfb - self.angle_efd_rad;
        let (ef, fg) = (self.ef_m, self.thigh_m);
        let eg = (ef * ef + fg * fg - 2.0 * ef * fg * efg.cos()).sqrt();
        let egf = acos_checked("triangle EFG", (eg * eg + fg * fg - ef * ef) / (2.0 * eg * fg))?;
        Ok(ThighSide { eg_m: eg, angle_egf_rad: egf, angle_efg_rad: efg })
    }

    /// x_l = EH from knee angle α and x_d (Appendix 1).
    pub fn vseu_length_m(&self, alpha_rad: f64, x_d_m: f64) -> Result<f64, VirtualLegError> {
        let t = self.thigh_side(x_d_m)?;
        let egh = std::f64::consts::PI - alpha_rad - t.angle_egf_rad - self.angle_hgi_rad;
        if !(0.0..=std::f64::consts::PI).contains(&egh) {
            return Err(VirtualLegError::CannotClose { what: "angle EGH outside [0, π]", arg: egh });
        }
        let (eg, hg) = (t.eg_m, self.hg_m);
        Ok((eg * eg + hg * hg - 2.0 * eg * hg * egh.cos()).sqrt())
    }

    /// β = ∠EHG from x_l and x_d (Appendix 1/2).
    pub fn beta_rad(&self, x_l_m: f64, x_d_m: f64) -> Result<f64, VirtualLegError> {
        let t = self.thigh_side(x_d_m)?;
        let hg = self.hg_m;
        acos_checked("triangle EGH (beta)", (x_l_m * x_l_m + hg * hg - t.eg_m * t.eg_m) / (2.0 * x_l_m * hg))
    }

    /// α_knee from x_l and x_d (Appendix 2).
    pub fn knee_angle_rad(&self, x_l_m: f64, x_d_m: f64) -> Result<f64, VirtualLegError> {
        let t = self.thigh_side(x_d_m)?;
        let hg = self.hg_m;
        let egh = acos_checked("triangle EGH (knee)", (t.eg_m * t.eg_m + hg * hg - x_l_m * x_l_m) / (2.0 * t.eg_m * hg))?;
        Ok(std::f64::consts::PI - t.angle_egf_rad - egh - self.angle_hgi_rad)
    }

    /// l = FI = 2 GI cos(α/2), m.
    pub fn leg_length_m(&self, alpha_rad: f64) -> f64 {
        2.0 * self.shank_m * (0.5 * alpha_rad).cos()
    }

    /// α for a leg length l (inverse of [`Self::leg_length_m`]).
    pub fn knee_angle_for_leg_length_rad(&self, l_m: f64) -> Result<f64, VirtualLegError> {
        Ok(2.0 * acos_checked("leg length", l_m / (2.0 * self.shank_m))?)
    }

    /// l_0, the virtual leg's rest length (at the equivalence knee angle), m.
    pub fn rest_leg_length_m(&self) -> f64 {
        self.leg_length_m(self.equivalence_knee_angle_rad)
    }

    /// T_sea(α, x_d) = F_sea · HG · sin β, N m (Appendix 1).
    pub fn sea_torque_n_m(&self, vseu: &Vseu, alpha_rad: f64, x_d_m: f64) -> Result<f64, VirtualLegError> {
        let xl = self.vseu_length_m(alpha_rad, x_d_m)?;
        let beta = self.beta_rad(xl, x_d_m)?;
        Ok(vseu.force_n(xl) * self.hg_m * beta.sin())
    }

    /// T_des(α, K) = K (l_0 − l(α)) GI sin(α/2), N m: the knee torque a virtual spring of
    /// stiffness K needs (eqs. 2–3).
    pub fn desired_torque_n_m(&self, alpha_rad: f64, k_virtual_n_per_m: f64) -> f64 {
        k_virtual_n_per_m * (self.rest_leg_length_m() - self.leg_length_m(alpha_rad)) * self.shank_m * (0.5 * alpha_rad).sin()
    }

    /// F_virtual from the knee torque balance T_sea = F · GI · sin(α/2), N.
    pub fn foot_force_n(&self, vseu: &Vseu, alpha_rad: f64, x_d_m: f64) -> Result<f64, VirtualLegError> {
        let s = (0.5 * alpha_rad).sin();
        if s <= 1e-6 {
            return Err(VirtualLegError::OutOfRange { name: "alpha_rad (straight leg carries no torque balance)", value: alpha_rad });
        }
        Ok(self.sea_torque_n_m(vseu, alpha_rad, x_d_m)? / (self.shank_m * s))
    }

    /// Knee angle of the unloaded leg (VSEU at its free length x_l0) at actuator x_d, rad.
    pub fn free_knee_angle_rad(&self, vseu: &Vseu, x_d_m: f64) -> Result<f64, VirtualLegError> {
        self.knee_angle_rad(vseu.rest_length_m, x_d_m)
    }

    /// Length of the unloaded (massless, in flight) leg at actuator x_d, m: the foot touches
    /// the ground when the hip is lower than this.
    pub fn free_leg_length_m(&self, vseu: &Vseu, x_d_m: f64) -> Result<f64, VirtualLegError> {
        Ok(self.leg_length_m(self.free_knee_angle_rad(vseu, x_d_m)?))
    }

    /// K_virtual(x_d, x_l), eq. (7), N/m.
    pub fn k_virtual_n_per_m(&self, vseu: &Vseu, x_d_m: f64, x_l_m: f64) -> Result<f64, VirtualLegError> {
        let alpha = self.knee_angle_rad(x_l_m, x_d_m)?;
        let beta = self.beta_rad(x_l_m, x_d_m)?;
        let eps = 0.5 * alpha;
        let dl = self.rest_leg_length_m() - self.leg_length_m(alpha);
        Ok(vseu.force_n(x_l_m) * self.hg_m * beta.sin() / (self.shank_m * eps.sin() * dl))
    }
}

/// Parameters of the standing body on two virtual legs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct VirtualLegParams {
    /// Knee mechanism.
    pub geometry: KneeGeometry,
    /// VSEU.
    pub vseu: Vseu,
    /// Body mass on the hip, kg (§3.1: ≈ 70 kg with the 60 kg payload).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub body_mass_kg: f64,
    /// Legs sharing the load (2: standing, §4.1).
    #[schemars(range(min = 1))]
    pub legs: u32,
    /// Viscous damping of the vertical hip motion while the feet are on the ground, N s/m
    /// (bearing/hydraulic losses in the legs; the paper gives none; 1500 N s/m lets the stance
    /// settle in ~1 s). Zero in flight.
    #[schemars(range(min = 0.0))]
    pub body_damping_n_s_per_m: f64,
    /// Time constant of the position-servoed hydraulic actuator, s (x_d' = (x_d* − x_d)/τ;
    /// 10 ms, a ~16 Hz servo).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub servo_time_constant_s: f64,
}

impl Default for VirtualLegParams {
    fn default() -> Self {
        VirtualLegParams {
            geometry: KneeGeometry::default(),
            vseu: Vseu::default(),
            body_mass_kg: 70.0,
            legs: 2,
            body_damping_n_s_per_m: 1500.0,
            servo_time_constant_s: 0.01,
        }
    }
}

/// What the sensors of §2.1/§4.1 report (knee encoder, VSEU potentiometer, foot load cell,
/// actuator position), plus the leg length of Appendix 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VirtualLegState {
    /// Hip height = leg length l, m.
    pub hip_height_m: f64,
    /// Hip vertical velocity, m/s.
    pub hip_velocity_m_per_s: f64,
    /// x_d, actuator displacement, m.
    pub actuator_m: f64,
    /// α_knee, rad.
    pub knee_angle_rad: f64,
    /// x_l, VSEU length, m.
    pub vseu_length_m: f64,
    /// F_sea, N.
    pub vseu_force_n: f64,
    /// Foot force per leg (= F_virtual), N.
    pub foot_force_n: f64,
    /// K_virtual = F_virtual / (l_0 − l), eq. (2), N/m (∞ at l = l_0).
    pub k_virtual_n_per_m: f64,
    /// x_l inside Table 2's range.
    pub vseu_in_range: bool,
    /// Foot on the ground (hip below the free leg length).
    pub in_contact: bool,
    /// Ground reaction force summed over the legs, N (0 in flight).
    pub ground_force_n: f64,
}

/// A body of mass m on `legs` identical virtual legs, foot under the hip, massless legs
/// (§3.1): `m h'' = legs · F_virtual(h, x_d) − m g − c h'`, `x_d' = (x_d* − x_d)/τ`,
/// x_d clamped to the stroke. Integrated with RK4.
#[derive(Debug, Clone)]
pub struct VirtualLegPlant {
    params: VirtualLegParams,
    x: Vector3<f64>,
    t_s: f64,
}

impl VirtualLegParams {
    /// Check masses, times and lengths.
    pub fn validate(&self) -> Result<(), VirtualLegError> {
        let g = &self.geometry;
        for (name, value) in [
            ("body_mass_kg", self.body_mass_kg),
            ("servo_time_constant_s", self.servo_time_constant_s),
            ("geometry.thigh_m", g.thigh_m),
            ("geometry.shank_m", g.shank_m),
            ("geometry.df_m", g.df_m),
            ("geometry.ef_m", g.ef_m),
            ("geometry.hg_m", g.hg_m),
            ("geometry.actuator_stroke_m", g.actuator_stroke_m),
            ("vseu.compression_stiffness_n_per_m", self.vseu.compression_stiffness_n_per_m),
            ("vseu.extension_stiffness_n_per_m", self.vseu.extension_stiffness_n_per_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(VirtualLegError::InvalidParam { name, value });
            }
        }
        if self.legs == 0 || !(self.body_damping_n_s_per_m.is_finite() && self.body_damping_n_s_per_m >= 0.0) {
            return Err(VirtualLegError::InvalidParam { name: "legs / body_damping_n_s_per_m", value: self.body_damping_n_s_per_m });
        }
        Ok(())
    }

    /// Total leg force legs · F_virtual at hip height h and actuator x_d, N.
    ///
    /// Unilateral contact: with the hip at or above the free leg length the foot is off the
    /// ground and the force is 0 (the leg is massless, §3.1, so it takes its free shape).
    pub fn support_force_n(&self, h_m: f64, x_d_m: f64) -> Result<f64, VirtualLegError> {
        if h_m >= self.geometry.free_leg_length_m(&self.vseu, x_d_m)? {
            return Ok(0.0);
        }
        let a = self.geometry.knee_angle_for_leg_length_rad(h_m)?;
        Ok(self.legs as f64 * self.geometry.foot_force_n(&self.vseu, a, x_d_m)?)
    }

    /// Static hip height at fixed x_d: legs · F = m g, by bisection over knee angles
    /// 5°–80° (Table 1's range).
    pub fn static_height_m(&self, x_d_m: f64) -> Result<f64, VirtualLegError> {
        let g = &self.geometry;
        let w = self.body_mass_kg * GRAVITY_M_PER_S2;
        let f = |a: f64| -> Result<f64, VirtualLegError> { Ok(self.legs as f64 * g.foot_force_n(&self.vseu, a, x_d_m)? - w) };
        let (mut lo, mut hi) = (5f64.to_radians(), 80f64.to_radians());
        let (flo, fhi) = (f(lo)?, f(hi)?);
        if flo.signum() == fhi.signum() {
            return Err(VirtualLegError::OutOfRange { name: "x_d_m (no standing equilibrium in 5–80° knee)", value: x_d_m });
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if f(mid)?.signum() == flo.signum() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(g.leg_length_m(0.5 * (lo + hi)))
    }
}

impl VirtualLegPlant {
    /// Start in static equilibrium at actuator position `x_d_m`.
    pub fn new_at_rest(params: VirtualLegParams, x_d_m: f64) -> Result<Self, VirtualLegError> {
        params.validate()?;
        let h = params.static_height_m(x_d_m)?;
        Ok(VirtualLegPlant { params, x: Vector3::new(h, 0.0, x_d_m), t_s: 0.0 })
    }

    /// Start at rest in the air: actuator at `x_d_m`, foot `clearance_m` above the ground
    /// (the drop of seed 004 §4.2; touchdown after sqrt(2 clearance / g)).
    pub fn new_dropped(params: VirtualLegParams, x_d_m: f64, clearance_m: f64) -> Result<Self, VirtualLegError> {
        params.validate()?;
        if !(clearance_m.is_finite() && clearance_m >= 0.0) {
            return Err(VirtualLegError::OutOfRange { name: "clearance_m", value: clearance_m });
        }
        let h = params.geometry.free_leg_length_m(&params.vseu, x_d_m)? + clearance_m;
        Ok(VirtualLegPlant { params, x: Vector3::new(h, 0.0, x_d_m), t_s: 0.0 })
    }

    /// Parameters.
    pub fn params(&self) -> &VirtualLegParams {
        &self.params
    }

    /// Time, s.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Sensors and derived quantities at the current state.
    pub fn state(&self) -> Result<VirtualLegState, VirtualLegError> {
        let (h, v, xd) = (self.x[0], self.x[1], self.x[2]);
        let g = &self.params.geometry;
        let in_contact = h < g.free_leg_length_m(&self.params.vseu, xd)?;
        let (a, xl, f) = if in_contact {
            let a = g.knee_angle_for_leg_length_rad(h)?;
            (a, g.vseu_length_m(a, xd)?, g.foot_force_n(&self.params.vseu, a, xd)?)
        } else {
            (g.free_knee_angle_rad(&self.params.vseu, xd)?, self.params.vseu.rest_length_m, 0.0)
        };
        Ok(VirtualLegState {
            hip_height_m: h,
            hip_velocity_m_per_s: v,
            actuator_m: xd,
            knee_angle_rad: a,
            vseu_length_m: xl,
            vseu_force_n: self.params.vseu.force_n(xl),
            foot_force_n: f,
            k_virtual_n_per_m: f / (g.rest_leg_length_m() - h),
            vseu_in_range: self.params.vseu.in_range(xl),
            in_contact,
            ground_force_n: self.params.legs as f64 * f,
        })
    }

    /// One RK4 step of `dt_s` with the servo set point `x_d_ref_m` held (clamped to the stroke).
    pub fn step(&mut self, x_d_ref_m: f64, dt_s: f64) -> Result<(), VirtualLegError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(VirtualLegError::OutOfRange { name: "dt_s", value: dt_s });
        }
        if !x_d_ref_m.is_finite() {
            return Err(VirtualLegError::OutOfRange { name: "x_d_ref_m", value: x_d_ref_m });
        }
        let p = self.params;
        let target = x_d_ref_m.clamp(0.0, p.geometry.actuator_stroke_m);
        let mut err = None;
        let x1 = rk4_step(
            |_, x: &Vector3<f64>| {
                let f = match p.support_force_n(x[0], x[2]) {
                    Ok(f) => f,
                    Err(e) => {
                        err = Some(e);
                        0.0
                    }
                };
                // The losses are in the legs: none in flight (free fall).
                let c = if f > 0.0 { p.body_damping_n_s_per_m } else { 0.0 };
                Vector3::new(x[1], (f - c * x[1]) / p.body_mass_kg - GRAVITY_M_PER_S2, (target - x[2]) / p.servo_time_constant_s)
            },
            self.t_s,
            &self.x,
            dt_s,
        );
        if let Some(e) = err {
            return Err(e);
        }
        self.x = x1;
        self.t_s += dt_s;
        Ok(())
    }
}
