//! Imposed motions for the AMASC bench experiments: a position `x(t)` (cable units, m) and its
//! velocity, applied to the motor (Fig. 13(b) bench, [`super::PlantMode::Bench`]) or to the leg
//! (Fig. 14 impedance test, [`super::PlantMode::LegImposed`]). Pure functions of `t`.
//!
//! * `sine`: `x = offset + A sin(2π f t)`.
//! * `stepped_sine`: one sine per frequency of `sweep_frequencies_hz()` (log-spaced, either order),
//!   each segment `settle_s` (rounded to whole cycles, so 0 at low frequency) plus `measure_cycles`
//!   cycles (at least `min_measure_s`). Segments start at a sine zero crossing, so position is
//!   continuous; sweeping downwards keeps the velocity jump at each switch small where cycles are
//!   long. The experiment recomputes the segment boundaries the same way.
//! * `multisine`: `x = offset + Σ a cos(2π k t / T + φ_k)` over the lines `k/T` in
//!   `[f_min, f_max]`, equal amplitudes scaled to `rms_m`, Schroeder phases `φ_k = −π k(k−1)/K`
//!   (periodic in `T`: a rectangular-window H1 FRF over whole periods has no leakage).

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Which motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ImposedKind {
    /// Nothing imposed (`x = offset`, `v = 0`).
    #[default]
    None,
    /// One sine.
    Sine,
    /// Log-spaced stepped sine.
    SteppedSine,
    /// Schroeder-phased periodic multisine.
    Multisine,
}

/// Parameters of the imposed motion (flat, so every field is one ROS 2 parameter).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ImposedMotion {
    /// Which motion.
    pub kind: ImposedKind,
    /// Constant offset, m.
    pub offset_m: f64,
    /// `A`, sine amplitude (sine, stepped sine), m.
    #[schemars(extend("x-constraints" = "kinds sine and stepped_sine: > 0"))]
    pub amplitude_m: f64,
    /// `f`, sine frequency, Hz.
    #[schemars(extend("x-constraints" = "kind sine: > 0"))]
    pub frequency_hz: f64,
    /// Sweep: first frequency, Hz.
    #[schemars(extend("x-constraints" = "kind stepped_sine: > 0"))]
    pub sweep_start_hz: f64,
    /// Sweep: last frequency, Hz.
    #[schemars(extend("x-constraints" = "kind stepped_sine: > 0"))]
    pub sweep_stop_hz: f64,
    /// Sweep: number of log-spaced points (≥ 2).
    #[schemars(extend("x-constraints" = "kind stepped_sine: >= 2"))]
    pub sweep_points: u32,
    /// Sweep: settling time per segment before measuring (rounded to whole cycles), s.
    #[schemars(extend("x-constraints" = "kind stepped_sine: >= 0"))]
    pub settle_s: f64,
    /// Sweep: measured cycles per segment.
    #[schemars(extend("x-constraints" = "kind stepped_sine: >= 1"))]
    pub measure_cycles: u32,
    /// Sweep: measure at least this long (more whole cycles at high frequency), s.
    #[schemars(extend("x-constraints" = "kind stepped_sine: > 0"))]
    pub min_measure_s: f64,
    /// Multisine: RMS of the signal, m.
    #[schemars(extend("x-constraints" = "kind multisine: > 0"))]
    pub rms_m: f64,
    /// Multisine: lowest line, Hz (rounded up to the grid 1/T).
    #[schemars(extend("x-constraints" = "kind multisine: 0 <= f_min_hz <= f_max_hz, at least one line in the band"))]
    pub f_min_hz: f64,
    /// Multisine: highest line, Hz.
    #[schemars(extend("x-constraints" = "kind multisine: > 0"))]
    pub f_max_hz: f64,
    /// Multisine: period `T`, s.
    #[schemars(extend("x-constraints" = "kind multisine: > 0"))]
    pub period_s: f64,
}

impl Default for ImposedMotion {
    fn default() -> Self {
        Self {
            kind: ImposedKind::None,
            offset_m: 0.0,
            amplitude_m: 0.005,
            frequency_hz: 1.0,
            sweep_start_hz: 0.5,
            sweep_stop_hz: 50.0,
            sweep_points: 14,
            settle_s: 0.15,
            measure_cycles: 1,
            min_measure_s: 0.2,
            rms_m: 0.002,
            f_min_hz: 0.5,
            f_max_hz: 6.0,
            period_s: 5.0,
        }
    }
}

/// One stepped-sine segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Segment {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Segment start, s.
    pub start_s: f64,
    /// Start of the measured whole cycles, s.
    pub measure_start_s: f64,
    /// Segment end (= measure end), s.
    pub end_s: f64,
}

