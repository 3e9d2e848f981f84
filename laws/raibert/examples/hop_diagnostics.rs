//! Per-hop traces of the closed loop (pure Raibert law + pure AMASC set-point law on the pure
//! hopper plant, control 1 kHz, plant 10 kHz): what the tests in `tests/closed_loop.rs` assert, hop
//! by hop, for when one of them fails or a gain is retuned. Prints only; asserts nothing.
//!
//! `cargo run --release -p raibert --example hop_diagnostics -- <terrain|fig16|running|speed_gains|all>`
#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use common::{Knee, Sim};
use raibert::RaibertParams;
use sim_plant::hopper::{Terrain, TerrainSegment};

/// Experiment 4: rigid → soft ground at x = 4 m, 1 m/s, with and without the stiffness schedule.
fn terrain() {
    for knee in [Knee::Ideal, Knee::Amasc] {
        for adapt in [false, true] {
            let mut params = RaibertParams::default();
            params.schedule.enabled = adapt;
            let terrain = Terrain::step_change(TerrainSegment::RIGID, 4.0, TerrainSegment::SOFT);
            let mut sim = Sim::new(knee, terrain, params);
            sim.cmd.forward_speed_m_per_s = 1.0;
            let ok = sim.run(14.0);
            println!("terrain {knee:?} adapt={adapt} ok={ok}");
            sim.print_hops(0);
        }
    }
}

/// Experiment 3 (seed 001 Fig. 16): ideal knee vs AMASC at 1 m/s, γ = 0 and 0.5, linear or
/// measured knee model; the last six hops.
fn fig16() {
    for gamma in [0.0, 0.5] {
        for knee in [Knee::Ideal, Knee::Amasc] {
            for knee_model in [false, true] {
                if knee == Knee::Ideal && knee_model {
                    continue;
                }
                let params = RaibertParams { loss_adaptation_gain: gamma, ..RaibertParams::default() };
                let mut sim = Sim::new(knee, Terrain::default(), params);
                sim.knee_model = knee_model;
                sim.cmd.forward_speed_m_per_s = 1.0;
                let ok = sim.run(12.0);
                println!("fig16 γ={gamma} {knee:?} knee_model={knee_model} ok={ok}");
                let n = sim.hops.len();
                sim.print_hops(n.saturating_sub(6));
            }
        }
    }
}

fn join(v: impl Iterator<Item = String>) -> String {
    v.collect::<Vec<_>>().join(" ")
}

/// Experiment 2: 1.0 → 0.5 → 1.5 m/s; per hop: apex, flight and stride speeds, bias, stance, K.
fn running() {
    for knee in [Knee::Ideal, Knee::Amasc] {
        let mut sim = Sim::new(knee, Terrain::default(), RaibertParams::default());
        for (i, v) in [1.0, 0.5, 1.5].into_iter().enumerate() {
            sim.cmd.forward_speed_m_per_s = v;
            let start = sim.hops.len();
            let ok = sim.run(if i == 0 { 8.0 } else { 5.0 });
            let hops = &sim.hops[start..];
            println!("running {knee:?} {v} m/s ok={ok}");
            println!("  apex speeds {}", join(hops.iter().map(|h| format!("{:.3}", h.apex_speed_m_per_s))));
            println!("  com speeds  {}", join(hops.iter().map(|h| format!("{:.3}", h.flight_com_speed_m_per_s))));
            println!("  stride spd  {}", join(common::stride_speeds(hops).iter().map(|v| format!("{v:.3}"))));
            println!("  bias        {}", join(hops.iter().map(|h| format!("{:+.4}", h.stance.placement_bias_m))));
            println!("  stance {}", join(hops.iter().map(|h| format!("{:.3}", h.stance_s))));
            println!("  K {}", join(hops.iter().map(|h| format!("{:.0}", h.leg_stiffness_n_per_m))));
        }
    }
}

/// Speed gains k_v, k_i: worst speed error from the 6th hop after each step (stride, flight COM,
/// apex speed).
fn speed_gains() {
    for (kv, ki) in [(0.1, 0.01), (0.1, 0.02), (0.1, 0.03), (0.15, 0.02), (0.15, 0.03), (0.2, 0.05)] {
        for knee in [Knee::Ideal, Knee::Amasc] {
            let params = RaibertParams { speed_gain_s: kv, speed_integral_gain_s: ki, ..RaibertParams::default() };
            let mut sim = Sim::new(knee, Terrain::default(), params);
            let mut line = format!("kv {kv} ki {ki} {knee:?}:");
            for (i, v) in [1.0, 0.5, 1.5].into_iter().enumerate() {
                sim.cmd.forward_speed_m_per_s = v;
                let start = sim.hops.len();
                let ok = sim.run(if i == 0 { 8.0 } else { 5.0 });
                let hops = &sim.hops[start..];
                let worst = |it: &mut dyn Iterator<Item = f64>| it.map(|s| (s - v).abs()).fold(0.0, f64::max);
                let st = worst(&mut common::stride_speeds(hops).into_iter().skip(5));
                let cs = worst(&mut hops.iter().skip(5).map(|h| h.flight_com_speed_m_per_s));
                let ap = worst(&mut hops.iter().skip(5).map(|h| h.apex_speed_m_per_s));
                line += &format!(" {v}: stride {st:.3} com {cs:.3} apex {ap:.3} ok={ok} |");
            }
            println!("{line}");
        }
    }
}

fn main() {
    let runs: [(&str, fn()); 4] = [("terrain", terrain), ("fig16", fig16), ("running", running), ("speed_gains", speed_gains)];
    let which = std::env::args().nth(1).unwrap_or_default();
    let chosen: Vec<_> = runs.iter().filter(|(n, _)| which == "all" || which == *n).collect();
    if chosen.is_empty() {
        let names: Vec<&str> = runs.iter().map(|(n, _)| *n).collect();
        eprintln!("usage: cargo run --release -p raibert --example hop_diagnostics -- <{}|all>", names.join("|"));
        std::process::exit(2);
    }
    for (name, run) in chosen {
        println!("== {name}");
        run();
    }
}
