//! The set-point adapter without DDS: its command and status are the law's for the same measurement
//! and impedance, the upstream impedance stamped t_k is the one used, and a bad state gets the safe
//! output (no torque, pretension held).
#![allow(clippy::expect_used, reason = "test helpers: a failed expect is the test failing")]

use amasc_control::{AmascMeasurement, ImpedanceCommand, SetpointController};
use amasc_setpoint_node::{AmascSetpoint, SetpointNodeParams};
use serde_json::json;
use tendon_contract::{controller::Recorded, ns_to_time, Engine, Served};
use tendon_msgs::msg::{AmascCommand, AmascImpedance, AmascState, AmascStatus};

const MS: i64 = 1_000_000;

fn state(t_ns: i64, leg_m: f64, x3_m: f64) -> AmascState {
    let mut s = AmascState::default();
    s.header.stamp = ns_to_time(t_ns);
    s.leg_position_m = leg_m;
    s.motor_position_m = 0.5 * leg_m;
    s.pretension_m = x3_m;
    s
}

fn engine(params: serde_json::Value) -> Engine<AmascSetpoint> {
    let p: Served<AmascSetpoint> = serde_json::from_value(params).expect("params");
    Engine::new(p, &mut Recorded::default()).expect("engine")
}

fn tick(e: &mut Engine<AmascSetpoint>, s: AmascState) -> (AmascCommand, AmascStatus, bool) {
    assert!(e.offer(s));
    let a = e.complete().expect("tick");
    let mut out = a.outputs.into_iter();
    let c = out.next().and_then(|(_, m)| m.downcast::<AmascCommand>().ok()).expect("command");
    let st = out.next().and_then(|(_, m)| m.downcast::<AmascStatus>().ok()).expect("status");
    (*c, *st, a.safe)
}

fn measurement(s: &AmascState) -> AmascMeasurement {
    AmascMeasurement {
        motor_position_m: s.motor_position_m,
        motor_velocity_m_per_s: s.motor_velocity_m_per_s,
        leg_position_m: s.leg_position_m,
        leg_velocity_m_per_s: s.leg_velocity_m_per_s,
        leg_acceleration_m_per_s2: None,
        pretension_m: s.pretension_m,
        pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
    }
}

#[test]
fn upstream_impedance_for_t_k_drives_the_law_tick_by_tick() {
    let mut e = engine(json!({}));
    let law = SetpointNodeParams::default().law().expect("law");
    let mut by_hand = SetpointController::new();
    for k in 0..20i64 {
        let imp = AmascImpedance {
            stiffness_n_per_m: 800.0 + 10.0 * k as f64,
            damping_n_s_per_m: 38.0,
            setpoint_m: 0.001 * k as f64,
            pretension_target_m: 0.08,
            ..AmascImpedance::default()
        };
        let mut m = imp.clone();
        m.header.stamp = ns_to_time(k * MS);
        e.push(0, Box::new(m));
        let s = state(k * MS, 0.002, 0.08);
        assert!(e.offer(s.clone()));
        assert!(!e.waiting(), "the impedance for t_k is there");
        let a = e.complete().expect("tick");
        let c = a.outputs[0].1.downcast_ref::<AmascCommand>().expect("command");
        let want = by_hand
            .step(
                &measurement(&s),
                &ImpedanceCommand {
                    stiffness_n_per_m: imp.stiffness_n_per_m,
                    damping_n_s_per_m: imp.damping_n_s_per_m,
                    setpoint_m: imp.setpoint_m,
                    setpoint_velocity_m_per_s: 0.0,
                    pretension_target_m: imp.pretension_target_m,
                },
                &law,
                1e-3,
            )
            .expect("law");
        assert_eq!((c.motor_torque_n_m, c.pretension_command_m), (want.motor_torque_n_m, want.pretension.target_m), "tick {k}");
    }
}

#[test]
fn fixed_tuned_impedance_gives_the_tuned_status_and_no_correction() {
    let mut e = engine(json!({"impedance_source": "fixed"}));
    let (_, st, safe) = tick(&mut e, state(0, 0.0, 0.08));
    assert!(!safe);
    assert_eq!(st.emulation_status, "tuned");
    // K* = K_eff(x3): what was asked is what the springs give.
    assert!((st.requested_stiffness_n_per_m - st.k_eff_n_per_m).abs() < 1e-9 * st.k_eff_n_per_m);
    assert_eq!(st.corrections, "");
}

#[test]
fn a_non_finite_state_gets_no_torque_and_the_pretension_held() {
    let mut e = engine(json!({"impedance_source": "fixed"}));
    let (c, st, safe) = tick(&mut e, state(0, f64::NAN, 0.07));
    assert!(safe);
    assert_eq!(c.motor_torque_n_m, 0.0);
    // The measured pretension is finite: it is held where it is.
    assert_eq!(c.pretension_command_m, 0.07);
    assert_eq!(st.emulation_status, "safe");
    assert_eq!(e.summary()["safe_ticks"].as_u64(), Some(1));
}
