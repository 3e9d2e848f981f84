//! Imposed output motion for the SEA plant node (seed 003 §4.3.3: the output moved "by hand", a
//! disturbance band of 0.7–4 Hz): the `imposed_output.*` parameters of `plant_simulator` and the
//! x3(t) they generate for `sim_plant::SeaLoad::Imposed`.
//!
//! The signals are existing generators: the multisine is `sim_plant::ident::multisine` (the same
//! crest-optimised multisine as the identification runs), tabulated at the plant rate and read
//! back through `sim_plant::effects::InputSignal` (linear); the sine is analytic. Each plant step
//! gets (x3(t), x3') with x3' the secant over the step, (x3(t + h) − x3(t)) / h: the `Imposed` load
//! moves x3 at constant velocity inside a step, so every step ends exactly on the signal.
//!
//! `kind: off` (default) gives `None` for every step: the plant runs as before, bit for bit.

use serde::{Deserialize, Serialize};
use sim_plant::effects::{Hold, InputSignal};
use sim_plant::ident::{multisine, MultisineSpec};
use sim_plant::{SeaLoad, SeaParams};

/// Which motion is imposed on the output x3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ImposedKind {
    /// No imposed motion (the load is whatever `sea.load` says; x3 is not driven).
    Off,
    /// x3 = A sin(2π f (t − start_s)).
    Sine,
    /// Crest-optimised multisine over [f_min_hz, f_max_hz], peak A, period `period_s`.
    Multisine,
}

/// `imposed_output.*`: flat so every field is a ROS 2 parameter. Read once at start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ImposedOutputParams {
    /// `off` | `sine` | `multisine`. Anything but `off` needs `sea.load.kind: imposed`.
    pub kind: ImposedKind,
    /// A, peak |x3| on the disk, m (5 mm ≈ 6° on the 0.047 m disk).
    #[schemars(range(min = 0.0, max = 0.1))]
    pub amplitude_m: f64,
    /// Sine frequency f, Hz.
    #[schemars(extend("x-constraints" = "kind sine: in (0, plant_rate_hz / 2)"))]
    pub frequency_hz: f64,
    /// Multisine band, Hz (seed 003 §4.3.3: the hand's spectrum, 0.7–4 Hz).
    #[schemars(extend("x-constraints" = "kind multisine: 0 < f_min_hz <= f_max_hz"))]
    pub f_min_hz: f64,
    /// Multisine band, Hz.
    #[schemars(extend("x-constraints" = "kind multisine: f_min_hz <= f_max_hz < plant_rate_hz / 2"))]
    pub f_max_hz: f64,
    /// Multisine period T, s (line spacing 1/T; 10 s puts a line on 0.7 Hz).
    #[schemars(extend("x-constraints" = "kind multisine: > 0, period_s × plant_rate_hz <= 2e7 samples"))]
    pub period_s: f64,
    /// Multisine crest-factor iterations.
    #[schemars(extend("x-constraints" = "kind multisine: in [0, 1000]"))]
    pub crest_iterations: i64,
    /// The motion starts at this plant time, s (x3 = 0 before).
    pub start_s: f64,
}

impl Default for ImposedOutputParams {
    fn default() -> Self {
        ImposedOutputParams {
            kind: ImposedKind::Off,
            amplitude_m: 5e-3,
            frequency_hz: 4.0,
            f_min_hz: 0.7,
            f_max_hz: 4.0,
            period_s: 10.0,
            crest_iterations: 40,
            start_s: 0.0,
        }
    }
}

/// Largest multisine table accepted (period × plant rate), samples.
const MAX_TABLE: f64 = 2e7;

