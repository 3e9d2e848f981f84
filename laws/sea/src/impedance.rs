//! Impedance modes of the Bowden-cable SEA (seed 003 §2.2–2.3, §4.3.3): the two "extreme
//! ideal modes" rendered through the existing §4.3.2 force loop ([`ForceLoop`]).
//!
//! ```text
//! robot in charge  (ImpedanceMode::Stiffness): F_ref = −K_d (x3 − x3_0) − B_d x3'
//! patient in charge (ImpedanceMode::ZeroForce): F_ref = 0
//! ```
//!
//! "Measure position and display force": x3, x3' come from the joint encoder, F_ref goes to
//! the spring-length PID. By default the PID's D term is fed the spring-length rate
//! `(x1' − x3')` instead of the raw motor velocity x1' (`d_term_on_spring_rate`): with the
//! output moving, the raw x1' makes the D term damp the *output* motion (seed 003 Fig. 9),
//! an extra k_m K_d c_tot/c_s ≈ 3 kN s/m on the default gains, which is exactly what the
//! zero-force mode must not do. The joint encoder that impedance control needs anyway makes
//! the correction free. `false` reproduces the paper's plain force loop.
//!
//! Sign convention: F_a = c_tot (x1 − x3) acts on the output in +x3, so a rendered spring
//! is F_a = −K_d (x3 − x3_0).

use serde::{Deserialize, Serialize};
use sim_plant::{SeaError, SeaLoad, SeaPlant, SeaPlantState};
use thiserror::Error;

use crate::{ForceLoop, ForceLoopError, ForceLoopOutput, ForceLoopParams, SeaMeasurement};

/// The interaction mode (typed; an unknown `mode` tag fails to deserialise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum ImpedanceMode {
    /// Patient in charge: F_ref = 0 (minimal output impedance, §4.3.3).
    ZeroForce,
    /// Robot in charge: F_ref = −K_d (x3 − x3_0) − B_d x3'.
    Stiffness {
        /// K_d, desired output stiffness, N/m (≥ 0). Translational, on the joint disk:
        /// angular = K_d r² (r = 0.047 m).
        stiffness_n_per_m: f64,
        /// B_d, desired output damping, N s/m (≥ 0).
        damping_n_s_per_m: f64,
        /// x3_0, rest position, m.
        rest_position_m: f64,
    },
}

/// Why an impedance mode or step was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ImpedanceError {
    /// A mode name that is not `zero_force` or `stiffness`.
    #[error("unknown impedance mode {name:?}; expected \"zero_force\" or \"stiffness\"")]
    UnknownMode { name: String },
    /// A mode parameter is NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFinite { name: &'static str, value: f64 },
    /// A stiffness or damping is negative (would render an active, energy-producing output).
    #[error("{name} must be >= 0 (negative values render an active output), got {value}")]
    Negative { name: &'static str, value: f64 },
    /// A measured output position or velocity is not finite.
    #[error("output measurement must be finite, got x3 = {x3_m} m, x3' = {v3_m_per_s} m/s")]
    NonFiniteOutput { x3_m: f64, v3_m_per_s: f64 },
    /// The force loop refused.
    #[error("force loop: {0}")]
    Loop(#[from] ForceLoopError),
}

impl ImpedanceMode {
    /// Build a mode from a parameter-server style name and values (`k`, `b`, `x0` are only
    /// used by `stiffness`), validated.
    pub fn from_name(name: &str, stiffness_n_per_m: f64, damping_n_s_per_m: f64, rest_position_m: f64) -> Result<Self, ImpedanceError> {
        let m = match name {
            "zero_force" => ImpedanceMode::ZeroForce,
            "stiffness" => ImpedanceMode::Stiffness { stiffness_n_per_m, damping_n_s_per_m, rest_position_m },
            other => return Err(ImpedanceError::UnknownMode { name: other.to_owned() }),
        };
        m.validate()?;
        Ok(m)
    }

    /// Finite values; K_d, B_d ≥ 0.
    pub fn validate(&self) -> Result<(), ImpedanceError> {
        match *self {
            ImpedanceMode::ZeroForce => Ok(()),
            ImpedanceMode::Stiffness { stiffness_n_per_m, damping_n_s_per_m, rest_position_m } => {
                for (name, value) in [
                    ("stiffness_n_per_m", stiffness_n_per_m),
                    ("damping_n_s_per_m", damping_n_s_per_m),
                    ("rest_position_m", rest_position_m),
                ] {
                    if !value.is_finite() {
                        return Err(ImpedanceError::NonFinite { name, value });
                    }
                }
                for (name, value) in [("stiffness_n_per_m", stiffness_n_per_m), ("damping_n_s_per_m", damping_n_s_per_m)] {
                    if value < 0.0 {
                        return Err(ImpedanceError::Negative { name, value });
                    }
                }
                Ok(())
            }
        }
    }

    /// F_ref(x3, x3'), N. Pure.
    pub fn force_reference_n(&self, x3_m: f64, v3_m_per_s: f64) -> f64 {
        match *self {
            ImpedanceMode::ZeroForce => 0.0,
            ImpedanceMode::Stiffness { stiffness_n_per_m, damping_n_s_per_m, rest_position_m } => {
                -stiffness_n_per_m * (x3_m - rest_position_m) - damping_n_s_per_m * v3_m_per_s
            }
        }
    }
}

/// What the impedance law reads each tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceMeasurement {
    /// l, SE spring deflection, m.
    pub spring_deflection_m: f64,
    /// x1', motor velocity, m/s.
    pub motor_velocity_m_per_s: f64,
    /// x3, output (joint) position on the disk, m.
    pub output_position_m: f64,
    /// x3', output velocity, m/s.
    pub output_velocity_m_per_s: f64,
}

