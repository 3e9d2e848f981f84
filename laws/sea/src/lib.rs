//! Force control of the Bowden-cable SEA, seed 003 §4.3.2: the pure law (no DDS, no clock,
//! no I/O). The node binary (`src/main.rs`) only wires topics, parameters and timing to it.
//!
//! The force reference is turned into a spring-length reference `l_ref = F_ref / c_s`
//! (Fig. 6) and a PID acts on the spring-length error `e = l_ref − l`:
//!
//! ```text
//! u = K_p e + I − K_d (c_tot / c_s) x1',    I_k = I_{k−1} + K_i e_k Δt   (anti-windup below)
//! u ← clamp(u, ±command_limit_v)
//! ```
//!
//! The D term uses the motor encoder velocity x1', not the noisy LVDT spring length (§4.3.2:
//! "the encoder measurement of the motor position was used in the differential part").
//! With the output fixed, `l = F_a / c_s = (c_tot / c_s)(x1 − x3)`, so `(c_tot / c_s) x1'` is
//! exactly the spring-length rate `l'` the motor motion implies; with a moving output it is
//! `l' + (c_tot/c_s) x3'`, i.e. the D term then also damps output motion (seed 003 Fig. 9).
//! It acts on the measurement only (`−K_d l'`, not `K_d e'`), so reference steps give no kick.
//!
//! Anti-windup: the integrator is clamped to ±`integrator_limit_v` and, in addition, is
//! frozen (conditional integration) in any tick where the unclamped command exceeds
//! `command_limit_v` and the error would drive it further out. Clamping alone would still
//! wind up to the limit during long saturation; freezing alone would let a sustained
//! error below saturation wind up unboundedly.
//!
//! Gains: Ziegler–Nichols ultimate cycle, done as the paper did it but on the model; see
//! [`ultimate_cycle`] and [`default_gains_medium_spring`].
//!
//! Closed-loop timing contract ([`simulate_closed_loop`]), which the multi-process lockstep
//! run reproduces: at tick k, `t_k = k · control_dt_s` (a product, never a running sum);
//! read the plant state; `u_k = ForceLoop::step(meas(state), F_ref(t_k), params, control_dt_s)`;
//! then `substeps` RK4 steps of `control_dt_s / substeps as f64` with `u_k` held.

use serde::{Deserialize, Serialize};
use sim_plant::{SeaError, SeaLoad, SeaParams, SeaPlant, SeaPlantState};
use thiserror::Error;

pub mod impedance;
pub mod modes;

// ---------------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------------

/// Gains and limits of the spring-length PID (seed 003 §4.3.2, C in eq. (2)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ForceLoopParams {
    /// K_p, V per m of spring-length error.
    #[schemars(range(min = 0.0))]
    pub kp_v_per_m: f64,
    /// K_i, V per (m s) of integrated spring-length error.
    #[schemars(range(min = 0.0))]
    pub ki_v_per_m_s: f64,
    /// K_d, V s/m, multiplies the spring-length rate implied by the motor velocity.
    #[schemars(range(min = 0.0))]
    pub kd_v_s_per_m: f64,
    /// c_s, SE spring stiffness, N/m: converts F_ref to l_ref.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub spring_stiffness_n_per_m: f64,
    /// c_b, Bowden cable stiffness, N/m, for c_tot = c_b c_s / (c_b + c_s) in the D term.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub cable_stiffness_n_per_m: f64,
    /// |u| limit, V.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub command_limit_v: f64,
    /// |I| limit, V.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub integrator_limit_v: f64,
}

/// Why [`ForceLoopParams::validate`] or [`ForceLoop::step`] refused; the loop state is unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ForceLoopError {
    /// A parameter is NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFiniteParam { name: &'static str, value: f64 },
    /// A gain is negative.
    #[error("{name} must be >= 0, got {value}")]
    NegativeGain { name: &'static str, value: f64 },
    /// A stiffness or limit is not > 0.
    #[error("{name} must be > 0, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    /// The force reference is NaN or infinite.
    #[error("force reference must be finite, got {force_ref_n} N")]
    NonFiniteReference { force_ref_n: f64 },
    /// A measurement is NaN or infinite.
    #[error("measurement must be finite, got l = {spring_deflection_m} m, x1' = {motor_velocity_m_per_s} m/s")]
    NonFiniteMeasurement { spring_deflection_m: f64, motor_velocity_m_per_s: f64 },
    /// The control period is not finite and > 0.
    #[error("control period must be finite and > 0, got {dt_s} s")]
    InvalidTimeStep { dt_s: f64 },
}

