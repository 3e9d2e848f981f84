//! ns per tick of the node's law (`modes::SeaController::step`) in each mode, and per phase-profile step.
use criterion::{criterion_group, criterion_main, Criterion};
use sea_control::default_gains_medium_spring;
use sea_control::impedance::{ImpedanceMode, ImpedanceOptions};
use sea_control::modes::{ActiveMode, SeaController, SeaReading};
use std::hint::black_box;
use stiffness_schedule::phase::{PhaseProfile, PhaseProfileParams};

fn bench(c: &mut Criterion) {
    let g = default_gains_medium_spring();
    let opts = ImpedanceOptions::default();
    for (name, mode) in [
        ("controller_step_force", ActiveMode::Force),
        ("controller_step_zero_force", ActiveMode::Impedance(ImpedanceMode::ZeroForce)),
        (
            "controller_step_stiffness",
            ActiveMode::Impedance(ImpedanceMode::Stiffness { stiffness_n_per_m: 10e3, damping_n_s_per_m: 50.0, rest_position_m: 0.0 }),
        ),
    ] {
        let mut ctl = SeaController::new(mode);
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let r = SeaReading {
                    spring_deflection_m: 1e-4 * ((k % 7) as f64),
                    motor_velocity_m_per_s: 1e-3,
                    output_position_m: 1e-3 * ((k % 5) as f64),
                    output_velocity_m_per_s: 0.01,
                };
                black_box(ctl.step(black_box(&r), black_box(100.0), &g, &opts, 638.0, 1e-3).map(|o| o.motor_command_v).unwrap_or(0.0))
            })
        });
    }
    let pp = PhaseProfileParams::default();
    let mut prof = PhaseProfile::default();
    let mut k = 0u64;
    c.bench_function("phase_profile_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let t = (k % 1000) as f64 * 1e-3;
            black_box(prof.step(&pp, black_box(t), black_box(if k % 1000 < 100 { 0.0 } else { 500.0 })).stiffness_n_per_m)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
