//! The planar quadruped's dynamics: one semi-implicit Euler step.
//!
//! Coordinates (15): body x, z (hip-line centre, m), pitch β (rad, nose up +); per leg i the
//! hip angle θ_h (leg from the body's down axis, + = foot forward), the knee input angle θ_in
//! (after the cable, + = retract) and the crank angle θ_c (same frame). Hip i sits at body-frame
//! x = ±hip_spacing/2 (legs 0 FL, 1 FR front; 2 RL, 3 RR rear), foot i at
//! p_f = hip + L(θ_c) (sin γ, −cos γ), γ = β + θ_h, L = L_ext − r (θ_c − θ_ext), r = 0.06/1.16 m/rad.
//!
//! Kinetic energy T = ½ m v_b² + ½ I β̇² + Σ_i ½ (J_h θ̇_h² + J_in θ̇_in² + J_c θ̇_c²): the
//! legs' mass moves with the body (it is part of m = 0.396 kg), their small inertias are lumped
//! with the servo armatures about their own joints (the cross terms with the body, ≈ 5 % of I per
//! leg, are dropped). The mass matrix is then diagonal and the step needs no solve. Generalized
//! forces: gravity, the foot forces through the foot Jacobian (Q = Jᵀ F), springs, joint
//! limits, servos; static friction as an implicit Coulomb impulse (it stops a joint exactly).

use super::params::{LegSprings, QuadrupedParams, QuadrupedParamsError};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Number of legs, in the CPG's order: 0 FL, 1 FR, 2 RL, 3 RR.
pub const NUM_LEGS: usize = 4;

/// Why a plant operation was refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum QuadrupedError {
    /// Invalid parameters.
    #[error("invalid quadruped parameters: {0}")]
    InvalidParams(#[from] QuadrupedParamsError),
    /// An input value is NaN or infinite (joint commands 0–7, external force 8–9).
    #[error("input {index} is {value}, not finite")]
    NonFiniteInput { index: usize, value: f64 },
    /// The state became non-finite (should not happen with valid parameters; the step is undone).
    #[error("state diverged at t = {time_s} s")]
    Diverged { time_s: f64 },
    /// A duration is negative or not finite.
    #[error("duration {duration_s} s is not finite and >= 0")]
    InvalidDuration { duration_s: f64 },
    /// A leg index is not 0–3.
    #[error("leg {leg} does not exist (0 FL, 1 FR, 2 RL, 3 RR)")]
    InvalidLeg { leg: usize },
}

/// Inputs held over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct QuadrupedInput {
    /// Servo angle commands, rad: hips FL, FR, RL, RR (+ = forward), then knee servos FL, FR,
    /// RL, RR (+ = retract) — the CPG's `joint_commands_rad` order.
    pub joint_commands_rad: [f64; 2 * NUM_LEGS],
    /// External force on the body centre, N (x forward, z up); pushes and drag tests.
    pub external_force_n: [f64; 2],
}

/// Full state; `with_state(state)` continues bit-exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuadrupedState {
    /// Simulated time, s.
    pub time_s: f64,
    /// Body x, m (forward).
    pub body_x_m: f64,
    /// Body z (hip line), m (up; ground at 0).
    pub body_z_m: f64,
    /// Body pitch β, rad (nose up +).
    pub body_pitch_rad: f64,
    /// ẋ, m/s.
    pub body_vx_m_per_s: f64,
    /// ż, m/s.
    pub body_vz_m_per_s: f64,
    /// β̇, rad/s.
    pub body_pitch_rate_rad_per_s: f64,
    /// θ_h, rad.
    pub hip_rad: [f64; NUM_LEGS],
    /// θ̇_h, rad/s.
    pub hip_rate_rad_per_s: [f64; NUM_LEGS],
    /// θ_in (knee input link, after the cable), rad.
    pub knee_input_rad: [f64; NUM_LEGS],
    /// θ̇_in, rad/s.
    pub knee_input_rate_rad_per_s: [f64; NUM_LEGS],
    /// θ_c (crank), rad.
    pub crank_rad: [f64; NUM_LEGS],
    /// θ̇_c, rad/s.
    pub crank_rate_rad_per_s: [f64; NUM_LEGS],
    /// Foot in contact (penetrating the ground) after the last step.
    pub in_contact: [bool; NUM_LEGS],
    /// Tangential stick anchor of each foot in contact, m.
    pub anchor_x_m: [f64; NUM_LEGS],
    /// Foot force from the ground in the last step, N: [x, z] per leg.
    pub foot_force_n: [[f64; 2]; NUM_LEGS],
    /// Servo output torques of the last step, N m: hips then knee servos (servo side).
    pub servo_torque_nm: [f64; 2 * NUM_LEGS],
    /// ∫ Σ max(0, τ ω) dt over all 8 servos, J (§V-D's "average positive mechanical power" × t).
    pub positive_servo_work_j: f64,
}

