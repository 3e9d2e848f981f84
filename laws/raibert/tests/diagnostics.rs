//! Diagnostics for issue 6 (ignored by default): per-hop traces of the closed loop.
//! `cargo test --release -p raibert --test diagnostics -- --ignored --nocapture <name>`
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Knee, Sim};
use raibert::RaibertParams;
use sim_plant::hopper::{Terrain, TerrainSegment};

#[test]
#[ignore]
fn terrain_trace() {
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

#[test]
#[ignore]
fn fig16_trace() {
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

/// Energy the linear knee model (½ K_small Δx²) sees vs the AMASC pulley pair, at the bottom of
/// a 1 m/s stance (x3, Δx, set-point step δ from `fig16_trace`, γ = 0, linear model).
#[test]
#[ignore]
fn amasc_energy_model_error() {
    use sim_plant::amasc::AmascParams;
    let sp = AmascParams::running().cable_spring();
    for (x3, dx, delta) in [(0.0767, -0.0956, 0.0105), (0.1005, -0.064, 0.0155), (0.0544, -0.1112, 0.0121)] {
        let k = sp.k_eff_n_per_m(x3, 0.0);
        let u = |d: f64| sp.pair_energy_j(x3, d) - sp.pair_energy_j(x3, 0.0);
        let lin_u = 0.5 * k * dx * dx;
        let lin_step = 0.5 * k * ((dx - delta).powi(2) - dx * dx);
        let true_step = u(dx - delta) - u(dx);
        println!(
            "x3 {x3} Δx {dx} δ {delta}: K_small {k:.0} N/m, K_t {:.0}, F {:.0} N (linear {:.0}); U true {:.1} J vs linear {lin_u:.1} J; step ΔU true {true_step:.2} J vs linear {lin_step:.2} J",
            sp.k_eff_n_per_m(x3, dx), -sp.f_eff_n(x3, dx), -k * dx, u(dx)
        );
    }
}

#[test]
#[ignore]
fn running_trace() {
    for knee in [Knee::Ideal, Knee::Amasc] {
        let mut sim = Sim::new(knee, Terrain::default(), RaibertParams::default());
        for (i, v) in [1.0, 0.5, 1.5].into_iter().enumerate() {
            sim.cmd.forward_speed_m_per_s = v;
            let start = sim.hops.len();
            let ok = sim.run(if i == 0 { 8.0 } else { 5.0 });
            println!("running {knee:?} {v} m/s ok={ok}");
            let speeds: Vec<String> = sim.hops[start..].iter().map(|h| format!("{:.3}", h.apex_speed_m_per_s)).collect();
            println!("  apex speeds {}", speeds.join(" "));
            let cs: Vec<String> = sim.hops[start..].iter().map(|h| format!("{:.3}", h.flight_com_speed_m_per_s)).collect();
            println!("  com speeds  {}", cs.join(" "));
            let st: Vec<String> = common::stride_speeds(&sim.hops[start..]).iter().map(|v| format!("{v:.3}")).collect();
            println!("  stride spd  {}", st.join(" "));
            let b: Vec<String> = sim.hops[start..].iter().map(|h| format!("{:+.4}", h.stance.placement_bias_m)).collect();
            println!("  bias        {}", b.join(" "));
            let ts: Vec<String> = sim.hops[start..].iter().map(|h| format!("{:.3}", h.stance_s)).collect();
            println!("  stance {}", ts.join(" "));
            let k: Vec<String> = sim.hops[start..].iter().map(|h| format!("{:.0}", h.leg_stiffness_n_per_m)).collect();
            println!("  K {}", k.join(" "));
        }
    }
}

#[test]
#[ignore]
fn speed_gain_sweep() {
    for (kv, ki) in [(0.1, 0.01), (0.1, 0.02), (0.1, 0.03), (0.15, 0.02), (0.15, 0.03), (0.2, 0.05)] {
        for knee in [Knee::Ideal, Knee::Amasc] {
            let params = RaibertParams { speed_gain_s: kv, speed_integral_gain_s: ki, ..RaibertParams::default() };
            let mut sim = Sim::new(knee, Terrain::default(), params);
            let mut line = format!("kv {kv} ki {ki} {knee:?}:");
            for (i, v) in [1.0, 0.5, 1.5].into_iter().enumerate() {
                sim.cmd.forward_speed_m_per_s = v;
                let start = sim.hops.len();
                let ok = sim.run(if i == 0 { 8.0 } else { 5.0 });
                let st = common::stride_speeds(&sim.hops[start..]);
                let worst = st.iter().skip(5).map(|s| (s - v).abs()).fold(0.0, f64::max);
                let cs = sim.hops[start..].iter().skip(5).map(|h| (h.flight_com_speed_m_per_s - v).abs()).fold(0.0, f64::max);
                let ap = sim.hops[start..].iter().skip(5).map(|h| (h.apex_speed_m_per_s - v).abs()).fold(0.0, f64::max);
                line += &format!(" {v}: stride {worst:.3} com {cs:.3} apex {ap:.3} ok={ok} |");
            }
            println!("{line}");
        }
    }
}
