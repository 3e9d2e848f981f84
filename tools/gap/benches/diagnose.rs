//! Issue 8 target: a 60 s, 1 kHz, 2-output record (SEA bench, x1 and f_a, hidden Coulomb friction
//! of 15 N, sensor noise) diagnosed in under 60 s on 2 cores.
//! `cargo bench -p tendon-gap --bench diagnose`

use criterion::{criterion_group, criterion_main, Criterion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim_plant::effects::{EffectSpec, Hold, InputSignal, SeaBench, SeaBenchParams};
use sim_plant::ident::{multisine, MultisineSpec};
use tendon_gap::{diagnose, ModelFile, Options, Record};

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    use rand::Rng;
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn record() -> (ModelFile, Record) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sim-plant/models/sea_bench.yaml");
    let model = ModelFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut u = Vec::new();
    for r in [0.5, 1.5, 3.0, 0.5, 1.5, 3.0] {
        let m = multisine(&MultisineSpec::band_0p1_to_20_hz(r)).unwrap_or_else(|e| panic!("{e}"));
        u.extend_from_slice(&m.samples);
    }
    let t: Vec<f64> = (0..u.len()).map(|k| k as f64 * 1e-3).collect();
    let b = SeaBench::new(&SeaBenchParams::default(), &[EffectSpec::new("coulomb_friction", "x1", &[("force_n", 15.0)])])
        .unwrap_or_else(|e| panic!("{e}"));
    let y = b.simulate(&t, InputSignal { t: &t, v: &u, hold: Hold::Zoh }, 0.0, 0.0).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let x1 = y.iter().map(|v| v[0] + 2e-6 * gauss(&mut rng)).collect();
    let fa = y.iter().map(|v| v[1] + 0.3 * gauss(&mut rng)).collect();
    (model, Record { time: t, inputs: vec![u], outputs: vec![x1, fa] })
}

fn bench(c: &mut Criterion) {
    let (model, rec) = record();
    let t0 = std::time::Instant::now();
    let d = diagnose(&model, &rec, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
    println!("one diagnosis of {} samples: {:.2} s, found {:?}", rec.len(), t0.elapsed().as_secs_f64(), d.found_names());
    let mut g = c.benchmark_group("gap");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(60));
    g.bench_function("diagnose_60s_1khz_2_outputs", |b| {
        b.iter(|| diagnose(&model, &rec, &Options::default()).map(|d| d.found.len()).unwrap_or(0))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