impl ImpedanceMeasurement {
    /// An ideal sensor set on a plant state.
    pub fn from_plant_state(s: &SeaPlantState) -> Self {
        ImpedanceMeasurement {
            spring_deflection_m: s.spring_deflection_m,
            motor_velocity_m_per_s: s.v1_m_per_s,
            output_position_m: s.x3_m,
            output_velocity_m_per_s: s.v3_m_per_s,
        }
    }
}

/// Options of the impedance law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImpedanceOptions {
    /// Feed the D term (x1' − x3') instead of x1' (see the module doc). Default true.
    pub d_term_on_spring_rate: bool,
}

impl Default for ImpedanceOptions {
    fn default() -> Self {
        ImpedanceOptions { d_term_on_spring_rate: true }
    }
}

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImpedanceOutput {
    /// F_ref handed to the force loop, N.
    pub force_ref_n: f64,
    /// The force loop's output (motor command).
    pub force_loop: ForceLoopOutput,
}

/// The impedance law: mode → F_ref → the §4.3.2 force loop. State: the force loop's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImpedanceLaw {
    /// The inner force loop (snapshot/restore through it).
    pub force_loop: ForceLoop,
}

impl ImpedanceLaw {
    /// One control tick. Errors leave the state unchanged.
    pub fn step(
        &mut self,
        meas: &ImpedanceMeasurement,
        mode: &ImpedanceMode,
        options: &ImpedanceOptions,
        loop_params: &ForceLoopParams,
        dt_s: f64,
    ) -> Result<ImpedanceOutput, ImpedanceError> {
        mode.validate()?;
        let (x3, v3) = (meas.output_position_m, meas.output_velocity_m_per_s);
        if !(x3.is_finite() && v3.is_finite()) {
            return Err(ImpedanceError::NonFiniteOutput { x3_m: x3, v3_m_per_s: v3 });
        }
        let force_ref_n = mode.force_reference_n(x3, v3);
        let v_d = if options.d_term_on_spring_rate { meas.motor_velocity_m_per_s - v3 } else { meas.motor_velocity_m_per_s };
        let inner = SeaMeasurement { spring_deflection_m: meas.spring_deflection_m, motor_velocity_m_per_s: v_d };
        let force_loop = self.force_loop.step(&inner, force_ref_n, loop_params, dt_s)?;
        Ok(ImpedanceOutput { force_ref_n, force_loop })
    }
}

// ---------------------------------------------------------------------------------------------
// Imposed-motion harness (§4.3.3: the output moved "by hand")
// ---------------------------------------------------------------------------------------------