impl QuadrupedState {
    /// Knee servo angles (θ_in / cable ratio), rad.
    pub fn knee_servo_rad(&self, params: &QuadrupedParams) -> [f64; NUM_LEGS] {
        self.knee_input_rad.map(|q| q / params.leg.cable_ratio)
    }

    /// The 8 servo angles, rad, in command order.
    pub fn joint_positions_rad(&self, params: &QuadrupedParams) -> [f64; 2 * NUM_LEGS] {
        let mut out = [0.0; 2 * NUM_LEGS];
        out[..NUM_LEGS].copy_from_slice(&self.hip_rad);
        out[NUM_LEGS..].copy_from_slice(&self.knee_servo_rad(params));
        out
    }

    /// The 8 servo speeds, rad/s, in command order.
    pub fn joint_velocities_rad_per_s(&self, params: &QuadrupedParams) -> [f64; 2 * NUM_LEGS] {
        let mut out = [0.0; 2 * NUM_LEGS];
        out[..NUM_LEGS].copy_from_slice(&self.hip_rate_rad_per_s);
        for i in 0..NUM_LEGS {
            out[NUM_LEGS + i] = self.knee_input_rate_rad_per_s[i] / params.leg.cable_ratio;
        }
        out
    }

    /// At rest, pitch 0, servos at `commands` (knees clamped to the travel), crank = input, body
    /// high enough that the lowest foot just touches the ground. Let it settle before measuring.
    pub fn standing(params: &QuadrupedParams, commands_rad: &[f64; 2 * NUM_LEGS]) -> Self {
        let leg = &params.leg;
        let q0 = leg.extended_input_rad();
        let mut s = Self {
            time_s: 0.0,
            body_x_m: 0.0,
            body_z_m: 0.0,
            body_pitch_rad: 0.0,
            body_vx_m_per_s: 0.0,
            body_vz_m_per_s: 0.0,
            body_pitch_rate_rad_per_s: 0.0,
            hip_rad: [0.0; NUM_LEGS],
            hip_rate_rad_per_s: [0.0; NUM_LEGS],
            knee_input_rad: [0.0; NUM_LEGS],
            knee_input_rate_rad_per_s: [0.0; NUM_LEGS],
            crank_rad: [0.0; NUM_LEGS],
            crank_rate_rad_per_s: [0.0; NUM_LEGS],
            in_contact: [false; NUM_LEGS],
            anchor_x_m: [0.0; NUM_LEGS],
            foot_force_n: [[0.0; 2]; NUM_LEGS],
            servo_torque_nm: [0.0; 2 * NUM_LEGS],
            positive_servo_work_j: 0.0,
        };
        let mut z: f64 = 0.0;
        for i in 0..NUM_LEGS {
            let h = commands_rad[i];
            let q = (leg.cable_ratio * commands_rad[NUM_LEGS + i]).clamp(q0, q0 + leg.crank_travel_rad);
            s.hip_rad[i] = if h.is_finite() { h } else { 0.0 };
            s.knee_input_rad[i] = if q.is_finite() { q } else { q0 };
            s.crank_rad[i] = s.knee_input_rad[i];
            z = z.max(leg.leg_length_m(s.crank_rad[i]) * s.hip_rad[i].cos());
        }
        s.body_z_m = z;
        s
    }
}

/// Energy bookkeeping, J (for conservation tests and reports).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct QuadrupedEnergy {
    /// Kinetic energy of the 15 coordinates.
    pub kinetic_j: f64,
    /// m g z.
    pub gravity_j: f64,
    /// Series + parallel springs.
    pub springs_j: f64,
    /// Joint-limit springs.
    pub limits_j: f64,
    /// Contact penalty springs (normal and tangential stick).
    pub contact_j: f64,
}

