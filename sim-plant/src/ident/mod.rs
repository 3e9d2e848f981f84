//! System identification of seed 003 §4.1 / §4.3: crest-optimised multisine excitation,
//! H1 frequency-response estimate with coherence (Welch segment averaging), nonlinear
//! least-squares fit of the second-order process model of eq. (1)
//! `H = K_H ω_e² / (s² + 2 ζ ω_e s + ω_e²)` to an FRF or to time data, the VAF of eq. (5)
//! and the fidelity of eq. (6).
//!
//! Pure functions on slices: no clocks, no I/O. Units are those of the data (the SEA tests
//! use u in V, y = F_a in N, so K_H is in N/V).

mod fit;
mod frf;
mod metrics;
mod multisine;

pub use fit::{fit_second_order_frf, fit_second_order_time, simulate_second_order, FitReport, SecondOrderModel};
pub use frf::{frf_h1, FrfPoint, Window};
pub use metrics::{fidelity_percent, sine_fit, vaf_percent, SineFit};
pub use multisine::{multisine, Multisine, MultisineSpec};

use thiserror::Error;

/// Why an identification routine refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdentError {
    /// An argument is out of its range.
    #[error("{name} = {value} is out of range: {reason}")]
    InvalidArgument { name: &'static str, value: f64, reason: &'static str },
    /// Two series that must be equally long are not.
    #[error("length mismatch: {a_name} has {a_len} samples, {b_name} has {b_len}")]
    LengthMismatch { a_name: &'static str, a_len: usize, b_name: &'static str, b_len: usize },
    /// Too little data for the operation.
    #[error("need at least {needed} {what}, got {got}")]
    TooFewSamples { what: &'static str, needed: usize, got: usize },
    /// A sample is NaN or infinite.
    #[error("{name}[{index}] is not finite")]
    NonFinite { name: &'static str, index: usize },
    /// The data carry no variance (var(y) = 0), so VAF/fidelity are undefined.
    #[error("{name} has zero variance")]
    ZeroVariance { name: &'static str },
    /// The fit did not produce a finite result.
    #[error("fit failed: {reason}")]
    FitFailed { reason: &'static str },
}

pub(crate) fn check_finite(name: &'static str, x: &[f64]) -> Result<(), IdentError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(IdentError::NonFinite { name, index }),
        None => Ok(()),
    }
}

pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), IdentError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(IdentError::InvalidArgument { name, value, reason: "must be finite and > 0" })
    }
}
