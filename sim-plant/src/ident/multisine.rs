//! Crest-optimised multisine (seed 003 §4.1: "a crest-optimized multisine signal was used,
//! containing frequencies from 0.1–20 Hz or 0.1–30 Hz").
//!
//! Flat-amplitude lines on the grid k/T (T = period) between f_min and f_max. Phases start
//! from Schroeder's law φ_k = −π k (k − 1) / K (k = 1..K over the excited lines), then
//! are improved by the clipping iteration of Van der Ouderaa et al. (1988): clip the time
//! signal at a fraction of its peak, take the FFT, keep the new phases on the excited lines
//! with the original flat amplitudes, zero everything else, inverse FFT; keep the best.
//! Crest factor = max|x| / rms(x) (√2 for one sine).

use rustfft::{num_complex::Complex, FftPlanner};
use serde::{Deserialize, Serialize};

use super::{check_positive, IdentError};

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultisineSpec {
    /// Lowest excited frequency, Hz (rounded up to the grid 1/period).
    pub f_min_hz: f64,
    /// Highest excited frequency, Hz (rounded down to the grid).
    pub f_max_hz: f64,
    /// Period T, s; the frequency resolution is 1/T.
    pub period_s: f64,
    /// Sample rate, Hz; must exceed 2 f_max.
    pub sample_rate_hz: f64,
    /// RMS of the generated signal (e.g. V of control command).
    pub rms: f64,
    /// Clipping iterations after the Schroeder start (0 = pure Schroeder).
    pub crest_iterations: usize,
}

impl MultisineSpec {
    /// 0.1–20 Hz, 10 s period, 1 kHz, 40 crest iterations, given RMS.
    pub fn band_0p1_to_20_hz(rms: f64) -> Self {
        MultisineSpec { f_min_hz: 0.1, f_max_hz: 20.0, period_s: 10.0, sample_rate_hz: 1000.0, rms, crest_iterations: 40 }
    }

    /// 0.1–30 Hz, 10 s period, 1 kHz, 40 crest iterations, given RMS.
    pub fn band_0p1_to_30_hz(rms: f64) -> Self {
        MultisineSpec { f_max_hz: 30.0, ..Self::band_0p1_to_20_hz(rms) }
    }
}

/// One period of the signal and what it contains.
#[derive(Debug, Clone, PartialEq)]
pub struct Multisine {
    /// One period, `round(period_s · sample_rate_hz)` samples, at t = n / sample_rate_hz.
    pub samples: Vec<f64>,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// FFT bin indices of the excited lines (frequency = bin / period).
    pub excited_bins: Vec<usize>,
    /// Crest factor of the returned signal.
    pub crest_factor: f64,
    /// Crest factor with the Schroeder phases alone (before the iteration).
    pub schroeder_crest_factor: f64,
}

impl Multisine {
    /// Excited frequencies, Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        let n = self.samples.len() as f64;
        self.excited_bins.iter().map(|&k| k as f64 * self.sample_rate_hz / n).collect()
    }

    /// The periodic signal at sample index `n` (wraps around the period).
    pub fn at(&self, n: usize) -> f64 {
        self.samples[n % self.samples.len()]
    }
}

fn crest(x: &[f64]) -> f64 {
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    peak / rms
}

/// Generate one period of a crest-optimised multisine.
pub fn multisine(spec: &MultisineSpec) -> Result<Multisine, IdentError> {
    check_positive("period_s", spec.period_s)?;
    check_positive("sample_rate_hz", spec.sample_rate_hz)?;
    check_positive("rms", spec.rms)?;
    check_positive("f_max_hz", spec.f_max_hz)?;
    if !(spec.f_min_hz.is_finite() && spec.f_min_hz >= 0.0 && spec.f_min_hz <= spec.f_max_hz) {
        return Err(IdentError::InvalidArgument { name: "f_min_hz", value: spec.f_min_hz, reason: "must be finite, >= 0 and <= f_max_hz" });
    }
    if 2.0 * spec.f_max_hz >= spec.sample_rate_hz {
        return Err(IdentError::InvalidArgument { name: "f_max_hz", value: spec.f_max_hz, reason: "must be below the Nyquist frequency" });
    }
    let n = (spec.period_s * spec.sample_rate_hz).round() as usize;
    // Bins on the grid k / T; a small tolerance so 0.1 Hz · 10 s = 1 is not lost to rounding.
    let k_lo = ((spec.f_min_hz * spec.period_s) - 1e-9).ceil().max(1.0) as usize;
    let k_hi = ((spec.f_max_hz * spec.period_s) + 1e-9).floor() as usize;
    if k_hi < k_lo {
        return Err(IdentError::TooFewSamples { what: "excited lines", needed: 1, got: 0 });
    }
    let bins: Vec<usize> = (k_lo..=k_hi).collect();
    let kk = bins.len() as f64;
    let mut phases: Vec<f64> = (1..=bins.len()).map(|k| -std::f64::consts::PI * (k as f64) * (k as f64 - 1.0) / kk).collect();

    let mut planner = FftPlanner::<f64>::new();
    let ifft = planner.plan_fft_inverse(n);
    let fft = planner.plan_fft_forward(n);
    let synth = |phases: &[f64]| -> Vec<f64> {
        let mut buf = vec![Complex::new(0.0, 0.0); n];
        for (&k, &ph) in bins.iter().zip(phases) {
            buf[k] = Complex::from_polar(1.0, ph);
            buf[n - k] = Complex::from_polar(1.0, -ph);
        }
        ifft.process(&mut buf);
        buf.iter().map(|c| c.re).collect()
    };
    let mut x = synth(&phases);
    let schroeder_cf = crest(&x);
    let (mut best_cf, mut best_x) = (schroeder_cf, x.clone());
    for _ in 0..spec.crest_iterations {
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        // Clip at the midpoint between rms·1.2 and the peak: aggressive enough to move
        // phases, mild enough not to flatten the spectrum.
        let level = 0.5 * (peak + 1.2 * rms).min(2.0 * peak);
        let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v.max(-level).min(level), 0.0)).collect();
        fft.process(&mut buf);
        for (ph, &k) in phases.iter_mut().zip(&bins) {
            *ph = buf[k].arg();
        }
        x = synth(&phases);
        let cf = crest(&x);
        if cf < best_cf {
            best_cf = cf;
            best_x = x.clone();
        }
    }
    let rms = (best_x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let scale = spec.rms / rms;
    Ok(Multisine {
        samples: best_x.iter().map(|v| v * scale).collect(),
        sample_rate_hz: spec.sample_rate_hz,
        excited_bins: bins,
        crest_factor: best_cf,
        schroeder_crest_factor: schroeder_cf,
    })
}
