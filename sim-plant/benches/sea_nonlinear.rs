//! ns per SEA plant RK4 step with the §4.2 nonlinearities on, and per virtual-leg plant step.
use criterion::{criterion_group, criterion_main, Criterion};
use sim_plant::sea::{CURRENT_LOOP_TIME_CONSTANT_S, JOINT_POWER_LIMIT_W};
use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegPlant};
use sim_plant::{SeaEffects, SeaParams, SeaPlant};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for (name, effects) in [
        ("sea_step_linear", SeaEffects::default()),
        ("sea_step_bowden_90deg", SeaEffects::bowden_standard_course()),
        (
            "sea_step_bowden_180deg_power_lag",
            SeaEffects::bowden_excessive_course().with_power_limit(JOINT_POWER_LIMIT_W).with_current_loop(CURRENT_LOOP_TIME_CONSTANT_S),
        ),
    ] {
        let Ok(mut plant) = SeaPlant::new(SeaParams { effects, ..SeaParams::default() }) else {
            return;
        };
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let u = if (k / 500).is_multiple_of(2) { 2.0 } else { -2.0 };
                let _ = black_box(plant.step(black_box(u), None, 2e-4));
            })
        });
    }
    let Ok(mut leg) = VirtualLegPlant::new_at_rest(VirtualLegParams::default(), 0.024) else {
        return;
    };
    let mut k = 0u64;
    c.bench_function("virtual_leg_plant_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let xd = if (k / 500).is_multiple_of(2) { 0.024 } else { 0.026 };
            let _ = black_box(leg.step(black_box(xd), 1e-3));
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
