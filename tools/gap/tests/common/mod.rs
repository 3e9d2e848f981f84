//! Truth data for the gap tests: the bench plants with hidden effects (sim_plant::effects, or
//! sim-plant's own SeaEffects for friction shapes that differ from the candidates), the papers'
//! excitations, sensor noise; and the checks the issue asks for.
#![allow(dead_code)]

use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_plant::effects::{AmascBench, EffectSpec, Hold, InputSignal, SeaBench, SeaBenchParams};
use sim_plant::ident::{multisine, MultisineSpec};
use sim_plant::sea::{SeaEffects, SeaPlant, SeaPlantState};
use tendon_gap::model::PlantSpec;
use tendon_gap::{diagnose, Diagnosis, ModelFile, Options, Record};

pub fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../sim-plant/models")
}

pub fn sea_model() -> ModelFile {
    ModelFile::load(&models_dir().join("sea_bench.yaml")).unwrap_or_else(|e| panic!("{e}"))
}

pub fn amasc_model() -> ModelFile {
    ModelFile::load(&models_dir().join("amasc_bench.yaml")).unwrap_or_else(|e| panic!("{e}"))
}

pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Seed 003 §4.3.2 excitation: 0.1–20 Hz multisines (10 s period) at the given RMS levels, V,
/// one period each, 1 kHz.
pub fn sea_excitation(rms_v: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut u = Vec::new();
    for &r in rms_v {
        let m = multisine(&MultisineSpec::band_0p1_to_20_hz(r)).unwrap_or_else(|e| panic!("{e}"));
        u.extend_from_slice(&m.samples);
    }
    let t = (0..u.len()).map(|k| k as f64 * 1e-3).collect();
    (t, u)
}

pub const SEA_NOISE_X1_M: f64 = 2e-6;
pub const SEA_NOISE_FA_N: f64 = 0.3;

fn noisy_sea_record(t: Vec<f64>, u: Vec<f64>, y: Vec<[f64; 2]>, seed: u64) -> Record {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x1 = y.iter().map(|v| v[0] + SEA_NOISE_X1_M * gauss(&mut rng)).collect();
    let fa = y.iter().map(|v| v[1] + SEA_NOISE_FA_N * gauss(&mut rng)).collect();
    Record { time: t, inputs: vec![u], outputs: vec![x1, fa] }
}

/// SEA truth with effects in the vocabulary (sim_plant::effects), noise added.
pub fn sea_truth(effects: &[EffectSpec], rms_v: &[f64], seed: u64) -> Record {
    let (t, u) = sea_excitation(rms_v);
    let b = SeaBench::new(&SeaBenchParams::default(), effects).unwrap_or_else(|e| panic!("{e}"));
    let y = b.simulate(&t, InputSignal { t: &t, v: &u, hold: Hold::Zoh }, 0.0, 0.0).unwrap_or_else(|e| panic!("{e}"));
    noisy_sea_record(t, u, y, seed)
}

