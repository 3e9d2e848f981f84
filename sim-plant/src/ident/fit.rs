//! Nonlinear least-squares fit of the second-order process model of seed 003 eq. (1):
//! `H(s) = K_H ω_e² / (s² + 2 ζ ω_e s + ω_e²)`, to an FRF or to time data (Process Model
//! Identification, Ljung 1999, as §4.1 describes).
//!
//! The optimiser is a small Levenberg–Marquardt (Marquardt's diagonal scaling, forward-
//! difference Jacobian) on nalgebra, written here because the problem has three parameters
//! and the `levenberg-marquardt` crate pins its own nalgebra major version, which would put
//! a second nalgebra into the workspace for ~60 lines of algorithm. Parameters are
//! optimised as (K_H, ln ω_e, ln ζ) so ω_e and ζ stay positive.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

use super::{check_finite, check_positive, FrfPoint, IdentError};
use crate::integrate::rk4_step;

/// Parameters of eq. (1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondOrderModel {
    /// K_H, static gain (output per input unit, e.g. N/V).
    pub gain: f64,
    /// ω_e, rad/s.
    pub eigenfrequency_rad_per_s: f64,
    /// ζ.
    pub damping_ratio: f64,
}

impl SecondOrderModel {
    /// H(jω) (times e^{−jω τ} for a known pure delay τ).
    pub fn response(&self, w_rad_per_s: f64, delay_s: f64) -> Complex<f64> {
        let (k, we, z) = (self.gain, self.eigenfrequency_rad_per_s, self.damping_ratio);
        let s = Complex::new(0.0, w_rad_per_s);
        let h = Complex::new(k * we * we, 0.0) / (s * s + s * (2.0 * z * we) + we * we);
        h * Complex::from_polar(1.0, -w_rad_per_s * delay_s)
    }

    fn to_p(self) -> [f64; 3] {
        [self.gain, self.eigenfrequency_rad_per_s.ln(), self.damping_ratio.ln()]
    }

    fn from_p(p: &[f64; 3]) -> Self {
        SecondOrderModel { gain: p[0], eigenfrequency_rad_per_s: p[1].exp(), damping_ratio: p[2].exp() }
    }
}

/// A fitted model and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The fitted parameters.
    pub model: SecondOrderModel,
    /// The start the optimiser used.
    pub initial: SecondOrderModel,
    /// Final ½ Σ r², in the residual's units.
    pub cost: f64,
    /// LM iterations taken.
    pub iterations: usize,
    /// Residuals used.
    pub residuals: usize,
}