impl QuadrupedEnergy {
    /// Sum, J.
    pub fn total_j(&self) -> f64 {
        self.kinetic_j + self.gravity_j + self.springs_j + self.limits_j + self.contact_j
    }
}

/// x offset of hip i in the body frame, m.
pub fn hip_offset_m(params: &QuadrupedParams, leg: usize) -> f64 {
    let half = 0.5 * params.body.hip_spacing_m;
    if leg < 2 {
        half
    } else {
        -half
    }
}

/// Leg kinematics at one state: foot position and the Jacobian columns.
#[derive(Debug, Clone, Copy)]
struct LegKin {
    foot: [f64; 2],
    d_pitch: [f64; 2],
    d_hip: [f64; 2],
    d_crank: [f64; 2],
    foot_vel: [f64; 2],
}

fn leg_kinematics(p: &QuadrupedParams, s: &QuadrupedState, i: usize, sb: f64, cb: f64) -> LegKin {
    let hx = hip_offset_m(p, i);
    let r = p.leg.length_per_crank_rad_m();
    // Unclamped linear L: the crank-limit springs keep θ_c in its travel; smooth and
    // energy-consistent.
    let len = p.leg.extended_length_m - r * (s.crank_rad[i] - p.leg.extended_input_rad());
    let (sg, cg) = (s.body_pitch_rad + s.hip_rad[i]).sin_cos();
    let foot = [s.body_x_m + hx * cb + len * sg, s.body_z_m + hx * sb - len * cg];
    let d_pitch = [-hx * sb + len * cg, hx * cb + len * sg];
    let d_hip = [len * cg, len * sg];
    let d_crank = [-r * sg, r * cg];
    let (w, th, tc) = (s.body_pitch_rate_rad_per_s, s.hip_rate_rad_per_s[i], s.crank_rate_rad_per_s[i]);
    let foot_vel = [
        s.body_vx_m_per_s + d_pitch[0] * w + d_hip[0] * th + d_crank[0] * tc,
        s.body_vz_m_per_s + d_pitch[1] * w + d_hip[1] * th + d_crank[1] * tc,
    ];
    LegKin { foot, d_pitch, d_hip, d_crank, foot_vel }
}

/// Foot positions [x, z], m, per leg.
pub fn foot_positions_m(params: &QuadrupedParams, state: &QuadrupedState) -> [[f64; 2]; NUM_LEGS] {
    let (sb, cb) = state.body_pitch_rad.sin_cos();
    [0, 1, 2, 3].map(|i| leg_kinematics(params, state, i, sb, cb).foot)
}

/// Torque of a one-sided spring: `inside` side uses `f`, beyond 0 the joint limit.
#[inline]
fn limit_torque(p: &QuadrupedParams, excess_rad: f64, rate: f64) -> f64 {
    p.leg.limit_stiffness_nm_per_rad * excess_rad + p.leg.limit_damping_nm_s_per_rad * rate
}

/// Coulomb friction as an implicit impulse: slows `v` by at most `dv`, never past zero.
#[inline]
fn apply_static_friction(v: f64, dv: f64) -> f64 {
    if v.abs() <= dv {
        0.0
    } else {
        v - dv.copysign(v)
    }
}

/// The quadruped plant: parameters plus state.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadrupedPlant {
    params: QuadrupedParams,
    state: QuadrupedState,
    inertia: Inertias,
    /// Springs per leg: `params.springs` on all four unless [`QuadrupedPlant::set_leg_springs`]
    /// swapped one (a run-time leg-variant change, one leg at a time).
    leg_springs: [LegSprings; NUM_LEGS],
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Inertias {
    hip: f64,
    input: f64,
    crank: f64,
    pitch: f64,
}

impl Inertias {
    fn of(p: &QuadrupedParams) -> Self {
        let n = p.leg.cable_ratio;
        Self {
            hip: p.leg.leg_inertia_kg_m2 + p.hip_servo.armature_kg_m2(),
            input: p.leg.input_inertia_kg_m2 + p.knee_servo.armature_kg_m2() / (n * n),
            crank: p.leg.crank_inertia_kg_m2,
            pitch: p.body.pitch_inertia_kg_m2(),
        }
    }
}