/// SEA truth with sim-plant's own §4.2 friction (`SeaEffects`: capstan, Stribeck, smoothing),
/// i.e. shapes the candidates are not written as; RK4 at 0.25 ms.
pub fn sea_truth_native(fx: SeaEffects, rms_v: &[f64], seed: u64) -> Record {
    let (t, u) = sea_excitation(rms_v);
    let base = SeaBench::new(&SeaBenchParams::default(), &[]).unwrap_or_else(|e| panic!("{e}"));
    let mut p = base.plant_params;
    p.effects = fx;
    let mut plant = SeaPlant::new(p).unwrap_or_else(|e| panic!("{e}"));
    plant.set_state(SeaPlantState::default());
    let mut y = Vec::with_capacity(t.len());
    for &uk in &u {
        let s = plant.state();
        y.push([s.x1_m, s.force_n]);
        for _ in 0..4 {
            plant.step(uk, None, 0.25e-3).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    noisy_sea_record(t, u, y, seed)
}

/// Seed 001 §5 / Fig. 13(b) style excitation: motor-angle chirps 0.5–5 Hz at several pretension
/// levels (10 s each, 0.5 s ramps between levels), 1 kHz. Returns (t, θ1, x3).
pub fn amasc_excitation(levels_m: &[f64], amp_rad: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (f0, f1, seg) = (0.5, 5.0, 10.0);
    let mut t = Vec::new();
    let mut th = Vec::new();
    let mut x3 = Vec::new();
    let n_seg = (seg * 1000.0) as usize;
    let mut x_prev = levels_m.first().copied().unwrap_or(0.08);
    for (i, &lvl) in levels_m.iter().enumerate() {
        for k in 0..n_seg {
            let ts = k as f64 * 1e-3;
            let phase = std::f64::consts::TAU * (f0 * ts + 0.5 * (f1 - f0) / seg * ts * ts);
            // Fade in/out so each segment starts and ends at rest.
            let env = (std::f64::consts::PI * ts / seg).sin().powf(0.5);
            t.push((i * n_seg + k) as f64 * 1e-3);
            th.push(amp_rad * env * phase.sin());
            let ramp = (ts / 0.5).min(1.0);
            x3.push(x_prev + (lvl - x_prev) * ramp);
        }
        x_prev = lvl;
    }
    (t, th, x3)
}

pub const AMASC_NOISE_RAD: f64 = 2e-4;

/// AMASC truth with effects, noise on θ2 (and a little on the measured inputs).
pub fn amasc_truth(effects: &[EffectSpec], levels_m: &[f64], amp_rad: f64, seed: u64) -> Record {
    let (t, th1, x3) = amasc_excitation(levels_m, amp_rad);
    let m = amasc_model();
    let PlantSpec::Amasc(p) = m.plant else { panic!("not amasc") };
    let mut p = p;
    p.max_substep_s = 0.25e-3;
    let b = AmascBench::new(&p, effects).unwrap_or_else(|e| panic!("{e}"));
    let y = b
        .simulate(&t, InputSignal { t: &t, v: &th1, hold: Hold::Linear }, InputSignal { t: &t, v: &x3, hold: Hold::Linear }, 0.0, 0.0)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let th2 = y.iter().map(|v| v[0] + AMASC_NOISE_RAD * gauss(&mut rng)).collect();
    let th1n = th1.iter().map(|v| v + 2e-5 * gauss(&mut rng)).collect();
    let x3n = x3.iter().map(|v| v + 2e-6 * gauss(&mut rng)).collect();
    Record { time: t, inputs: vec![th1n, x3n], outputs: vec![th2] }
}

pub fn run(model: &ModelFile, rec: &Record) -> Diagnosis {
    let t0 = std::time::Instant::now();
    rec.validate(model, "truth").unwrap_or_else(|e| panic!("{e}"));
    let d = diagnose(model, rec, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "diagnosed in {:.1} s: found {:?}; stop: {}",
        t0.elapsed().as_secs_f64(),
        d.found.iter().map(|f| (&f.spec.effect, &f.spec.params)).collect::<Vec<_>>(),
        d.stop_reason
    );
    for c in d.candidates.iter().filter(|c| c.round > 0 || c.delta_bic_heldout < 0.0).take(12) {
        eprintln!("  r{} {} {:?} dBIC {:.1} excess {:.2}", c.round, c.spec.effect, c.spec.params, c.delta_bic_heldout, c.excess_fraction);
    }
    d
}

/// The checks: `names` found (in any order, nothing else), `main` param within 15 %,
/// held-out NRMSE after ≤ half before per output, or at the noise floor (≤ 1.5 × σ̂/RMS).
pub fn check(d: &Diagnosis, names: &[&str], main: &[(&str, &str, f64)]) {
    let mut got = d.found_names();
    got.sort();
    let mut want: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(got, want, "found {got:?}, expected {want:?}; stop: {}", d.stop_reason);
    for (effect, param, truth) in main {
        let f = d.found.iter().find(|f| f.spec.effect == *effect).unwrap_or_else(|| panic!("{effect} not found"));
        let v = f.spec.params[*param];
        let rel = (v / truth - 1.0).abs();
        eprintln!("  {effect}.{param}: fitted {v:.5e}, truth {truth:.5e}, error {:.2} %", 100.0 * rel);
        assert!(rel <= 0.15, "{effect}.{param} = {v}, truth {truth} ({:.1} % off)", 100.0 * rel);
    }
    let held = Some(d.heldout.as_slice());
    let before = d.nrmse_map(&d.before, held);
    let after = d.nrmse_map(&d.after, held);
    let floor = d.noise_nrmse();
    for (o, b) in &before {
        let a = after[o];
        eprintln!("  {o}: held-out NRMSE {b:.5} -> {a:.5} (noise floor {:.5})", floor[o]);
        if !names.is_empty() {
            assert!(a <= 0.5 * b || a <= 1.5 * floor[o], "{o}: held-out NRMSE {b} -> {a}, floor {}", floor[o]);
        }
    }
}
