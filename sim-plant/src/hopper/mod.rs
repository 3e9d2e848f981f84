//! # Planar one-legged hopper (issue 6; seed 001 §2, §3.1, §4.3)
//!
//! A body (mass, pitch inertia; hip at its centre of mass), one massless leg from the hip to a
//! foot point mass, a hip torque actuator, and a knee spring along the leg that is either the
//! AMASC ([`KneeModel::Amasc`], reusing [`crate::amasc`]'s pulley physics `F_eff(x3, Δx)` and
//! Table 3 motor) or an ideal spring whose stiffness and set-point change instantly
//! ([`KneeModel::Ideal`]) — the two cases of §4.3 / Fig. 16. Pure: [`HopperPlant::step`]`(input,
//! dt_s)`, no clock, no I/O.
//!
//! ## Equations
//! Leg vector `d = p_f − p_b`, `l = |d|`, `u = d/l`, `n = (−u_z, u_x)`, leg angle `φ` from the
//! downward vertical (`u = (sin φ, −cos φ)`), extension `e = l − l0` (the AMASC `x2`).
//! * Knee: AMASC `Δx = e − x1`, `x1 = θ1 r1`, `F_eff = F_z(x3+Δx) − F_z(x3−Δx)` (seed 001 eq. 1,
//!   log-spiral pulleys eqs. 3–5); `J1 θ̈1 = τ1 − B1 θ̇1 + r1 F_eff`; `ẋ3` limited to the
//!   AMASC rate limit. Ideal: `F_eff = k (e − s)`. Axial force on the foot `F_ax = −F_eff − b2 ė`.
//!   The knee acts along the leg 1:1 (`x2 = e`), a telescoping reading of the knee (Raibert's
//!   hoppers are prismatic), so the leg stiffness is `K_eff(x3)` itself.
//! * Hip: torque `τ` on the leg, `−τ` on the body; on the massless leg it is the foot force `(τ/l) n`.
//! * Foot: `m_f p̈_f = F_ax u + (τ/l) n + (F_t, F_n) − m_f g ẑ`; body: `m_b p̈_b = −(F_ax u + (τ/l) n)
//!   − m_b g ẑ`, `I_b θ̈_b = −τ`.
//! * Ground (flat, z = 0): normal `F_n = k_g p − b_g ż_f` (`p = −z_f`), Coulomb friction
//!   **regularised**: `F_t = −μ F_n tanh(ẋ_f / v_s)`. `k_g, b_g, μ` come from the [`Terrain`] segment
//!   under the touchdown point and stay fixed for the stance. Lift-off is `F_n = 0` (the ground
//!   never pulls); the depression then left in the ground relaxes as a massless Kelvin–Voigt
//!   surface (`ḋ = −(k_g/b_g) d`) and the next touchdown is when the foot reaches that surface.
//! * Events: each step is one RK4 step in a fixed contact mode; if the guard (`z_f + d` in
//!   flight, `F_n` in stance) changes sign, the crossing time is bisected on the step fraction to
//!   `event_tolerance_s` (1 ns), the mode switched and the rest of the step integrated.
//! * Energy: kinetic + potential + knee spring + ground spring ([`HopperPlant::energy`]) against
//!   the [`EnergyLedger`] (hip, motor, pretension work and ideal-knee jumps; knee damping and
//!   contact dissipation), integrated inside the same RK4 stages.
//!
//! ## Parameters (defaults)
//! | field | value | unit | source / why |
//! |---|---|---|---|
//! | `body_mass_kg` | 29 | kg | seed 001 §3.1: biped of "approximately 30 kg total mass"; 29 + 1 foot = 30 |
//! | `body_pitch_inertia_kg_m2` | 3.0 | kg m² | ours: a 29 kg torso of radius of gyration 0.32 m (≈ 1.0 × 0.4 m box); 3× the foot's `m_f l0²` so flight leg swing moves pitch by ≤ 1/3 of the swing |
//! | `foot_mass_kg` | 1.0 | kg | ours: unsprung mass ≈ 3% (Raibert's hoppers ≈ 10% incl. lower leg) |
//! | `leg_rest_length_m` | 1.0 | m | seed 001 §3.1: "approximately 1 meter leg length" |
//! | `leg_min_length_m` | 0.5 | m | ours: below it the robot has fallen (step refused) |
//! | `gravity_m_per_s2` | 9.81 | m/s² | |
//! | `leg_damping_n_s_per_m` | 38 | N s/m | seed 001 Table 3 `B2/r2² = 0.38/0.1²` (leg-side friction) |
//! | `knee` | `Amasc(AmascParams::running())` | — | §4.3: Table 3 motor (`J1 = 0.00134 kg m²`, `B1 = 0.0517 N m s/rad`, `r1 = 0.00474 m`), plates `a1 = 30 000 N/m` ("ten times stiffer"), `x3 ∈ [0, 0.12] m`, rate limit 0.1 m/s; `J2` is not used (the leg side here is the foot mass) |
//! | `terrain` | rigid: 1e6 N/m, 2000 N s/m, μ 0.8 | | issue 6: rigid ≥ 1e6 N/m; ζ = 1 on the 1 kg foot (ζ = 0.5 let the foot rebound at touchdown); soft preset 3e4 N/m, 350 N s/m |
//! | `friction_smoothing_velocity_m_per_s` | 0.1 | m/s | ours: creep ≈ 4 cm/s at 30% of the friction cone (a few mm per stance); the friction slope `μ F_n / v_s` on the 1 kg foot stays inside RK4's stability at dt = 0.1 ms even at 2 kN impact forces (0.03 m/s was unstable there) |
//! | `event_tolerance_s` | 1e-9 | s | bisection stop |
//!
//! Step size: tests use dt = 0.1 ms (foot on rigid ground: `sqrt(k_g/m_f)` = 1000 rad/s, 0.1 per
//! step). Running springs: `K_eff(x3, 0)` ≈ 7.7 / 10.7 / 14.9 / 20.8 kN/m at x3 = 0.06 / 0.08 /
//! 0.10 / 0.12 m; one cable goes slack when `|Δx| > x3` and the leg then softens to one cable.
//!
//! Must not: read a clock, touch DDS/files, or contain control laws (those are in `laws/raibert`).

pub mod plant;
pub mod terrain;

pub use plant::{
    EnergyLedger, EnergySplit, HopperError, HopperInput, HopperObservation, HopperParams, HopperParamsError, HopperPlant, HopperState,
    KneeModel,
};
pub use terrain::{Terrain, TerrainError, TerrainSegment};
