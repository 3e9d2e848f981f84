//! H1 frequency-response estimate with coherence, Welch segment averaging (seed 003 §4.3.2:
//! "the frequency response functions were directly calculated from the output response and
//! this signal, averaged ... and then checked on validity ... calculating the coherence").
//!
//! For segments m = 1..M of length L (window w, overlap o):
//! `S_uu = Σ|U_m|²`, `S_yy = Σ|Y_m|²`, `S_yu = Σ Y_m U_m*`,
//! `H1 = S_yu / S_uu`, `γ² = |S_yu|² / (S_uu S_yy)` (1 = linear and noise-free; < 1 means
//! noise, nonlinearity or leakage; with one segment γ² ≡ 1, so use M ≥ 2).
//! For a periodic multisine use L = one period and a rectangular window (no leakage).

use rustfft::{num_complex::Complex, FftPlanner};
use serde::{Deserialize, Serialize};

use super::{check_finite, check_positive, IdentError};

/// Segment window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Window {
    /// No window: for periodic excitation with L = an integer number of periods.
    Rectangular,
    /// Periodic Hann window: for arbitrary (e.g. hand-imposed) signals.
    Hann,
}

/// One frequency line of an FRF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrfPoint {
    /// Hz.
    pub frequency_hz: f64,
    /// H1(jω), output unit per input unit.
    pub h: Complex<f64>,
    /// γ², in [0, 1].
    pub coherence: f64,
}

/// H1 estimate of y/u. `bins` selects FFT bins (e.g. a multisine's excited bins, which must
/// be < L/2); `None` returns bins 1..L/2.
pub fn frf_h1(
    u: &[f64],
    y: &[f64],
    sample_rate_hz: f64,
    segment_len: usize,
    overlap: usize,
    window: Window,
    bins: Option<&[usize]>,
) -> Result<Vec<FrfPoint>, IdentError> {
    check_positive("sample_rate_hz", sample_rate_hz)?;
    if u.len() != y.len() {
        return Err(IdentError::LengthMismatch { a_name: "u", a_len: u.len(), b_name: "y", b_len: y.len() });
    }
    check_finite("u", u)?;
    check_finite("y", y)?;
    if segment_len < 4 || overlap >= segment_len {
        return Err(IdentError::InvalidArgument {
            name: "segment_len",
            value: segment_len as f64,
            reason: "need segment_len >= 4 and overlap < segment_len",
        });
    }
    if u.len() < segment_len {
        return Err(IdentError::TooFewSamples { what: "samples for one segment", needed: segment_len, got: u.len() });
    }
    let all: Vec<usize> = (1..segment_len / 2).collect();
    let bins = bins.unwrap_or(&all);
    if let Some(&b) = bins.iter().find(|&&b| b == 0 || b >= segment_len.div_ceil(2)) {
        return Err(IdentError::InvalidArgument { name: "bins", value: b as f64, reason: "bins must be in 1..segment_len/2" });
    }
    let w: Vec<f64> = (0..segment_len)
        .map(|n| match window {
            Window::Rectangular => 1.0,
            Window::Hann => {
                let x = std::f64::consts::PI * n as f64 / segment_len as f64;
                x.sin().powi(2)
            }
        })
        .collect();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(segment_len);
    let hop = segment_len - overlap;
    let mut suu = vec![0.0; bins.len()];
    let mut syy = vec![0.0; bins.len()];
    let mut syu = vec![Complex::new(0.0, 0.0); bins.len()];
    let mut start = 0;
    let mut segments = 0usize;
    let mut bu = vec![Complex::new(0.0, 0.0); segment_len];
    let mut by = vec![Complex::new(0.0, 0.0); segment_len];
    while start + segment_len <= u.len() {
        // Remove each segment's mean so a DC offset does not leak into low bins.
        let mu = u[start..start + segment_len].iter().sum::<f64>() / segment_len as f64;
        let my = y[start..start + segment_len].iter().sum::<f64>() / segment_len as f64;
        for n in 0..segment_len {
            bu[n] = Complex::new((u[start + n] - mu) * w[n], 0.0);
            by[n] = Complex::new((y[start + n] - my) * w[n], 0.0);
        }
        fft.process(&mut bu);
        fft.process(&mut by);
        for (i, &k) in bins.iter().enumerate() {
            suu[i] += bu[k].norm_sqr();
            syy[i] += by[k].norm_sqr();
            syu[i] += by[k] * bu[k].conj();
        }
        segments += 1;
        start += hop;
    }
    let df = sample_rate_hz / segment_len as f64;
    let _ = segments;
    Ok(bins
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let h = if suu[i] > 0.0 { syu[i] / suu[i] } else { Complex::new(0.0, 0.0) };
            let den = suu[i] * syy[i];
            let coherence = if den > 0.0 { (syu[i].norm_sqr() / den).min(1.0) } else { 0.0 };
            FrfPoint { frequency_hz: k as f64 * df, h, coherence }
        })
        .collect())
}
