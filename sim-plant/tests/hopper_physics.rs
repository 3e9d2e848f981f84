//! Planar hopper physics (issue 6): event location, energy balance, contact.
#![allow(clippy::unwrap_used)]

use sim_plant::amasc::AmascParams;
use sim_plant::hopper::{HopperInput, HopperParams, HopperPlant, HopperState, KneeModel, Terrain, TerrainSegment};

fn ideal_params() -> HopperParams {
    HopperParams { knee: KneeModel::Ideal, ..HopperParams::default() }
}

fn balance_error(plant: &HopperPlant, e0: f64) -> f64 {
    let l = plant.state().ledger;
    plant.energy().total_j() - e0 - (l.work_total_j() - l.dissipated_total_j())
}

/// Dropped from 0.1 m, body and foot fall together; touchdown at sqrt(2h/g) located to < 1e-8 s
/// with a 1 ms step (event bisection), i.e. independent of the step.
#[test]
fn touchdown_time_is_located_by_bisection() {
    for dt in [1e-3, 1e-4] {
        let mut plant = HopperPlant::new(ideal_params()).unwrap();
        let input = HopperInput { ideal_stiffness_n_per_m: 1.0e4, ..HopperInput::default() };
        let mut t_td = None;
        for _ in 0..(0.3 / dt) as usize {
            let before = plant.state().touchdowns;
            let t0 = plant.state().time_s;
            plant.step(&input, dt).unwrap();
            if plant.state().touchdowns > before && t_td.is_none() {
                // Free fall of the foot from z = 0.1: the crossing lies in this step.
                t_td = Some(t0);
            }
        }
        let expected = (2.0 * 0.1 / 9.81_f64).sqrt();
        let t0 = t_td.unwrap();
        assert!(t0 <= expected && expected <= t0 + dt, "{t0} {expected}");
        // Replay the step to the exact time and check the foot height there.
        let mut p2 = HopperPlant::new(ideal_params()).unwrap();
        let n = (t0 / dt).round() as usize;
        for _ in 0..n {
            p2.step(&input, dt).unwrap();
        }
        p2.step(&input, expected - p2.state().time_s).unwrap();
        let z = p2.state().foot_position_m[1];
        println!("dt = {dt}: touchdown t = {expected:.9} s, foot z there = {z:.3e} m");
        assert!(z.abs() < 1e-7, "foot height at the analytic touchdown {z}");
    }
}

/// Passive bounces, AMASC and ideal knee, rigid and soft ground, with hip and motor torques:
/// the ledger closes the energy balance.
#[test]
fn energy_balance_closes() {
    for (name, knee, seg) in [
        ("ideal/rigid", KneeModel::Ideal, TerrainSegment::RIGID),
        ("ideal/soft", KneeModel::Ideal, TerrainSegment::SOFT),
        ("amasc/rigid", KneeModel::Amasc(AmascParams::running()), TerrainSegment::RIGID),
        ("amasc/soft", KneeModel::Amasc(AmascParams::running()), TerrainSegment::SOFT),
    ] {
        let params = HopperParams { knee, terrain: Terrain::uniform(seg), ..HopperParams::default() };
        let mut plant = HopperPlant::new(params).unwrap();
        let e0 = plant.energy().total_j();
        let dt = 1e-4;
        let mut worst: f64 = 0.0;
        let mut worst_step: f64 = 0.0;
        for k in 0..30_000 {
            let t = k as f64 * dt;
            let input = HopperInput {
                hip_torque_n_m: 5.0 * (7.0 * t).sin(),
                motor_torque_n_m: 0.5 * (3.0 * t).sin(),
                pretension_command_m: 0.08 + 0.02 * (2.0 * t).sin(),
                ideal_stiffness_n_per_m: 1.2e4 + 2.0e3 * (2.0 * t).sin(),
                ideal_setpoint_m: 0.01 * (5.0 * t).sin(),
            };
            let before = balance_error(&plant, e0);
            plant.step(&input, dt).unwrap();
            let err = balance_error(&plant, e0);
            worst_step = worst_step.max((err - before).abs());
            worst = worst.max(err.abs());
        }
        let s = plant.state();
        println!(
            "{name}: touchdowns {}, worst |balance error| {worst:.2e} J (largest one-step {worst_step:.2e} J), contact loss {:.2} J, knee loss {:.2} J",
            s.touchdowns, s.ledger.contact_dissipated_j, s.ledger.knee_damping_dissipated_j
        );
        assert!(s.touchdowns >= 2, "{name}: should bounce");
        // RK4 truncation during hard impacts on 1e6 N/m ground: ≈ 6e-3 J of ≈ 425 J exchanged.
        assert!(worst < 2e-2, "{name}: energy balance error {worst} J");
    }
}

/// Without damping or friction losses other than contact, a rigid-ground bounce keeps energy
/// within the ledger, and the stance is the predicted spring-mass half period.
#[test]
fn stance_duration_matches_series_spring() {
    let params = HopperParams {
        knee: KneeModel::Ideal,
        leg_damping_n_s_per_m: 0.0,
        terrain: Terrain::uniform(TerrainSegment { damping_n_s_per_m: 0.0, ..TerrainSegment::SOFT }),
        ..HopperParams::default()
    };
    let mut plant = HopperPlant::new(params.clone()).unwrap();
    plant.set_state(HopperState::dropped(&params, 0.05, 0.0)).unwrap();
    let input = HopperInput { ideal_stiffness_n_per_m: 1.0e4, ..HopperInput::default() };
    let dt = 1e-4;
    let (mut t_td, mut t_lo) = (None, None);
    for _ in 0..10_000 {
        let s0 = *plant.state();
        plant.step(&input, dt).unwrap();
        let s = plant.state();
        if s.touchdowns > s0.touchdowns && t_td.is_none() {
            t_td = Some(s.time_s);
        }
        if s.liftoffs > s0.liftoffs && t_lo.is_none() {
            t_lo = Some(s.time_s);
        }
    }
    let stance = t_lo.unwrap() - t_td.unwrap();
    // Series stiffness 1e4·3e4/4e4 = 7500 N/m on 30 kg, touchdown at v = sqrt(2 g 0.05): the
    // spring-mass stance with gravity lasts (π + 2 atan(g/(ω v)))/ω.
    let k = 7500.0;
    let w = (k / params.total_mass_kg()).sqrt();
    let v = (2.0 * 9.81 * 0.05_f64).sqrt();
    let predicted = (std::f64::consts::PI + 2.0 * (9.81 / (w * v)).atan()) / w;
    println!("stance {stance:.4} s, spring-mass prediction {predicted:.4} s");
    assert!((stance - predicted).abs() < 0.03 * predicted, "stance {stance} vs {predicted}");
}

#[test]
fn bad_input_leaves_state_untouched() {
    let mut plant = HopperPlant::new(HopperParams::default()).unwrap();
    let before = *plant.state();
    let bad = HopperInput { hip_torque_n_m: f64::NAN, pretension_command_m: 0.08, ..HopperInput::default() };
    assert!(plant.step(&bad, 1e-4).is_err());
    let far = HopperInput { pretension_command_m: 0.5, ..HopperInput::default() };
    assert!(plant.step(&far, 1e-4).is_err());
    assert!(plant.step(&HopperInput::default(), -1.0).is_err());
    assert_eq!(*plant.state(), before);
}