impl QuadrupedPlant {
    /// A plant standing on its Table-I-like default pose (hips 0, knees 0), not yet settled.
    pub fn new(params: QuadrupedParams) -> Result<Self, QuadrupedError> {
        let state = QuadrupedState::standing(&params, &[0.0; 2 * NUM_LEGS]);
        Self::with_state(params, state)
    }

    /// Standing on `commands_rad` (see [`QuadrupedState::standing`]), settled for `settle_s` with
    /// them held, then re-zeroed: t = 0, x = 0, work = 0. The plant node starts every run this way,
    /// so an in-process replay of its recorded commands reproduces the run bit for bit.
    pub fn settled(params: QuadrupedParams, commands_rad: &[f64; 2 * NUM_LEGS], settle_s: f64) -> Result<Self, QuadrupedError> {
        let mut plant = Self::with_state(params, QuadrupedState::standing(&params, commands_rad))?;
        let hold = QuadrupedInput { joint_commands_rad: *commands_rad, external_force_n: [0.0; 2] };
        plant.advance(&hold, settle_s)?;
        let mut s = plant.state;
        for a in s.anchor_x_m.iter_mut() {
            *a -= plant.state.body_x_m;
        }
        s.time_s = 0.0;
        s.body_x_m = 0.0;
        s.positive_servo_work_j = 0.0;
        plant.state = s;
        Ok(plant)
    }

    /// A plant at a given state.
    pub fn with_state(params: QuadrupedParams, state: QuadrupedState) -> Result<Self, QuadrupedError> {
        params.validate()?;
        Ok(Self { inertia: Inertias::of(&params), leg_springs: [params.springs; NUM_LEGS], params, state })
    }

    /// Parameters.
    pub fn params(&self) -> &QuadrupedParams {
        &self.params
    }

    /// Replaces the parameters (e.g. a leg-variant change of all legs at once; every leg gets
    /// `params.springs`); the state is kept.
    pub fn set_params(&mut self, params: QuadrupedParams) -> Result<(), QuadrupedError> {
        params.validate()?;
        self.inertia = Inertias::of(&params);
        self.leg_springs = [params.springs; NUM_LEGS];
        self.params = params;
        Ok(())
    }

    /// Swaps the knee springs of one leg (0 FL, 1 FR, 2 RL, 3 RR), as a variable-stiffness leg
    /// would; the state is kept, so a loaded spring's torque jumps by Δk × deflection — swap while
    /// the leg is in the air. Refuses springs outside the documented ranges or a leg ≥ 4.
    pub fn set_leg_springs(&mut self, leg: usize, springs: LegSprings) -> Result<(), QuadrupedError> {
        let check = QuadrupedParams { springs, ..self.params };
        check.validate()?;
        let Some(slot) = self.leg_springs.get_mut(leg) else {
            return Err(QuadrupedError::InvalidLeg { leg });
        };
        *slot = springs;
        Ok(())
    }

    /// The springs each leg carries now.
    pub fn leg_springs(&self) -> &[LegSprings; NUM_LEGS] {
        &self.leg_springs
    }

    /// State.
    pub fn state(&self) -> &QuadrupedState {
        &self.state
    }

    /// Replaces the state.
    pub fn set_state(&mut self, state: QuadrupedState) {
        self.state = state;
    }

    /// Energy of the current state.
    pub fn energy(&self) -> QuadrupedEnergy {
        energy_with_springs(&self.params, &self.leg_springs, &self.state)
    }

