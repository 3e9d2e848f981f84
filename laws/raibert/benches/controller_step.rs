//! Raibert controller step (phase machine, placement, attitude, schedule).
#![allow(clippy::unwrap_used)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use raibert::{HopCommand, HopMeasurement, RaibertController, RaibertParams};

fn bench(c: &mut Criterion) {
    let p = RaibertParams::default();
    let cmd = HopCommand::default();
    c.bench_function("raibert_controller_step", |b| {
        let mut ctl = RaibertController::new();
        let mut k = 0u64;
        b.iter(|| {
            k += 1;
            // Cycle flight / stance so every branch runs.
            let phase = k % 400;
            let m = HopMeasurement {
                body_height_m: 1.05,
                com_height_m: 1.02,
                leg_length_m: 1.0 - 0.0005 * (phase as f64 % 100.0),
                leg_extension_m: -0.0005 * (phase as f64 % 100.0),
                leg_extension_rate_m_per_s: if phase % 200 < 100 { -0.5 } else { 0.5 },
                knee_stiffness_n_per_m: 1.0e4,
                in_contact: phase >= 200,
                foot_normal_force_n: 300.0,
                foot_penetration_m: 1e-3,
                foot_penetration_rate_m_per_s: 0.01,
                com_velocity_m_per_s: [1.0, 0.0],
                ..HopMeasurement::default()
            };
            black_box(ctl.step(black_box(&m), &cmd, &p, 1e-3).unwrap());
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
