//! The coupled oscillators of seed 002 eq. (1), the joint maps of eqs. (2)–(5) and the
//! parameter smoothing of eq. (6), as one pure stepper.

use crate::gait::{psi_from_offsets, GaitCommand, NUM_LEGS};
use crate::params::{CpgParams, ParamsError, PerLeg};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};
use thiserror::Error;

/// The paper's CPG rate, Hz (§III: "runs at 100 Hz on the microcontroller").
pub const PAPER_RATE_HZ: f64 = 100.0;
/// Step of the paper's rate, s.
pub const PAPER_DT_S: f64 = 1.0 / PAPER_RATE_HZ;
/// Longest accepted step, s (RK4 stability with α_φ ≤ 10, see `MAX_PHASE_COUPLING_GAIN_PER_S`).
pub const MAX_DT_S: f64 = 0.05;

/// Wraps into [0, 2π). `rem_euclid` alone can return exactly 2π for tiny negative inputs.
pub fn wrap_phase(x: f64) -> f64 {
    let r = x.rem_euclid(TAU);
    if r >= TAU {
        0.0
    } else {
        r
    }
}

/// Wraps into [−π, π) (so a difference of exactly −π keeps the paper's sign).
pub fn wrap_pi(x: f64) -> f64 {
    wrap_phase(x + PI) - PI
}

/// φ^h of eq. (3): φ/(2d) in stance (φ < 2πd), (φ − 2πd)/(2(1 − d)) + π in swing.
pub fn hip_phase(phase_rad: f64, duty_factor: f64) -> f64 {
    let stance_end = TAU * duty_factor;
    if phase_rad < stance_end {
        phase_rad / (2.0 * duty_factor)
    } else {
        (phase_rad - stance_end) / (2.0 * (1.0 - duty_factor)) + PI
    }
}

/// θ^h of eq. (2), rad: a^h cos(φ^h) + o^h.
pub fn hip_angle_rad(phase_rad: f64, duty_factor: f64, amplitude_rad: f64, offset_rad: f64) -> f64 {
    amplitude_rad * hip_phase(phase_rad, duty_factor).cos() + offset_rad
}

/// φ^k of eq. (5): retracted (1) when 2π(d + o_r(1 − d)) < φ < 2π, else 0.
pub fn knee_retracted(phase_rad: f64, duty_factor: f64, retraction_timing_fraction: f64) -> bool {
    let start = TAU * (duty_factor + retraction_timing_fraction * (1.0 - duty_factor));
    start < phase_rad && phase_rad < TAU
}

/// θ^k of eq. (4), rad: a^k φ^k + o^k.
pub fn knee_angle_rad(phase_rad: f64, duty_factor: f64, retraction_timing_fraction: f64, amplitude_rad: f64, offset_rad: f64) -> f64 {
    let on = knee_retracted(phase_rad, duty_factor, retraction_timing_fraction);
    amplitude_rad * if on { 1.0 } else { 0.0 } + offset_rad
}

/// Stance is the first branch of eq. (3): φ < 2πd.
pub fn in_stance(phase_rad: f64, duty_factor: f64) -> bool {
    phase_rad < TAU * duty_factor
}

/// The smoothed values p of eq. (6) (the paper's p = [f, d, o_r, a^h, a^k, o^h, o^k]) plus
/// the smoothed per-leg offsets θ that define ψ (ψ_ij = θ_j − θ_i; Tendon's extension).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothedParams {
    /// f, Hz.
    pub frequency_hz: f64,
    /// d.
    pub duty_factor: f64,
    /// o_r.
    pub knee_retraction_timing_fraction: f64,
    /// a^h_i, rad.
    pub hip_amplitude_rad: PerLeg,
    /// o^h_i, rad.
    pub hip_offset_rad: PerLeg,
    /// a^k_i, rad.
    pub knee_amplitude_rad: PerLeg,
    /// o^k_i, rad.
    pub knee_offset_rad: PerLeg,
    /// θ_i, rad, kept in [−π, π) (only differences inside sin matter).
    pub phase_offsets_rad: [f64; NUM_LEGS],
}

impl SmoothedParams {
    fn at_target(params: &CpgParams, command: &GaitCommand) -> Self {
        Self {
            frequency_hz: params.frequency_hz,
            duty_factor: params.duty_factor,
            knee_retraction_timing_fraction: params.knee_retraction_timing_fraction,
            hip_amplitude_rad: params.hip_amplitude_rad,
            hip_offset_rad: params.hip_offset_rad,
            knee_amplitude_rad: params.knee_amplitude_rad,
            knee_offset_rad: params.knee_offset_rad,
            phase_offsets_rad: command.gait.phase_offsets_rad().map(wrap_pi),
        }
    }
}

