//! ns per AMASC plant step (one RK4 step at 1 ms; Full and Bench modes) and per eq. (11) F_eff.
use criterion::{criterion_group, criterion_main, Criterion};
use sim_plant::amasc::{AmascInput, AmascParams, AmascPlant, AmascState, PlantMode, PulleyFit, PulleyGeometry};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for (name, mode) in [("full", PlantMode::Full), ("bench", PlantMode::Bench), ("leg_imposed", PlantMode::LegImposed)] {
        let Ok(mut plant) = AmascPlant::new(AmascParams { mode, ..AmascParams::default() }) else {
            return;
        };
        let start = AmascState { leg_angle_rad: 0.2, pretension_m: 0.06, ..AmascState::default() };
        if plant.set_state(start).is_err() {
            return;
        }
        let mut k = 0u64;
        c.bench_function(&format!("amasc_plant_step_{name}"), |b| {
            b.iter(|| {
                // Bounded, varying inputs; restart from `start` now and then so the state stays in range.
                k = k.wrapping_add(1);
                if k.is_multiple_of(10_000) {
                    let _ = plant.set_state(start);
                }
                let phase = (k % 1000) as f64 * 1e-3 * std::f64::consts::TAU;
                let input = AmascInput {
                    motor_torque_n_m: 0.05 * phase.sin(),
                    motor_angle_rad: 0.2 * phase.sin(),
                    motor_velocity_rad_per_s: 0.2 * std::f64::consts::TAU * phase.cos(),
                    pretension_command_m: 0.06,
                    external_torque_n_m: 0.0,
                    ..AmascInput::default()
                };
                black_box(plant.step(black_box(&input), black_box(1e-3)).is_ok())
            })
        });
    }
    let fit = PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, 3000.0] };
    let mut k = 0u64;
    c.bench_function("amasc_f_eff_eq11", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let dx = (k % 121) as f64 * 1e-3 - 0.06;
            black_box(fit.force_n(black_box(0.08), black_box(dx)))
        })
    });
    let spring = AmascParams::default().cable_spring();
    c.bench_function("amasc_f_eff_plant_law", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let dx = (k % 121) as f64 * 1e-3 - 0.06;
            black_box(spring.f_eff_n(black_box(0.08), black_box(dx)))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
