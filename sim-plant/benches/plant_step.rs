//! ns per SEA plant step (one RK4 step at 0.2 ms), clamped and 2nd-order load.
use criterion::{criterion_group, criterion_main, Criterion};
use sim_plant::{SeaLoad, SeaParams, SeaPlant};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let loads = [
        ("clamped", SeaLoad::Clamped),
        ("second_order", SeaLoad::SecondOrder { mass_kg: 2.0, damping_n_s_per_m: 20.0, stiffness_n_per_m: 5e3 }),
    ];
    for (name, load) in loads {
        let Ok(mut plant) = SeaPlant::new(SeaParams { load, ..SeaParams::default() }) else {
            return;
        };
        let mut k = 0u64;
        c.bench_function(&format!("sea_plant_step_{name}"), |b| {
            b.iter(|| {
                // A bounded, varying command so the state stays in range.
                k = k.wrapping_add(1);
                let u = if (k / 500).is_multiple_of(2) { 2.0 } else { -2.0 };
                let r = plant.step(black_box(u), None, black_box(2e-4));
                black_box(r.is_ok())
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
