//! ns per impedance-law step (both modes), per TBA and SFA x_d* evaluation.
use criterion::{criterion_group, criterion_main, Criterion};
use sea_control::default_gains_medium_spring;
use sea_control::impedance::{ImpedanceLaw, ImpedanceMeasurement, ImpedanceMode, ImpedanceOptions};
use sim_plant::virtual_leg::VirtualLegParams;
use std::hint::black_box;
use virtual_leg::{SurfaceFit, TorqueBalance};

fn bench(c: &mut Criterion) {
    let g = default_gains_medium_spring();
    let opts = ImpedanceOptions::default();
    for (name, mode) in [
        ("impedance_step_zero_force", ImpedanceMode::ZeroForce),
        ("impedance_step_stiffness", ImpedanceMode::Stiffness { stiffness_n_per_m: 10e3, damping_n_s_per_m: 50.0, rest_position_m: 0.0 }),
    ] {
        let mut law = ImpedanceLaw::default();
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let m = ImpedanceMeasurement {
                    spring_deflection_m: 1e-4 * ((k % 7) as f64),
                    motor_velocity_m_per_s: 1e-3,
                    output_position_m: 1e-3 * ((k % 5) as f64),
                    output_velocity_m_per_s: 0.01,
                };
                black_box(law.step(black_box(&m), &mode, &opts, &g, 1e-3).map(|o| o.force_loop.motor_command_v).unwrap_or(0.0))
            })
        });
    }
    let p = VirtualLegParams::default();
    let (Ok(tba), Ok(sfa)) = (TorqueBalance::fit(&p.geometry, &p.vseu), SurfaceFit::fit(&p.geometry, &p.vseu)) else {
        return;
    };
    let mut k = 0u64;
    c.bench_function("tba_x_d_star", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let a = 0.5 + 0.01 * ((k % 11) as f64);
            black_box(tba.x_d_star_m(black_box(10e3), black_box(a)).unwrap_or(0.0))
        })
    });
    c.bench_function("sfa_x_d_star", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let xl = 0.325 + 1e-3 * ((k % 7) as f64);
            black_box(sfa.x_d_star_m(black_box(10e3), black_box(xl)).unwrap_or(0.0))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