/// Everything a [`Cpg`] carries between steps; `restore(snapshot())` continues bit-exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CpgState {
    /// φ_i, rad, in [0, 2π).
    pub phases_rad: [f64; NUM_LEGS],
    /// p of eq. (6) and θ.
    pub smoothed: SmoothedParams,
}

/// One step's commands, in leg order FL, FR, RL, RR.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CpgOutput {
    /// θ^h_i of eq. (2), rad, positive = forward.
    pub hip_rad: [f64; NUM_LEGS],
    /// θ^k_i of eq. (4), rad, positive = retract.
    pub knee_rad: [f64; NUM_LEGS],
    /// φ_i, rad, in [0, 2π).
    pub phases_rad: [f64; NUM_LEGS],
    /// φ_i < 2πd.
    pub stance: [bool; NUM_LEGS],
    /// The smoothed d these commands used.
    pub duty_factor: f64,
    /// The smoothed f at the end of the step, Hz.
    pub frequency_hz: f64,
}

impl CpgOutput {
    /// The 8 joint commands, rad: hips FL, FR, RL, RR, then knees FL, FR, RL, RR.
    pub fn joint_commands_rad(&self) -> [f64; 2 * NUM_LEGS] {
        let mut out = [0.0; 2 * NUM_LEGS];
        out[..NUM_LEGS].copy_from_slice(&self.hip_rad);
        out[NUM_LEGS..].copy_from_slice(&self.knee_rad);
        out
    }
}

/// Why [`Cpg::try_step`] refused; the CPG state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum StepError {
    /// The parameters fail [`CpgParams::validate`].
    #[error("invalid CPG parameters: {0}")]
    InvalidParams(#[from] ParamsError),
    /// dt is NaN, infinite, ≤ 0 or longer than [`MAX_DT_S`].
    #[error("time step {dt_s} s is outside (0, {max_dt_s}] s")]
    InvalidTimeStep { dt_s: f64, max_dt_s: f64 },
}

/// Why [`Cpg::restore`] or [`Cpg::from_state`] refused; the CPG state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum RestoreError {
    /// A phase is not in [0, 2π).
    #[error("phase of leg {leg} is {phase_rad} rad, not in [0, 2π)")]
    PhaseOutOfRange { leg: usize, phase_rad: f64 },
    /// An offset θ is not finite.
    #[error("phase offset of leg {leg} is {value} rad, not finite")]
    NonFiniteOffset { leg: usize, value: f64 },
    /// The smoothed parameters are invalid (same ranges as [`CpgParams::validate`]).
    #[error("invalid smoothed parameters: {0}")]
    InvalidParams(#[from] ParamsError),
}

/// Why [`Cpg::new`] or [`Cpg::with_phases`] refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum NewCpgError {
    /// The parameters fail [`CpgParams::validate`].
    #[error("invalid CPG parameters: {0}")]
    InvalidParams(#[from] ParamsError),
    /// An initial phase is not finite.
    #[error("initial phase of leg {leg} is {phase_rad}, not finite")]
    NonFinitePhase { leg: usize, phase_rad: f64 },
}

/// The CPG of seed 002 §III. State: four phases and the smoothed parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Cpg {
    state: CpgState,
}

/// φ̇_i of eq. (1) with ψ_ij = θ_j − θ_i and c_ij = 1 − δ_ij:
/// 2πf + α_φ Σ_{j≠i} sin((φ_j − θ_j) − (φ_i − θ_i)). Each pair's sine is computed once.
fn phase_rates(phi: &[f64; NUM_LEGS], theta: &[f64; NUM_LEGS], f_hz: f64, alpha: f64) -> [f64; NUM_LEGS] {
    let u = [phi[0] - theta[0], phi[1] - theta[1], phi[2] - theta[2], phi[3] - theta[3]];
    let omega = TAU * f_hz;
    let mut rate = [omega; NUM_LEGS];
    for i in 0..NUM_LEGS {
        for j in (i + 1)..NUM_LEGS {
            let s = alpha * (u[j] - u[i]).sin();
            rate[i] += s;
            rate[j] -= s;
        }
    }
    rate
}

