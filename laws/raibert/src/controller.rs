//! Raibert hop controller (Raibert 1986, ch. 2–3) with the seed 001 §4.3 energy modification.
//!
//! * Phase machine: `Flight → Compression` at touchdown (foot contact), `Compression → Thrust` at
//!   the bottom (`ė ≥ 0`), `Thrust → Flight` at lift-off.
//! * Hopping height (§4.3): at the bottom the energy needed for the commanded apex height and
//!   speed is computed, `ΔE = M g z*_com + ½ M v*² + Ê_loss − E_now`,
//!   `E_now = ½ M |v_com|² + M g z_com + U_knee + ½ F_n p`, and the knee set-point is moved so
//!   the spring gains exactly `ΔE`: step `δ` with `F δ + ½ K_t δ² = ΔE` (instant for an ideal
//!   knee; the AMASC motor follows at its bandwidth). Linear knee ([`RaibertController::step`]):
//!   `U = ½ K (e − s)²`, `F = K (s − e)`, `K_t = K`, i.e. `s₁ = e + sqrt((e − s₀)² + 2ΔE/K)`;
//!   nonlinear knee ([`RaibertController::step_with_knee`]): the measured `U, F, K_t` (issue 6: the
//!   AMASC pulley spring stores 23% more than `½ K_small Δx²` at the running bottom and the linear
//!   model made the AMASC hop 4 cm higher than the ideal knee, the opposite of Fig. 16). The
//!   ground term uses this stance's own force and penetration, not the last stance's `k̂_g`. `Ê_loss` (ours) learns the losses of the rest
//!   of the stance from each apex: `Ê_loss += γ (E*_apex − E_apex)` — `γ = 0` is the paper's law.
//! * Forward speed: foot placement `x_f = v T_s / 2 + k_v (v − v*)` ahead of the hip, leg angle
//!   `φ* = asin(x_f / l)`, hip PD on the absolute leg angle in flight; ours: the foot-impact terms
//!   and bias `b` (`foot_impact_compensation`, `speed_integral_gain_s`) and `v − v*` clamped
//!   (`speed_error_limit_m_per_s`).
//! * Attitude: hip PD on body pitch in stance, `τ = k_p (θ − θ*) + k_d θ̇ + k_i ∫_stance (θ − θ*) dt`
//!   (the body feels `−τ`; the integral is ours, see `attitude_integral_gain_n_m_per_rad_s`).
//! * Leg stiffness: from the [`stiffness_schedule::terrain`] (terrain adaptation), changed in flight only; the
//!   knee force and compression of each stance feed its leg correction.
//! * Touchdown only while the centre of mass is not rising faster than
//!   `touchdown_max_rise_rate_m_per_s` (a foot ringing on the knee spring after lift-off is not a
//!   stance).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use stiffness_schedule::terrain::{ScheduleParams, ScheduleParamsError, StiffnessSchedule, StiffnessScheduleState};

/// Hop phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Foot off the ground.
    #[default]
    Flight,
    /// Touchdown to bottom: the leg shortens.
    Compression,
    /// Bottom to lift-off: the set-point is extended (energy insertion).
    Thrust,
}

/// Commands (a topic and parameters in the node).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct HopCommand {
    /// Desired apex height of the hip (body), m.
    #[schemars(extend("x-constraints" = "> controller.leg_rest_length_m (raibert_node)"))]
    pub apex_height_m: f64,
    /// Desired forward speed `v*`, m/s.
    pub forward_speed_m_per_s: f64,
    /// Desired body pitch `θ*`, rad.
    pub body_pitch_rad: f64,
}

impl Default for HopCommand {
    fn default() -> Self {
        Self { apex_height_m: 1.1, forward_speed_m_per_s: 0.0, body_pitch_rad: 0.0 }
    }
}

/// What the controller reads (from the plant state or sensors).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HopMeasurement {
    /// Body (hip) height, m.
    pub body_height_m: f64,
    /// Body velocity `[v_x, v_z]`, m/s.
    pub body_velocity_m_per_s: [f64; 2],
    /// Body pitch, rad.
    pub body_pitch_rad: f64,
    /// Pitch rate, rad/s.
    pub body_pitch_rate_rad_per_s: f64,
    /// Centre of mass height, m.
    pub com_height_m: f64,
    /// Centre of mass velocity, m/s.
    pub com_velocity_m_per_s: [f64; 2],
    /// Absolute leg angle from the downward vertical, + = foot ahead, rad.
    pub leg_angle_rad: f64,
    /// Leg angle rate, rad/s.
    pub leg_angle_rate_rad_per_s: f64,
    /// Leg length, m.
    pub leg_length_m: f64,
    /// Leg extension `e = l − l0` (AMASC `x2`), m.
    pub leg_extension_m: f64,
    /// `ė`, m/s.
    pub leg_extension_rate_m_per_s: f64,
    /// Present knee set-point (AMASC `x1`, ideal `s`), m.
    pub knee_setpoint_m: f64,
    /// Present physical knee stiffness (AMASC `K_eff(x3)`, ideal `k`), N/m.
    pub knee_stiffness_n_per_m: f64,
    /// Foot contact switch.
    pub in_contact: bool,
    /// Foot normal force (load cell), N.
    pub foot_normal_force_n: f64,
    /// Foot penetration into the ground, m.
    pub foot_penetration_m: f64,
    /// Penetration rate, m/s.
    pub foot_penetration_rate_m_per_s: f64,
}

