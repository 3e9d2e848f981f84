//! Outputs of a run: `report.json` (issue 8 schema plus extras), `report.md` with PNG plots,
//! and `model.augmented.yaml` (the model with the found effects appended).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use tendon_report::plot::{save, Chart, Series, Style};

use crate::diagnose::{Diagnosis, Scored};
use crate::metrics::derivative;
use crate::model::ModelFile;
use crate::record::Record;
use crate::regimes::{frf_table, FrfBand, Regime};
use crate::GapError;

/// NRMSE and VAF per output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gap {
    /// RMS(residual)/RMS(measured).
    pub nrmse: BTreeMap<String, f64>,
    /// Seed 003 eq. (5), %.
    pub vaf_percent: BTreeMap<String, f64>,
}

/// A named effect.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Found {
    pub effect: String,
    pub acts_on: String,
    pub params: BTreeMap<String, f64>,
    pub ci95: BTreeMap<String, [f64; 2]>,
    pub heldout_improvement_percent: f64,
    pub evidence: String,
}

/// A scored candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateJson {
    pub effect: String,
    pub acts_on: String,
    pub round: usize,
    pub params: BTreeMap<String, f64>,
    pub heldout_nrmse: BTreeMap<String, f64>,
    pub aic: f64,
    pub bic: f64,
    pub delta_bic_heldout: f64,
    pub significant: bool,
}

/// Held-out NRMSE before/after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Heldout {
    pub nrmse_before: BTreeMap<String, f64>,
    pub nrmse_after: BTreeMap<String, f64>,
}

/// report.json.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub model: String,
    pub measured: String,
    pub gap_before: Gap,
    pub gap_after: Gap,
    pub found: Vec<Found>,
    pub candidates: Vec<CandidateJson>,
    pub regimes: Vec<Regime>,
    pub heldout: Heldout,
    pub noise_floor_nrmse: BTreeMap<String, f64>,
    pub frf: Vec<FrfBand>,
    pub stop_reason: String,
    pub samples: usize,
    pub duration_s: f64,
}

fn evidence(s: &Scored, d: &Diagnosis) -> String {
    // Regime where this run's augmented model gained most (first output).
    let out = d.outputs.first().cloned().unwrap_or_default();
    let best = d
        .regimes
        .iter()
        .filter_map(|r| {
            let b = *r.nrmse_before.get(&out)?;
            let a = *r.nrmse_after.get(&out)?;
            (b.is_finite() && a.is_finite()).then(|| (r.name.clone(), b, a))
        })
        .max_by(|x, y| (x.1 - x.2).total_cmp(&(y.1 - y.2)));
    let mut e = format!(
        "round {}: held-out ΔBIC {:.1} with {} parameter(s) (gain {:.0} > {:.0} needed); removes {:.0}% of the held-out residual above the noise floor",
        s.round + 1,
        s.delta_bic_heldout,
        s.k,
        s.gain,
        25.0 * s.k as f64,
        100.0 * s.excess_fraction
    );
    if let Some((name, b, a)) = best {
        e.push_str(&format!("; largest drop of {out} NRMSE in regime `{name}`: {b:.4} → {a:.4}"));
    }
    e
}

/// Build the report.
pub fn build(model_path: &str, measured_path: &str, model: &ModelFile, rec: &Record, d: &Diagnosis) -> Report {
    let held = Some(d.heldout.as_slice());
    Report {
        model: model_path.to_string(),
        measured: measured_path.to_string(),
        gap_before: Gap { nrmse: d.nrmse_map(&d.before, None), vaf_percent: d.vaf_map(&d.before, None) },
        gap_after: Gap { nrmse: d.nrmse_map(&d.after, None), vaf_percent: d.vaf_map(&d.after, None) },
        found: d
            .found
            .iter()
            .map(|s| Found {
                effect: s.spec.effect.clone(),
                acts_on: s.spec.acts_on.clone(),
                params: s.spec.params.clone(),
                ci95: s.ci95.clone(),
                heldout_improvement_percent: s.heldout_improvement_percent,
                evidence: evidence(s, d),
            })
            .collect(),
        candidates: d
            .candidates
            .iter()
            .map(|s| CandidateJson {
                effect: s.spec.effect.clone(),
                acts_on: s.spec.acts_on.clone(),
                round: s.round + 1,
                params: s.spec.params.clone(),
                heldout_nrmse: s.heldout_nrmse.clone(),
                aic: s.aic,
                bic: s.bic,
                delta_bic_heldout: s.delta_bic_heldout,
                significant: s.significant,
            })
            .collect(),
        regimes: d.regimes.clone(),
        heldout: Heldout { nrmse_before: d.nrmse_map(&d.before, held), nrmse_after: d.nrmse_map(&d.after, held) },
        noise_floor_nrmse: d.noise_nrmse(),
        frf: frf_table(model, rec, &d.before, &d.after),
        stop_reason: d.stop_reason.clone(),
        samples: rec.len(),
        duration_s: rec.time[rec.len() - 1] - rec.time[0],
    }
}