impl ImposedOutputParams {
    /// Field ranges (the load is checked by [`ImposedOutput::build`] against the plant it drives).
    pub fn validate(&self, plant_rate_hz: f64) -> Result<(), String> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("imposed_output.{name} must be finite, got {v}"))
            }
        };
        finite("amplitude_m", self.amplitude_m)?;
        finite("start_s", self.start_s)?;
        if !(0.0..=0.1).contains(&self.amplitude_m) {
            return Err(format!("imposed_output.amplitude_m must be in [0, 0.1] m, got {}", self.amplitude_m));
        }
        let nyquist = 0.5 * plant_rate_hz;
        match self.kind {
            ImposedKind::Off => Ok(()),
            ImposedKind::Sine => {
                if !(self.frequency_hz.is_finite() && self.frequency_hz > 0.0 && self.frequency_hz < nyquist) {
                    return Err(format!("imposed_output.frequency_hz must be in (0, {nyquist}) Hz, got {}", self.frequency_hz));
                }
                Ok(())
            }
            ImposedKind::Multisine => {
                if !(self.f_min_hz.is_finite()
                    && self.f_max_hz.is_finite()
                    && self.f_min_hz > 0.0
                    && self.f_min_hz <= self.f_max_hz
                    && self.f_max_hz < nyquist)
                {
                    return Err(format!(
                        "imposed_output band needs 0 < f_min_hz <= f_max_hz < {nyquist} Hz, got {} / {}",
                        self.f_min_hz, self.f_max_hz
                    ));
                }
                if !(self.period_s.is_finite() && self.period_s > 0.0 && self.period_s * plant_rate_hz <= MAX_TABLE) {
                    return Err(format!(
                        "imposed_output.period_s must be > 0 with period × plant_rate_hz <= {MAX_TABLE:e}, got {}",
                        self.period_s
                    ));
                }
                if !(0..=1000).contains(&self.crest_iterations) {
                    return Err(format!("imposed_output.crest_iterations must be in [0, 1000], got {}", self.crest_iterations));
                }
                Ok(())
            }
        }
    }
}

#[derive(Debug, Clone)]
enum Signal {
    Off,
    Sine {
        amplitude_m: f64,
        omega_rad_per_s: f64,
    },
    /// One period t = k / fs, k = 0..=N (the last sample repeats the first, so the wrap is linear too).
    Table {
        t: Vec<f64>,
        v: Vec<f64>,
        period_s: f64,
    },
}

/// A built imposed motion (the multisine table computed once).
#[derive(Debug, Clone)]
pub struct ImposedOutput {
    signal: Signal,
    start_s: f64,
}

impl ImposedOutput {
    /// No motion: [`Self::at`] is always `None`.
    pub fn off() -> Self {
        ImposedOutput { signal: Signal::Off, start_s: 0.0 }
    }

    /// Builds the motion for a plant stepping at `plant_rate_hz`. A motion needs the plant's load to
    /// be `Imposed`, and an `Imposed` load needs a motion (else every step would fail).
    pub fn build(p: &ImposedOutputParams, plant: &SeaParams, plant_rate_hz: f64) -> Result<Self, String> {
        p.validate(plant_rate_hz)?;
        let imposed_load = matches!(plant.load, SeaLoad::Imposed);
        match (p.kind, imposed_load) {
            (ImposedKind::Off, false) => return Ok(Self::off()),
            (ImposedKind::Off, true) => {
                return Err("sea.load.kind is imposed but imposed_output.kind is off: set imposed_output.kind (sine | multisine)".into())
            }
            (_, false) => {
                let name = if p.kind == ImposedKind::Sine { "sine" } else { "multisine" };
                return Err(format!("imposed_output.kind {name} needs sea.load.kind: imposed (launch arg load:=imposed)"));
            }
            (_, true) => {}
        }
        let signal = match p.kind {
            ImposedKind::Off => Signal::Off,
            ImposedKind::Sine => Signal::Sine { amplitude_m: p.amplitude_m, omega_rad_per_s: std::f64::consts::TAU * p.frequency_hz },
            ImposedKind::Multisine => {
                let spec = MultisineSpec {
                    f_min_hz: p.f_min_hz,
                    f_max_hz: p.f_max_hz,
                    period_s: p.period_s,
                    sample_rate_hz: plant_rate_hz,
                    rms: 1.0,
                    crest_iterations: usize::try_from(p.crest_iterations).unwrap_or(0),
                };
                let ms = multisine(&spec).map_err(|e| format!("imposed_output multisine: {e}"))?;
                let peak = ms.samples.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                if !peak.is_finite() || peak <= 0.0 {
                    return Err("imposed_output multisine is all zeros".into());
                }
                let scale = p.amplitude_m / peak;
                let n = ms.samples.len();
                let mut v: Vec<f64> = ms.samples.iter().map(|x| x * scale).collect();
                v.push(v[0]);
                let t: Vec<f64> = (0..=n).map(|k| k as f64 / plant_rate_hz).collect();
                Signal::Table { t, v, period_s: n as f64 / plant_rate_hz }
            }
        };
        Ok(ImposedOutput { signal, start_s: p.start_s })
    }

    /// x3(t), m (0 before `start_s`).
    pub fn position_m(&self, t_s: f64) -> f64 {
        let tau = t_s - self.start_s;
        if tau < 0.0 {
            return 0.0;
        }
        match &self.signal {
            Signal::Off => 0.0,
            Signal::Sine { amplitude_m, omega_rad_per_s } => amplitude_m * (omega_rad_per_s * tau).sin(),
            Signal::Table { t, v, period_s } => InputSignal { t, v, hold: Hold::Linear }.at(tau.rem_euclid(*period_s)),
        }
    }