/// What the knee spring does now, beyond the small-signal stiffness in [`HopMeasurement`]
/// (for a nonlinear knee such as the AMASC pulley spring; from its force model or load cell).
/// All zero (the default) = a linear spring `K = knee_stiffness_n_per_m` is assumed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KneeSpringMeasurement {
    /// Spring force along the leg, + = compressed (pushes the foot out), N (AMASC `−F_eff`).
    pub force_n: f64,
    /// Tangent stiffness at the present deflection `∂F/∂Δx`, N/m (AMASC `K_eff(x3, Δx)`).
    pub tangent_stiffness_n_per_m: f64,
    /// Energy stored relative to zero deflection, J (AMASC `U(x3+Δx) + U(x3−Δx) − 2U(x3)`).
    pub energy_j: f64,
    /// True when the three fields above are measured.
    pub valid: bool,
}

/// Controller parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RaibertParams {
    /// Total mass `M`, kg.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "> foot_mass_kg"))]
    pub total_mass_kg: f64,
    /// Foot (unsprung) mass, kg (for the apex centre-of-mass height).
    #[schemars(range(min = 0.0), extend("x-constraints" = "< total_mass_kg"))]
    pub foot_mass_kg: f64,
    /// Leg rest length `l0`, m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "< command.apex_height_m (raibert_node)"))]
    pub leg_rest_length_m: f64,
    /// Gravity, m/s².
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub gravity_m_per_s2: f64,
    /// Foot-placement speed gain `k_v`, s (Raibert's `K_ẋ`). A metre of placement changes the
    /// speed by about `G = 6.3` m/s per hop here (0.5 → 1.5 m/s step: −0.1 m gave +0.63 m/s), so
    /// the error shrinks by `1 − G k_v` = 0.24 per hop at 0.12 s (0.16 s and more overshot, with
    /// the attitude k_d at 40).
    #[schemars(range(min = 0.0))]
    pub speed_gain_s: f64,
    /// The placement's speed correction uses `clamp(v − v*, ±this)`, m/s (ours): a large speed
    /// step asks for one large placement, whose leg swing turns the body by `−(m_f l² / I_b) Δφ`
    /// (a direct 2 → 0 m/s step: 0.43 m ahead, −12° in one flight). With 0.75 the 0.5 → 1.5 m/s
    /// step settles in 3 hops on both knees (ideal knee: 5 without) with a 7.4–7.7° pitch peak
    /// (10.1° without); the speed then changes by at most `G k_v` × 0.75 ≈ 0.57 m/s per hop.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub speed_error_limit_m_per_s: f64,
    /// Stance duration before the first stance is measured, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub initial_stance_duration_s: f64,
    /// Flight leg-angle PD: N m/rad.
    #[schemars(range(min = 0.0))]
    pub flight_angle_gain_n_m_per_rad: f64,
    /// Flight leg-angle PD: N m s/rad.
    #[schemars(range(min = 0.0))]
    pub flight_rate_gain_n_m_s_per_rad: f64,
    /// Stance attitude PD: N m/rad.
    #[schemars(range(min = 0.0))]
    pub attitude_gain_n_m_per_rad: f64,
    /// Stance attitude PD: N m s/rad. Default `2 sqrt(k_p I_b)` (I_b = 3 kg m²): critically
    /// damped. Issue 6: each flight's leg swing pitches the body by `−(m_f l² / I_b) Δφ` (−0.09 rad
    /// at 1.5 m/s) and the stance servo's torque reaches the ground as a horizontal force `τ / l`;
    /// under-damped (40) the lift-off pitch rate alternated 0.30 / 0.63 rad/s hop to hop, which
    /// made the speed alternate ±0.05 m/s for 8 hops after a 0.5 → 1.5 m/s step.
    #[schemars(range(min = 0.0))]
    pub attitude_rate_gain_n_m_s_per_rad: f64,
    /// Stance attitude integral `k_i`, N m/(rad s): integrates the pitch error in stance only
    /// (ours, issue 6). Over a steady stride the hip torque's impulse is fixed by the leg: flight
    /// stops the leg's backward sweep (`∫τ = m_f l v`, 1.5 N m s at 1.5 m/s), so stance must give it
    /// back, and with the pitch rising through stance the D term pushes the other way; a PD alone
    /// pays for both with a mean pitch error (at 1.5 m/s: mean −7.1°, −9.1° to −3.6°). The integral
    /// carries that torque instead, so the mean stance pitch is the command (stride: −2.5° to +3.0°,
    /// the swing's own range). `k_i / k_p` = 3.3 /s, well below the PD's 10 rad/s: the mean comes
    /// back within ~2 s of a speed step (300 took 8 s). 0 = Raibert's PD.
    #[schemars(range(min = 0.0))]
    pub attitude_integral_gain_n_m_per_rad_s: f64,
    /// `|τ_hip| ≤` this, N m (the attitude integral is limited to half of it).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub hip_torque_limit_n_m: f64,
    /// Largest foot-placement angle, rad.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub max_leg_angle_rad: f64,
    /// Thrust set-point range `[min, max]`, m.
    #[schemars(extend("x-constraints" = "min < max"))]
    pub setpoint_range_m: [f64; 2],
    /// Set-point return rate in flight, m/s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub setpoint_return_rate_m_per_s: f64,
    /// `γ` of the loss estimate (0 = seed 001's exact-energy law alone).
    #[schemars(range(min = 0.0))]
    pub loss_adaptation_gain: f64,
    /// `|Ê_loss| ≤` this, J.
    #[schemars(range(min = 0.0))]
    pub loss_estimate_limit_j: f64,
    /// Knee damping command `b*`, N s/m (38 = the AMASC's own `b2`: no added damping).
    #[schemars(range(min = 0.0))]
    pub knee_damping_n_s_per_m: f64,
    /// Stance needs at least this long before the bottom is accepted, s (contact chatter guard).
    #[schemars(range(min = 0.0))]
    pub min_compression_s: f64,
    /// Per-hop integral gain on the speed error, added to the placement, s (ours: removes the
    /// steady-state speed error of the neutral-point law; 0 = Raibert's law alone).
    #[schemars(range(min = 0.0))]
    pub speed_integral_gain_s: f64,
    /// `|bias| ≤` this, m.
    #[schemars(range(min = 0.0))]
    pub placement_bias_limit_m: f64,
    /// The integral learns only from hops whose speed error is below this, m/s (conditional
    /// integration: right after a speed command step the error is the P-law's to remove; summing
    /// those 0.5 m/s errors wound the bias up by 0.007 m and left a 0.07 m/s offset that took
    /// 10+ hops to unwind).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub speed_integral_window_m_per_s: f64,
    /// Gain on the foot-impact term of the neutral point (1 = the model, 0 = Raibert's `v T_s / 2`
    /// alone). Ours, issue 6: at touchdown the foot's horizontal momentum `m_f v` goes into the
    /// ground, a loss of `ε v` per hop (`ε = m_f / M`; 0.033 m/s at 1 m/s) that `v T_s / 2` does not
    /// see, so the P-law ran 0.05–0.08 m/s slow until the integral had learnt the bias (10 hops).
    /// Model: the stance starts at `(1 − ε) v`, and the foot goes `ε v / G` behind that neutral
    /// point to win the loss back, `G = g T_stride / l` being the speed change per hop per metre of
    /// placement (`∫F_n dt = M g T_stride`, horizontal force `F_n δ / l`). At 0.5–2 m/s it predicts
    /// the bias the integral alone learns to 66–88 % (1 m/s: −0.0103 m against −0.0076 m learnt,
    /// AMASC; `laws/raibert/tests/closed_loop.rs::foot_impact_model_predicts_the_learnt_bias`); the
    /// integral keeps only the rest.
    #[schemars(range(min = 0.0))]
    pub foot_impact_compensation: f64,
    /// Contact loss during compression shorter than this is a foot rebound, s.
    #[schemars(range(min = 0.0))]
    pub liftoff_debounce_s: f64,
    /// A foot contact in flight starts a stance only while the centre of mass rises slower than
    /// this, m/s (ours, issue 6: the AMASC foot rings on the knee spring after lift-off, 13.7 Hz
    /// at 7.4 kN/m, and re-touched the ground 2 ms into the flight with the body still rising at
    /// 0.97 m/s; that "stance" split every flight in two). ∞ = any contact.
    #[schemars(extend("x-constraints" = "any number but NaN (inf = no limit)"))]
    pub touchdown_max_rise_rate_m_per_s: f64,
    /// Terrain-adaptation schedule.
    pub schedule: ScheduleParams,
}