    /// Steps for `duration_s` (rounded to whole steps) with `input` held; returns the steps taken.
    pub fn advance(&mut self, input: &QuadrupedInput, duration_s: f64) -> Result<u64, QuadrupedError> {
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(QuadrupedError::InvalidDuration { duration_s });
        }
        let n = (duration_s / self.params.time_step_s).round() as u64;
        for _ in 0..n {
            self.step(input)?;
        }
        Ok(n)
    }

    /// One semi-implicit Euler step of `params.time_step_s` (velocities first, then positions
    /// with the new velocities). A refused or diverged step leaves the state unchanged.
    pub fn step(&mut self, input: &QuadrupedInput) -> Result<(), QuadrupedError> {
        for (index, &value) in input.joint_commands_rad.iter().chain(input.external_force_n.iter()).enumerate() {
            if !value.is_finite() {
                return Err(QuadrupedError::NonFiniteInput { index, value });
            }
        }
        let next = step_state(&self.params, &self.inertia, &self.leg_springs, &self.state, input);
        let finite = next.body_x_m.is_finite()
            && next.body_z_m.is_finite()
            && next.body_pitch_rad.is_finite()
            && next.body_vx_m_per_s.is_finite()
            && next.body_vz_m_per_s.is_finite()
            && next.body_pitch_rate_rad_per_s.is_finite()
            && next.hip_rate_rad_per_s.iter().all(|v| v.is_finite())
            && next.knee_input_rate_rad_per_s.iter().all(|v| v.is_finite())
            && next.crank_rate_rad_per_s.iter().all(|v| v.is_finite());
        if !finite {
            return Err(QuadrupedError::Diverged { time_s: self.state.time_s });
        }
        self.state = next;
        Ok(())
    }
}

fn step_state(
    p: &QuadrupedParams,
    inertia: &Inertias,
    leg_springs: &[LegSprings; NUM_LEGS],
    s: &QuadrupedState,
    input: &QuadrupedInput,
) -> QuadrupedState {
    let dt = p.time_step_s;
    let c = &p.contact;
    let leg = &p.leg;
    let n = leg.cable_ratio;
    let q0 = leg.extended_input_rad();
    let q_max = q0 + leg.crank_travel_rad;
    let (sb, cb) = s.body_pitch_rad.sin_cos();

    let mut next = *s;
    let mut force = [input.external_force_n[0], input.external_force_n[1] - p.body.mass_kg * p.gravity_m_per_s2];
    let mut moment = 0.0;
    let mut positive_power = 0.0;

    for (i, springs) in leg_springs.iter().enumerate() {
        let k = leg_kinematics(p, s, i, sb, cb);

        // Ground: penalty normal force (never pulling), stick spring to the touchdown anchor
        // capped at μ F_n (the anchor slides while slipping).
        let mut f = [0.0, 0.0];
        if k.foot[1] < 0.0 {
            let pen = -k.foot[1];
            let f_n = (c.normal_stiffness_n_per_m * pen - c.normal_damping_n_s_per_m * k.foot_vel[1]).max(0.0);
            let anchor = if s.in_contact[i] { s.anchor_x_m[i] } else { k.foot[0] };
            let f_spring = -c.tangential_stiffness_n_per_m * (k.foot[0] - anchor);
            let trial = f_spring - c.tangential_damping_n_s_per_m * k.foot_vel[0];
            let limit = c.friction_coefficient * f_n;
            let (f_t, new_anchor) = if trial.abs() > limit {
                let f_t = limit.copysign(trial);
                (f_t, k.foot[0] + f_t / c.tangential_stiffness_n_per_m)
            } else {
                (trial, anchor)
            };
            f = [f_t, f_n];
            next.in_contact[i] = true;
            next.anchor_x_m[i] = new_anchor;
        } else {
            next.in_contact[i] = false;
            next.anchor_x_m[i] = k.foot[0];
        }
        next.foot_force_n[i] = f;
        force[0] += f[0];
        force[1] += f[1];
        moment += k.d_pitch[0] * f[0] + k.d_pitch[1] * f[1];
        let q_hip_contact = k.d_hip[0] * f[0] + k.d_hip[1] * f[1];
        let q_crank_contact = k.d_crank[0] * f[0] + k.d_crank[1] * f[1];

        // Knee springs (torques on the input link; the series spring's reaction on the crank).
        let (q_in, w_in) = (s.knee_input_rad[i], s.knee_input_rate_rad_per_s[i]);
        let (q_c, w_c) = (s.crank_rad[i], s.crank_rate_rad_per_s[i]);
        let d_s = q_c - q_in;
        let series = if d_s >= 0.0 { springs.series_torque_nm(d_s, w_c - w_in) } else { limit_torque(p, d_s, w_c - w_in) };
        let d_p = q_in - q0;
        let parallel = if d_p >= 0.0 {
            springs.parallel_elastic_torque_nm(d_p) + springs.parallel_damping_nm_s_per_rad * w_in
        } else {
            limit_torque(p, d_p, w_in)
        };
        let crank_limit = if q_c < q0 {
            -limit_torque(p, q_c - q0, w_c)
        } else if q_c > q_max {
            -limit_torque(p, q_c - q_max, w_c)
        } else {
            0.0
        };

        // Servos (hip direct, knee through the cable: θ_servo = θ_in / n, τ_in = τ_servo / n).
        let tau_hip = p.hip_servo.torque_nm(input.joint_commands_rad[i] - s.hip_rad[i], s.hip_rate_rad_per_s[i]);
        let w_knee_servo = w_in / n;
        let tau_knee = p.knee_servo.torque_nm(input.joint_commands_rad[NUM_LEGS + i] - q_in / n, w_knee_servo);
        next.servo_torque_nm[i] = tau_hip;
        next.servo_torque_nm[NUM_LEGS + i] = tau_knee;
        positive_power += (tau_hip * s.hip_rate_rad_per_s[i]).max(0.0) + (tau_knee * w_knee_servo).max(0.0);

        let a_hip = (tau_hip + q_hip_contact) / inertia.hip;
        let a_in = (tau_knee / n + series - parallel) / inertia.input;
        let a_c = (-series + crank_limit + q_crank_contact) / inertia.crank;

        let hip_fric_dv = dt * p.hip_servo.static_friction_nm / inertia.hip;
        let in_fric_dv = dt * (p.knee_servo.static_friction_nm / n + leg.cable_friction_nm) / inertia.input;
        next.hip_rate_rad_per_s[i] = apply_static_friction(s.hip_rate_rad_per_s[i] + dt * a_hip, hip_fric_dv);
        next.knee_input_rate_rad_per_s[i] = apply_static_friction(w_in + dt * a_in, in_fric_dv);
        next.crank_rate_rad_per_s[i] = w_c + dt * a_c;
        next.hip_rad[i] = s.hip_rad[i] + dt * next.hip_rate_rad_per_s[i];
        next.knee_input_rad[i] = q_in + dt * next.knee_input_rate_rad_per_s[i];
        next.crank_rad[i] = q_c + dt * next.crank_rate_rad_per_s[i];
    }

    next.body_vx_m_per_s = s.body_vx_m_per_s + dt * force[0] / p.body.mass_kg;
    next.body_vz_m_per_s = s.body_vz_m_per_s + dt * force[1] / p.body.mass_kg;
    next.body_pitch_rate_rad_per_s = s.body_pitch_rate_rad_per_s + dt * moment / inertia.pitch;
    next.body_x_m = s.body_x_m + dt * next.body_vx_m_per_s;
    next.body_z_m = s.body_z_m + dt * next.body_vz_m_per_s;
    next.body_pitch_rad = s.body_pitch_rad + dt * next.body_pitch_rate_rad_per_s;
    next.positive_servo_work_j = s.positive_servo_work_j + dt * positive_power;
    next.time_s = s.time_s + dt;
    next
}

