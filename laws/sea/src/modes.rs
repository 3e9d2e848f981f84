//! Runtime-switchable control modes of the SEA impedance node (seed 003 §2.2–2.3): the pure
//! per-tick decision the node binary wires to DDS, so that mode switching, command
//! validation and the saturation guarantee are tested without processes.
//!
//! ```text
//! force       F_ref = reference (profile, ForceCommand or excitation), clamped to ±F_max
//! stiffness   F_ref = clamp(−K_d (x3 − x3_0) − B_d x3', ±F_max)      robot in charge
//! zero_force  F_ref = 0                                              patient in charge
//! open_loop   u = excitation (V) or 0: the uncontrolled actuator of eqs. (1), (3)
//! ```
//!
//! In every closed mode u comes from the §4.3.2 spring-length PID ([`crate::ForceLoop`]),
//! whose output is clamped to ±`command_limit_v`; open-loop u is clamped to the same limit.
//! So |u| ≤ `command_limit_v` for every input (property test in `tests/modes.rs`).
//! The PID integrator is kept across switches (no reset: the spring force is continuous).
//!
//! Commands (topic or parameter) are validated by [`resolve`]: an unknown mode name and
//! NaN/inf values are refused; a stiffness or damping outside `[0, max]` is clamped, and
//! each clamp is reported so the node can log it.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::impedance::{ImpedanceMode, ImpedanceOptions};
use crate::{ForceLoop, ForceLoopError, ForceLoopParams, SeaMeasurement};

/// The mode names accepted on the topic and the `mode` parameter.
pub const MODE_NAMES: [&str; 4] = ["force", "stiffness", "zero_force", "open_loop"];

/// Control mode, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlMode {
    /// Force tracking (§4.3.2).
    Force,
    /// Rendered stiffness and damping (robot in charge).
    Stiffness,
    /// Zero force (patient in charge, §4.3.3).
    ZeroForce,
    /// No feedback: u from the excitation, else 0.
    OpenLoop,
}

impl ControlMode {
    /// Parse a mode name; unknown names are refused with the list of valid ones.
    pub fn parse(name: &str) -> Result<Self, ModeError> {
        Ok(match name {
            "force" => ControlMode::Force,
            "stiffness" => ControlMode::Stiffness,
            "zero_force" => ControlMode::ZeroForce,
            "open_loop" => ControlMode::OpenLoop,
            other => return Err(ModeError::UnknownMode { name: other.to_owned() }),
        })
    }

    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            ControlMode::Force => "force",
            ControlMode::Stiffness => "stiffness",
            ControlMode::ZeroForce => "zero_force",
            ControlMode::OpenLoop => "open_loop",
        }
    }
}

/// Ranges a mode command is held to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModeLimits {
    /// Largest rendered stiffness K_d, N/m. Default 50 kN/m (above c_tot = 41.4 kN/m of
    /// the medium set the series spring, not the controller, sets the stiffness).
    pub max_stiffness_n_per_m: f64,
    /// Largest rendered damping B_d, N s/m. Default 2000 N s/m.
    pub max_damping_n_s_per_m: f64,
    /// |F_ref| limit, N: 30 N m / 0.047 m = 638 N (seed 003 §3).
    pub max_force_n: f64,
}

impl Default for ModeLimits {
    fn default() -> Self {
        ModeLimits { max_stiffness_n_per_m: 50e3, max_damping_n_s_per_m: 2000.0, max_force_n: 638.0 }
    }
}

impl ModeLimits {
    /// All finite and > 0.
    pub fn validate(&self) -> Result<(), ModeError> {
        for (name, value) in [
            ("max_stiffness_n_per_m", self.max_stiffness_n_per_m),
            ("max_damping_n_s_per_m", self.max_damping_n_s_per_m),
            ("max_force_n", self.max_force_n),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ModeError::BadLimit { name, value });
            }
        }
        Ok(())
    }
}