impl Default for RaibertParams {
    fn default() -> Self {
        Self {
            total_mass_kg: 30.0,
            foot_mass_kg: 1.0,
            leg_rest_length_m: 1.0,
            gravity_m_per_s2: 9.81,
            speed_gain_s: 0.12,
            speed_error_limit_m_per_s: 0.75,
            initial_stance_duration_s: 0.2,
            flight_angle_gain_n_m_per_rad: 400.0,
            flight_rate_gain_n_m_s_per_rad: 28.0,
            attitude_gain_n_m_per_rad: 300.0,
            attitude_rate_gain_n_m_s_per_rad: 60.0,
            attitude_integral_gain_n_m_per_rad_s: 1000.0,
            hip_torque_limit_n_m: 150.0,
            max_leg_angle_rad: 0.5,
            setpoint_range_m: [-0.03, 0.08],
            setpoint_return_rate_m_per_s: 0.5,
            loss_adaptation_gain: 0.5,
            loss_estimate_limit_j: 40.0,
            knee_damping_n_s_per_m: 38.0,
            min_compression_s: 0.01,
            liftoff_debounce_s: 0.02,
            touchdown_max_rise_rate_m_per_s: 0.1,
            speed_integral_gain_s: 0.01,
            placement_bias_limit_m: 0.1,
            speed_integral_window_m_per_s: 0.1,
            foot_impact_compensation: 1.0,
            schedule: ScheduleParams::default(),
        }
    }
}

