//! Where the disagreement sits: NRMSE per regime (velocity reversals, small vs large drive
//! amplitude, pretension level, frequency band) and an H1 FRF comparison with coherence.

use std::collections::BTreeMap;

use serde::Serialize;
use sim_plant::ident::{frf_h1, Window};

use crate::metrics::{band_nrmse, derivative, median, moving_rms, nrmse, quantile, rms};
use crate::model::{ModelFile, PlantSpec};
use crate::record::Record;

/// NRMSE per output in one regime.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Regime {
    /// Regime name.
    pub name: String,
    /// Share of the samples in it.
    pub fraction: f64,
    /// Nominal model.
    pub nrmse_before: BTreeMap<String, f64>,
    /// Augmented model.
    pub nrmse_after: BTreeMap<String, f64>,
}

/// Frequency bands, Hz.
pub const BANDS: &[(f64, f64)] = &[(0.1, 1.0), (1.0, 5.0), (5.0, 20.0)];

fn sample_rate(t: &[f64]) -> f64 {
    let d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    1.0 / median(&d).max(1e-12)
}

/// The regime table for the before/after simulations.
pub fn regime_table(model: &ModelFile, rec: &Record, before: &[Vec<f64>], after: &[Vec<f64>]) -> Vec<Regime> {
    let n = rec.len();
    let t = &rec.time;
    let fs = sample_rate(t);
    let mut masks: Vec<(String, Vec<bool>)> = Vec::new();
    // Velocity of the coordinate friction acts on, from the measurement.
    let vel: Option<Vec<f64>> = match &model.plant {
        PlantSpec::Sea(p) => {
            let c_tot = p.cable_stiffness_n_per_m * p.spring_stiffness_n_per_m / (p.cable_stiffness_n_per_m + p.spring_stiffness_n_per_m);
            if let Some(i) = model.output_index("x1") {
                Some(derivative(t, &rec.outputs[i], 3))
            } else {
                model.output_index("f_a").map(|i| derivative(t, &rec.outputs[i], 3).iter().map(|v| v / c_tot).collect())
            }
        }
        PlantSpec::Amasc(p) => match (model.output_index("theta2"), model.input_index("theta1")) {
            (Some(o), Some(i)) => {
                let w2 = derivative(t, &rec.outputs[o], 3);
                let w1 = derivative(t, &rec.inputs[i], 3);
                Some(w2.iter().zip(&w1).map(|(a, b)| a * p.leg_radius_m - b * p.motor_radius_m).collect())
            }
            _ => None,
        },
    };
    if let Some(v) = vel {
        let r = rms(&v, None);
        let m: Vec<bool> = v.iter().map(|x| x.abs() < 0.1 * r).collect();
        masks.push(("velocity_reversal".into(), m.clone()));
        masks.push(("moving".into(), m.iter().map(|b| !b).collect()));
    }
    // Drive amplitude: 1 s moving RMS of the first input.
    if let Some(u) = rec.inputs.first() {
        let mean = u.iter().sum::<f64>() / n as f64;
        let uc: Vec<f64> = u.iter().map(|x| x - mean).collect();
        let env = moving_rms(&uc, (fs as usize).max(3));
        let med = median(&env);
        let lo = quantile(&env, 0.1);
        let hi = quantile(&env, 0.9);
        if hi > 1.3 * lo {
            masks.push(("small_amplitude".into(), env.iter().map(|e| *e < med).collect()));
            masks.push(("large_amplitude".into(), env.iter().map(|e| *e >= med).collect()));
        }
    }
    if let (PlantSpec::Amasc(_), Some(i)) = (&model.plant, model.input_index("x3")) {
        let x3 = &rec.inputs[i];
        let (q1, q2) = (quantile(x3, 1.0 / 3.0), quantile(x3, 2.0 / 3.0));
        let (lo, hi) = (quantile(x3, 0.0), quantile(x3, 1.0));
        if hi - lo > 1e-3 {
            let mm = |a: f64| (a * 1000.0).round();
            masks.push((format!("pretension_{}-{}_mm", mm(lo), mm(q1)), x3.iter().map(|x| *x <= q1).collect()));
            masks.push((format!("pretension_{}-{}_mm", mm(q1), mm(q2)), x3.iter().map(|x| *x > q1 && *x <= q2).collect()));
            masks.push((format!("pretension_{}-{}_mm", mm(q2), mm(hi)), x3.iter().map(|x| *x > q2).collect()));
        }
    }
    let per = |yh: &[Vec<f64>], m: &[bool]| -> BTreeMap<String, f64> {
        model.outputs.iter().enumerate().map(|(o, s)| (s.name.clone(), nrmse(&rec.outputs[o], &yh[o], Some(m)))).collect()
    };
    let mut out: Vec<Regime> = masks
        .iter()
        .filter(|(_, m)| m.iter().filter(|b| **b).count() >= 50)
        .map(|(name, m)| Regime {
            name: name.clone(),
            fraction: m.iter().filter(|b| **b).count() as f64 / n as f64,
            nrmse_before: per(before, m),
            nrmse_after: per(after, m),
        })
        .collect();
    let duration = t[n - 1] - t[0];
    for &(lo, hi) in BANDS {
        if hi < 0.5 * fs && duration * lo >= 2.0 {
            let band = |yh: &[Vec<f64>]| -> BTreeMap<String, f64> {
                model.outputs.iter().enumerate().map(|(o, s)| (s.name.clone(), band_nrmse(&rec.outputs[o], &yh[o], fs, lo, hi))).collect()
            };
            out.push(Regime {
                name: format!("band_{lo}-{hi}_hz"),
                fraction: f64::NAN,
                nrmse_before: band(before),
                nrmse_after: band(after),
            });
        }
    }
    out
}