fn decimate(t: &[f64], y: &[f64], a: usize, b: usize, max_points: usize) -> (Vec<f64>, Vec<f64>) {
    let step = ((b - a) / max_points.max(1)).max(1);
    (a..b).step_by(step).map(|k| (t[k], y[k])).unzip()
}

fn fmt_map(m: &BTreeMap<String, f64>) -> String {
    m.iter().map(|(k, v)| format!("{k} {v:.4}")).collect::<Vec<_>>().join(", ")
}

/// Plots; returns the file names written.
fn plots(out: &Path, model: &ModelFile, rec: &Record, d: &Diagnosis) -> Result<Vec<String>, GapError> {
    let mut names = Vec::new();
    let t = &rec.time;
    let n = rec.len();
    // A 3 s window around the largest nominal residual of the first output.
    let (imax, _) = d.before[0].iter().zip(&d.measured[0]).enumerate().map(|(k, (a, b))| (k, (a - b).abs())).fold((0, 0.0), |acc, x| {
        if x.1 > acc.1 {
            x
        } else {
            acc
        }
    });
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let half = ((1.5 / dt) as usize).min(n / 2);
    let a = imax.saturating_sub(half);
    let b = (a + 2 * half).min(n);
    let perr = |e: tendon_report::ReportError| GapError::Io { path: out.display().to_string(), reason: e.to_string() };
    for (o, name) in d.outputs.iter().enumerate() {
        let unit = &model.outputs[o].unit;
        let (x, ym) = decimate(t, &d.measured[o], a, b, 1500);
        let (_, yb) = decimate(t, &d.before[o], a, b, 1500);
        let (_, ya) = decimate(t, &d.after[o], a, b, 1500);
        let rb: Vec<f64> = yb.iter().zip(&ym).map(|(p, q)| p - q).collect();
        let ra: Vec<f64> = ya.iter().zip(&ym).map(|(p, q)| p - q).collect();
        let file = format!("time_{name}.png");
        save(
            &out.join(&file),
            &[
                Chart::new(&format!("{name}: measured vs simulated"), "time [s]", &format!("{name} [{unit}]"))
                    .with(Series::xy("measured", &x, &ym, Style::Line))
                    .with(Series::xy("nominal model", &x, &yb, Style::Line))
                    .with(Series::xy("augmented model", &x, &ya, Style::Line)),
                Chart::new(&format!("{name}: residual (simulated − measured)"), "time [s]", &format!("[{unit}]"))
                    .with(Series::xy("nominal", &x, &rb, Style::Line))
                    .with(Series::xy("augmented", &x, &ra, Style::Line)),
            ],
        )
        .map_err(perr)?;
        names.push(file);
        // Residual map: |residual| against the output's rate (where friction, backlash sit).
        let v = derivative(t, &d.measured[o], 3);
        let step = (n / 3000).max(1);
        let pb: Vec<(f64, f64)> = (0..n).step_by(step).map(|k| (v[k], d.before[o][k] - d.measured[o][k])).collect();
        let pa: Vec<(f64, f64)> = (0..n).step_by(step).map(|k| (v[k], d.after[o][k] - d.measured[o][k])).collect();
        let file = format!("residual_map_{name}.png");
        save(
            &out.join(&file),
            &[Chart::new(&format!("{name}: residual vs d{name}/dt"), &format!("d{name}/dt [{unit}/s]"), &format!("residual [{unit}]"))
                .with(Series::points("nominal", pb))
                .with(Series::points("augmented", pa))],
        )
        .map_err(perr)?;
        names.push(file);
    }
    // Candidate ranking of the first round: −ΔBIC (log).
    let first: Vec<&Scored> = d.candidates.iter().filter(|s| s.round == 0).collect();
    if !first.is_empty() {
        let pts: Vec<(f64, f64)> = first.iter().enumerate().map(|(i, s)| ((i + 1) as f64, (-s.delta_bic_heldout).max(1.0))).collect();
        let file = "candidates.png".to_string();
        let labels: Vec<String> = first.iter().enumerate().map(|(i, s)| format!("{}={}", i + 1, s.spec.effect)).collect();
        save(
            &out.join(&file),
            &[Chart::new(&format!("round 1 ranking: {}", labels.join(" ")), "rank", "−ΔBIC held-out (≥1)")
                .log_y()
                .with(Series::points("candidates", pts))
                .with(Series::reference("ΔBIC = −10", vec![(1.0, 10.0), (first.len() as f64, 10.0)]))],
        )
        .map_err(perr)?;
        names.push(file);
    }
    Ok(names)
}

