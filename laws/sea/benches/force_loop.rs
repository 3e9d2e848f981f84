//! ns per force-loop controller step, and per closed-loop tick (controller + 5 RK4 plant steps).
use criterion::{criterion_group, criterion_main, Criterion};
use sea_control::{default_gains_medium_spring, ForceLoop, SeaMeasurement};
use sim_plant::{SeaParams, SeaPlant};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = default_gains_medium_spring();
    let mut ctrl = ForceLoop::default();
    let mut k = 0u64;
    c.bench_function("force_loop_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let m = SeaMeasurement { spring_deflection_m: 1e-4 * ((k % 7) as f64), motor_velocity_m_per_s: 1e-3 };
            black_box(ctrl.step(black_box(&m), black_box(100.0), &p, 1e-3).map(|o| o.motor_command_v).unwrap_or(0.0))
        })
    });
    let Ok(mut plant) = SeaPlant::new(SeaParams::default()) else {
        return;
    };
    let mut ctrl = ForceLoop::default();
    let mut k = 0u64;
    c.bench_function("closed_loop_tick_1khz_5_substeps", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let f_ref = if (k / 1000).is_multiple_of(2) { 100.0 } else { -100.0 };
            let m = SeaMeasurement::from_plant_state(&plant.state());
            let u = ctrl.step(&m, f_ref, &p, 1e-3).map(|o| o.motor_command_v).unwrap_or(0.0);
            for _ in 0..5 {
                let _ = plant.step(u, None, 2e-4);
            }
            black_box(plant.state().force_n)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
