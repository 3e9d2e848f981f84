//! Closed loop of the pure Raibert law (+ the pure AMASC set-point law) on the pure hopper plant.
//! Control 1 kHz, plant 10 kHz RK4 with event location. `cargo test --release -p raibert -- --nocapture`
//! prints every number.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{mean, Hop, Knee, Sim};
use raibert::RaibertParams;
use sim_plant::hopper::{HopperState, Terrain, TerrainSegment};

/// Experiment 1: hopping in place 60 s, apex within 5% of 1.10 m, pitch within ±5°.
fn hop_in_place(knee: Knee) {
    let mut sim = Sim::new(knee, Terrain::default(), RaibertParams::default());
    assert!(sim.run(60.0), "{knee:?}: fell");
    let cmd = sim.cmd.apex_height_m;
    let hops: Vec<Hop> = sim.hops.iter().copied().filter(|h| h.touchdown_s > 5.0).collect();
    let apex: Vec<f64> = hops.iter().map(|h| h.apex_m).collect();
    let worst = apex.iter().map(|a| ((a - cmd) / cmd).abs()).fold(0.0, f64::max);
    let drift = sim.plant.state().body_position_m[0];
    println!(
        "hop in place {knee:?}: {} hops, apex mean {:.4} m (cmd {cmd}), worst |err| {:.2}% after 5 s, \
         stance {:.3} s, max |pitch| {:.2}°, x drift {:.3} m",
        sim.hops.len(),
        mean(&apex),
        100.0 * worst,
        mean(&hops.iter().map(|h| h.stance_s).collect::<Vec<_>>()),
        sim.max_abs_pitch_after_s.1.to_degrees(),
        drift
    );
    assert!(sim.hops.len() > 100, "hops {}", sim.hops.len());
    assert!(worst < 0.05, "apex error {worst}");
    assert!(sim.max_abs_pitch_after_s.1.to_degrees() < 5.0);
}

#[test]
fn hopping_in_place_ideal_60s() {
    hop_in_place(Knee::Ideal);
}

#[test]
fn hopping_in_place_amasc_60s() {
    hop_in_place(Knee::Amasc);
}

/// Experiment 2: 1.0 m/s, then 0.5 and 1.5 m/s; within 0.05 m/s within 5 hops.
#[test]
fn running_speed_steps() {
    for knee in [Knee::Ideal, Knee::Amasc] {
        let mut sim = Sim::new(knee, Terrain::default(), RaibertParams::default());
        let mut report = Vec::new();
        for (i, v) in [1.0, 0.5, 1.5].into_iter().enumerate() {
            sim.cmd.forward_speed_m_per_s = v;
            let start = sim.hops.len();
            let settle = if i == 0 { 8.0 } else { 5.0 };
            assert!(sim.run(settle), "{knee:?} fell at {v} m/s");
            let speeds: Vec<f64> = sim.hops[start..].iter().map(|h| h.flight_com_speed_m_per_s).collect();
            // Hops after the 5th since the command, within 0.05 m/s?
            let first_ok = speeds.iter().position(|s| (s - v).abs() < 0.05).unwrap_or(usize::MAX);
            let after5 = &speeds[5.min(speeds.len())..];
            let worst_after5 = after5.iter().map(|s| (s - v).abs()).fold(0.0, f64::max);
            report.push((v, first_ok, worst_after5, mean(after5)));
        }
        println!("running {knee:?}: (cmd, first hop within 0.05, worst |err| after 5 hops, mean)");
        for r in &report {
            println!("  {:.1} m/s: first ok hop {}, worst {:.3} m/s, mean {:.3} m/s", r.0, r.1, r.2, r.3);
        }
        // Also printed: the stride-average speed (hip travel touchdown to touchdown / period).
        let st = common::stride_speeds(&sim.hops);
        println!("  stride speeds (all hops): {:?}", st.iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>());
        // Speed = the flight (ballistic centre-of-mass) speed, as in `tendon experiment
        // hopper_running`; the body's apex speed reads up to 0.04 m/s low from the leg-swing recoil.
        for r in &report {
            assert!(r.2 < 0.05, "{knee:?} {} m/s: worst {:.3}", r.0, r.2);
        }
    }
}