/// Eq. (1) read literally with a full ψ matrix; the reference the fast form is tested against.
pub fn phase_rates_eq1(
    phases_rad: &[f64; NUM_LEGS],
    psi_rad: &[[f64; NUM_LEGS]; NUM_LEGS],
    frequency_hz: f64,
    phase_coupling_gain_per_s: f64,
) -> [f64; NUM_LEGS] {
    let mut rate = [0.0; NUM_LEGS];
    for (i, r) in rate.iter_mut().enumerate() {
        *r = TAU * frequency_hz;
        for j in 0..NUM_LEGS {
            let c_ij = if i == j { 0.0 } else { 1.0 };
            *r += phase_coupling_gain_per_s * c_ij * (phases_rad[j] - phases_rad[i] - psi_rad[i][j]).sin();
        }
    }
    rate
}

impl Cpg {
    /// Starts locked in `command.gait` (phases θ_i wrapped to [0, 2π)) with p = p_d.
    pub fn new(params: &CpgParams, command: &GaitCommand) -> Result<Self, NewCpgError> {
        let phases = command.gait.phase_offsets_rad().map(wrap_phase);
        Self::with_phases(params, command, phases)
    }

    /// Starts at the given phases (wrapped to [0, 2π)) with p = p_d and ψ = ψ(gait).
    pub fn with_phases(params: &CpgParams, command: &GaitCommand, phases_rad: [f64; NUM_LEGS]) -> Result<Self, NewCpgError> {
        params.validate()?;
        for (leg, &p) in phases_rad.iter().enumerate() {
            if !p.is_finite() {
                return Err(NewCpgError::NonFinitePhase { leg, phase_rad: p });
            }
        }
        Ok(Self { state: CpgState { phases_rad: phases_rad.map(wrap_phase), smoothed: SmoothedParams::at_target(params, command) } })
    }

    /// Builds a CPG from a snapshot.
    pub fn from_state(state: CpgState) -> Result<Self, RestoreError> {
        validate_state(&state)?;
        Ok(Self { state })
    }

    /// The full state, for a mid-bag replay.
    pub fn snapshot(&self) -> CpgState {
        self.state
    }

    /// Replaces the state with a snapshot after checking it.
    pub fn restore(&mut self, state: CpgState) -> Result<(), RestoreError> {
        validate_state(&state)?;
        self.state = state;
        Ok(())
    }

    /// Current phases φ_i, rad, in [0, 2π).
    pub fn phases_rad(&self) -> [f64; NUM_LEGS] {
        self.state.phases_rad
    }

    /// Current (smoothed) p and θ.
    pub fn smoothed(&self) -> &SmoothedParams {
        &self.state.smoothed
    }

    /// Current (smoothed) ψ matrix, rad.
    pub fn psi_matrix_rad(&self) -> [[f64; NUM_LEGS]; NUM_LEGS] {
        psi_from_offsets(&self.state.smoothed.phase_offsets_rad)
    }

    /// Advances by `dt_s` (the paper: 0.01 s) and returns the joint commands at the end of the
    /// step. Invalid input (see [`StepError`]) leaves the state unchanged and returns the
    /// current commands; use [`Cpg::try_step`] to see why.
    pub fn step(&mut self, params: &CpgParams, command: &GaitCommand, dt_s: f64) -> CpgOutput {
        match self.try_step(params, command, dt_s) {
            Ok(out) => out,
            Err(_) => self.output(),
        }
    }

