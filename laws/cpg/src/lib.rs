//! Open-loop central pattern generator of seed 002 §III (the 400 g laminate-leg quadruped).
//! Pure: no DDS, no clock, no I/O; time is the `dt_s` argument of [`Cpg::step`].
//!
//! Four coupled phase oscillators, eq. (1):
//! ```text
//! φ̇_i = 2π f + Σ_j α_φ c_ij sin(φ_j − φ_i − ψ_ij),   α_φ = 1, c_ij = 0 if i = j else 1
//! ```
//! leg i = 0 FL (LF), 1 FR (RF), 2 RL (LH), 3 RR (RH). ψ per [`Gait`] (see `gait`).
//! Hip, eqs. (2)–(3): θ^h = a^h cos φ^h + o^h, φ^h = φ/(2d) if φ < 2πd else
//! (φ − 2πd)/(2(1 − d)) + π. Knee, eqs. (4)–(5): θ^k = a^k φ^k + o^k, φ^k = 1 if
//! 2π(d + o_r(1 − d)) < φ < 2π else 0. Parameters, eq. (6): ṗ = α_p (p_d − p), α_p = 10;
//! here ψ is smoothed the same way (through its per-leg offsets), so a gait switch moves the
//! targets, never the phases. Defaults: Table I ([`CpgParams`]).

pub mod convergence;
mod cpg;
mod diagram;
mod gait;
mod params;

pub use cpg::{
    hip_angle_rad, hip_phase, in_stance, knee_angle_rad, knee_retracted, phase_rates_eq1, wrap_phase, wrap_pi, Cpg, CpgOutput, CpgState,
    NewCpgError, RestoreError, SmoothedParams, StepError, MAX_DT_S, PAPER_DT_S, PAPER_RATE_HZ,
};
pub use diagram::{gait_diagram, ContactInterval, ContactKind, GaitDiagram, GaitDiagramError, GaitSample};
pub use gait::{psi_from_offsets, Gait, GaitCommand, Leg, NUM_LEGS};
pub use params::{CpgParams, LegVariant, ParamsError, PerLeg, TableIError, MAX_FREQUENCY_HZ, MAX_PHASE_COUPLING_GAIN_PER_S};