fn check(name: &'static str, value: f64, strictly_positive: bool) -> Result<(), ForceLoopError> {
    if !value.is_finite() {
        return Err(ForceLoopError::NonFiniteParam { name, value });
    }
    match (strictly_positive, value) {
        (true, v) if v <= 0.0 => Err(ForceLoopError::NotPositive { name, value }),
        (false, v) if v < 0.0 => Err(ForceLoopError::NegativeGain { name, value }),
        _ => Ok(()),
    }
}

/// Ultimate-cycle PID rules (K_p, T_i, T_d from K_u, T_u).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZieglerNicholsRule {
    /// Classic ZN: K_p = 0.6 K_u, T_i = T_u/2, T_d = T_u/8.
    Classic,
    /// ZN "some overshoot": K_p = 0.33 K_u, T_i = T_u/2, T_d = T_u/3.
    SomeOvershoot,
    /// ZN "no overshoot": K_p = 0.2 K_u, T_i = T_u/2, T_d = T_u/3.
    NoOvershoot,
    /// Tyreus–Luyben: K_p = K_u/2.2, T_i = 2.2 T_u, T_d = T_u/6.3.
    TyreusLuyben,
    /// ZN "some overshoot" K_p and T_d with the Tyreus–Luyben integral time:
    /// K_p = 0.33 K_u, T_i = 2.2 T_u, T_d = T_u/3. The default; see [`default_gains_medium_spring`].
    SomeOvershootLongIntegral,
}

impl ZieglerNicholsRule {
    /// (K_p/K_u, T_i/T_u, T_d/T_u).
    pub fn factors(self) -> (f64, f64, f64) {
        match self {
            ZieglerNicholsRule::Classic => (0.6, 0.5, 0.125),
            ZieglerNicholsRule::SomeOvershoot => (0.33, 0.5, 1.0 / 3.0),
            ZieglerNicholsRule::NoOvershoot => (0.2, 0.5, 1.0 / 3.0),
            ZieglerNicholsRule::TyreusLuyben => (1.0 / 2.2, 2.2, 1.0 / 6.3),
            ZieglerNicholsRule::SomeOvershootLongIntegral => (0.33, 2.2, 1.0 / 3.0),
        }
    }
}

impl ForceLoopParams {
    /// Check every field: finite; gains ≥ 0; stiffnesses and limits > 0.
    pub fn validate(&self) -> Result<(), ForceLoopError> {
        check("kp_v_per_m", self.kp_v_per_m, false)?;
        check("ki_v_per_m_s", self.ki_v_per_m_s, false)?;
        check("kd_v_s_per_m", self.kd_v_s_per_m, false)?;
        check("spring_stiffness_n_per_m", self.spring_stiffness_n_per_m, true)?;
        check("cable_stiffness_n_per_m", self.cable_stiffness_n_per_m, true)?;
        check("command_limit_v", self.command_limit_v, true)?;
        check("integrator_limit_v", self.integrator_limit_v, true)
    }

    /// c_tot = c_b c_s / (c_b + c_s), N/m.
    pub fn c_tot(&self) -> f64 {
        let (cb, cs) = (self.cable_stiffness_n_per_m, self.spring_stiffness_n_per_m);
        cb * cs / (cb + cs)
    }

    /// Classic Ziegler–Nichols PID from the ultimate gain `ku_v_per_m` and period `tu_s`:
    /// K_p = 0.6 K_u, K_i = K_p / (T_u/2), K_d = K_p T_u/8. Integrator limit = command limit.
    pub fn ziegler_nichols(ku_v_per_m: f64, tu_s: f64, c_s_n_per_m: f64, c_b_n_per_m: f64, command_limit_v: f64) -> Self {
        Self::ziegler_nichols_rule(ZieglerNicholsRule::Classic, ku_v_per_m, tu_s, c_s_n_per_m, c_b_n_per_m, command_limit_v)
    }

    /// Ziegler–Nichols PID with the chosen rule variant.
    pub fn ziegler_nichols_rule(
        rule: ZieglerNicholsRule,
        ku_v_per_m: f64,
        tu_s: f64,
        c_s_n_per_m: f64,
        c_b_n_per_m: f64,
        command_limit_v: f64,
    ) -> Self {
        let (kp_f, ti_f, td_f) = rule.factors();
        let kp = kp_f * ku_v_per_m;
        ForceLoopParams {
            kp_v_per_m: kp,
            ki_v_per_m_s: kp / (ti_f * tu_s),
            kd_v_s_per_m: kp * td_f * tu_s,
            spring_stiffness_n_per_m: c_s_n_per_m,
            cable_stiffness_n_per_m: c_b_n_per_m,
            command_limit_v,
            integrator_limit_v: command_limit_v,
        }
    }
}

/// Command limit of the default gains, V: 10 V × k_m = 60 N/V = 600 N, inside the
/// 638 N (30 N m / 0.047 m) motor force limit of the plant.
pub const DEFAULT_COMMAND_LIMIT_V: f64 = 10.0;

