//! The README example: a "lab run" of the SEA bench with a hidden Stribeck friction (sim-plant's
//! own law, F_C = 12 N, F_S = 24 N, v_s = 20 mm/s, v_ε = 1 mm/s) and a 4 ms command delay, 30 s of
//! 0.1–20 Hz multisines at 0.5/1.5/3 V RMS, noise 2 µm / 0.3 N; written as CSV, then diagnosed.
//! `cargo run --release -p tendon-gap --example lab_run -- OUT_DIR`

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_plant::effects::{EffectSpec, Hold, InputSignal, SeaBench, SeaBenchParams};
use sim_plant::ident::{multisine, MultisineSpec};
use tendon_gap::{ModelFile, Options, Record};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "gap-example".into()));
    std::fs::create_dir_all(&out)?;
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sim-plant/models");
    let model = ModelFile::load(&models.join("sea_bench.yaml"))?;
    let mut u = Vec::new();
    for r in [0.5, 1.5, 3.0] {
        u.extend_from_slice(&multisine(&MultisineSpec::band_0p1_to_20_hz(r))?.samples);
    }
    let t: Vec<f64> = (0..u.len()).map(|k| k as f64 * 1e-3).collect();
    let hidden = [
        EffectSpec::new(
            "stiction",
            "x1",
            &[("static_n", 24.0), ("coulomb_n", 12.0), ("stribeck_velocity_m_per_s", 0.02), ("smoothing_velocity_m_per_s", 1e-3)],
        ),
        EffectSpec::new("time_delay", "u", &[("delay_s", 0.004)]),
    ];
    let p = SeaBenchParams { max_substep_s: 0.25e-3, ..SeaBenchParams::default() };
    let y = SeaBench::new(&p, &hidden)?.simulate(&t, InputSignal { t: &t, v: &u, hold: Hold::Zoh }, 0.0, 0.0)?;
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut g = || {
        let (a, b): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let x1 = y.iter().map(|v| v[0] + 2e-6 * g()).collect();
    let fa = y.iter().map(|v| v[1] + 0.3 * g()).collect();
    let rec = Record { time: t, inputs: vec![u], outputs: vec![x1, fa] };
    let csv = out.join("lab_run.csv");
    std::fs::write(&csv, rec.to_csv(&model))?;
    let t0 = std::time::Instant::now();
    let rep = tendon_gap::run(&models.join("sea_bench.yaml"), &csv, &out.join("report"), &Options::default())?;
    println!("diagnosed in {:.1} s", t0.elapsed().as_secs_f64());
    println!("{}", serde_json::to_string_pretty(&rep.found)?);
    println!("before {:?}\nafter  {:?}", rep.gap_before.nrmse, rep.gap_after.nrmse);
    Ok(())
}