/// Why a mode command was refused (nothing applied).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModeError {
    /// Not one of [`MODE_NAMES`].
    #[error("unknown mode {name:?}; expected one of force, stiffness, zero_force, open_loop")]
    UnknownMode { name: String },
    /// A value the mode uses is NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFinite { name: &'static str, value: f64 },
    /// A limit is not finite and > 0.
    #[error("limit {name} must be finite and > 0, got {value}")]
    BadLimit { name: &'static str, value: f64 },
}

/// A mode request as it arrives (topic message or parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeRequest<'a> {
    /// Mode name.
    pub mode: &'a str,
    /// K_d, N/m (stiffness mode).
    pub stiffness_n_per_m: f64,
    /// B_d, N s/m (stiffness mode).
    pub damping_n_s_per_m: f64,
    /// x3_0, m (stiffness mode).
    pub rest_position_m: f64,
}

/// A value moved into its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clamp {
    /// Field name.
    pub field: &'static str,
    /// What was asked.
    pub requested: f64,
    /// What is applied.
    pub applied: f64,
}

/// The mode the controller runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActiveMode {
    /// Force tracking.
    Force,
    /// Stiffness or zero force.
    Impedance(ImpedanceMode),
    /// Open loop.
    OpenLoop,
}

impl ActiveMode {
    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            ActiveMode::Force => "force",
            ActiveMode::Impedance(ImpedanceMode::ZeroForce) => "zero_force",
            ActiveMode::Impedance(ImpedanceMode::Stiffness { .. }) => "stiffness",
            ActiveMode::OpenLoop => "open_loop",
        }
    }
}

/// Validate a request: unknown name or non-finite value → error; K_d, B_d outside
/// `[0, max]` → clamped (reported).
pub fn resolve(req: &ModeRequest<'_>, limits: &ModeLimits) -> Result<(ActiveMode, Vec<Clamp>), ModeError> {
    limits.validate()?;
    let mode = ControlMode::parse(req.mode)?;
    let mut clamps = Vec::new();
    let active = match mode {
        ControlMode::Force => ActiveMode::Force,
        ControlMode::ZeroForce => ActiveMode::Impedance(ImpedanceMode::ZeroForce),
        ControlMode::OpenLoop => ActiveMode::OpenLoop,
        ControlMode::Stiffness => {
            for (name, value) in [
                ("stiffness_n_per_m", req.stiffness_n_per_m),
                ("damping_n_s_per_m", req.damping_n_s_per_m),
                ("rest_position_m", req.rest_position_m),
            ] {
                if !value.is_finite() {
                    return Err(ModeError::NonFinite { name, value });
                }
            }
            let mut clamp = |field: &'static str, v: f64, max: f64| {
                let c = v.clamp(0.0, max);
                if c != v {
                    clamps.push(Clamp { field, requested: v, applied: c });
                }
                c
            };
            let k = clamp("stiffness_n_per_m", req.stiffness_n_per_m, limits.max_stiffness_n_per_m);
            let b = clamp("damping_n_s_per_m", req.damping_n_s_per_m, limits.max_damping_n_s_per_m);
            ActiveMode::Impedance(ImpedanceMode::Stiffness {
                stiffness_n_per_m: k,
                damping_n_s_per_m: b,
                rest_position_m: req.rest_position_m,
            })
        }
    };
    Ok((active, clamps))
}

/// What the controller reads each tick (one `SeaState`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeaReading {
    /// l, m.
    pub spring_deflection_m: f64,
    /// x1', m/s.
    pub motor_velocity_m_per_s: f64,
    /// x3, m.
    pub output_position_m: f64,
    /// x3', m/s.
    pub output_velocity_m_per_s: f64,
}

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerOutput {
    /// u, V; |u| ≤ command_limit_v.
    pub motor_command_v: f64,
    /// F_ref tracked (NaN-free; 0 in open loop), N.
    pub force_reference_n: f64,
    /// l_ref = F_ref / c_s, m.
    pub spring_length_reference_m: f64,
    /// The PID (or the open-loop clamp) limited u.
    pub saturated: bool,
    /// F_ref was clamped to ±max_force_n.
    pub force_clamped: bool,
}