/// Ultimate cycle of the default medium-spring plant (`SeaParams::default()`: M = 14 kg,
/// c_b = 100 kN/m, c_s = 70.6 kN/m, d = 680 N s/m, k_m = 60 N/V, clamped) in the 1 kHz
/// sample-and-hold P loop, found by [`ultimate_cycle`] with 5 RK4 substeps:
/// **K_u = 38 994 V/m (0.552 V/N), T_u = 19.94 ms (50.2 Hz)**. The `tuning` test recomputes
/// both and checks them against the eigenvalues of the exact ZOH discretisation (agree to
/// 1e-5). For the high/low springs: K_u = 29 437 / 63 597 V/m, T_u = 20.08 / 19.78 ms.
pub const MEDIUM_SPRING_ULTIMATE_CYCLE: UltimateCycle = UltimateCycle { ku_v_per_m: 38_994.3, tu_s: 19.9395e-3 };

/// Default gains for the medium spring, 1 kHz loop:
/// [`ZieglerNicholsRule::SomeOvershootLongIntegral`] on [`MEDIUM_SPRING_ULTIMATE_CYCLE`]:
/// K_p = 0.33 K_u = 12 868 V/m (0.182 V/N, i.e. 10.9 N of motor force per N of force error),
/// K_i = K_p/(2.2 T_u) = 2.933e5 V/(m s), K_d = K_p T_u/3 = 85.5 V s/m.
///
/// Why not classic ZN: on this model every T_i = T_u/2 rule rings. Measured in the 1 kHz
/// loop (5 N small-signal sweep; 100 N step, motor saturating for the first ticks):
///
/// | rule | overshoot | |H| peak | −3 dB |
/// |---|---|---|---|
/// | classic ZN | 30 % | 3.9 (11.8 dB) | 61 Hz |
/// | ZN some overshoot | 34 % | 1.97 | 39 Hz |
/// | ZN no overshoot | 51 % | 2.71 | 33 Hz |
/// | Tyreus–Luyben | 19 % | 1.52 | 49 Hz |
/// | **some overshoot, T_i = 2.2 T_u** | **7 %** | **1.09 (0.75 dB)** | **32 Hz** |
///
/// ZN assumes T_u reflects a slow process lag; here T_u is set by the sample-and-hold (the
/// continuous loop never goes unstable), so T_i = T_u/2 = 10 ms puts the integral corner
/// (16 Hz) inside the ~30 Hz crossover. T_i = 2.2 T_u moves it to 3.6 Hz; the integral then
/// only removes the steady error, as intended. The gain margin stays 1/0.33 = 9.6 dB.
pub fn default_gains_medium_spring() -> ForceLoopParams {
    let p = SeaParams::default();
    let uc = MEDIUM_SPRING_ULTIMATE_CYCLE;
    ForceLoopParams::ziegler_nichols_rule(
        ZieglerNicholsRule::SomeOvershootLongIntegral,
        uc.ku_v_per_m,
        uc.tu_s,
        p.c_s(),
        p.cable_stiffness_n_per_m,
        DEFAULT_COMMAND_LIMIT_V,
    )
}

// ---------------------------------------------------------------------------------------------
// The law
// ---------------------------------------------------------------------------------------------

/// What the force loop reads each tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeaMeasurement {
    /// l, SE spring deflection (LVDT), m.
    pub spring_deflection_m: f64,
    /// x1', motor velocity from the encoder, translated to the cable on the disk, m/s.
    pub motor_velocity_m_per_s: f64,
}

impl SeaMeasurement {
    /// The measurement an ideal sensor set takes from a plant state.
    pub fn from_plant_state(s: &SeaPlantState) -> Self {
        SeaMeasurement { spring_deflection_m: s.spring_deflection_m, motor_velocity_m_per_s: s.v1_m_per_s }
    }
}

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForceLoopOutput {
    /// u, motor command, V, within ±command_limit_v.
    pub motor_command_v: f64,
    /// l_ref = F_ref / c_s, m.
    pub spring_length_reference_m: f64,
    /// The unclamped command exceeded the limit this tick.
    pub saturated: bool,
}

/// Serialisable state of [`ForceLoop`], for starting a replay mid-bag.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceLoopState {
    /// I, integrator output, V.
    pub integrator_v: f64,
}

/// The spring-length PID of seed 003 §4.3.2. State: the integrator only.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceLoop {
    integrator_v: f64,
}

impl ForceLoop {
    /// The loop's state.
    pub fn snapshot(&self) -> ForceLoopState {
        ForceLoopState { integrator_v: self.integrator_v }
    }

