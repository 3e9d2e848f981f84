//! The workflow: replay → disagreement map → fit every candidate on the fit split → score on the
//! held-out split → keep the best if significant → repeat on the augmented model (greedy forward
//! selection) → re-simulate and compare before/after per output and regime.
//!
//! Weighted residuals: output o is divided by w_o⁻¹ = max(σ̂_o, 10⁻³ RMS(y_o)), σ̂_o the sensor
//! noise estimated from the nominal residual's spectrum (0.3–0.5 f_s). With that weighting the
//! held-out sum S is ≈ the noise count when the model is right, and −2 log L = S (known σ), so
//! ΔBIC = −G + k ln n_h with gain G = S_current − S_candidate. A candidate is kept when
//! ΔBIC < −10, G > 25 k (noise cannot produce that with k parameters), and it removes at least
//! a quarter of the residual above the noise floor (and 0.2 % of the nominal model's); selection stops at the noise floor
//! (S ≤ 1.05 × its noise expectation) or when no candidate qualifies.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use sim_plant::effects::EffectSpec;

use crate::candidates::{candidates, slot_of, Candidate};
use crate::fit::fit;
use crate::metrics::{heldout_mask, noise_sigma, nrmse, rms, sse, vaf_percent};
use crate::model::ModelFile;
use crate::record::Record;
use crate::regimes::{regime_table, Regime};
use crate::replay::simulate;
use crate::GapError;

/// Friction laws (refined with a free smoothing velocity once named).
const FRICTION: &[&str] = &["coulomb_friction", "stiction", "pretension_friction"];

/// Tuning of the selection.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Most effects added.
    pub max_effects: usize,
    /// LM iterations per candidate.
    pub max_iterations: usize,
    /// Worker threads (0 = available parallelism).
    pub threads: usize,
    /// Fraction of the excess residual a kept effect must remove.
    pub min_excess_fraction: f64,
    /// Fraction of the nominal model's excess a kept effect must remove (so a shape mismatch
    /// left by the first effect is not named as a second one).
    pub min_original_fraction: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options { max_effects: 3, max_iterations: 12, threads: 0, min_excess_fraction: 0.25, min_original_fraction: 0.002 }
    }
}

/// One scored candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// Selection round (0-based).
    pub round: usize,
    /// The fitted effect.
    pub spec: EffectSpec,
    /// Number of fitted parameters.
    pub k: usize,
    /// 95 % intervals per parameter name.
    pub ci95: BTreeMap<String, [f64; 2]>,
    /// Held-out NRMSE per output with this effect added.
    pub heldout_nrmse: BTreeMap<String, f64>,
    /// AIC on the fit split (weighted SSE + 2k).
    pub aic: f64,
    /// BIC on the fit split.
    pub bic: f64,
    /// Held-out ΔBIC against the current model.
    pub delta_bic_heldout: f64,
    /// Held-out gain G.
    pub gain: f64,
    /// Fraction of the held-out residual above the noise floor it removes.
    pub excess_fraction: f64,
    /// Held-out NRMSE reduction, % (combined weighted residual).
    pub heldout_improvement_percent: f64,
    /// Whether it passed every test.
    pub significant: bool,
}

/// What the workflow found.
#[derive(Debug, Clone)]
pub struct Diagnosis {
    /// Output names (model order).
    pub outputs: Vec<String>,
    /// Measured outputs.
    pub measured: Vec<Vec<f64>>,
    /// Nominal simulation.
    pub before: Vec<Vec<f64>>,
    /// Augmented simulation.
    pub after: Vec<Vec<f64>>,
    /// Effects added, in order, with their scores.
    pub found: Vec<Scored>,
    /// Every candidate of every round.
    pub candidates: Vec<Scored>,
    /// The model's effects plus the found ones.
    pub effects: Vec<EffectSpec>,
    /// σ̂ per output (noise), signal units.
    pub noise_sigma: Vec<f64>,
    /// Held-out mask.
    pub heldout: Vec<bool>,
    /// Regimes before/after.
    pub regimes: Vec<Regime>,
    /// Why selection stopped.
    pub stop_reason: String,
}

struct Ctx<'a> {
    model: &'a ModelFile,
    rec: &'a Record,
    w: Vec<f64>,
    held: Vec<bool>,
}