/// What is wrong with [`RaibertParams`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RaibertParamsError {
    /// Out of range.
    #[error("{name} = {value} out of range")]
    OutOfRange {
        /// Field.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// Schedule.
    #[error("schedule: {0}")]
    Schedule(#[from] ScheduleParamsError),
}

impl RaibertParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), RaibertParamsError> {
        let positive = [
            ("total_mass_kg", self.total_mass_kg),
            ("leg_rest_length_m", self.leg_rest_length_m),
            ("gravity_m_per_s2", self.gravity_m_per_s2),
            ("initial_stance_duration_s", self.initial_stance_duration_s),
            ("hip_torque_limit_n_m", self.hip_torque_limit_n_m),
            ("max_leg_angle_rad", self.max_leg_angle_rad),
            ("speed_integral_window_m_per_s", self.speed_integral_window_m_per_s),
            ("speed_error_limit_m_per_s", self.speed_error_limit_m_per_s),
            ("setpoint_return_rate_m_per_s", self.setpoint_return_rate_m_per_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(RaibertParamsError::OutOfRange { name, value });
            }
        }
        let non_negative = [
            ("foot_mass_kg", self.foot_mass_kg),
            ("speed_gain_s", self.speed_gain_s),
            ("flight_angle_gain_n_m_per_rad", self.flight_angle_gain_n_m_per_rad),
            ("flight_rate_gain_n_m_s_per_rad", self.flight_rate_gain_n_m_s_per_rad),
            ("attitude_gain_n_m_per_rad", self.attitude_gain_n_m_per_rad),
            ("attitude_rate_gain_n_m_s_per_rad", self.attitude_rate_gain_n_m_s_per_rad),
            ("loss_adaptation_gain", self.loss_adaptation_gain),
            ("loss_estimate_limit_j", self.loss_estimate_limit_j),
            ("knee_damping_n_s_per_m", self.knee_damping_n_s_per_m),
            ("attitude_integral_gain_n_m_per_rad_s", self.attitude_integral_gain_n_m_per_rad_s),
            ("min_compression_s", self.min_compression_s),
            ("liftoff_debounce_s", self.liftoff_debounce_s),
            ("speed_integral_gain_s", self.speed_integral_gain_s),
            ("placement_bias_limit_m", self.placement_bias_limit_m),
            ("foot_impact_compensation", self.foot_impact_compensation),
        ];
        if self.touchdown_max_rise_rate_m_per_s.is_nan() {
            return Err(RaibertParamsError::OutOfRange {
                name: "touchdown_max_rise_rate_m_per_s",
                value: self.touchdown_max_rise_rate_m_per_s,
            });
        }
        for (name, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(RaibertParamsError::OutOfRange { name, value });
            }
        }
        if self.foot_mass_kg >= self.total_mass_kg {
            return Err(RaibertParamsError::OutOfRange { name: "foot_mass_kg", value: self.foot_mass_kg });
        }
        let [lo, hi] = self.setpoint_range_m;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(RaibertParamsError::OutOfRange { name: "setpoint_range_m", value: hi });
        }
        self.schedule.validate()?;
        Ok(())
    }
}

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct HopOutput {
    /// Phase after this step.
    pub phase: Phase,
    /// Hip torque on the leg, N m.
    pub hip_torque_n_m: f64,
    /// Knee stiffness `K*`, N/m (AMASC impedance command / ideal `k`).
    pub knee_stiffness_n_per_m: f64,
    /// Knee damping `b*`, N s/m.
    pub knee_damping_n_s_per_m: f64,
    /// Knee set-point `x2*` (ideal `s`), m.
    pub knee_setpoint_m: f64,
    /// Desired leg angle in flight, rad.
    pub leg_angle_target_rad: f64,
    /// Energy asked at the last bottom, J (`ΔE`).
    pub energy_request_j: f64,
}