/// Attitude in steady running (`RaibertParams::attitude_integral_gain_n_m_per_rad_s`): each flight's
/// leg swing turns the body by `−(μ l² / I_b) Δφ` (μ = m_f m_b / M; angular momentum about the centre
/// of mass), so the pitch must swing about the command, not sit beside it. With the stance PD alone
/// the mean pitch at 1.5 m/s is offset by the torque the stance owes the leg; the integral takes that
/// torque over: the mean stance pitch is the command (the stride mean −0.6°, measured) and the swing's
/// own range is left (PD: mean −7.1°, range −9.1° to −3.6°).
#[test]
fn attitude_integral_centres_the_running_pitch() {
    let run = |knee: Knee, ki: f64| {
        let p = RaibertParams { attitude_integral_gain_n_m_per_rad_s: ki, ..RaibertParams::default() };
        let mut sim = Sim::new(knee, Terrain::default(), p);
        let mut st = HopperState::dropped(sim.plant.params(), 0.1, 0.08);
        st.body_velocity_m_per_s[0] = 1.5;
        st.foot_velocity_m_per_s[0] = 1.5;
        sim.plant.set_state(st).unwrap();
        sim.cmd.forward_speed_m_per_s = 1.5;
        assert!(sim.run(12.0), "{knee:?} fell");
        // 3 s of 1 ms samples: mean and range of the pitch.
        const N: usize = 3000;
        let (mut sum, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for _ in 0..N {
            assert!(sim.run(1e-3));
            let th = sim.plant.state().body_pitch_rad;
            sum += th;
            lo = lo.min(th);
            hi = hi.max(th);
        }
        let speed = sim.hops.last().unwrap().flight_com_speed_m_per_s;
        (sum / N as f64, lo, hi, speed)
    };
    for knee in [Knee::Amasc, Knee::Ideal] {
        let (m0, lo0, hi0, _) = run(knee, 0.0);
        let (m1, lo1, hi1, v1) = run(knee, RaibertParams::default().attitude_integral_gain_n_m_per_rad_s);
        println!(
            "{knee:?} 1.5 m/s pitch: PD mean {:+.2}° [{:+.2}°, {:+.2}°]; PID mean {:+.2}° [{:+.2}°, {:+.2}°], speed {v1:.3} m/s",
            m0.to_degrees(),
            lo0.to_degrees(),
            hi0.to_degrees(),
            m1.to_degrees(),
            lo1.to_degrees(),
            hi1.to_degrees()
        );
        // Swing range predicted from the leg angles (±0.14 rad at touchdown / lift-off here):
        // μ l² / I_b × 0.28 rad = 0.090 rad = 5.2°; measured 5.4–5.5° with either law.
        assert!(m0.to_degrees() < -3.0, "{knee:?}: PD mean pitch {m0}");
        assert!(m1.abs().to_degrees() < 1.0, "{knee:?}: PID mean pitch {m1}");
        assert!((hi1 - lo1).to_degrees() < 7.0 && hi1.to_degrees() < 4.0 && lo1.to_degrees() > -4.0, "{knee:?}: range [{lo1}, {hi1}]");
        assert!((v1 - 1.5).abs() < 0.05, "{knee:?}: speed {v1}");
    }
}

/// The foot-impact term of the neutral point (`RaibertParams::foot_impact_compensation`): with it
/// off, the speed integral alone learns the placement bias that steady running at v needs; the model
/// `−ε (v T_s / 2 + v l / (g T_stride))`, ε = m_f / M, must predict it (same sign, ∝ v, most of its
/// size), and with it on the integral must be left only a small residual.
#[test]
fn foot_impact_model_predicts_the_learnt_bias() {
    let learnt = |knee: Knee, v: f64, compensation: f64| {
        let mut p = RaibertParams::default();
        p.foot_impact_compensation = compensation;
        p.speed_integral_gain_s = 0.02;
        p.speed_integral_window_m_per_s = 100.0;
        let mut sim = Sim::new(knee, Terrain::default(), p);
        let mut st = HopperState::dropped(sim.plant.params(), 0.1, 0.08);
        st.body_velocity_m_per_s[0] = v;
        st.foot_velocity_m_per_s[0] = v;
        sim.plant.set_state(st).unwrap();
        sim.cmd.forward_speed_m_per_s = v;
        sim.cmd.apex_height_m = 1.1;
        assert!(sim.run(30.0), "{knee:?} fell at {v} m/s");
        let n = sim.hops.len();
        let last = &sim.hops[n - 10..];
        let speed = mean(&last.iter().map(|h| h.flight_com_speed_m_per_s).collect::<Vec<_>>());
        assert!((speed - v).abs() < 0.01, "{knee:?} {v} m/s: not steady ({speed})");
        let s = sim.ctl.snapshot();
        let eps = p.foot_mass_kg / p.total_mass_kg;
        let model = -eps * (v * s.stance_duration_s / 2.0 + v * p.leg_rest_length_m / (p.gravity_m_per_s2 * s.stride_duration_s));
        (s.placement_bias_m, model)
    };
    for knee in [Knee::Amasc, Knee::Ideal] {
        for v in [0.5, 1.0, 1.5, 2.0] {
            let (bias, model) = learnt(knee, v, 0.0);
            let (residual, _) = learnt(knee, v, 1.0);
            println!(
                "{knee:?} {v} m/s: learnt bias {bias:.5} m, model {model:.5} m (ratio {:.2}); residual with the model {residual:+.5} m",
                bias / model
            );
            assert!(bias < 0.0 && (0.6..=1.0).contains(&(bias / model)), "{knee:?} {v}: bias {bias} vs model {model}");
            assert!(residual.abs() < 0.55 * bias.abs(), "{knee:?} {v}: residual {residual} vs {bias}");
        }
    }
}

/// Experiment 3 (Fig. 16): same controller, ideal knee vs AMASC, running 1 m/s with the paper's
/// exact-energy law (no loss learning) and with it.
#[test]
fn amasc_vs_ideal_fig16() {
    for gamma in [0.0, 0.5] {
        let mut res = Vec::new();
        for knee in [Knee::Ideal, Knee::Amasc] {
            let params = RaibertParams { loss_adaptation_gain: gamma, ..RaibertParams::default() };
            let mut sim = Sim::new(knee, Terrain::default(), params);
            sim.cmd.forward_speed_m_per_s = 1.0;
            assert!(sim.run(6.0), "{knee:?} fell");
            let w0 = sim.plant.state().ledger.work_total_j();
            let x0 = sim.plant.state().body_position_m[0];
            let start = sim.hops.len();
            assert!(sim.run(10.0), "{knee:?} fell");
            let hops = &sim.hops[start..];
            let apex = mean(&hops.iter().map(|h| h.apex_m).collect::<Vec<_>>());
            let strides: Vec<f64> = hops.windows(2).map(|w| w[1].touchdown_x_m - w[0].touchdown_x_m).collect();
            let speed = mean(&hops.iter().map(|h| h.apex_speed_m_per_s).collect::<Vec<_>>());
            let cot = sim.cot(w0, x0);
            println!(
                "fig16 γ={gamma} {knee:?}: {} hops, apex {:.4} m, stride {:.4} m, speed {:.3} m/s, COT {:.3}",
                hops.len(),
                apex,
                mean(&strides),
                speed,
                cot
            );
            res.push((apex, mean(&strides)));
        }
        let d_apex = (res[1].0 - res[0].0) / res[0].0;
        let d_stride = (res[1].1 - res[0].1) / res[0].1;
        println!(
            "fig16 γ={gamma}: AMASC − ideal: apex {:+.4} m ({:+.2}%), stride {:+.4} m ({:+.2}%)",
            res[1].0 - res[0].0,
            100.0 * d_apex,
            res[1].1 - res[0].1,
            100.0 * d_stride
        );
        if gamma == 0.0 {
            // The paper's law alone (Fig. 16): with the AMASC both slightly lower (measured
            // −0.6% apex, −1.8% stride): the set-point follows the motor, not instantly.
            assert!(d_apex < 0.0 && d_apex > -0.03, "apex {d_apex}");
            assert!(d_stride < 0.0 && d_stride > -0.05, "stride {d_stride}");
        } else {
            // With loss learning both reach the command: within 1% of each other.
            assert!(d_apex.abs() < 0.01 && d_stride.abs() < 0.02, "{d_apex} {d_stride}");
        }
    }
}

/// Fig. 16 regression (issue 6): the earlier "AMASC hops higher than the ideal knee with γ = 0"
/// came from the controller's linear knee model `½ K_small Δx²`. The pulley spring hardens: at
/// the bottom (x3 = 0.077 m, Δx = −0.096 m) it stores 56.9 J where the linear model says 46.2 J,
/// and a 10.5 mm set-point step adds 16.6 J where it says 10.7 J — both make the law insert too
/// much. With the knee's measured force / tangent stiffness / energy (`step_with_knee`) it is
/// lower, as in the paper.
#[test]
fn linear_knee_model_overshoots_with_amasc() {
    let apex = |knee: Knee, knee_model: bool| {
        let params = RaibertParams { loss_adaptation_gain: 0.0, ..RaibertParams::default() };
        let mut sim = Sim::new(knee, Terrain::default(), params);
        sim.knee_model = knee_model;
        sim.cmd.forward_speed_m_per_s = 1.0;
        assert!(sim.run(8.0), "{knee:?} fell");
        let start = sim.hops.len();
        assert!(sim.run(4.0), "{knee:?} fell");
        mean(&sim.hops[start..].iter().map(|h| h.apex_m).collect::<Vec<_>>())
    };
    let ideal = apex(Knee::Ideal, true);
    let linear = apex(Knee::Amasc, false);
    let exact = apex(Knee::Amasc, true);
    println!("γ = 0 apex: ideal {ideal:.4} m, AMASC linear model {linear:.4} m, AMASC measured knee {exact:.4} m");
    assert!(linear - ideal > 0.02, "linear {linear} ideal {ideal}");
    assert!(exact < ideal, "exact {exact} ideal {ideal}");
}

/// Experiment 4: rigid (1e6) → soft (3e4) at x = 4 m, running 1 m/s.
#[test]
fn terrain_change_with_and_without_adaptation() {
    for knee in [Knee::Ideal, Knee::Amasc] {
        for adapt in [false, true] {
            let mut params = RaibertParams::default();
            params.schedule.enabled = adapt;
            let terrain = Terrain::step_change(TerrainSegment::RIGID, 4.0, TerrainSegment::SOFT);
            let mut sim = Sim::new(knee, terrain, params);
            sim.cmd.forward_speed_m_per_s = 1.0;
            assert!(sim.run(14.0), "{knee:?} adapt={adapt} fell");
            // Rigid = every hop before the first soft touchdown (after 3 s of settling); a run that
            // falls back across x = 4 m must not count as rigid.
            let first_soft = sim.hops.iter().position(|h| h.touchdown_x_m >= 4.0).unwrap_or(sim.hops.len());
            let rigid: Vec<Hop> = sim.hops[..first_soft].iter().copied().filter(|h| h.touchdown_s > 3.0).collect();
            let soft: Vec<Hop> = sim.hops[first_soft..].to_vec();
            let t_r = mean(&rigid.iter().map(|h| h.stance_s).collect::<Vec<_>>());
            let a_r = mean(&rigid.iter().map(|h| h.apex_m).collect::<Vec<_>>());
            let t_s_late = mean(&soft[soft.len().saturating_sub(5)..].iter().map(|h| h.stance_s).collect::<Vec<_>>());
            let a_s_late = mean(&soft[soft.len().saturating_sub(5)..].iter().map(|h| h.apex_m).collect::<Vec<_>>());
            let rel = |a: f64, b: f64| (a - b) / b;
            // Hops on soft ground from the 4th on (index 3): within 5%?
            let worst_after3_t = soft.iter().skip(3).map(|h| rel(h.stance_s, t_r).abs()).fold(0.0, f64::max);
            let worst_after3_a = soft.iter().skip(3).map(|h| rel(h.apex_m, a_r).abs()).fold(0.0, f64::max);
            println!(
                "terrain {knee:?} adapt={adapt}: rigid stance {:.4} s apex {:.4} m | soft (last 5) stance {:.4} s ({:+.1}%) apex {:.4} m ({:+.1}%) | soft hops {} ; worst after 3 hops: stance {:.1}%, apex {:.1}% ; K_leg last {:.0} N/m, ground est {:?}",
                t_r, a_r, t_s_late, 100.0 * rel(t_s_late, t_r), a_s_late, 100.0 * rel(a_s_late, a_r),
                soft.len(), 100.0 * worst_after3_t, 100.0 * worst_after3_a,
                soft.last().map(|h| h.leg_stiffness_n_per_m).unwrap_or(0.0),
                sim.ctl.ground_stiffness_estimate_n_per_m()
            );
            for (i, h) in soft.iter().take(6).enumerate() {
                println!("    soft hop {i}: stance {:.4} s apex {:.4} m K {:.0}", h.stance_s, h.apex_m, h.leg_stiffness_n_per_m);
            }
            if adapt {
                // Both knees: stance and apex within 5% of rigid from the 4th soft hop on
                // (measured: ideal 1.7% / 0.5%, AMASC 0.5% / 0.9%).
                assert!(worst_after3_t < 0.05, "{knee:?}: stance {worst_after3_t}");
                assert!(worst_after3_a < 0.05, "{knee:?}: apex {worst_after3_a}");
            } else {
                // Without adaptation the stance lengthens markedly (measured +16.5% ideal,
                // +23.4% AMASC); the energy law keeps the apex (+0.5%).
                assert!(rel(t_s_late, t_r) > 0.10, "{knee:?}: stance {}", rel(t_s_late, t_r));
            }
        }
    }
}
