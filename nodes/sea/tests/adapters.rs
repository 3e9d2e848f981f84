//! The SEA adapters without DDS: each tick's command equals the pure law's for the same reading,
//! references come from where the parameters say, mode commands apply at their stamp, and a bad
//! state gets the safe output (0 V).
#![allow(clippy::expect_used, reason = "test helpers: a failed expect is the test failing")]

use sea_control::{
    force_reference_n,
    impedance::ImpedanceOptions,
    modes::{ActiveMode, SeaController, SeaReading},
    ReferenceProfile,
};
use sea_nodes::{force_reference::ForceReference, impedance::SeaImpedance};
use serde_json::json;
use tendon_contract::{controller::Recorded, ns_to_time, Controller, Engine, Served};
use tendon_msgs::msg::{ForceCommand, ImpedanceCommand, SeaCommand, SeaState};

const MS: i64 = 1_000_000;

fn state(t_ns: i64, x: f64, v: f64) -> SeaState {
    let mut s = SeaState::default();
    s.header.stamp = ns_to_time(t_ns);
    s.spring_deflection_m = x;
    s.motor_velocity_m_per_s = v;
    s
}

fn engine<C: Controller>(params: serde_json::Value) -> Engine<C> {
    let p: Served<C> = serde_json::from_value(params).expect("params");
    Engine::<C>::new(p, &mut Recorded::default()).expect("engine")
}

fn answer<C: Controller>(e: &mut Engine<C>, s: C::State) -> (SeaCommand, bool) {
    assert!(e.offer(s), "on the grid");
    let a = e.complete().expect("tick");
    let (_, m) = a.outputs.into_iter().next().expect("an answer");
    (*m.downcast::<SeaCommand>().expect("SeaCommand"), a.safe)
}

#[test]
fn force_mode_commands_are_the_laws_for_the_default_reference() {
    let mut e = engine::<SeaImpedance>(json!({}));
    let p = sea_nodes::impedance::SeaNodeParams::default();
    let mut law = SeaController::new(ActiveMode::Force);
    for k in 0..50i64 {
        let (x, v) = (1e-4 * (k % 7) as f64, 1e-3 * (k % 3) as f64);
        let (c, safe) = answer(&mut e, state(k * MS, x, v));
        let r = SeaReading { spring_deflection_m: x, motor_velocity_m_per_s: v, output_position_m: 0.0, output_velocity_m_per_s: 0.0 };
        let f_ref = force_reference_n(&p.reference, k as f64 * 1e-3);
        let o = law.step(&r, f_ref, &p.force_loop, &ImpedanceOptions::default(), p.max_force_n, 1e-3).expect("law step");
        assert!(!safe);
        assert_eq!((c.motor_command_v, c.force_reference_n), (o.motor_command_v, o.force_reference_n), "tick {k}");
        assert_eq!(c.header.stamp, ns_to_time(k * MS), "answer stamped t_k");
    }
}

#[test]
fn an_impedance_command_sent_ahead_switches_the_mode_at_its_stamp() {
    let mut e = engine::<SeaImpedance>(json!({}));
    let mut mc = ImpedanceCommand::default();
    mc.header.stamp = ns_to_time(3 * MS);
    mc.mode = "stiffness".into();
    mc.stiffness_n_per_m = 5e3;
    mc.damping_n_s_per_m = 0.0;
    // Input 1 = impedance_command (declared after force_command).
    e.push(1, Box::new(mc));
    let x = 2e-3;
    let u: Vec<f64> = (0..5).map(|k| answer(&mut e, state(k * MS, x, 0.0)).0.force_reference_n).collect();
    // The law run by hand, switched to the same stiffness mode at t = 3 ms exactly:
    let mut law = SeaController::new(ActiveMode::Force);
    let p = sea_nodes::impedance::SeaNodeParams::default();
    let r = SeaReading { spring_deflection_m: x, motor_velocity_m_per_s: 0.0, output_position_m: 0.0, output_velocity_m_per_s: 0.0 };
    let want: Vec<f64> = (0..5)
        .map(|k| {
            if k == 3 {
                law.mode = sea_control::modes::resolve(
                    &sea_control::modes::ModeRequest {
                        mode: "stiffness",
                        stiffness_n_per_m: 5e3,
                        damping_n_s_per_m: 0.0,
                        rest_position_m: 0.0,
                    },
                    &p.limits(),
                )
                .expect("valid")
                .0;
            }
            let f = force_reference_n(&p.reference, k as f64 * 1e-3);
            law.step(&r, f, &p.force_loop, &ImpedanceOptions::default(), p.max_force_n, 1e-3).expect("step").force_reference_n
        })
        .collect();
    assert_eq!(u, want);
    let s = e.summary();
    assert_eq!((s["mode"].as_str(), s["mode_switches"].as_u64()), (Some("stiffness"), Some(1)));
}

#[test]
fn upstream_references_are_used_at_their_tick_and_clamped_to_the_force_limit() {
    let mut e = engine::<SeaImpedance>(json!({"reference_source": "upstream", "max_force_n": 100.0}));
    for (k, f) in [(0i64, 20.0), (1, 250.0), (2, -40.0)] {
        let mut fc = ForceCommand::default();
        fc.header.stamp = ns_to_time(k * MS);
        fc.force_n = f;
        e.push(0, Box::new(fc));
    }
    let refs: Vec<f64> = (0..3).map(|k| answer(&mut e, state(k * MS, 0.0, 0.0)).0.force_reference_n).collect();
    assert_eq!(refs, vec![20.0, 100.0, -40.0]);
}

#[test]
fn a_non_finite_state_gets_zero_volts() {
    let mut e = engine::<SeaImpedance>(json!({"reference": {"kind": "constant", "force_n": 50.0}}));
    let (c, safe) = answer(&mut e, state(0, f64::NAN, 0.0));
    assert!(safe);
    assert_eq!(c.motor_command_v, 0.0);
    assert_eq!(e.summary()["inputs"]["state"]["non_finite"].as_u64(), Some(1));
}

#[test]
fn the_force_reference_node_answers_the_profile_at_the_time_since_the_first_state() {
    let profile = ReferenceProfile::default_run();
    let mut e = engine::<ForceReference>(json!({}));
    for k in [0i64, 1, 2, 250, 251] {
        let mut s = SeaState::default();
        s.header.stamp = ns_to_time(5 * MS + k * MS);
        assert!(e.offer(s));
        let a = e.complete().expect("tick");
        let f = a.outputs[0].1.downcast_ref::<ForceCommand>().expect("ForceCommand").force_n;
        assert_eq!(f, force_reference_n(&profile, k as f64 * 1e-3), "t = {k} ms after the first state");
    }
}
