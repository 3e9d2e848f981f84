//! ns per set-point control step (eqs. 7–9 + pretension loop) and per scheduler step.
use amasc_control::{
    AmascMeasurement, ImpedanceCommand, InversionMethod, SchedulerParams, SetpointController, SetpointParams, StiffnessRequest,
    StiffnessScheduler,
};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = SetpointParams::default();
    let mut ctrl = SetpointController::new();
    let cmd = ImpedanceCommand {
        stiffness_n_per_m: 1500.0,
        damping_n_s_per_m: 50.0,
        setpoint_m: 0.01,
        setpoint_velocity_m_per_s: 0.0,
        pretension_target_m: 0.09,
    };
    let mut k = 0u64;
    c.bench_function("setpoint_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let m = AmascMeasurement {
                motor_position_m: 1e-4 * ((k % 7) as f64),
                leg_position_m: 2e-3,
                leg_velocity_m_per_s: 0.01,
                pretension_m: 0.08,
                ..AmascMeasurement::default()
            };
            black_box(ctrl.step(black_box(&m), black_box(&cmd), &p, 1e-3).map(|o| o.motor_torque_n_m).unwrap_or(0.0))
        })
    });
    for inversion in [InversionMethod::ClosedForm, InversionMethod::Numerical] {
        let sp = SchedulerParams { inversion, ..SchedulerParams::default() };
        let mut s = StiffnessScheduler::new();
        let req = |k: f64| StiffnessRequest {
            joint: "knee".into(),
            stiffness_n_per_m: k,
            damping_n_s_per_m: 10.0,
            setpoint_m: 0.0,
            ramp_time_s: 10.0,
        };
        if s.request(&req(600.0), &sp).is_err() {
            return;
        }
        let _ = s.step(0.05, &sp, 1e-3);
        if s.request(&req(2000.0), &sp).is_err() {
            return;
        }
        let name = match inversion {
            InversionMethod::ClosedForm => "scheduler_step_closed_form",
            InversionMethod::Numerical => "scheduler_step_numerical",
        };
        let snap = s.snapshot();
        let mut n = 0u32;
        c.bench_function(name, |b| {
            b.iter(|| {
                // Stay inside the ramp so every step inverts a new K*.
                n += 1;
                if n == 5000 {
                    n = 0;
                    let _ = s.restore(snap);
                }
                black_box(s.step(black_box(0.08), &sp, 1e-3).map(|o| o.pretension_target_m).unwrap_or(0.0))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