/// Energy of a state under `params` (every leg with `params.springs`), J.
pub fn energy(p: &QuadrupedParams, s: &QuadrupedState) -> QuadrupedEnergy {
    energy_with_springs(p, &[p.springs; NUM_LEGS], s)
}

fn energy_with_springs(p: &QuadrupedParams, leg_springs: &[LegSprings; NUM_LEGS], s: &QuadrupedState) -> QuadrupedEnergy {
    let inertia = Inertias::of(p);
    let mut e = QuadrupedEnergy {
        kinetic_j: 0.5 * p.body.mass_kg * (s.body_vx_m_per_s.powi(2) + s.body_vz_m_per_s.powi(2))
            + 0.5 * inertia.pitch * s.body_pitch_rate_rad_per_s.powi(2),
        gravity_j: p.body.mass_kg * p.gravity_m_per_s2 * s.body_z_m,
        ..QuadrupedEnergy::default()
    };
    let q0 = p.leg.extended_input_rad();
    let q_max = q0 + p.leg.crank_travel_rad;
    let k_lim = p.leg.limit_stiffness_nm_per_rad;
    let (sb, cb) = s.body_pitch_rad.sin_cos();
    for (i, springs) in leg_springs.iter().enumerate() {
        e.kinetic_j += 0.5
            * (inertia.hip * s.hip_rate_rad_per_s[i].powi(2)
                + inertia.input * s.knee_input_rate_rad_per_s[i].powi(2)
                + inertia.crank * s.crank_rate_rad_per_s[i].powi(2));
        let d_s = s.crank_rad[i] - s.knee_input_rad[i];
        if d_s >= 0.0 {
            e.springs_j += 0.5 * springs.series_stiffness_nm_per_rad * d_s * d_s;
        } else {
            e.limits_j += 0.5 * k_lim * d_s * d_s;
        }
        let d_p = s.knee_input_rad[i] - q0;
        if d_p >= 0.0 {
            e.springs_j += springs.parallel_energy_j(d_p);
        } else {
            e.limits_j += 0.5 * k_lim * d_p * d_p;
        }
        let q_c = s.crank_rad[i];
        let excess = if q_c < q0 {
            q_c - q0
        } else if q_c > q_max {
            q_c - q_max
        } else {
            0.0
        };
        e.limits_j += 0.5 * k_lim * excess * excess;
        let k = leg_kinematics(p, s, i, sb, cb);
        if k.foot[1] < 0.0 {
            e.contact_j += 0.5 * p.contact.normal_stiffness_n_per_m * k.foot[1].powi(2);
            if s.in_contact[i] {
                e.contact_j += 0.5 * p.contact.tangential_stiffness_n_per_m * (k.foot[0] - s.anchor_x_m[i]).powi(2);
            }
        }
    }
    e
}

