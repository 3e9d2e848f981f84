//! Hopper plant step (RK4 + event check), AMASC and ideal knee, dt = 0.1 ms.
#![allow(clippy::unwrap_used)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use sim_plant::amasc::AmascParams;
use sim_plant::hopper::{HopperInput, HopperParams, HopperPlant, KneeModel};

fn bench(c: &mut Criterion) {
    for (name, knee) in [("hopper_step_amasc", KneeModel::Amasc(AmascParams::running())), ("hopper_step_ideal", KneeModel::Ideal)] {
        let params = HopperParams { knee, ..HopperParams::default() };
        let plant0 = HopperPlant::new(params).unwrap();
        let input = HopperInput { pretension_command_m: 0.08, ideal_stiffness_n_per_m: 1.0e4, ..HopperInput::default() };
        // Passive bounce: flight and stance steps and events, in proportion.
        c.bench_function(name, |b| {
            let mut plant = plant0.clone();
            let mut k = 0u32;
            b.iter(|| {
                if k % 20_000 == 0 {
                    plant = plant0.clone();
                }
                k += 1;
                plant.step(black_box(&input), 1e-4).unwrap();
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