/// Everything the controller remembers.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RaibertState {
    /// Phase.
    pub phase: Phase,
    /// Time since the first step, s.
    pub time_s: f64,
    /// Time the phase began, s.
    pub phase_start_s: f64,
    /// Last touchdown time, s.
    pub touchdown_s: f64,
    /// Last measured stance duration `T_s`, s (0 = none yet).
    pub stance_duration_s: f64,
    /// Last stride, touchdown to touchdown, s (0 = none yet).
    #[serde(default)]
    pub stride_duration_s: f64,
    /// Centre-of-mass forward speed on the last flight tick without contact, m/s (the touchdown
    /// tick's own speed already has part of the foot impact in it).
    #[serde(default)]
    pub flight_speed_m_per_s: f64,
    /// Knee set-point now, m.
    pub setpoint_m: f64,
    /// Leg stiffness latched for the current hop, N/m (0 = not yet).
    pub stiffness_n_per_m: f64,
    /// `Ê_loss`, J.
    pub loss_estimate_j: f64,
    /// Highest body height of the current flight, m.
    pub flight_max_height_m: f64,
    /// Apex energy `M g z_com + ½ M v_x²` at the highest point of the current flight, J.
    pub flight_apex_energy_j: f64,
    /// Energy target of the last thrust, J (0 = none yet).
    pub last_target_energy_j: f64,
    /// `ΔE` of the last thrust, J.
    pub last_energy_request_j: f64,
    /// Completed hops (lift-offs).
    pub hops: u64,
    /// Apex height of the last completed flight, m.
    pub last_apex_height_m: f64,
    /// Foot-placement bias from the per-hop speed-error integral, m.
    pub placement_bias_m: f64,
    /// Stance attitude integral `k_i ∫ (θ − θ*) dt` over the stances so far, N m.
    #[serde(default)]
    pub attitude_integral_n_m: f64,
    /// Time the foot has been off the ground during compression, s.
    pub contact_lost_s: f64,
    /// Terrain schedule.
    pub schedule: StiffnessScheduleState,
}

/// Why a step was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RaibertError {
    /// `dt_s` not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    BadTimeStep {
        /// s.
        dt_s: f64,
    },
    /// Non-finite measurement or command.
    #[error("{field} is not finite: {value}")]
    NonFinite {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
}

/// The controller.
#[derive(Debug, Clone, Default)]
pub struct RaibertController {
    state: RaibertState,
    schedule: StiffnessSchedule,
}

impl RaibertController {
    /// Fresh controller (flight).
    pub fn new() -> Self {
        Self::default()
    }

    /// Snapshot.
    pub fn snapshot(&self) -> RaibertState {
        let mut s = self.state;
        s.schedule = self.schedule.snapshot();
        s
    }

    /// Restore.
    pub fn restore(&mut self, state: RaibertState) {
        self.schedule.restore(state.schedule);
        self.state = state;
    }

    /// Leg correction `ρ̂ = K̂_leg / K_small` of the schedule (1 before any fit).
    pub fn leg_stiffness_ratio(&self) -> f64 {
        self.schedule.leg_ratio()
    }

    /// Latest ground estimate, N/m.
    pub fn ground_stiffness_estimate_n_per_m(&self) -> Option<f64> {
        self.schedule.ground().map(|g| g.stiffness_n_per_m)
    }

    fn apex_energy(p: &RaibertParams, apex_height_m: f64, speed: f64) -> f64 {
        let m = p.total_mass_kg;
        let z_com = apex_height_m - p.foot_mass_kg / m * p.leg_rest_length_m;
        m * p.gravity_m_per_s2 * z_com + 0.5 * m * speed * speed
    }

    /// One control step (linear knee model: `K = m.knee_stiffness_n_per_m`).
    pub fn step(&mut self, m: &HopMeasurement, cmd: &HopCommand, p: &RaibertParams, dt_s: f64) -> Result<HopOutput, RaibertError> {
        self.step_with_knee(m, &KneeSpringMeasurement::default(), cmd, p, dt_s)
    }