impl Ctx<'_> {
    fn sim(&self, effects: &[EffectSpec]) -> Option<Vec<Vec<f64>>> {
        let bench = self.model.bench(effects).ok()?;
        simulate(self.model, &bench, self.rec).ok()
    }
    /// Weighted residual on the fit split.
    fn fit_residual(&self, yh: &[Vec<f64>]) -> Vec<f64> {
        let mut r = Vec::new();
        for (o, y) in self.rec.outputs.iter().enumerate() {
            for k in 0..y.len() {
                if !self.held[k] {
                    r.push(self.w[o] * (yh[o][k] - y[k]));
                }
            }
        }
        r
    }
    /// Weighted SSE on the held-out (true) or fit (false) split.
    fn s(&self, yh: &[Vec<f64>], held: bool) -> f64 {
        let mask: Vec<bool> = self.held.iter().map(|h| *h == held).collect();
        self.rec.outputs.iter().enumerate().map(|(o, y)| self.w[o] * self.w[o] * sse(y, &yh[o], Some(&mask)).0).sum()
    }
    fn heldout_nrmse(&self, yh: &[Vec<f64>]) -> BTreeMap<String, f64> {
        self.model
            .outputs
            .iter()
            .enumerate()
            .map(|(o, m)| (m.name.clone(), nrmse(&self.rec.outputs[o], &yh[o], Some(&self.held))))
            .collect()
    }
}

fn run_parallel<T: Send>(n: usize, threads: usize, f: &(dyn Fn(usize) -> T + Sync)) -> Vec<Option<T>> {
    let out: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1).min(n.max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n {
                    break;
                }
                let v = f(i);
                if let Ok(mut o) = out.lock() {
                    o[i] = Some(v);
                }
            });
        }
    });
    out.into_inner().unwrap_or_default()
}