    /// Continue from a snapshot.
    pub fn restore(&mut self, s: ForceLoopState) {
        self.integrator_v = s.integrator_v;
    }

    /// One control tick of period `dt_s`. Errors (non-finite input, bad params or period)
    /// leave the state unchanged; the caller decides the safe command.
    pub fn step(
        &mut self,
        meas: &SeaMeasurement,
        force_ref_n: f64,
        p: &ForceLoopParams,
        dt_s: f64,
    ) -> Result<ForceLoopOutput, ForceLoopError> {
        p.validate()?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(ForceLoopError::InvalidTimeStep { dt_s });
        }
        if !force_ref_n.is_finite() {
            return Err(ForceLoopError::NonFiniteReference { force_ref_n });
        }
        if !(meas.spring_deflection_m.is_finite() && meas.motor_velocity_m_per_s.is_finite()) {
            return Err(ForceLoopError::NonFiniteMeasurement {
                spring_deflection_m: meas.spring_deflection_m,
                motor_velocity_m_per_s: meas.motor_velocity_m_per_s,
            });
        }
        let cs = p.spring_stiffness_n_per_m;
        let l_ref = force_ref_n / cs;
        let e = l_ref - meas.spring_deflection_m;
        let p_term = p.kp_v_per_m * e;
        let d_term = -p.kd_v_s_per_m * (p.c_tot() / cs) * meas.motor_velocity_m_per_s;
        let (ilim, ulim) = (p.integrator_limit_v, p.command_limit_v);
        let candidate = (self.integrator_v + p.ki_v_per_m_s * e * dt_s).max(-ilim).min(ilim);
        let u_try = p_term + candidate + d_term;
        // Conditional integration: do not integrate further into saturation.
        let integrator = if u_try.abs() > ulim && e * u_try > 0.0 { self.integrator_v } else { candidate };
        let u_unsat = p_term + integrator + d_term;
        let u = u_unsat.max(-ulim).min(ulim);
        if !u.is_finite() {
            // Only reachable through overflow of huge finite inputs; refuse rather than emit.
            return Err(ForceLoopError::NonFiniteMeasurement {
                spring_deflection_m: meas.spring_deflection_m,
                motor_velocity_m_per_s: meas.motor_velocity_m_per_s,
            });
        }
        self.integrator_v = integrator;
        Ok(ForceLoopOutput { motor_command_v: u, spring_length_reference_m: l_ref, saturated: u_unsat.abs() > ulim })
    }
}

// ---------------------------------------------------------------------------------------------
// Reference profiles
// ---------------------------------------------------------------------------------------------

/// Force reference as a function of time (all times absolute, s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceProfile {
    /// F = force_n.
    Constant {
        /// The constant force F, N.
        force_n: f64,
    },
    /// F = 0 for t < at_s, force_n from at_s on.
    Step {
        /// Force from `at_s` on, N.
        force_n: f64,
        /// Step time, s.
        at_s: f64,
    },
    /// F = offset_n + amplitude_n sin(2π frequency_hz t).
    Sine {
        /// Sine amplitude, N.
        amplitude_n: f64,
        /// Sine frequency, Hz.
        frequency_hz: f64,
        /// Mean force, N.
        offset_n: f64,
    },
    /// The first segment with t < until_s decides; after the last segment F = 0 (the safe
    /// force). Segments see absolute time.
    Sequence {
        /// The pieces, in increasing `until_s`.
        segments: Vec<Segment>,
    },
}

/// One piece of a [`ReferenceProfile::Sequence`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// The segment applies for t < until_s (and t ≥ the previous segment's until_s), s.
    pub until_s: f64,
    /// Profile evaluated at absolute time.
    pub profile: ReferenceProfile,
}

impl ReferenceProfile {
    /// The default run: 100 N step at 0.5 s, then from 5 s to 10 s a 2 Hz sine of 100 N
    /// amplitude about 0 N, then 0 N.
    pub fn default_run() -> Self {
        ReferenceProfile::Sequence {
            segments: vec![
                Segment { until_s: 5.0, profile: ReferenceProfile::Step { force_n: 100.0, at_s: 0.5 } },
                Segment { until_s: 10.0, profile: ReferenceProfile::Sine { amplitude_n: 100.0, frequency_hz: 2.0, offset_n: 0.0 } },
            ],
        }
    }
}