    /// [`Cpg::step`] that says why it refused.
    ///
    /// Method: eq. (6) is linear, so over the step p(τ) = p_d + (p₀ − p_d) e^{−α_p τ} exactly
    /// (p_d held); eq. (1) is integrated with classic RK4 whose stages read f and θ from that
    /// exact solution at τ = 0, dt/2, dt. θ moves toward the target by the shortest way
    /// (difference wrapped to [−π, π)), so a gait switch never slips a full cycle.
    pub fn try_step(&mut self, params: &CpgParams, command: &GaitCommand, dt_s: f64) -> Result<CpgOutput, StepError> {
        if !(dt_s > 0.0 && dt_s <= MAX_DT_S) {
            return Err(StepError::InvalidTimeStep { dt_s, max_dt_s: MAX_DT_S });
        }
        params.validate()?;
        let alpha_p = params.smoothing_rate_per_s;
        let alpha_phi = params.phase_coupling_gain_per_s;
        let s0 = self.state.smoothed;

        // Remaining fraction of the initial error after τ: e^{−α_p τ}.
        let keep_half = (-alpha_p * 0.5 * dt_s).exp();
        let keep_full = (-alpha_p * dt_s).exp();

        let f_at = |keep: f64| params.frequency_hz + (s0.frequency_hz - params.frequency_hz) * keep;
        let gait_theta = command.gait.phase_offsets_rad();
        let mut theta_target = [0.0; NUM_LEGS];
        for i in 0..NUM_LEGS {
            theta_target[i] = s0.phase_offsets_rad[i] + wrap_pi(gait_theta[i] - s0.phase_offsets_rad[i]);
        }
        let theta_at = |keep: f64| {
            let mut t = [0.0; NUM_LEGS];
            for i in 0..NUM_LEGS {
                t[i] = theta_target[i] + (s0.phase_offsets_rad[i] - theta_target[i]) * keep;
            }
            t
        };

        let (f0, f_half, f1) = (s0.frequency_hz, f_at(keep_half), f_at(keep_full));
        let (th0, th_half, th1) = (s0.phase_offsets_rad, theta_at(keep_half), theta_at(keep_full));

        let phi0 = self.state.phases_rad;
        let add = |a: &[f64; NUM_LEGS], k: &[f64; NUM_LEGS], h: f64| [a[0] + h * k[0], a[1] + h * k[1], a[2] + h * k[2], a[3] + h * k[3]];
        let k1 = phase_rates(&phi0, &th0, f0, alpha_phi);
        let k2 = phase_rates(&add(&phi0, &k1, 0.5 * dt_s), &th_half, f_half, alpha_phi);
        let k3 = phase_rates(&add(&phi0, &k2, 0.5 * dt_s), &th_half, f_half, alpha_phi);
        let k4 = phase_rates(&add(&phi0, &k3, dt_s), &th1, f1, alpha_phi);
        let mut phi1 = [0.0; NUM_LEGS];
        for i in 0..NUM_LEGS {
            phi1[i] = wrap_phase(phi0[i] + dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }

        let relax = |p0: f64, pd: f64| pd + (p0 - pd) * keep_full;
        let relax_legs = |p0: PerLeg, pd: PerLeg| {
            let (a, b) = (p0.to_array(), pd.to_array());
            PerLeg::from_array([relax(a[0], b[0]), relax(a[1], b[1]), relax(a[2], b[2]), relax(a[3], b[3])])
        };
        self.state = CpgState {
            phases_rad: phi1,
            smoothed: SmoothedParams {
                frequency_hz: f1,
                duty_factor: relax(s0.duty_factor, params.duty_factor),
                knee_retraction_timing_fraction: relax(s0.knee_retraction_timing_fraction, params.knee_retraction_timing_fraction),
                hip_amplitude_rad: relax_legs(s0.hip_amplitude_rad, params.hip_amplitude_rad),
                hip_offset_rad: relax_legs(s0.hip_offset_rad, params.hip_offset_rad),
                knee_amplitude_rad: relax_legs(s0.knee_amplitude_rad, params.knee_amplitude_rad),
                knee_offset_rad: relax_legs(s0.knee_offset_rad, params.knee_offset_rad),
                phase_offsets_rad: th1.map(wrap_pi),
            },
        };
        Ok(self.output())
    }

    /// Joint commands of eqs. (2)–(5) for the current state.
    pub fn output(&self) -> CpgOutput {
        let s = &self.state.smoothed;
        let d = s.duty_factor;
        let (a_h, o_h) = (s.hip_amplitude_rad.to_array(), s.hip_offset_rad.to_array());
        let (a_k, o_k) = (s.knee_amplitude_rad.to_array(), s.knee_offset_rad.to_array());
        let phi = self.state.phases_rad;
        let mut out = CpgOutput {
            hip_rad: [0.0; NUM_LEGS],
            knee_rad: [0.0; NUM_LEGS],
            phases_rad: phi,
            stance: [false; NUM_LEGS],
            duty_factor: d,
            frequency_hz: s.frequency_hz,
        };
        for i in 0..NUM_LEGS {
            out.hip_rad[i] = hip_angle_rad(phi[i], d, a_h[i], o_h[i]);
            out.knee_rad[i] = knee_angle_rad(phi[i], d, s.knee_retraction_timing_fraction, a_k[i], o_k[i]);
            out.stance[i] = in_stance(phi[i], d);
        }
        out
    }
}

fn validate_state(state: &CpgState) -> Result<(), RestoreError> {
    for (leg, &p) in state.phases_rad.iter().enumerate() {
        if !(0.0..TAU).contains(&p) {
            return Err(RestoreError::PhaseOutOfRange { leg, phase_rad: p });
        }
    }
    for (leg, &v) in state.smoothed.phase_offsets_rad.iter().enumerate() {
        if !v.is_finite() {
            return Err(RestoreError::NonFiniteOffset { leg, value: v });
        }
    }
    let s = &state.smoothed;
    // Reuse the parameter ranges; the gains are not part of the state.
    CpgParams {
        frequency_hz: s.frequency_hz,
        duty_factor: s.duty_factor,
        knee_retraction_timing_fraction: s.knee_retraction_timing_fraction,
        hip_amplitude_rad: s.hip_amplitude_rad,
        hip_offset_rad: s.hip_offset_rad,
        knee_amplitude_rad: s.knee_amplitude_rad,
        knee_offset_rad: s.knee_offset_rad,
        ..CpgParams::default()
    }
    .validate()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::Gait;

    #[test]
    fn fast_rates_equal_literal_eq1_for_every_gait() {
        let phi = [0.3, 2.9, 5.1, 1.7];
        for g in Gait::ALL {
            let fast = phase_rates(&phi, &g.phase_offsets_rad(), 2.5, 1.0);
            let lit = phase_rates_eq1(&phi, &g.psi_matrix_rad(), 2.5, 1.0);
            for i in 0..4 {
                assert!((fast[i] - lit[i]).abs() < 1e-12, "{g:?} leg {i}: {} vs {}", fast[i], lit[i]);
            }
        }
    }

    #[test]
    fn hip_map_eq3_is_continuous_and_spans_stance_then_swing() {
        let d = 0.6;
        assert_eq!(hip_phase(0.0, d), 0.0);
        assert!((hip_phase(TAU * d - 1e-12, d) - PI).abs() < 1e-9);
        assert_eq!(hip_phase(TAU * d, d), PI);
        assert!((hip_phase(TAU - 1e-12, d) - TAU).abs() < 1e-9);
        // Stance: hip from o + a (forward) to o − a (back).
        assert!((hip_angle_rad(0.0, d, 0.5, 0.1) - 0.6).abs() < 1e-12);
        assert!((hip_angle_rad(TAU * d, d, 0.5, 0.1) + 0.4).abs() < 1e-12);
    }

    #[test]
    fn knee_eq5_retracts_after_or_of_flight() {
        // d = 0.6, o_r = 0.5: retraction from 0.8 of the cycle to its end.
        let (d, o_r) = (0.6, 0.5);
        assert!(!knee_retracted(TAU * 0.79, d, o_r));
        assert!(knee_retracted(TAU * 0.81, d, o_r));
        assert!(knee_retracted(TAU * 0.999, d, o_r));
        assert!(!knee_retracted(0.0, d, o_r));
        assert_eq!(knee_angle_rad(TAU * 0.9, d, o_r, 1.5, -0.5), 1.0);
        assert_eq!(knee_angle_rad(TAU * 0.1, d, o_r, 1.5, -0.5), -0.5);
        // o_r = 1 never retracts.
        assert!(!knee_retracted(TAU * 0.9999, d, 1.0));
    }

    #[test]
    fn wrap_phase_never_returns_two_pi() {
        assert_eq!(wrap_phase(-1e-18), 0.0);
        assert_eq!(wrap_phase(TAU), 0.0);
        assert_eq!(wrap_pi(-PI), -PI);
        assert_eq!(wrap_pi(PI), -PI);
    }

    #[test]
    fn invalid_step_leaves_state_unchanged() {
        let p = CpgParams::default();
        let c = GaitCommand::default();
        let Ok(mut cpg) = Cpg::new(&p, &c) else { panic!("default params invalid") };
        let before = cpg.snapshot();
        assert_eq!(cpg.try_step(&p, &c, 0.0), Err(StepError::InvalidTimeStep { dt_s: 0.0, max_dt_s: MAX_DT_S }));
        let mut bad = p;
        bad.frequency_hz = -1.0;
        assert!(matches!(cpg.try_step(&bad, &c, 0.01), Err(StepError::InvalidParams(_))));
        let out = cpg.step(&bad, &c, f64::NAN);
        assert_eq!(cpg.snapshot(), before);
        assert_eq!(out.phases_rad, before.phases_rad);
    }
}