/// Write report.json, report.md, plots and model.augmented.yaml into `out`.
pub fn write(out: &Path, report: &Report, model: &ModelFile, rec: &Record, d: &Diagnosis) -> Result<(), GapError> {
    let io = |e: std::io::Error| GapError::Io { path: out.display().to_string(), reason: e.to_string() };
    std::fs::create_dir_all(out).map_err(io)?;
    let json = serde_json::to_string_pretty(report).map_err(|e| GapError::Internal { reason: e.to_string() })?;
    std::fs::write(out.join("report.json"), json).map_err(io)?;
    let mut aug = model.clone();
    aug.effects = d.effects.clone();
    aug.name = format!("{}_augmented", model.name);
    let yaml = format!("# {} with the effects found by `tendon gap` on {}\n{}", report.model, report.measured, aug.to_yaml()?);
    std::fs::write(out.join("model.augmented.yaml"), yaml).map_err(io)?;
    let pngs = plots(out, model, rec, d)?;
    std::fs::write(out.join("report.md"), markdown(report, &pngs)).map_err(io)?;
    Ok(())
}

fn markdown(r: &Report, pngs: &[String]) -> String {
    let mut s = String::new();
    s.push_str(&format!("# Gap report: `{}` vs `{}`\n\n", r.model, r.measured));
    s.push_str(&format!("{} samples over {:.1} s. Selection stopped: {}.\n\n", r.samples, r.duration_s, r.stop_reason));
    s.push_str("## Found\n\n");
    if r.found.is_empty() {
        s.push_str("`found: []`: no effect of the vocabulary explains the residual beyond noise.\n\n");
    } else {
        s.push_str("| effect | acts on | parameters (95 % CI) | held-out improvement | evidence |\n|---|---|---|---|---|\n");
        for f in &r.found {
            let ps = f
                .params
                .iter()
                .map(|(k, v)| {
                    let ci = f.ci95.get(k).map_or(String::new(), |c| format!(" [{:.4e}, {:.4e}]", c[0], c[1]));
                    format!("{k} = {v:.4e}{ci}")
                })
                .collect::<Vec<_>>()
                .join("; ");
            s.push_str(&format!("| `{}` | {} | {} | {:.1} % | {} |\n", f.effect, f.acts_on, ps, f.heldout_improvement_percent, f.evidence));
        }
        s.push('\n');
    }
    s.push_str("## Gap before / after\n\n| output | NRMSE before | NRMSE after | VAF before % | VAF after % | held-out NRMSE before | after | noise floor |\n|---|---|---|---|---|---|---|---|\n");
    for (o, b) in &r.gap_before.nrmse {
        let g = |m: &BTreeMap<String, f64>| m.get(o).copied().unwrap_or(f64::NAN);
        s.push_str(&format!(
            "| {o} | {b:.4} | {:.4} | {:.2} | {:.2} | {:.4} | {:.4} | {:.4} |\n",
            g(&r.gap_after.nrmse),
            g(&r.gap_before.vaf_percent),
            g(&r.gap_after.vaf_percent),
            g(&r.heldout.nrmse_before),
            g(&r.heldout.nrmse_after),
            g(&r.noise_floor_nrmse)
        ));
    }
    s.push_str("\n## Where they disagree (regimes)\n\n| regime | NRMSE before | NRMSE after |\n|---|---|---|\n");
    for g in &r.regimes {
        s.push_str(&format!("| {} | {} | {} |\n", g.name, fmt_map(&g.nrmse_before), fmt_map(&g.nrmse_after)));
    }
    if !r.frf.is_empty() {
        s.push_str("\n## FRF (H1, Hann) against the first input\n\n| output | band | mean γ² | |H_sim/H_meas − 1| before % | after % |\n|---|---|---|---|---|\n");
        for f in &r.frf {
            s.push_str(&format!(
                "| {} | {} | {:.3} | {:.2} | {:.2} |\n",
                f.output, f.band, f.mean_coherence, f.gain_error_before_percent, f.gain_error_after_percent
            ));
        }
    }
    s.push_str("\n## Candidates (ranked per round by held-out ΔBIC)\n\n| round | effect | acts on | params | held-out NRMSE | AIC (fit) | ΔBIC held-out | kept |\n|---|---|---|---|---|---|---|---|\n");
    for c in &r.candidates {
        s.push_str(&format!(
            "| {} | `{}` | {} | {} | {} | {:.1} | {:.1} | {} |\n",
            c.round,
            c.effect,
            c.acts_on,
            fmt_map(&c.params),
            fmt_map(&c.heldout_nrmse),
            c.aic,
            c.delta_bic_heldout,
            if c.significant { "significant" } else { "" }
        ));
    }
    s.push_str("\n## Plots\n\n");
    for p in pngs {
        s.push_str(&format!("![{p}]({p})\n\n"));
    }
    s
}
