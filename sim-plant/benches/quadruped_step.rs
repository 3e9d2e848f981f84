//! ns per quadruped plant step (semi-implicit Euler, 0.1 ms) standing and trotting, and the
//! real-time factor it implies (printed: simulated s per wall s of plant stepping alone).
use cpg::{Cpg, CpgParams, Gait, GaitCommand, PAPER_DT_S};
use criterion::{criterion_group, criterion_main, Criterion};
use sim_plant::quadruped::{LegVariant, QuadrupedInput, QuadrupedParams, QuadrupedPlant, QuadrupedState};
use std::hint::black_box;
use std::time::Instant;

fn bench(c: &mut Criterion) {
    let p = QuadrupedParams::with_variant(LegVariant::S1);
    let cp = CpgParams::default();
    let cmd = GaitCommand { gait: Gait::Trot };
    let Ok(mut cpg) = Cpg::new(&cp, &cmd) else { return };
    let first = cpg.output().joint_commands_rad();
    let Ok(mut plant) = QuadrupedPlant::with_state(p, QuadrupedState::standing(&p, &first)) else {
        return;
    };
    let mut input = QuadrupedInput { joint_commands_rad: first, external_force_n: [0.0; 2] };
    let per_cpg_tick = (PAPER_DT_S / p.time_step_s).round() as u64;
    c.bench_function("quadruped_step_trot_4hz", |b| {
        let mut k = 0u64;
        b.iter(|| {
            if k.is_multiple_of(per_cpg_tick) {
                input.joint_commands_rad = cpg.step(&cp, &cmd, PAPER_DT_S).joint_commands_rad();
            }
            k += 1;
            black_box(plant.step(black_box(&input)).is_ok())
        })
    });
    let Ok(mut standing) = QuadrupedPlant::with_state(p, QuadrupedState::standing(&p, &first)) else {
        return;
    };
    let hold = QuadrupedInput { joint_commands_rad: first, external_force_n: [0.0; 2] };
    c.bench_function("quadruped_step_standing", |b| b.iter(|| black_box(standing.step(black_box(&hold)).is_ok())));

    // Real-time factor of the plant alone: 10 s of trot at 4 Hz, CPG included.
    let Ok(mut plant) = QuadrupedPlant::with_state(p, QuadrupedState::standing(&p, &first)) else {
        return;
    };
    let Ok(mut cpg) = Cpg::new(&cp, &cmd) else { return };
    let start = Instant::now();
    for _ in 0..1000 {
        input.joint_commands_rad = cpg.step(&cp, &cmd, PAPER_DT_S).joint_commands_rad();
        if plant.advance(&input, PAPER_DT_S).is_err() {
            break;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "quadruped plant + CPG in-process: 10 s simulated in {wall:.3} s wall = {:.1} x real time ({} plant steps)",
        10.0 / wall,
        1000 * per_cpg_tick
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