/// Why a tick was refused (the node then sends 0 V and logs this).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum StepError {
    /// A measurement is NaN/inf.
    #[error("non-finite measurement {0:?}")]
    NonFiniteMeasurement(SeaReadingDebug),
    /// The force reference or excitation is NaN/inf.
    #[error("non-finite reference {value}")]
    NonFiniteReference { value: f64 },
    /// The force loop refused.
    #[error("force loop: {0}")]
    Loop(#[from] ForceLoopError),
}

/// The reading, for error messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeaReadingDebug {
    /// l, m.
    pub l_m: f64,
    /// x1', m/s.
    pub v1_m_per_s: f64,
    /// x3, m.
    pub x3_m: f64,
    /// x3', m/s.
    pub v3_m_per_s: f64,
}

/// The node's law: the active mode and the PID state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeaController {
    /// The inner force loop.
    pub force_loop: ForceLoop,
    /// The mode in force.
    pub mode: ActiveMode,
}

impl SeaController {
    /// Start in `mode`.
    pub fn new(mode: ActiveMode) -> Self {
        SeaController { force_loop: ForceLoop::default(), mode }
    }

    /// One tick. `reference` is the force mode's F_ref (N) or the open loop's u (V); the
    /// impedance modes ignore it. Errors leave the state unchanged.
    pub fn step(
        &mut self,
        r: &SeaReading,
        reference: f64,
        loop_params: &ForceLoopParams,
        options: &ImpedanceOptions,
        max_force_n: f64,
        dt_s: f64,
    ) -> Result<ControllerOutput, StepError> {
        if ![r.spring_deflection_m, r.motor_velocity_m_per_s, r.output_position_m, r.output_velocity_m_per_s].iter().all(|v| v.is_finite())
        {
            return Err(StepError::NonFiniteMeasurement(SeaReadingDebug {
                l_m: r.spring_deflection_m,
                v1_m_per_s: r.motor_velocity_m_per_s,
                x3_m: r.output_position_m,
                v3_m_per_s: r.output_velocity_m_per_s,
            }));
        }
        if !reference.is_finite() {
            return Err(StepError::NonFiniteReference { value: reference });
        }
        loop_params.validate()?;
        let f_max = if max_force_n.is_finite() && max_force_n > 0.0 { max_force_n } else { 0.0 };
        let (f_raw, v_d) = match self.mode {
            ActiveMode::OpenLoop => {
                let lim = loop_params.command_limit_v;
                let u = reference.clamp(-lim, lim);
                return Ok(ControllerOutput {
                    motor_command_v: u,
                    force_reference_n: 0.0,
                    spring_length_reference_m: 0.0,
                    saturated: u != reference,
                    force_clamped: false,
                });
            }
            ActiveMode::Force => (reference, r.motor_velocity_m_per_s),
            ActiveMode::Impedance(m) => {
                let v_d = if options.d_term_on_spring_rate {
                    r.motor_velocity_m_per_s - r.output_velocity_m_per_s
                } else {
                    r.motor_velocity_m_per_s
                };
                (m.force_reference_n(r.output_position_m, r.output_velocity_m_per_s), v_d)
            }
        };
        if !f_raw.is_finite() {
            return Err(StepError::NonFiniteReference { value: f_raw });
        }
        let f_ref = f_raw.clamp(-f_max, f_max);
        let meas = SeaMeasurement { spring_deflection_m: r.spring_deflection_m, motor_velocity_m_per_s: v_d };
        let o = self.force_loop.step(&meas, f_ref, loop_params, dt_s)?;
        Ok(ControllerOutput {
            motor_command_v: o.motor_command_v,
            force_reference_n: f_ref,
            spring_length_reference_m: o.spring_length_reference_m,
            saturated: o.saturated,
            force_clamped: f_ref != f_raw,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Excitation (identification signals, seed 003 §4.1 / §4.3.2)
// ---------------------------------------------------------------------------------------------

/// A test signal added in place of the reference, flat so every field is a ROS 2 parameter
/// (`excitation.kind`, `excitation.rms`, …). Values are in the target's unit (N or V).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ExcitationParams {
    /// `none`, `multisine` (crest-optimised, §4.1), `sine` or `stepped_sine` (one sine per
    /// `frequencies_hz` entry, each for `dwell_s`, phase restarting at each step).
    #[schemars(extend("enum" = ["none", "multisine", "sine", "stepped_sine"]))]
    pub kind: String,
    /// `force_reference` (F_ref in force mode, N) or `motor_command` (u in open_loop, V).
    #[schemars(extend("enum" = ["force_reference", "motor_command"]))]
    pub target: String,
    /// Multisine RMS, N or V.
    #[schemars(extend("x-constraints" = "kind multisine: > 0"))]
    pub rms: f64,
    /// Multisine band, Hz.
    #[schemars(extend("x-constraints" = "kind multisine: 0 <= f_min_hz <= f_max_hz"))]
    pub f_min_hz: f64,
    /// Multisine band, Hz.
    #[schemars(extend("x-constraints" = "kind multisine: > 0 and < sample_rate_hz / 2"))]
    pub f_max_hz: f64,
    /// Multisine period (frequency resolution 1/period), s.
    #[schemars(extend("x-constraints" = "kind multisine: > 0"))]
    pub period_s: f64,
    /// Multisine sample rate (= the control rate), Hz.
    #[schemars(extend("x-constraints" = "kind multisine: > 0"))]
    pub sample_rate_hz: f64,
    /// Crest-factor iterations.
    #[schemars(extend("x-constraints" = "clamped to [0, 1000]"))]
    pub crest_iterations: i64,
    /// Sine amplitude, N or V.
    #[schemars(extend("x-constraints" = "kinds sine and stepped_sine: finite"))]
    pub amplitude: f64,
    /// Sine frequency, Hz.
    #[schemars(extend("x-constraints" = "kind sine: > 0"))]
    pub frequency_hz: f64,
    /// Stepped-sine frequencies, Hz, in order.
    #[schemars(extend("x-constraints" = "kind stepped_sine: not empty, each > 0"))]
    pub frequencies_hz: Vec<f64>,
    /// Stepped-sine time per frequency, s (use whole periods of every frequency).
    #[schemars(extend("x-constraints" = "kind stepped_sine: > 0"))]
    pub dwell_s: f64,
    /// Constant added, N or V.
    pub offset: f64,
    /// The signal starts at this time (before: `offset`), s.
    pub start_s: f64,
}

impl Default for ExcitationParams {
    fn default() -> Self {
        ExcitationParams {
            kind: "none".into(),
            target: "force_reference".into(),
            rms: 1.0,
            f_min_hz: 0.1,
            f_max_hz: 20.0,
            period_s: 10.0,
            sample_rate_hz: 1000.0,
            crest_iterations: 40,
            amplitude: 0.0,
            frequency_hz: 1.0,
            frequencies_hz: vec![1.0],
            dwell_s: 1.0,
            offset: 0.0,
            start_s: 0.0,
        }
    }
}

/// Which input the excitation drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExcitationTarget {
    /// F_ref, N.
    ForceReference,
    /// u, V.
    MotorCommand,
}

/// A built excitation (the multisine table computed once).
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// What it drives.
    pub target: ExcitationTarget,
    signal: Signal,
    offset: f64,
    start_s: f64,
}

#[derive(Debug, Clone, PartialEq)]
enum Signal {
    Multisine(sim_plant::ident::Multisine),
    Sine { amplitude: f64, frequency_hz: f64 },
    Stepped { amplitude: f64, frequencies_hz: Vec<f64>, dwell_s: f64 },
}

impl ExcitationParams {
    /// `None` for kind `none`; the built signal otherwise; a reason for bad fields.
    pub fn build(&self) -> Result<Option<Excitation>, String> {
        let target = match self.target.as_str() {
            "force_reference" => ExcitationTarget::ForceReference,
            "motor_command" => ExcitationTarget::MotorCommand,
            t => return Err(format!("excitation.target {t:?} unknown; expected force_reference or motor_command")),
        };
        if !(self.offset.is_finite() && self.start_s.is_finite()) {
            return Err(format!("excitation.offset {} / start_s {} must be finite", self.offset, self.start_s));
        }
        let signal = match self.kind.as_str() {
            "none" => return Ok(None),
            "sine" => {
                if !(self.amplitude.is_finite() && self.frequency_hz.is_finite() && self.frequency_hz > 0.0) {
                    return Err(format!(
                        "excitation sine needs finite amplitude and frequency_hz > 0, got {} / {}",
                        self.amplitude, self.frequency_hz
                    ));
                }
                Signal::Sine { amplitude: self.amplitude, frequency_hz: self.frequency_hz }
            }
            "stepped_sine" => {
                if !(self.amplitude.is_finite()
                    && self.dwell_s.is_finite()
                    && self.dwell_s > 0.0
                    && !self.frequencies_hz.is_empty()
                    && self.frequencies_hz.iter().all(|f| f.is_finite() && *f > 0.0))
                {
                    return Err(format!(
                        "excitation stepped_sine needs finite amplitude, dwell_s > 0 and frequencies > 0, got {} / {} / {:?}",
                        self.amplitude, self.dwell_s, self.frequencies_hz
                    ));
                }
                Signal::Stepped { amplitude: self.amplitude, frequencies_hz: self.frequencies_hz.clone(), dwell_s: self.dwell_s }
            }
            "multisine" => {
                let spec = sim_plant::ident::MultisineSpec {
                    f_min_hz: self.f_min_hz,
                    f_max_hz: self.f_max_hz,
                    period_s: self.period_s,
                    sample_rate_hz: self.sample_rate_hz,
                    rms: self.rms,
                    crest_iterations: usize::try_from(self.crest_iterations.clamp(0, 1000)).unwrap_or(0),
                };
                Signal::Multisine(sim_plant::ident::multisine(&spec).map_err(|e| format!("excitation multisine: {e}"))?)
            }
            k => return Err(format!("excitation.kind {k:?} unknown; expected none, multisine or sine")),
        };
        Ok(Some(Excitation { target, signal, offset: self.offset, start_s: self.start_s }))
    }
}

impl Excitation {
    /// Value at t (s). The multisine is sampled at index round((t − start) · fs), so on the
    /// control grid it is exactly its table (periodic).
    pub fn at(&self, t_s: f64) -> f64 {
        let tau = t_s - self.start_s;
        if tau < 0.0 {
            return self.offset;
        }
        self.offset
            + match &self.signal {
                Signal::Sine { amplitude, frequency_hz } => amplitude * (std::f64::consts::TAU * frequency_hz * tau).sin(),
                Signal::Multisine(ms) => ms.at((tau * ms.sample_rate_hz).round() as usize),
                Signal::Stepped { amplitude, frequencies_hz, dwell_s } => {
                    // Integer step index from rounded ns so tick times on the grid never fall
                    // into the previous step by rounding.
                    let i = ((tau * 1e9).round() as i64 / (dwell_s * 1e9).round().max(1.0) as i64) as usize;
                    match frequencies_hz.get(i) {
                        Some(f) => amplitude * (std::f64::consts::TAU * f * (tau - i as f64 * dwell_s)).sin(),
                        None => 0.0,
                    }
                }
            }
    }

    /// The multisine, if that is what this is.
    pub fn multisine(&self) -> Option<&sim_plant::ident::Multisine> {
        match &self.signal {
            Signal::Multisine(m) => Some(m),
            Signal::Sine { .. } | Signal::Stepped { .. } => None,
        }
    }
}
