//! Fit-quality measures of seed 003: VAF, eq. (5), and the sine fidelity, eq. (6).

use serde::{Deserialize, Serialize};

use super::{check_finite, check_positive, IdentError};

fn variance(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    let m = x.clone().sum::<f64>() / n;
    x.map(|v| (v - m) * (v - m)).sum::<f64>() / n
}

/// VAF = (1 − var(y − ŷ) / var(y)) · 100 %, eq. (5). 100 % = perfect; can be negative.
pub fn vaf_percent(y: &[f64], y_hat: &[f64]) -> Result<f64, IdentError> {
    if y.len() != y_hat.len() {
        return Err(IdentError::LengthMismatch { a_name: "y", a_len: y.len(), b_name: "y_hat", b_len: y_hat.len() });
    }
    if y.len() < 2 {
        return Err(IdentError::TooFewSamples { what: "samples", needed: 2, got: y.len() });
    }
    check_finite("y", y)?;
    check_finite("y_hat", y_hat)?;
    let vy = variance(y.iter().copied());
    if vy <= 0.0 {
        return Err(IdentError::ZeroVariance { name: "y" });
    }
    let ve = variance(y.iter().zip(y_hat).map(|(a, b)| a - b));
    Ok((1.0 - ve / vy) * 100.0)
}

/// RMS-optimal sine `R(t) = a sin(ωt) + b cos(ωt) + c` fitted to samples (least squares:
/// the "RMS-based optimal fit" of §4.3.4 that removes gain and phase).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SineFit {
    /// a.
    pub sin_coeff: f64,
    /// b.
    pub cos_coeff: f64,
    /// c.
    pub offset: f64,
    /// sqrt(a² + b²).
    pub amplitude: f64,
    /// atan2(b, a), rad: R = amplitude · sin(ωt + phase) + c.
    pub phase_rad: f64,
}

impl SineFit {
    /// R(t).
    pub fn eval(&self, w_rad_per_s: f64, t_s: f64) -> f64 {
        self.sin_coeff * (w_rad_per_s * t_s).sin() + self.cos_coeff * (w_rad_per_s * t_s).cos() + self.offset
    }
}

/// Least-squares sine of known frequency through `y` sampled at `t_s`.
pub fn sine_fit(t_s: &[f64], y: &[f64], frequency_hz: f64) -> Result<SineFit, IdentError> {
    check_positive("frequency_hz", frequency_hz)?;
    if t_s.len() != y.len() {
        return Err(IdentError::LengthMismatch { a_name: "t_s", a_len: t_s.len(), b_name: "y", b_len: y.len() });
    }
    if y.len() < 3 {
        return Err(IdentError::TooFewSamples { what: "samples", needed: 3, got: y.len() });
    }
    check_finite("t_s", t_s)?;
    check_finite("y", y)?;
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (&t, &v) in t_s.iter().zip(y) {
        let r = nalgebra::Vector3::new((w * t).sin(), (w * t).cos(), 1.0);
        ata += r * r.transpose();
        atb += r * v;
    }
    let sol = ata
        .cholesky()
        .map(|c| c.solve(&atb))
        .ok_or(IdentError::FitFailed { reason: "singular sine regression (samples cover too little of a period)" })?;
    Ok(SineFit { sin_coeff: sol[0], cos_coeff: sol[1], offset: sol[2], amplitude: sol[0].hypot(sol[1]), phase_rad: sol[1].atan2(sol[0]) })
}

/// Fidelity, eq. (6): `(1 − var(y − R)/var(y)) · 100 %` with R the RMS-optimal sine of
/// [`sine_fit`]. 100 % = an undistorted sine.
pub fn fidelity_percent(t_s: &[f64], y: &[f64], frequency_hz: f64) -> Result<f64, IdentError> {
    let fit = sine_fit(t_s, y, frequency_hz)?;
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let r: Vec<f64> = t_s.iter().map(|&t| fit.eval(w, t)).collect();
    vaf_percent(y, &r)
}