    /// One control step with the knee spring's measured force, tangent stiffness and energy: the
    /// bottom's energy balance and set-point step use them (exact for a nonlinear knee such as
    /// the AMASC), and the schedule's leg correction fits them.
    pub fn step_with_knee(
        &mut self,
        m: &HopMeasurement,
        knee: &KneeSpringMeasurement,
        cmd: &HopCommand,
        p: &RaibertParams,
        dt_s: f64,
    ) -> Result<HopOutput, RaibertError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(RaibertError::BadTimeStep { dt_s });
        }
        for (field, value) in [
            ("body_height_m", m.body_height_m),
            ("body_velocity_x", m.body_velocity_m_per_s[0]),
            ("body_velocity_z", m.body_velocity_m_per_s[1]),
            ("body_pitch_rad", m.body_pitch_rad),
            ("body_pitch_rate_rad_per_s", m.body_pitch_rate_rad_per_s),
            ("com_height_m", m.com_height_m),
            ("com_velocity_x", m.com_velocity_m_per_s[0]),
            ("com_velocity_z", m.com_velocity_m_per_s[1]),
            ("leg_angle_rad", m.leg_angle_rad),
            ("leg_angle_rate_rad_per_s", m.leg_angle_rate_rad_per_s),
            ("leg_length_m", m.leg_length_m),
            ("leg_extension_m", m.leg_extension_m),
            ("leg_extension_rate_m_per_s", m.leg_extension_rate_m_per_s),
            ("knee_setpoint_m", m.knee_setpoint_m),
            ("knee_stiffness_n_per_m", m.knee_stiffness_n_per_m),
            ("foot_normal_force_n", m.foot_normal_force_n),
            ("foot_penetration_m", m.foot_penetration_m),
            ("foot_penetration_rate_m_per_s", m.foot_penetration_rate_m_per_s),
            ("apex_height_m", cmd.apex_height_m),
            ("forward_speed_m_per_s", cmd.forward_speed_m_per_s),
            ("command.body_pitch_rad", cmd.body_pitch_rad),
            ("knee.force_n", knee.force_n),
            ("knee.tangent_stiffness_n_per_m", knee.tangent_stiffness_n_per_m),
            ("knee.energy_j", knee.energy_j),
        ] {
            if !value.is_finite() {
                return Err(RaibertError::NonFinite { field, value });
            }
        }
        let s = &mut self.state;
        s.time_s += dt_s;
        let t = s.time_s;
        if s.stiffness_n_per_m <= 0.0 {
            s.stiffness_n_per_m = self.schedule.leg_stiffness_n_per_m(&p.schedule);
        }
        let mass = p.total_mass_kg;
        let g = p.gravity_m_per_s2;

        // Phase transitions.
        match s.phase {
            Phase::Flight => {
                if m.body_height_m > s.flight_max_height_m {
                    s.flight_max_height_m = m.body_height_m;
                    s.flight_apex_energy_j = mass * g * m.com_height_m + 0.5 * mass * m.com_velocity_m_per_s[0].powi(2);
                }
                if !m.in_contact {
                    s.flight_speed_m_per_s = m.com_velocity_m_per_s[0];
                }
                if m.in_contact && m.com_velocity_m_per_s[1] <= p.touchdown_max_rise_rate_m_per_s {
                    // Apex of the flight just ended: learn the loss against the last target.
                    if s.last_target_energy_j > 0.0 && s.flight_max_height_m > 0.0 {
                        let err = s.last_target_energy_j - s.flight_apex_energy_j;
                        s.loss_estimate_j =
                            (s.loss_estimate_j + p.loss_adaptation_gain * err).clamp(-p.loss_estimate_limit_j, p.loss_estimate_limit_j);
                    }
                    if s.flight_max_height_m > 0.0 {
                        s.last_apex_height_m = s.flight_max_height_m;
                    }
                    let ev = s.flight_speed_m_per_s - cmd.forward_speed_m_per_s;
                    if ev.abs() < p.speed_integral_window_m_per_s {
                        s.placement_bias_m =
                            (s.placement_bias_m + p.speed_integral_gain_s * ev).clamp(-p.placement_bias_limit_m, p.placement_bias_limit_m);
                    }
                    s.phase = Phase::Compression;
                    s.phase_start_s = t;
                    if s.hops > 0 {
                        s.stride_duration_s = t - s.touchdown_s;
                    }
                    s.touchdown_s = t;
                    s.contact_lost_s = 0.0;
                }
            }
            Phase::Compression => {
                // A foot rebound right after touchdown is not a lift-off: only a contact loss
                // longer than `liftoff_debounce_s` aborts the stance.
                if m.in_contact {
                    s.contact_lost_s = 0.0;
                } else {
                    s.contact_lost_s += dt_s;
                }
                if s.contact_lost_s > p.liftoff_debounce_s {
                    s.phase = Phase::Flight;
                    s.phase_start_s = t;
                    s.flight_max_height_m = f64::NEG_INFINITY;
                } else if m.in_contact && t - s.phase_start_s >= p.min_compression_s && m.leg_extension_rate_m_per_s >= 0.0 {
                    // Bottom: seed 001 §4.3, exactly the energy for the commanded apex and speed.
                    let k = m.knee_stiffness_n_per_m.max(1.0);
                    // Ground spring energy ½ k_g p² = ½ F_n p from this stance's own force and
                    // penetration (at the bottom ṗ ≈ 0): the estimate k̂_g is the LAST stance's,
                    // wrong by 30× on the first stance after a terrain change (issue 6: it asked
                    // −457 J on the first soft stance and the gait broke).
                    let ground_u = if m.foot_normal_force_n > 0.0 && m.foot_penetration_m > 0.0 {
                        0.5 * m.foot_normal_force_n * m.foot_penetration_m
                    } else {
                        0.0
                    };
                    let v2 = m.com_velocity_m_per_s[0].powi(2) + m.com_velocity_m_per_s[1].powi(2);
                    let defl = m.leg_extension_m - m.knee_setpoint_m;
                    // Knee: measured force/energy of a nonlinear spring, else linear in K.
                    let (knee_u, knee_f, knee_kt) = if knee.valid && knee.tangent_stiffness_n_per_m > 0.0 {
                        (knee.energy_j, knee.force_n, knee.tangent_stiffness_n_per_m)
                    } else {
                        (0.5 * k * defl * defl, -k * defl, k)
                    };
                    let e_now = 0.5 * mass * v2 + mass * g * m.com_height_m + knee_u + ground_u;
                    let target = Self::apex_energy(p, cmd.apex_height_m, cmd.forward_speed_m_per_s);
                    let de = target + s.loss_estimate_j - e_now;
                    // Set-point step δ with F δ + ½ K_t δ² = ΔE (linear: ½ K ((e−s₁)² − (e−s₀)²)).
                    let disc = knee_f * knee_f + 2.0 * knee_kt * de;
                    let delta = (disc.max(0.0).sqrt() - knee_f) / knee_kt;
                    let s1 = m.knee_setpoint_m + delta;
                    let [lo, hi] = p.setpoint_range_m;
                    s.setpoint_m = s1.clamp(lo, hi);
                    s.last_target_energy_j = target;
                    s.last_energy_request_j = de;
                    s.phase = Phase::Thrust;
                    s.phase_start_s = t;
                }
            }
            Phase::Thrust => {
                if !m.in_contact {
                    s.phase = Phase::Flight;
                    s.phase_start_s = t;
                    s.stance_duration_s = t - s.touchdown_s;
                    s.hops += 1;
                    s.flight_max_height_m = f64::NEG_INFINITY;
                    s.flight_apex_energy_j = 0.0;
                    self.schedule.liftoff(&p.schedule);
                    // New stiffness only now, in flight.
                    s.stiffness_n_per_m = self.schedule.leg_stiffness_n_per_m(&p.schedule);
                }
            }
        }
        if s.phase != Phase::Flight {
            self.schedule.stance_sample(&p.schedule, m.foot_normal_force_n, m.foot_penetration_m, m.foot_penetration_rate_m_per_s);
            if m.in_contact {
                let compression = m.knee_setpoint_m - m.leg_extension_m;
                let force = if knee.valid { knee.force_n } else { m.knee_stiffness_n_per_m * compression };
                self.schedule.leg_sample(force, compression, m.knee_stiffness_n_per_m);
            }
        }

        let lim = p.hip_torque_limit_n_m;
        let mut out = HopOutput {
            phase: s.phase,
            knee_stiffness_n_per_m: s.stiffness_n_per_m,
            knee_damping_n_s_per_m: p.knee_damping_n_s_per_m,
            energy_request_j: s.last_energy_request_j,
            ..HopOutput::default()
        };
        match s.phase {
            Phase::Flight => {
                // Set-point back to rest for the next touchdown.
                let step = p.setpoint_return_rate_m_per_s * dt_s;
                s.setpoint_m -= s.setpoint_m.clamp(-step, step);
                let ts = if s.stance_duration_s > 0.0 { s.stance_duration_s } else { p.initial_stance_duration_s };
                let v = m.com_velocity_m_per_s[0];
                let l = m.leg_length_m.max(0.1 * p.leg_rest_length_m);
                // Foot-impact term (see `foot_impact_compensation`); before the first stride is
                // measured, the stride is T_s plus the ballistic flight to the commanded apex.
                let eps = (p.foot_mass_kg / mass).min(1.0) * p.foot_impact_compensation;
                let t_stride = if s.stride_duration_s > 0.0 {
                    s.stride_duration_s
                } else {
                    ts + 2.0 * (2.0 * (cmd.apex_height_m - p.leg_rest_length_m).max(0.0) / g).sqrt()
                };
                let xf = (1.0 - eps) * v * ts / 2.0 - eps * v * l / (g * t_stride)
                    + p.speed_gain_s * (v - cmd.forward_speed_m_per_s).clamp(-p.speed_error_limit_m_per_s, p.speed_error_limit_m_per_s)
                    + s.placement_bias_m;
                let target = (xf / l).clamp(-1.0, 1.0).asin().clamp(-p.max_leg_angle_rad, p.max_leg_angle_rad);
                out.leg_angle_target_rad = target;
                out.hip_torque_n_m = (p.flight_angle_gain_n_m_per_rad * (target - m.leg_angle_rad)
                    - p.flight_rate_gain_n_m_s_per_rad * m.leg_angle_rate_rad_per_s)
                    .clamp(-lim, lim);
            }
            Phase::Compression | Phase::Thrust => {
                out.leg_angle_target_rad = m.leg_angle_rad;
                let e = m.body_pitch_rad - cmd.body_pitch_rad;
                s.attitude_integral_n_m =
                    (s.attitude_integral_n_m + p.attitude_integral_gain_n_m_per_rad_s * e * dt_s).clamp(-0.5 * lim, 0.5 * lim);
                out.hip_torque_n_m = (p.attitude_gain_n_m_per_rad * e
                    + p.attitude_rate_gain_n_m_s_per_rad * m.body_pitch_rate_rad_per_s
                    + s.attitude_integral_n_m)
                    .clamp(-lim, lim);
            }
        }
        out.knee_setpoint_m = s.setpoint_m;
        Ok(out)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_input_is_refused() {
        let p = RaibertParams::default();
        p.validate().unwrap();
        let mut c = RaibertController::new();
        let before = c.snapshot();
        let m = HopMeasurement { body_height_m: f64::NAN, ..HopMeasurement::default() };
        assert!(c.step(&m, &HopCommand::default(), &p, 1e-3).is_err());
        assert!(c.step(&HopMeasurement::default(), &HopCommand::default(), &p, 0.0).is_err());
        assert_eq!(c.snapshot(), before);
        let bad = RaibertParams { total_mass_kg: -1.0, ..p };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn exact_energy_setpoint_for_ideal_spring() {
        // At the bottom, the set-point jump adds ΔE to ½ K (e − s)².
        let p = RaibertParams { loss_adaptation_gain: 0.0, ..RaibertParams::default() };
        let mut c = RaibertController::new();
        let cmd = HopCommand::default();
        let mut m = HopMeasurement {
            body_height_m: 1.0,
            com_height_m: 0.95,
            leg_length_m: 0.92,
            leg_extension_m: -0.08,
            leg_extension_rate_m_per_s: -0.1,
            knee_stiffness_n_per_m: 1.0e4,
            in_contact: true,
            ..HopMeasurement::default()
        };
        c.step(&m, &cmd, &p, 1e-3).unwrap();
        for _ in 0..20 {
            c.step(&m, &cmd, &p, 1e-3).unwrap();
        }
        m.leg_extension_rate_m_per_s = 0.0;
        let out = c.step(&m, &cmd, &p, 1e-3).unwrap();
        assert_eq!(out.phase, Phase::Thrust);
        let k = 1.0e4;
        let gained = 0.5 * k * (m.leg_extension_m - out.knee_setpoint_m).powi(2) - 0.5 * k * m.leg_extension_m.powi(2);
        assert!((gained - out.energy_request_j).abs() < 1e-9, "{gained} vs {}", out.energy_request_j);
    }

    #[test]
    fn exact_energy_setpoint_for_measured_nonlinear_knee() {
        // A hardening knee: the step δ solves F δ + ½ K_t δ² = ΔE with the measured F, K_t.
        let p = RaibertParams { loss_adaptation_gain: 0.0, ..RaibertParams::default() };
        let mut c = RaibertController::new();
        let cmd = HopCommand::default();
        let mut m = HopMeasurement {
            body_height_m: 1.0,
            com_height_m: 0.95,
            leg_length_m: 0.92,
            leg_extension_m: -0.08,
            leg_extension_rate_m_per_s: -0.1,
            knee_stiffness_n_per_m: 1.0e4,
            in_contact: true,
            ..HopMeasurement::default()
        };
        let knee = KneeSpringMeasurement { force_n: 1200.0, tangent_stiffness_n_per_m: 2.5e4, energy_j: 45.0, valid: true };
        for _ in 0..21 {
            c.step_with_knee(&m, &knee, &cmd, &p, 1e-3).unwrap();
        }
        m.leg_extension_rate_m_per_s = 0.0;
        let out = c.step_with_knee(&m, &knee, &cmd, &p, 1e-3).unwrap();
        assert_eq!(out.phase, Phase::Thrust);
        let d = out.knee_setpoint_m - m.knee_setpoint_m;
        let gained = knee.force_n * d + 0.5 * knee.tangent_stiffness_n_per_m * d * d;
        assert!((gained - out.energy_request_j).abs() < 1e-9, "{gained} vs {}", out.energy_request_j);
        // E_now used the measured 45 J, not ½ K Δx² = 32 J.
        let m_tot = p.total_mass_kg;
        let target = m_tot * p.gravity_m_per_s2 * (1.1 - p.foot_mass_kg / m_tot);
        let e_now = m_tot * p.gravity_m_per_s2 * 0.95 + 45.0;
        assert!((out.energy_request_j - (target - e_now)).abs() < 1e-9);
    }

    #[test]
    fn placement_speed_correction_is_limited() {
        // In flight at v = 2 m/s: a command of 0 asks for the same correction as 2 − 0.75 m/s.
        let p = RaibertParams { foot_impact_compensation: 0.0, ..RaibertParams::default() };
        let m = HopMeasurement {
            com_velocity_m_per_s: [2.0, 0.0],
            leg_length_m: 1.0,
            knee_stiffness_n_per_m: 1.0e4,
            ..HopMeasurement::default()
        };
        let target = |v_cmd: f64| {
            let cmd = HopCommand { forward_speed_m_per_s: v_cmd, ..HopCommand::default() };
            RaibertController::new().step(&m, &cmd, &p, 1e-3).unwrap().leg_angle_target_rad
        };
        let neutral = 2.0 * p.initial_stance_duration_s / 2.0;
        assert!((target(0.0) - (neutral + p.speed_gain_s * 0.75).asin()).abs() < 1e-12);
        assert_eq!(target(0.0), target(1.25));
        assert!((target(1.5) - (neutral + p.speed_gain_s * 0.5).asin()).abs() < 1e-12);
    }

    #[test]
    fn touchdown_ignored_while_rising() {
        let p = RaibertParams::default();
        let mut c = RaibertController::new();
        let m = HopMeasurement {
            in_contact: true,
            com_velocity_m_per_s: [0.0, 0.9],
            leg_length_m: 1.0,
            knee_stiffness_n_per_m: 1.0e4,
            ..HopMeasurement::default()
        };
        let out = c.step(&m, &HopCommand::default(), &p, 1e-3).unwrap();
        assert_eq!(out.phase, Phase::Flight);
        let m = HopMeasurement { com_velocity_m_per_s: [0.0, -0.5], ..m };
        let out = c.step(&m, &HopCommand::default(), &p, 1e-3).unwrap();
        assert_eq!(out.phase, Phase::Compression);
    }
}
