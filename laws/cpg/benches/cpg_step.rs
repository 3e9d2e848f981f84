//! ns per CPG step (eq. (1) RK4 + eq. (6) smoothing + eqs. (2)–(5)), at the paper's 100 Hz dt.

use cpg::{Cpg, CpgParams, Gait, GaitCommand, PAPER_DT_S};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn bench_step(c: &mut Criterion) {
    let params = CpgParams::default();
    let trot = GaitCommand { gait: Gait::Trot };
    let Ok(mut cpg) = Cpg::new(&params, &trot) else {
        return;
    };
    c.bench_function("cpg_step_steady_trot", |b| b.iter(|| black_box(cpg.step(black_box(&params), black_box(&trot), PAPER_DT_S))));

    // Alternate gait and parameters every 50 steps so the smoothing is always moving.
    let pronk_params = CpgParams::table_i_pronk(3.0);
    let pronk = GaitCommand { gait: Gait::Pronk };
    let Ok(mut cpg) = Cpg::new(&params, &trot) else {
        return;
    };
    let mut k = 0u32;
    c.bench_function("cpg_step_switching", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let (p, g) = if (k / 50).is_multiple_of(2) { (&params, &trot) } else { (&pronk_params, &pronk) };
            black_box(cpg.step(black_box(p), black_box(g), PAPER_DT_S))
        })
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