impl ImposedMotion {
    /// Says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |n: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{n} must be finite and > 0, got {v}"))
            }
        };
        if !self.offset_m.is_finite() {
            return Err(format!("offset_m must be finite, got {}", self.offset_m));
        }
        match self.kind {
            ImposedKind::None => Ok(()),
            ImposedKind::Sine => {
                pos("amplitude_m", self.amplitude_m)?;
                pos("frequency_hz", self.frequency_hz)
            }
            ImposedKind::SteppedSine => {
                pos("amplitude_m", self.amplitude_m)?;
                pos("sweep_start_hz", self.sweep_start_hz)?;
                pos("sweep_stop_hz", self.sweep_stop_hz)?;
                pos("min_measure_s", self.min_measure_s)?;
                if !(self.settle_s.is_finite() && self.settle_s >= 0.0) {
                    return Err(format!("settle_s must be finite and >= 0, got {}", self.settle_s));
                }
                if self.sweep_points < 2 || self.measure_cycles < 1 {
                    return Err(format!(
                        "sweep_points must be >= 2 and measure_cycles >= 1, got {} and {}",
                        self.sweep_points, self.measure_cycles
                    ));
                }
                Ok(())
            }
            ImposedKind::Multisine => {
                pos("rms_m", self.rms_m)?;
                pos("period_s", self.period_s)?;
                pos("f_max_hz", self.f_max_hz)?;
                if !(self.f_min_hz.is_finite() && self.f_min_hz >= 0.0 && self.f_min_hz <= self.f_max_hz) {
                    return Err(format!("f_min_hz must be in [0, f_max_hz], got {}", self.f_min_hz));
                }
                if self.lines().is_empty() {
                    return Err("multisine has no line in [f_min_hz, f_max_hz]".into());
                }
                Ok(())
            }
        }
    }

    /// Log-spaced sweep frequencies, Hz.
    pub fn sweep_frequencies_hz(&self) -> Vec<f64> {
        let n = self.sweep_points.max(2) as usize;
        let (lo, hi) = (self.sweep_start_hz, self.sweep_stop_hz);
        (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
    }

    /// The stepped-sine schedule (empty for other kinds).
    pub fn segments(&self) -> Vec<Segment> {
        if self.kind != ImposedKind::SteppedSine {
            return Vec::new();
        }
        let mut t = 0.0;
        let mut out = Vec::new();
        for f in self.sweep_frequencies_hz() {
            let period = 1.0 / f;
            let settle = (self.settle_s / period).round() * period;
            let cycles = (self.measure_cycles as f64).max((self.min_measure_s / period).ceil());
            let seg = Segment { frequency_hz: f, start_s: t, measure_start_s: t + settle, end_s: t + settle + cycles * period };
            t = seg.end_s;
            out.push(seg);
        }
        out
    }

    /// Total length of the stepped-sine schedule, s (0 for other kinds).
    pub fn duration_s(&self) -> f64 {
        self.segments().last().map_or(0.0, |s| s.end_s)
    }

    /// Multisine lines `(frequency Hz, amplitude m, phase rad)`.
    pub fn lines(&self) -> Vec<(f64, f64, f64)> {
        if !(self.period_s > 0.0 && self.period_s.is_finite()) {
            return Vec::new();
        }
        let k0 = (self.f_min_hz * self.period_s).ceil().max(1.0) as u64;
        let k1 = (self.f_max_hz * self.period_s + 1e-9).floor() as u64;
        if k1 < k0 {
            return Vec::new();
        }
        let n = (k1 - k0 + 1) as f64;
        // Σ a²/2 = rms² → a = rms sqrt(2/n).
        let a = self.rms_m * (2.0 / n).sqrt();
        (k0..=k1)
            .enumerate()
            .map(|(i, k)| {
                let j = i as f64 + 1.0;
                (k as f64 / self.period_s, a, -PI * j * (j - 1.0) / n)
            })
            .collect()
    }

    /// `(x, ẋ)` at `t_s` (m, m/s). After the stepped-sine schedule ends the last sine continues.
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        match self.kind {
            ImposedKind::None => (self.offset_m, 0.0),
            ImposedKind::Sine => {
                let w = TAU * self.frequency_hz;
                let (s, c) = (w * t_s).sin_cos();
                (self.offset_m + self.amplitude_m * s, self.amplitude_m * w * c)
            }
            ImposedKind::SteppedSine => {
                let segs = self.segments();
                let seg = segs.iter().find(|s| t_s < s.end_s).or(segs.last()).copied();
                let Some(seg) = seg else {
                    return (self.offset_m, 0.0);
                };
                let w = TAU * seg.frequency_hz;
                let (s, c) = (w * (t_s - seg.start_s)).sin_cos();
                (self.offset_m + self.amplitude_m * s, self.amplitude_m * w * c)
            }
            ImposedKind::Multisine => {
                let (mut x, mut v) = (self.offset_m, 0.0);
                for (f, a, ph) in self.lines() {
                    let w = TAU * f;
                    let (s, c) = (w * t_s + ph).sin_cos();
                    x += a * c;
                    v -= a * w * s;
                }
                (x, v)
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn stepped_sine_is_continuous_and_whole_cycles() {
        let m = ImposedMotion { kind: ImposedKind::SteppedSine, ..ImposedMotion::default() };
        m.validate().unwrap();
        let segs = m.segments();
        assert_eq!(segs.len(), 14);
        for s in &segs {
            let cycles = (s.end_s - s.measure_start_s) * s.frequency_hz;
            assert!((cycles - cycles.round()).abs() < 1e-9 && cycles >= 1.0 - 1e-9);
            // Position continuous at the boundary: sin(whole cycles) = 0.
            let (x_before, _) = m.at(s.end_s - 1e-12);
            assert!(x_before.abs() < 1e-6, "{x_before}");
        }
    }

    #[test]
    fn multisine_rms_and_velocity() {
        let m = ImposedMotion { kind: ImposedKind::Multisine, ..ImposedMotion::default() };
        m.validate().unwrap();
        let n = 50_000;
        let dt = m.period_s / n as f64;
        let mut ss = 0.0;
        let mut worst = 0.0f64;
        for i in 0..n {
            let t = i as f64 * dt;
            let (x, v) = m.at(t);
            ss += x * x;
            let (xp, _) = m.at(t + 1e-7);
            let (xm, _) = m.at(t - 1e-7);
            worst = worst.max(((xp - xm) / 2e-7 - v).abs());
        }
        let rms = (ss / n as f64).sqrt();
        assert!((rms / m.rms_m - 1.0).abs() < 1e-6, "{rms}");
        assert!(worst < 1e-5, "{worst}");
    }
}