/// F_ref(t), N. Pure.
pub fn force_reference_n(profile: &ReferenceProfile, t_s: f64) -> f64 {
    match profile {
        ReferenceProfile::Constant { force_n } => *force_n,
        ReferenceProfile::Step { force_n, at_s } => {
            if t_s >= *at_s {
                *force_n
            } else {
                0.0
            }
        }
        ReferenceProfile::Sine { amplitude_n, frequency_hz, offset_n } => {
            offset_n + amplitude_n * (2.0 * std::f64::consts::PI * frequency_hz * t_s).sin()
        }
        ReferenceProfile::Sequence { segments } => {
            segments.iter().find(|s| t_s < s.until_s).map_or(0.0, |s| force_reference_n(&s.profile, t_s))
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Closed-loop harness
// ---------------------------------------------------------------------------------------------

/// One control tick of [`simulate_closed_loop`]: the state read at t_k and the command u_k
/// computed from it (applied over [t_k, t_{k+1}]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopSample {
    /// t_k = k · control_dt_s, s.
    pub t_s: f64,
    /// F_ref(t_k), N.
    pub force_ref_n: f64,
    /// F_a = c_tot (x1 − x3) at t_k, N.
    pub force_n: f64,
    /// l at t_k, m.
    pub spring_deflection_m: f64,
    /// x1' at t_k, m/s.
    pub motor_velocity_m_per_s: f64,
    /// u_k, V.
    pub motor_command_v: f64,
    /// F_m applied over [t_k, t_{k+1}], N (plant saturation included).
    pub motor_force_n: f64,
    /// The controller clamped u_k.
    pub saturated: bool,
}

/// Why the closed-loop harness stopped.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ClosedLoopError {
    /// The controller refused at tick `tick`.
    #[error("controller at tick {tick}: {source}")]
    Control { tick: usize, source: ForceLoopError },
    /// The plant refused at tick `tick`.
    #[error("plant at tick {tick}: {source}")]
    Plant { tick: usize, source: SeaError },
    /// Bad timing arguments.
    #[error("need control_dt_s > 0, t_end_s >= 0, substeps >= 1; got {control_dt_s} s, {t_end_s} s, {substeps}")]
    InvalidTiming { control_dt_s: f64, t_end_s: f64, substeps: usize },
    /// The harness gives no imposed motion; use a Clamped or SecondOrder load.
    #[error("simulate_closed_loop does not drive an Imposed load")]
    ImposedLoadUnsupported,
}

/// Run plant and controller in lockstep for `round(t_end_s / control_dt_s)` ticks.
///
/// Contract (the multi-process run must match it to 1e-9): at tick k,
/// 1. `t_k = k as f64 * control_dt_s`;
/// 2. `s = plant.state()`, `meas = SeaMeasurement::from_plant_state(&s)`;
/// 3. `u_k = ctrl.step(&meas, force_reference_n(profile, t_k), params, control_dt_s)`;
/// 4. `substeps` × `plant.step(u_k, None, control_dt_s / substeps as f64)`.
///
/// Returns one [`LoopSample`] per tick (state at t_k, u_k). The plant and controller are
/// left at t_end, so calls can be chained.
pub fn simulate_closed_loop(
    plant: &mut SeaPlant,
    ctrl: &mut ForceLoop,
    params: &ForceLoopParams,
    profile: &ReferenceProfile,
    t_end_s: f64,
    control_dt_s: f64,
    substeps: usize,
) -> Result<Vec<LoopSample>, ClosedLoopError> {
    if !(control_dt_s.is_finite() && control_dt_s > 0.0 && t_end_s.is_finite() && t_end_s >= 0.0 && substeps >= 1) {
        return Err(ClosedLoopError::InvalidTiming { control_dt_s, t_end_s, substeps });
    }
    if let SeaLoad::Imposed = plant.params().load {
        return Err(ClosedLoopError::ImposedLoadUnsupported);
    }
    let n_ticks = (t_end_s / control_dt_s).round() as usize;
    let h = control_dt_s / substeps as f64;
    let mut out = Vec::with_capacity(n_ticks);
    for tick in 0..n_ticks {
        let t = tick as f64 * control_dt_s;
        let s = plant.state();
        let meas = SeaMeasurement::from_plant_state(&s);
        let f_ref = force_reference_n(profile, t);
        let o = ctrl.step(&meas, f_ref, params, control_dt_s).map_err(|source| ClosedLoopError::Control { tick, source })?;
        for _ in 0..substeps {
            plant.step(o.motor_command_v, None, h).map_err(|source| ClosedLoopError::Plant { tick, source })?;
        }
        out.push(LoopSample {
            t_s: t,
            force_ref_n: f_ref,
            force_n: s.force_n,
            spring_deflection_m: s.spring_deflection_m,
            motor_velocity_m_per_s: s.v1_m_per_s,
            motor_command_v: o.motor_command_v,
            motor_force_n: plant.state().motor_force_n,
            saturated: o.saturated,
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Tuning and identification on the model
// ---------------------------------------------------------------------------------------------

/// Ziegler–Nichols ultimate cycle: the P gain K_u at which the sampled loop oscillates
/// steadily, and the period T_u of that oscillation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UltimateCycle {
    /// K_u, V/m of spring-length error.
    pub ku_v_per_m: f64,
    /// T_u, s.
    pub tu_s: f64,
}

/// Why a tuning or identification run failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TuningError {
    /// The closed-loop simulation failed.
    #[error(transparent)]
    Loop(#[from] ClosedLoopError),
    /// The plant parameters are invalid.
    #[error(transparent)]
    Plant(#[from] SeaError),
    /// No unstable P gain below the search ceiling.
    #[error("P loop stays stable up to {kp_max_v_per_m} V/m")]
    NoUltimateGain { kp_max_v_per_m: f64 },
    /// Too few zero crossings to measure a period.
    #[error("only {crossings} zero crossings at K_u; cannot measure T_u")]
    NoOscillation { crossings: usize },
    /// Bad arguments.
    #[error("invalid argument {name} = {value}")]
    InvalidArgument { name: &'static str, value: f64 },
}

/// Spring deflections l(t_k) of the P-only loop (l_ref = 0) from a small initial deflection,
/// same tick order as [`simulate_closed_loop`]. The motor force limit is lifted (the ultimate
/// cycle is a property of the linear loop); `None` if |l| grows past 10⁶ × its start value,
/// which is unstable for certain.
fn p_loop_response(
    plant: &SeaParams,
    kp: f64,
    control_dt_s: f64,
    substeps: usize,
    n_ticks: usize,
) -> Result<Option<Vec<f64>>, TuningError> {
    let p = SeaParams { load: SeaLoad::Clamped, motor_force_limit_n: f64::MAX, ..*plant };
    let mut sea = SeaPlant::new(p)?;
    sea.set_state(SeaPlantState { x1_m: 1e-6, ..SeaPlantState::default() });
    let l0 = sea.state().spring_deflection_m.abs();
    let gains = ForceLoopParams {
        kp_v_per_m: kp,
        ki_v_per_m_s: 0.0,
        kd_v_s_per_m: 0.0,
        spring_stiffness_n_per_m: p.c_s(),
        cable_stiffness_n_per_m: p.cable_stiffness_n_per_m,
        command_limit_v: f64::MAX,
        integrator_limit_v: 1.0,
    };
    let mut ctrl = ForceLoop::default();
    let h = control_dt_s / substeps as f64;
    let mut out = Vec::with_capacity(n_ticks);
    for tick in 0..n_ticks {
        let meas = SeaMeasurement::from_plant_state(&sea.state());
        if meas.spring_deflection_m.abs() > 1e6 * l0 {
            return Ok(None);
        }
        out.push(meas.spring_deflection_m);
        let o = ctrl.step(&meas, 0.0, &gains, control_dt_s).map_err(|source| ClosedLoopError::Control { tick, source })?;
        for _ in 0..substeps {
            sea.step(o.motor_command_v, None, h).map_err(|source| ClosedLoopError::Plant { tick, source })?;
        }
    }
    Ok(Some(out))
}

/// Growth of the P loop: peak |l| over the last quarter of the run / over the third quarter.
fn growth(l: &[f64]) -> f64 {
    let n = l.len();
    let peak = |a: &[f64]| a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let q3 = peak(&l[n / 2..3 * n / 4]);
    let q4 = peak(&l[3 * n / 4..]);
    q4 / q3
}

/// Ziegler–Nichols ultimate cycle of the clamped plant under a P-only spring-length loop at
/// `control_dt_s` with zero-order hold (the [`simulate_closed_loop`] contract: u_k from the
/// state at t_k, held over [t_k, t_{k+1}], plant by `substeps` RK4 steps per tick).
///
/// The continuous loop is stable for every K_p; the sample-and-hold phase lag is what makes
/// it oscillate. K_u: bisection (to 1e-4 relative) on whether the peak |l| grows from the
/// third to the fourth quarter of a 4 s run. T_u: mean zero-crossing spacing × 2 at K_u.
pub fn ultimate_cycle(plant: &SeaParams, control_dt_s: f64, substeps: usize) -> Result<UltimateCycle, TuningError> {
    if !(control_dt_s.is_finite() && control_dt_s > 0.0) {
        return Err(TuningError::InvalidArgument { name: "control_dt_s", value: control_dt_s });
    }
    let n_ticks = (4.0 / control_dt_s).round().max(400.0) as usize;
    let unstable = |kp: f64| -> Result<bool, TuningError> {
        Ok(p_loop_response(plant, kp, control_dt_s, substeps, n_ticks)?.is_none_or(|l| growth(&l) > 1.0))
    };
    // Bracket: start at the gain that doubles the loop stiffness and double up.
    let mut lo = plant.c_s() / plant.motor_gain_n_per_v;
    let kp_max = lo * 1e6;
    let mut hi = lo;
    while !unstable(hi)? {
        lo = hi;
        hi *= 2.0;
        if hi > kp_max {
            return Err(TuningError::NoUltimateGain { kp_max_v_per_m: kp_max });
        }
    }
    while (hi - lo) > 1e-4 * hi {
        let mid = 0.5 * (lo + hi);
        if unstable(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let ku = 0.5 * (lo + hi);
    let l = p_loop_response(plant, lo, control_dt_s, substeps, n_ticks)?.unwrap_or_default();
    let tail = &l[l.len() / 2..];
    let mut crossings = Vec::new();
    for (k, w) in tail.windows(2).enumerate() {
        if w[0] != 0.0 && w[0].signum() != w[1].signum() {
            crossings.push(k as f64 + w[0] / (w[0] - w[1]));
        }
    }
    if crossings.len() < 4 {
        return Err(TuningError::NoOscillation { crossings: crossings.len() });
    }
    let spacing_ticks = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    Ok(UltimateCycle { ku_v_per_m: ku, tu_s: 2.0 * spacing_ticks * control_dt_s })
}

/// Steady-state sine response of the force loop: gain |F_a/F_ref| and phase (rad, negative =
/// lag) at one frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SineResponse {
    /// Hz.
    pub frequency_hz: f64,
    /// |F_a| / |F_ref| at the fundamental.
    pub gain: f64,
    /// arg(F_a / F_ref), rad.
    pub phase_rad: f64,
}

/// Fundamental (a, b) of `y ≈ a sin(ωt) + b cos(ωt)` by correlation over samples.
fn fundamental(samples: &[(f64, f64)], w: f64) -> (f64, f64) {
    let (mut a, mut b) = (0.0, 0.0);
    for &(t, y) in samples {
        a += y * (w * t).sin();
        b += y * (w * t).cos();
    }
    let n = samples.len() as f64;
    (2.0 * a / n, 2.0 * b / n)
}

/// Closed-loop F_ref → F_a response to `offset_n + amplitude_n sin(2π f t)` from rest:
/// settle for `settle_s` (rounded up to whole periods), then correlate F_a and F_ref over
/// `periods` whole periods of the tick samples.
#[allow(clippy::too_many_arguments)]
pub fn sine_response(
    plant: &SeaParams,
    gains: &ForceLoopParams,
    frequency_hz: f64,
    amplitude_n: f64,
    offset_n: f64,
    settle_s: f64,
    periods: usize,
    control_dt_s: f64,
    substeps: usize,
) -> Result<SineResponse, TuningError> {
    if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
        return Err(TuningError::InvalidArgument { name: "frequency_hz", value: frequency_hz });
    }
    let period = 1.0 / frequency_hz;
    let t_settle = (settle_s / period).ceil() * period;
    let t_end = t_settle + periods as f64 * period;
    let mut sea = SeaPlant::new(SeaParams { load: SeaLoad::Clamped, ..*plant })?;
    let profile = ReferenceProfile::Sine { amplitude_n, frequency_hz, offset_n };
    let s = simulate_closed_loop(&mut sea, &mut ForceLoop::default(), gains, &profile, t_end, control_dt_s, substeps)?;
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    // Whole periods only: the last tick index with t < t_end that keeps an integer window.
    let n_window = ((periods as f64 * period) / control_dt_s).round() as usize;
    let start = s.len().saturating_sub(n_window);
    let win = &s[start..];
    let y: Vec<(f64, f64)> = win.iter().map(|x| (x.t_s, x.force_n - offset_n)).collect();
    let r: Vec<(f64, f64)> = win.iter().map(|x| (x.t_s, x.force_ref_n - offset_n)).collect();
    let (ya, yb) = fundamental(&y, w);
    let (ra, rb) = fundamental(&r, w);
    // y = ya sin + yb cos = |Y| sin(wt + φy).
    let phase = yb.atan2(ya) - rb.atan2(ra);
    let phase = (phase + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    Ok(SineResponse { frequency_hz, gain: (ya * ya + yb * yb).sqrt() / (ra * ra + rb * rb).sqrt(), phase_rad: phase })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meas(l: f64, v: f64) -> SeaMeasurement {
        SeaMeasurement { spring_deflection_m: l, motor_velocity_m_per_s: v }
    }

    #[test]
    fn pid_terms_match_the_equation() {
        let p = ForceLoopParams { command_limit_v: 1e3, integrator_limit_v: 1e3, ..default_gains_medium_spring() };
        let mut c = ForceLoop::default();
        let (l, v, f_ref, dt) = (1e-4, 0.01, 10.0, 1e-3);
        let o = c.step(&meas(l, v), f_ref, &p, dt).unwrap_or_else(|e| panic!("{e}"));
        let cs = p.spring_stiffness_n_per_m;
        let e = f_ref / cs - l;
        let expect = p.kp_v_per_m * e + p.ki_v_per_m_s * e * dt - p.kd_v_s_per_m * p.c_tot() / cs * v;
        assert!((o.motor_command_v - expect).abs() < 1e-12, "{} vs {expect}", o.motor_command_v);
        assert_eq!(o.spring_length_reference_m, f_ref / cs);
        assert!(!o.saturated);
    }

    #[test]
    fn non_finite_inputs_are_errors_without_state_change() {
        let p = default_gains_medium_spring();
        let mut c = ForceLoop::default();
        c.step(&meas(0.0, 0.0), 50.0, &p, 1e-3).unwrap_or_else(|e| panic!("{e}"));
        let before = c.snapshot();
        assert!(matches!(c.step(&meas(0.0, 0.0), f64::NAN, &p, 1e-3), Err(ForceLoopError::NonFiniteReference { .. })));
        assert!(matches!(c.step(&meas(f64::INFINITY, 0.0), 1.0, &p, 1e-3), Err(ForceLoopError::NonFiniteMeasurement { .. })));
        assert!(matches!(c.step(&meas(0.0, f64::NAN), 1.0, &p, 1e-3), Err(ForceLoopError::NonFiniteMeasurement { .. })));
        assert!(matches!(c.step(&meas(0.0, 0.0), 1.0, &p, 0.0), Err(ForceLoopError::InvalidTimeStep { .. })));
        let bad = ForceLoopParams { command_limit_v: -1.0, ..p };
        assert!(matches!(c.step(&meas(0.0, 0.0), 1.0, &bad, 1e-3), Err(ForceLoopError::NotPositive { name: "command_limit_v", .. })));
        assert_eq!(c.snapshot(), before);
    }

    #[test]
    fn integrator_does_not_wind_up_in_saturation() {
        let p = default_gains_medium_spring();
        let mut c = ForceLoop::default();
        // 10 kN reference, plant stuck: the command saturates from the first tick.
        for _ in 0..10_000 {
            let o = c.step(&meas(0.0, 0.0), 1e4, &p, 1e-3).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(o.motor_command_v, p.command_limit_v);
            assert!(o.saturated);
        }
        assert!(c.snapshot().integrator_v <= p.integrator_limit_v);
        // P alone saturates here, so the integrator never moved.
        assert_eq!(c.snapshot().integrator_v, 0.0);
    }

    #[test]
    fn snapshot_restore_reproduces_the_sequence() {
        let p = default_gains_medium_spring();
        let mut a = ForceLoop::default();
        for k in 0..50 {
            a.step(&meas(1e-5 * k as f64, 0.0), 20.0, &p, 1e-3).unwrap_or_else(|e| panic!("{e}"));
        }
        let snap: ForceLoopState = serde_json::from_str(&serde_json::to_string(&a.snapshot()).unwrap_or_default()).unwrap_or_default();
        let mut b = ForceLoop::default();
        b.restore(snap);
        for k in 0..50 {
            let m = meas(3e-4 - 1e-6 * k as f64, 1e-3);
            let oa = a.step(&m, 20.0, &p, 1e-3).unwrap_or_else(|e| panic!("{e}"));
            let ob = b.step(&m, 20.0, &p, 1e-3).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(oa, ob);
        }
    }

    #[test]
    fn reference_profiles() {
        let p = ReferenceProfile::default_run();
        assert_eq!(force_reference_n(&p, 0.499), 0.0);
        assert_eq!(force_reference_n(&p, 0.5), 100.0);
        assert_eq!(force_reference_n(&p, 4.999), 100.0);
        assert!((force_reference_n(&p, 5.125) - 100.0).abs() < 1e-9);
        assert!((force_reference_n(&p, 5.375) + 100.0).abs() < 1e-9);
        assert_eq!(force_reference_n(&p, 10.0), 0.0);
        let yaml = serde_json::to_string(&p).unwrap_or_default();
        let back: ReferenceProfile = serde_json::from_str(&yaml).unwrap_or_else(|e| panic!("{e}: {yaml}"));
        assert_eq!(back, p);
        let sine: ReferenceProfile = serde_json::from_str(r#"{"kind":"sine","amplitude_n":2.0,"frequency_hz":1.0,"offset_n":3.0}"#)
            .unwrap_or_else(|e| panic!("{e}"));
        assert!((force_reference_n(&sine, 0.25) - 5.0).abs() < 1e-12);
        assert!(serde_json::from_str::<ReferenceProfile>(r#"{"kind":"constant","force_n":1.0,"x":2}"#).is_err());
    }
}