/// Run the workflow on a validated record.
pub fn diagnose(model: &ModelFile, rec: &Record, opts: &Options) -> Result<Diagnosis, GapError> {
    let bench = model.bench(&model.effects)?;
    let before = simulate(model, &bench, rec)?;
    let n = rec.len();
    let held = heldout_mask(n);
    let sigma: Vec<f64> = rec
        .outputs
        .iter()
        .zip(&before)
        .map(|(y, yh)| {
            let r: Vec<f64> = yh.iter().zip(y).map(|(a, b)| a - b).collect();
            noise_sigma(&r)
        })
        .collect();
    let w: Vec<f64> = rec.outputs.iter().zip(&sigma).map(|(y, s)| 1.0 / s.max(1e-3 * rms(y, None)).max(1e-300)).collect();
    let n_h = held.iter().filter(|h| **h).count();
    let n_f = n - n_h;
    let n_out = rec.outputs.len();
    // Expected held-out S from noise alone.
    let s_noise: f64 = sigma.iter().zip(&w).map(|(s, w)| n_h as f64 * (s * w).powi(2)).sum();
    let ctx = Ctx { model, rec, w, held: held.clone() };
    let threads = if opts.threads == 0 { std::thread::available_parallelism().map_or(2, |p| p.get()) } else { opts.threads };
    let all = candidates(model, rec);
    let v_smooth = match &model.plant {
        crate::model::PlantSpec::Sea(p) => p.friction_smoothing_velocity_m_per_s,
        crate::model::PlantSpec::Amasc(p) => p.friction_smoothing_velocity_m_per_s,
    };
    let mut effects = model.effects.clone();
    let mut current = before.clone();
    let mut found = Vec::new();
    let mut scored_all = Vec::new();
    let mut stop_reason = format!("reached the limit of {} effects", opts.max_effects);
    let excess0 = (ctx.s(&before, true) - s_noise).max(1e-300);
    for round in 0..opts.max_effects {
        let s_cur = ctx.s(&current, true);
        if s_cur <= 1.05 * s_noise {
            stop_reason = format!("held-out residual at the noise floor ({:.3} × the noise expectation)", s_cur / s_noise.max(1e-300));
            break;
        }
        let used: Vec<String> = effects.iter().map(slot_of).collect();
        let cands: Vec<&Candidate> = all.iter().filter(|c| !used.contains(&c.slot)).collect();
        if cands.is_empty() {
            stop_reason = "no candidate left".into();
            break;
        }
        let score_c = |c: &Candidate| -> Option<Scored> {
            let res = |p: &[f64]| -> Option<Vec<f64>> {
                let mut e = effects.clone();
                e.push(c.spec(p));
                let yh = ctx.sim(&e)?;
                Some(ctx.fit_residual(&yh))
            };
            let f = fit(&res, &c.defs, &c.starts, opts.max_iterations)?;
            let spec = c.spec(&f.params);
            let mut e = effects.clone();
            e.push(spec.clone());
            let yh = ctx.sim(&e)?;
            let k = c.defs.len();
            let s_h = ctx.s(&yh, true);
            let s_f = ctx.s(&yh, false);
            let gain = s_cur - s_h;
            let excess = (s_cur - s_noise).max(1e-300);
            let dbic = -gain + k as f64 * (n_h as f64 * n_out as f64).ln();
            let nf = (n_f * n_out) as f64;
            Some(Scored {
                round,
                ci95: c.defs.iter().map(|d| d.name.to_string()).zip(f.ci95.iter().copied()).collect(),
                heldout_nrmse: ctx.heldout_nrmse(&yh),
                aic: s_f + 2.0 * k as f64,
                bic: s_f + k as f64 * nf.ln(),
                delta_bic_heldout: dbic,
                gain,
                excess_fraction: gain / excess,
                heldout_improvement_percent: 100.0 * (1.0 - (s_h / s_cur).max(0.0).sqrt()),
                significant: dbic < -10.0
                    && gain > 25.0 * k as f64
                    && gain / excess >= opts.min_excess_fraction
                    && gain / excess0 >= opts.min_original_fraction,
                spec,
                k,
            })
        };
        let score = |i: usize| score_c(cands[i]);
        let mut round_scores: Vec<Scored> = run_parallel(cands.len(), threads, &score).into_iter().flatten().flatten().collect();
        round_scores.sort_by(|a, b| a.delta_bic_heldout.total_cmp(&b.delta_bic_heldout));
        // Equivalent fits (gain within 1 % of the best): the one with fewer parameters is the
        // effect (a stiction fit with F_S = F_C is Coulomb friction; ΔBIC alone would decide
        // that tie by optimiser round-off on a large gain).
        let top_gain = round_scores.first().map_or(0.0, |s| s.gain);
        let best = round_scores
            .iter()
            .filter(|s| s.gain >= top_gain - 0.01 * top_gain.abs())
            .min_by(|a, b| a.k.cmp(&b.k).then(a.delta_bic_heldout.total_cmp(&b.delta_bic_heldout)))
            .cloned();
        scored_all.extend(round_scores);
        // A friction law is refined with its shape (the tanh smoothing velocity) free: real
        // friction curves are rounded at zero speed; kept only if that parameter earns its place.
        let best = match best {
            Some(b) if b.significant && FRICTION.contains(&b.spec.effect.as_str()) => {
                let refined = all
                    .iter()
                    .find(|c| c.effect == b.spec.effect && c.acts_on == b.spec.acts_on)
                    .map(|c| {
                        let mut r = c.clone();
                        r.defs.push(crate::fit::ParamDef::inv("smoothing_velocity_m_per_s", 2e-4, 0.05));
                        let p0: Vec<f64> = c.defs.iter().map(|d| b.spec.params.get(d.name).copied().unwrap_or(0.0)).collect();
                        r.starts = [1.0, 3.0, 10.0]
                            .iter()
                            .map(|f| {
                                let mut p = p0.clone();
                                p.push(f * v_smooth);
                                p
                            })
                            .collect();
                        r
                    })
                    .and_then(|r| score_c(&r));
                match refined {
                    Some(r) if r.gain - b.gain > 25.0 && -(r.gain - b.gain) + (n_h as f64 * n_out as f64).ln() < -10.0 => {
                        scored_all.push(r.clone());
                        Some(r)
                    }
                    _ => Some(b),
                }
            }
            other => other,
        };
        match best {
            Some(b) if b.significant => {
                effects.push(b.spec.clone());
                current = ctx.sim(&effects).ok_or_else(|| GapError::Internal { reason: "augmented model failed to re-simulate".into() })?;
                found.push(b);
            }
            Some(b) => {
                stop_reason = format!(
                    "best remaining candidate `{}` not significant (held-out ΔBIC {:.1}, gain {:.1}, removes {:.0}% of the excess)",
                    b.spec.effect,
                    b.delta_bic_heldout,
                    b.gain,
                    100.0 * b.excess_fraction
                );
                break;
            }
            None => {
                stop_reason = "no candidate could be fitted".into();
                break;
            }
        }
    }
    // Joint polish: with two or more effects found greedily, refit all their parameters together
    // (each was fitted with the later ones absent); kept if the held-out residual drops.
    if found.len() >= 2 {
        let base = model.effects.len();
        let defs_of = |sc: &Scored| -> Option<Candidate> {
            let mut c = all.iter().find(|c| c.effect == sc.spec.effect && c.acts_on == sc.spec.acts_on)?.clone();
            if sc.spec.params.contains_key("smoothing_velocity_m_per_s") {
                c.defs.push(crate::fit::ParamDef::inv("smoothing_velocity_m_per_s", 2e-4, 0.05));
            }
            Some(c)
        };
        let cs: Option<Vec<Candidate>> = found.iter().map(defs_of).collect();
        if let Some(cs) = cs {
            let defs: Vec<crate::fit::ParamDef> = cs.iter().flat_map(|c| c.defs.clone()).collect();
            let start: Vec<f64> = found
                .iter()
                .zip(&cs)
                .flat_map(|(f, c)| c.defs.iter().map(|d| f.spec.params.get(d.name).copied().unwrap_or(0.0)).collect::<Vec<_>>())
                .collect();
            let build = |p: &[f64]| -> Vec<EffectSpec> {
                let mut e = effects[..base].to_vec();
                let mut i = 0;
                for c in &cs {
                    e.push(c.spec(&p[i..i + c.defs.len()]));
                    i += c.defs.len();
                }
                e
            };
            let res = |p: &[f64]| -> Option<Vec<f64>> { Some(ctx.fit_residual(&ctx.sim(&build(p))?)) };
            if let Some(f) = fit(&res, &defs, &[start], opts.max_iterations) {
                let e = build(&f.params);
                if let Some(yh) = ctx.sim(&e) {
                    if ctx.s(&yh, true) < ctx.s(&current, true) {
                        let mut i = 0;
                        for (sc, c) in found.iter_mut().zip(&cs) {
                            let k = c.defs.len();
                            sc.spec = c.spec(&f.params[i..i + k]);
                            sc.ci95 = c.defs.iter().map(|d| d.name.to_string()).zip(f.ci95[i..i + k].iter().copied()).collect();
                            i += k;
                        }
                        effects = e;
                        current = yh;
                    }
                }
            }
        }
    }
    let after = current;
    let regimes = regime_table(model, rec, &before, &after);
    Ok(Diagnosis {
        outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
        measured: rec.outputs.clone(),
        before,
        after,
        found,
        candidates: scored_all,
        effects,
        noise_sigma: sigma,
        heldout: held,
        regimes,
        stop_reason,
    })
}

impl Diagnosis {
    /// NRMSE per output of `yh` over `mask`.
    pub fn nrmse_map(&self, yh: &[Vec<f64>], mask: Option<&[bool]>) -> BTreeMap<String, f64> {
        self.outputs.iter().enumerate().map(|(o, n)| (n.clone(), nrmse(&self.measured[o], &yh[o], mask))).collect()
    }
    /// VAF per output.
    pub fn vaf_map(&self, yh: &[Vec<f64>], mask: Option<&[bool]>) -> BTreeMap<String, f64> {
        self.outputs.iter().enumerate().map(|(o, n)| (n.clone(), vaf_percent(&self.measured[o], &yh[o], mask))).collect()
    }
    /// Noise-floor NRMSE per output: σ̂/RMS(y).
    pub fn noise_nrmse(&self) -> BTreeMap<String, f64> {
        self.outputs.iter().enumerate().map(|(o, n)| (n.clone(), self.noise_sigma[o] / rms(&self.measured[o], None))).collect()
    }
    /// Names of the found effects.
    pub fn found_names(&self) -> Vec<String> {
        self.found.iter().map(|f| f.spec.effect.clone()).collect()
    }
}