#[cfg(test)]
mod leg_swap_tests {
    use super::*;
    use crate::quadruped::LegVariant;

    fn trot_input(k: usize) -> QuadrupedInput {
        // A crude alternating hip swing, enough to lift feet.
        let s = (k as f64 * 1e-4 * std::f64::consts::TAU * 3.0).sin();
        QuadrupedInput { joint_commands_rad: [0.4 * s, -0.4 * s, -0.4 * s, 0.4 * s, 0.0, 0.5, 0.5, 0.0], external_force_n: [0.0; 2] }
    }

    #[test]
    fn per_leg_springs_match_whole_robot_variant_and_refuse_bad_input() {
        let s1 = QuadrupedParams::with_variant(LegVariant::S1);
        let s3 = QuadrupedParams::with_variant(LegVariant::S3);
        let (Ok(mut a), Ok(mut b), Ok(mut c)) = (QuadrupedPlant::new(s1), QuadrupedPlant::new(s1), QuadrupedPlant::new(s1)) else {
            panic!("valid params refused")
        };
        for k in 0..2000 {
            let u = trot_input(k);
            assert!(a.step(&u).is_ok() && b.step(&u).is_ok() && c.step(&u).is_ok());
        }
        // a: all four legs swapped one by one; b: the whole parameter set; c: swapped to what it has.
        for leg in 0..NUM_LEGS {
            assert!(a.set_leg_springs(leg, LegVariant::S3.springs()).is_ok());
            assert!(c.set_leg_springs(leg, LegVariant::S1.springs()).is_ok());
        }
        assert!(b.set_params(s3).is_ok());
        let Ok(mut d) = QuadrupedPlant::new(s1) else { panic!() };
        for k in 0..2000 {
            assert!(d.step(&trot_input(k)).is_ok());
        }
        for k in 2000..6000 {
            let u = trot_input(k);
            assert!(a.step(&u).is_ok() && b.step(&u).is_ok() && c.step(&u).is_ok() && d.step(&u).is_ok());
        }
        assert_eq!(a.state(), b.state(), "per-leg S3 on all legs = the S3 parameter set");
        assert_eq!(c.state(), d.state(), "swapping to the same springs changes nothing");
        assert_ne!(a.state(), d.state(), "S3 springs changed the motion");
        assert_eq!(a.energy(), b.energy());
        assert!(matches!(a.set_leg_springs(4, LegVariant::S2.springs()), Err(QuadrupedError::InvalidLeg { leg: 4 })));
        let bad = LegSprings { series_stiffness_nm_per_rad: f64::NAN, ..LegVariant::S2.springs() };
        assert!(matches!(a.set_leg_springs(0, bad), Err(QuadrupedError::InvalidParams(_))));
        assert_eq!(a.leg_springs()[0], LegVariant::S3.springs(), "a refused swap changes nothing");
    }
}
