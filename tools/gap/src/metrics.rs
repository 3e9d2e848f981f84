//! Disagreement measures: NRMSE = RMS(residual)/RMS(measured), VAF (seed 003 eq. 5), the sensor
//! noise floor from the residual's spectrum above the plant's band, band-limited NRMSE, and the
//! fit / held-out split.

use rustfft::{num_complex::Complex, FftPlanner};

/// RMS of `y` over `mask` (all when `None`).
pub fn rms(y: &[f64], mask: Option<&[bool]>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (k, v) in y.iter().enumerate() {
        if mask.is_none_or(|m| m[k]) {
            s += v * v;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// Sum of squared residuals over `mask` and the sample count.
pub fn sse(y: &[f64], yh: &[f64], mask: Option<&[bool]>) -> (f64, usize) {
    let (mut s, mut n) = (0.0, 0usize);
    for k in 0..y.len() {
        if mask.is_none_or(|m| m[k]) {
            let r = yh[k] - y[k];
            s += r * r;
            n += 1;
        }
    }
    (s, n)
}

/// NRMSE = RMS(ŷ − y)/RMS(y) over `mask`.
pub fn nrmse(y: &[f64], yh: &[f64], mask: Option<&[bool]>) -> f64 {
    let (s, n) = sse(y, yh, mask);
    let d = rms(y, mask);
    if n == 0 || d == 0.0 {
        return f64::NAN;
    }
    (s / n as f64).sqrt() / d
}

/// VAF, % (seed 003 eq. 5): (1 − var(y − ŷ)/var(y))·100 over `mask`.
pub fn vaf_percent(y: &[f64], yh: &[f64], mask: Option<&[bool]>) -> f64 {
    let (a, b): (Vec<f64>, Vec<f64>) = (0..y.len()).filter(|&k| mask.is_none_or(|m| m[k])).map(|k| (y[k], yh[k])).unzip();
    sim_plant::ident::vaf_percent(&a, &b).unwrap_or(f64::NAN)
}

/// Hann-windowed power spectrum |X_k|² (k = 0..N/2) of the mean-removed signal, with Σw².
fn hann_power(x: &[f64]) -> (Vec<f64>, f64) {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n.max(1) as f64;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n as f64).cos();
            Complex::new((v - mean) * w, 0.0)
        })
        .collect();
    let sw2: f64 = (0..n)
        .map(|k| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n as f64).cos();
            w * w
        })
        .sum();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    (buf[..n / 2 + 1].iter().map(|c| c.norm_sqr()).collect(), sw2)
}

/// White-noise σ of a residual, from its spectrum between 0.3 and 0.5 of the sample rate
/// (far above the bench dynamics, so model errors have decayed there): E|R_k|² = σ² Σw².
pub fn noise_sigma(residual: &[f64]) -> f64 {
    let n = residual.len();
    if n < 16 {
        return 0.0;
    }
    let (p, sw2) = hann_power(residual);
    let lo = (0.3 * n as f64) as usize;
    let hi = n / 2;
    let band = &p[lo..hi.max(lo + 1).min(p.len())];
    let mean = band.iter().sum::<f64>() / band.len().max(1) as f64;
    (mean / sw2).sqrt()
}

/// NRMSE restricted to a frequency band [f_lo, f_hi) Hz: sqrt(Σ|R_k|²/Σ|Y_k|²) over its bins.
pub fn band_nrmse(y: &[f64], yh: &[f64], fs_hz: f64, f_lo: f64, f_hi: f64) -> f64 {
    let n = y.len();
    let r: Vec<f64> = yh.iter().zip(y).map(|(a, b)| a - b).collect();
    let (pr, _) = hann_power(&r);
    let (py, _) = hann_power(y);
    let df = fs_hz / n as f64;
    let (mut sr, mut sy) = (0.0, 0.0);
    for k in 1..pr.len() {
        let f = k as f64 * df;
        if f >= f_lo && f < f_hi {
            sr += pr[k];
            sy += py[k];
        }
    }
    if sy > 0.0 {
        (sr / sy).sqrt()
    } else {
        f64::NAN
    }
}

/// Held-out mask: the record in 12 blocks, every third block (2, 5, 8, 11) held out, so every
/// part of an excitation sequence (amplitudes, pretensions) is in both splits.
pub fn heldout_mask(n: usize) -> Vec<bool> {
    let blocks = 12;
    (0..n).map(|k| (k * blocks / n.max(1)) % 3 == 2).collect()
}

/// Moving-window RMS (centred, `w` samples).
pub fn moving_rms(x: &[f64], w: usize) -> Vec<f64> {
    let n = x.len();
    let mut c = vec![0.0; n + 1];
    for k in 0..n {
        c[k + 1] = c[k] + x[k] * x[k];
    }
    let h = w / 2;
    (0..n)
        .map(|k| {
            let a = k.saturating_sub(h);
            let b = (k + h + 1).min(n);
            ((c[b] - c[a]) / (b - a) as f64).sqrt()
        })
        .collect()
}

/// Smoothed derivative (central difference of a 2h+1 moving average).
pub fn derivative(t: &[f64], y: &[f64], h: usize) -> Vec<f64> {
    let n = y.len();
    (0..n)
        .map(|k| {
            let a = k.saturating_sub(h);
            let b = (k + h).min(n - 1);
            if b > a {
                (y[b] - y[a]) / (t[b] - t[a])
            } else {
                0.0
            }
        })
        .collect()
}

/// Median of a slice (NaN-free).
pub fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        0.0
    } else {
        v[v.len() / 2]
    }
}

/// Quantile q in [0, 1].
pub fn quantile(x: &[f64], q: f64) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return 0.0;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn noise_sigma_finds_white_noise_under_a_big_slow_signal() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 20000;
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let g: f64 = (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0;
                5.0 * (2.0 * t).sin() + 0.3 * (40.0 * t).sin() + 0.01 * g
            })
            .collect();
        let s = noise_sigma(&x);
        assert!((s / 0.01 - 1.0).abs() < 0.05, "σ̂ = {s}");
    }
}