/// FRF comparison in one band: H1 from the first input to an output, measured vs simulated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrfBand {
    /// Output.
    pub output: String,
    /// Input.
    pub input: String,
    /// Band name.
    pub band: String,
    /// Mean coherence γ² of the measured FRF in the band.
    pub mean_coherence: f64,
    /// Mean |H_sim/H_meas − 1| over bins with γ² ≥ 0.8, %, nominal model.
    pub gain_error_before_percent: f64,
    /// The same for the augmented model.
    pub gain_error_after_percent: f64,
}

/// H1 estimates (Hann, 50 % overlap, segments of min(10 s, N/4)).
pub fn frf_table(model: &ModelFile, rec: &Record, before: &[Vec<f64>], after: &[Vec<f64>]) -> Vec<FrfBand> {
    let t = &rec.time;
    let fs = sample_rate(t);
    let n = rec.len();
    let seg = ((10.0 * fs) as usize).min(n / 4);
    let mut out = Vec::new();
    let Some(u) = rec.inputs.first() else {
        return out;
    };
    if seg < 64 {
        return out;
    }
    for (o, s) in model.outputs.iter().enumerate() {
        let (Ok(hm), Ok(hb), Ok(ha)) = (
            frf_h1(u, &rec.outputs[o], fs, seg, seg / 2, Window::Hann, None),
            frf_h1(u, &before[o], fs, seg, seg / 2, Window::Hann, None),
            frf_h1(u, &after[o], fs, seg, seg / 2, Window::Hann, None),
        ) else {
            continue;
        };
        for &(lo, hi) in BANDS {
            let (mut coh, mut nc, mut eb, mut ea, mut ne) = (0.0, 0, 0.0, 0.0, 0);
            for k in 0..hm.len() {
                let f = hm[k].frequency_hz;
                if f < lo || f >= hi {
                    continue;
                }
                coh += hm[k].coherence;
                nc += 1;
                if hm[k].coherence >= 0.8 && hm[k].h.norm() > 0.0 {
                    eb += (hb[k].h / hm[k].h - 1.0).norm();
                    ea += (ha[k].h / hm[k].h - 1.0).norm();
                    ne += 1;
                }
            }
            if nc == 0 {
                continue;
            }
            out.push(FrfBand {
                output: s.name.clone(),
                input: model.inputs[0].name.clone(),
                band: format!("{lo}-{hi}_hz"),
                mean_coherence: coh / nc as f64,
                gain_error_before_percent: if ne > 0 { 100.0 * eb / ne as f64 } else { f64::NAN },
                gain_error_after_percent: if ne > 0 { 100.0 * ea / ne as f64 } else { f64::NAN },
            });
        }
    }
    out
}