/// An output motion x3(t) imposed from outside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ImposedMotion {
    /// x3 = offset + A sin(2π f t).
    Sine {
        /// A, m.
        amplitude_m: f64,
        /// f, Hz.
        frequency_hz: f64,
        /// m.
        offset_m: f64,
    },
    /// Sum of sines (a hand-like band, e.g. 0.7–4 Hz): x3 = Σ A_i sin(2π f_i t + φ_i).
    SumOfSines {
        /// (A_i m, f_i Hz, φ_i rad).
        components: Vec<(f64, f64, f64)>,
    },
}

impl ImposedMotion {
    /// (x3, x3') at t.
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        let tau = 2.0 * std::f64::consts::PI;
        match self {
            ImposedMotion::Sine { amplitude_m, frequency_hz, offset_m } => {
                let w = tau * frequency_hz;
                (offset_m + amplitude_m * (w * t_s).sin(), amplitude_m * w * (w * t_s).cos())
            }
            ImposedMotion::SumOfSines { components } => components.iter().fold((0.0, 0.0), |(x, v), &(a, f, ph)| {
                let w = tau * f;
                (x + a * (w * t_s + ph).sin(), v + a * w * (w * t_s + ph).cos())
            }),
        }
    }
}

/// Who drives the motor in the imposed-motion harness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation<'a> {
    /// u = 0: the uncontrolled, back-driven actuator (eq. (3)).
    Uncontrolled,
    /// The impedance law in the given mode.
    Controlled {
        /// Mode.
        mode: &'a ImpedanceMode,
        /// Options.
        options: &'a ImpedanceOptions,
        /// Force-loop gains.
        loop_params: &'a ForceLoopParams,
    },
}

/// One tick of [`simulate_imposed_motion`] (state at t_k, command u_k).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImposedSample {
    /// t_k, s.
    pub t_s: f64,
    /// x3(t_k), m.
    pub x3_m: f64,
    /// x3'(t_k), m/s.
    pub v3_m_per_s: f64,
    /// F_a(t_k), N.
    pub force_n: f64,
    /// F_ref(t_k), N (0 when uncontrolled).
    pub force_ref_n: f64,
    /// u_k, V.
    pub motor_command_v: f64,
}

/// Why the imposed-motion harness stopped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ImposedHarnessError {
    /// The plant's load is not `Imposed`.
    #[error("the plant's load must be SeaLoad::Imposed")]
    NotImposed,
    /// Bad timing.
    #[error("need control_dt_s > 0, t_end_s >= 0, substeps >= 1; got {control_dt_s} s, {t_end_s} s, {substeps}")]
    InvalidTiming { control_dt_s: f64, t_end_s: f64, substeps: usize },
    /// The law refused at a tick.
    #[error("law at tick {tick}: {source}")]
    Law { tick: usize, source: ImpedanceError },
    /// The plant refused at a tick.
    #[error("plant at tick {tick}: {source}")]
    Plant { tick: usize, source: SeaError },
}

/// Run an `Imposed`-load plant and the law (or u = 0) in lockstep, same tick contract as
/// [`crate::simulate_closed_loop`]: t_k = k·dt; read state; u_k; then `substeps` RK4 steps,
/// each given the imposed (x3, x3') at its own start time.
pub fn simulate_imposed_motion(
    plant: &mut SeaPlant,
    law: &mut ImpedanceLaw,
    actuation: Actuation<'_>,
    motion: &ImposedMotion,
    t_end_s: f64,
    control_dt_s: f64,
    substeps: usize,
) -> Result<Vec<ImposedSample>, ImposedHarnessError> {
    if !matches!(plant.params().load, SeaLoad::Imposed) {
        return Err(ImposedHarnessError::NotImposed);
    }
    if !(control_dt_s.is_finite() && control_dt_s > 0.0 && t_end_s.is_finite() && t_end_s >= 0.0 && substeps >= 1) {
        return Err(ImposedHarnessError::InvalidTiming { control_dt_s, t_end_s, substeps });
    }
    let n_ticks = (t_end_s / control_dt_s).round() as usize;
    let h = control_dt_s / substeps as f64;
    let t0 = plant.time_s();
    // Put the output where the motion starts so the first step is not a jump.
    if n_ticks > 0 {
        let (x, v) = motion.at(t0);
        let mut s = plant.state();
        if s.x3_m != x {
            s.x1_m += x - s.x3_m;
            s.x3_m = x;
            s.v3_m_per_s = v;
            plant.set_state(s);
        }
    }
    let mut out = Vec::with_capacity(n_ticks);
    for tick in 0..n_ticks {
        let t = t0 + tick as f64 * control_dt_s;
        let s = plant.state();
        let (x3, v3) = motion.at(t);
        let (u, f_ref) = match actuation {
            Actuation::Uncontrolled => (0.0, 0.0),
            Actuation::Controlled { mode, options, loop_params } => {
                let meas = ImpedanceMeasurement {
                    output_position_m: x3,
                    output_velocity_m_per_s: v3,
                    ..ImpedanceMeasurement::from_plant_state(&s)
                };
                let o = law
                    .step(&meas, mode, options, loop_params, control_dt_s)
                    .map_err(|source| ImposedHarnessError::Law { tick, source })?;
                (o.force_loop.motor_command_v, o.force_ref_n)
            }
        };
        for j in 0..substeps {
            let tj = t + j as f64 * h;
            plant.step(u, Some(motion.at(tj)), h).map_err(|source| ImposedHarnessError::Plant { tick, source })?;
        }
        out.push(ImposedSample { t_s: t, x3_m: x3, v3_m_per_s: v3, force_n: s.force_n, force_ref_n: f_ref, motor_command_v: u });
    }
    Ok(out)
}