    /// The `imposed` argument of `SeaPlant::step` for the step [t, t + dt]: `None` when off, else
    /// (x3(t), (x3(t + dt) − x3(t)) / dt).
    pub fn at(&self, t_s: f64, dt_s: f64) -> Option<(f64, f64)> {
        if matches!(self.signal, Signal::Off) {
            return None;
        }
        let x0 = self.position_m(t_s);
        let v = if dt_s > 0.0 { (self.position_m(t_s + dt_s) - x0) / dt_s } else { 0.0 };
        Some((x0, v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imposed_plant() -> SeaParams {
        SeaParams { load: SeaLoad::Imposed, ..SeaParams::default() }
    }

    #[test]
    fn off_is_none_and_needs_a_clamped_or_free_load() {
        let o = ImposedOutput::build(&ImposedOutputParams::default(), &SeaParams::default(), 5000.0).unwrap();
        assert_eq!(o.at(0.3, 2e-4), None);
        assert!(ImposedOutput::build(&ImposedOutputParams::default(), &imposed_plant(), 5000.0).is_err());
        let sine = ImposedOutputParams { kind: ImposedKind::Sine, ..ImposedOutputParams::default() };
        assert!(ImposedOutput::build(&sine, &SeaParams::default(), 5000.0).is_err());
    }

    #[test]
    fn sine_secant_velocity_ends_each_step_on_the_signal() {
        let p = ImposedOutputParams { kind: ImposedKind::Sine, amplitude_m: 5e-3, frequency_hz: 4.0, ..ImposedOutputParams::default() };
        let o = ImposedOutput::build(&p, &imposed_plant(), 5000.0).unwrap();
        let h = 2e-4;
        let (x, v) = o.at(0.01, h).unwrap();
        assert!((x + v * h - 5e-3 * (std::f64::consts::TAU * 4.0 * (0.01 + h)).sin()).abs() < 1e-15);
        // Secant ≈ analytic derivative A ω cos(ω t) to O(h).
        let w = std::f64::consts::TAU * 4.0;
        assert!((v - 5e-3 * w * (w * 0.01).cos()).abs() < 5e-3 * w * w * h);
    }

    #[test]
    fn multisine_has_the_peak_and_only_the_band() {
        let p = ImposedOutputParams { kind: ImposedKind::Multisine, amplitude_m: 5e-3, period_s: 10.0, ..ImposedOutputParams::default() };
        let fs = 1000.0;
        let o = ImposedOutput::build(&p, &imposed_plant(), fs).unwrap();
        let n = 10_000;
        let x: Vec<f64> = (0..n).map(|k| o.position_m(k as f64 / fs)).collect();
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((peak - 5e-3).abs() < 1e-12, "peak {peak}");
        // Periodic, and continuous across the wrap.
        assert!((o.position_m(10.0 + 0.123) - o.position_m(0.123)).abs() < 1e-12);
        // DFT power: lines 7..=40 (0.7–4 Hz at 0.1 Hz spacing) hold it all.
        let power = |k: usize| {
            let (mut a, mut b) = (0.0, 0.0);
            for (i, v) in x.iter().enumerate() {
                let ph = std::f64::consts::TAU * (k * i) as f64 / n as f64;
                a += v * ph.cos();
                b += v * ph.sin();
            }
            a * a + b * b
        };
        let inband: f64 = (7..=40).map(power).sum();
        let outband: f64 = (1..7).chain(41..60).map(power).sum();
        assert!(outband < 1e-12 * inband, "out of band {outband} vs {inband}");
    }

    #[test]
    fn bad_values_are_refused() {
        let base = ImposedOutputParams { kind: ImposedKind::Sine, ..ImposedOutputParams::default() };
        for p in [
            ImposedOutputParams { amplitude_m: f64::NAN, ..base.clone() },
            ImposedOutputParams { amplitude_m: -1e-3, ..base.clone() },
            ImposedOutputParams { frequency_hz: 0.0, ..base.clone() },
            ImposedOutputParams { frequency_hz: 3000.0, ..base.clone() },
            ImposedOutputParams { kind: ImposedKind::Multisine, f_min_hz: 5.0, f_max_hz: 4.0, ..base.clone() },
            ImposedOutputParams { kind: ImposedKind::Multisine, period_s: 1e9, ..base.clone() },
        ] {
            assert!(p.validate(5000.0).is_err(), "{p:?}");
        }
    }
}