/// Levenberg–Marquardt on a residual function of 3 parameters. `None` from `f` = infeasible.
fn levenberg_marquardt<F>(f: F, p0: [f64; 3], max_iter: usize) -> Result<([f64; 3], f64, usize), IdentError>
where
    F: Fn(&[f64; 3]) -> Option<Vec<f64>>,
{
    let cost_of = |r: &[f64]| 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let mut p = p0;
    let mut r = f(&p).ok_or(IdentError::FitFailed { reason: "residual not finite at the initial guess" })?;
    let mut cost = cost_of(&r);
    let mut lambda = 1e-3;
    let mut it = 0;
    while it < max_iter {
        it += 1;
        let m = r.len();
        let mut jac = DMatrix::<f64>::zeros(m, 3);
        for j in 0..3 {
            let h = 1e-6 * (1.0 + p[j].abs());
            let mut q = p;
            q[j] += h;
            let rq = f(&q).ok_or(IdentError::FitFailed { reason: "residual not finite near the current estimate" })?;
            for i in 0..m {
                jac[(i, j)] = (rq[i] - r[i]) / h;
            }
        }
        let rv = DVector::from_column_slice(&r);
        let jtj: Matrix3<f64> = (jac.transpose() * &jac).fixed_view::<3, 3>(0, 0).into_owned();
        let jtr: Vector3<f64> = (jac.transpose() * rv).fixed_view::<3, 1>(0, 0).into_owned();
        let mut improved = false;
        for _ in 0..20 {
            let mut a = jtj;
            for d in 0..3 {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-12);
            }
            let Some(delta) = a.lu().solve(&(-jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let q = [p[0] + delta[0], p[1] + delta[1], p[2] + delta[2]];
            if let Some(rq) = f(&q) {
                let cq = cost_of(&rq);
                if cq.is_finite() && cq < cost {
                    let rel = (cost - cq) / cost.max(1e-300);
                    p = q;
                    r = rq;
                    cost = cq;
                    lambda = (lambda / 3.0).max(1e-12);
                    improved = true;
                    if rel < 1e-12 || delta.norm() < 1e-12 {
                        return Ok((p, cost, it));
                    }
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    Ok((p, cost, it))
}

/// Initial guess from an FRF: ω_e where the phase crosses −90°, K_H from the lowest line,
/// ζ = K_H / (2 |H(jω_e)|).
fn initial_from_frf(points: &[&FrfPoint], delay_s: f64) -> SecondOrderModel {
    let gain = points.first().map_or(1.0, |p| p.h.norm());
    let mut we = points.last().map_or(10.0, |p| 2.0 * std::f64::consts::PI * p.frequency_hz * 0.5);
    let mut mag_at = gain;
    for w in points.windows(2) {
        let ph = |p: &FrfPoint| {
            let w = 2.0 * std::f64::consts::PI * p.frequency_hz;
            (p.h * Complex::from_polar(1.0, w * delay_s)).arg()
        };
        let (a, b) = (ph(w[0]), ph(w[1]));
        let half = -std::f64::consts::FRAC_PI_2;
        if a > half && b <= half {
            let fa = w[0].frequency_hz;
            let fb = w[1].frequency_hz;
            let f = fa + (fb - fa) * (a - half) / (a - b);
            we = 2.0 * std::f64::consts::PI * f;
            mag_at = 0.5 * (w[0].h.norm() + w[1].h.norm());
            break;
        }
    }
    let zeta = (gain / (2.0 * mag_at.max(1e-12))).clamp(0.05, 5.0);
    SecondOrderModel { gain, eigenfrequency_rad_per_s: we, damping_ratio: zeta }
}

/// Fit eq. (1) to FRF points with coherence ≥ `min_coherence`, minimising the relative
/// complex error Σ |(H_model(jω_i) e^{−jωτ} − H_i) / H_i|² (every line counts equally, as on
/// a Bode plot). `delay_s` is a known pure delay (e.g. half a sample for ZOH data), not fitted.
pub fn fit_second_order_frf(points: &[FrfPoint], min_coherence: f64, delay_s: f64) -> Result<FitReport, IdentError> {
    let used: Vec<&FrfPoint> =
        points.iter().filter(|p| p.coherence >= min_coherence && p.h.norm() > 0.0 && p.h.norm().is_finite()).collect();
    if used.len() < 3 {
        return Err(IdentError::TooFewSamples { what: "FRF lines above the coherence threshold", needed: 3, got: used.len() });
    }
    let initial = initial_from_frf(&used, delay_s);
    let resid = |p: &[f64; 3]| -> Option<Vec<f64>> {
        let m = SecondOrderModel::from_p(p);
        let mut r = Vec::with_capacity(2 * used.len());
        for pt in &used {
            let w = 2.0 * std::f64::consts::PI * pt.frequency_hz;
            let e = (m.response(w, delay_s) - pt.h) / pt.h.norm();
            r.push(e.re);
            r.push(e.im);
        }
        r.iter().all(|v| v.is_finite()).then_some(r)
    };
    let (p, cost, iterations) = levenberg_marquardt(resid, initial.to_p(), 200)?;
    Ok(FitReport { model: SecondOrderModel::from_p(&p), initial, cost, iterations, residuals: 2 * used.len() })
}

/// Output of eq. (1) driven by `u` held constant over each sample (ZOH), from rest,
/// 4 RK4 substeps per sample. `ŷ[n]` is the output at t = n·dt.
pub fn simulate_second_order(model: &SecondOrderModel, u: &[f64], dt_s: f64) -> Vec<f64> {
    let (k, we, z) = (model.gain, model.eigenfrequency_rad_per_s, model.damping_ratio);
    let h = dt_s / 4.0;
    let mut x = nalgebra::Vector2::<f64>::zeros();
    let mut out = Vec::with_capacity(u.len());
    for &un in u {
        out.push(x[0]);
        for _ in 0..4 {
            x = rk4_step(
                |_, s: &nalgebra::Vector2<f64>| nalgebra::Vector2::new(s[1], we * we * (k * un - s[0]) - 2.0 * z * we * s[1]),
                0.0,
                &x,
                h,
            );
        }
    }
    out
}

/// Fit eq. (1) to time data (output error, ZOH input, model from rest), starting at
/// `initial` (e.g. an FRF fit). The first `skip` samples are simulated but not weighted, so
/// a run that started from rest can drop its transient either way.
pub fn fit_second_order_time(u: &[f64], y: &[f64], dt_s: f64, initial: SecondOrderModel, skip: usize) -> Result<FitReport, IdentError> {
    check_positive("dt_s", dt_s)?;
    if u.len() != y.len() {
        return Err(IdentError::LengthMismatch { a_name: "u", a_len: u.len(), b_name: "y", b_len: y.len() });
    }
    check_finite("u", u)?;
    check_finite("y", y)?;
    if y.len() < skip + 10 {
        return Err(IdentError::TooFewSamples { what: "samples after skip", needed: skip + 10, got: y.len() });
    }
    for (name, v) in
        [("initial.eigenfrequency_rad_per_s", initial.eigenfrequency_rad_per_s), ("initial.damping_ratio", initial.damping_ratio)]
    {
        check_positive(name, v)?;
    }
    let resid = |p: &[f64; 3]| -> Option<Vec<f64>> {
        let m = SecondOrderModel::from_p(p);
        let yh = simulate_second_order(&m, u, dt_s);
        let r: Vec<f64> = yh[skip..].iter().zip(&y[skip..]).map(|(a, b)| a - b).collect();
        r.iter().all(|v| v.is_finite()).then_some(r)
    };
    let (p, cost, iterations) = levenberg_marquardt(resid, initial.to_p(), 60)?;
    Ok(FitReport { model: SecondOrderModel::from_p(&p), initial, cost, iterations, residuals: y.len() - skip })
}