/// Output impedance at one frequency from a sine test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImpedancePoint {
    /// Hz.
    pub frequency_hz: f64,
    /// |F_a / x3| at the fundamental, N/m.
    pub magnitude_n_per_m: f64,
    /// arg(F_a / x3), rad (a spring rendered as F = −K x gives ±π).
    pub phase_rad: f64,
    /// max |F_a − mean| over the measured periods, N (includes stick peaks).
    pub peak_force_n: f64,
    /// Fundamental (a, b) of F_a: F ≈ a sin(ωt) + b cos(ωt) + c.
    pub force_fundamental: (f64, f64),
}

/// |F_a/x3| of `plant_params` (load forced to `Imposed`) under a sine x3 of amplitude
/// `amplitude_m`: settle `settle_periods`, then correlate over `periods` periods.
#[allow(clippy::too_many_arguments)]
pub fn impedance_sine_test(
    plant_params: &sim_plant::SeaParams,
    actuation: Actuation<'_>,
    amplitude_m: f64,
    frequency_hz: f64,
    settle_periods: usize,
    periods: usize,
    control_dt_s: f64,
    substeps: usize,
) -> Result<ImpedancePoint, ImposedHarnessError> {
    let mut plant = SeaPlant::new(sim_plant::SeaParams { load: SeaLoad::Imposed, ..*plant_params })
        .map_err(|source| ImposedHarnessError::Plant { tick: 0, source })?;
    let period = 1.0 / frequency_hz;
    let motion = ImposedMotion::Sine { amplitude_m, frequency_hz, offset_m: 0.0 };
    let t_end = (settle_periods + periods) as f64 * period;
    let s = simulate_imposed_motion(&mut plant, &mut ImpedanceLaw::default(), actuation, &motion, t_end, control_dt_s, substeps)?;
    let n_win = ((periods as f64 * period) / control_dt_s).round() as usize;
    let win = &s[s.len().saturating_sub(n_win)..];
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let n = win.len() as f64;
    let (mut fa, mut fb, mut xa, mut xb, mut mean) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for x in win {
        let (sn, cs) = ((w * x.t_s).sin(), (w * x.t_s).cos());
        fa += x.force_n * sn;
        fb += x.force_n * cs;
        xa += x.x3_m * sn;
        xb += x.x3_m * cs;
        mean += x.force_n;
    }
    let (fa, fb, xa, xb, mean) = (2.0 * fa / n, 2.0 * fb / n, 2.0 * xa / n, 2.0 * xb / n, mean / n);
    let peak = win.iter().map(|x| (x.force_n - mean).abs()).fold(0.0, f64::max);
    let phase = fb.atan2(fa) - xb.atan2(xa);
    let phase = (phase + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    Ok(ImpedancePoint {
        frequency_hz,
        magnitude_n_per_m: fa.hypot(fb) / xa.hypot(xb),
        phase_rad: phase,
        peak_force_n: peak,
        force_fundamental: (fa, fb),
    })
}
