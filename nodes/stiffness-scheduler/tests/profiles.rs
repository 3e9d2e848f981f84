//! The scheduler's four profile adapters without DDS: each output is the pure profile's for the same
//! input, stamped t_k; a stiffness command sent ahead applies exactly at its stamp.
#![allow(clippy::expect_used, reason = "test helpers: a failed expect is the test failing")]

use serde_json::json;
use stiffness_schedule::{
    frequency::{FrequencySchedule, Objective, DEFAULT_SWEEP_TABLE_JSON},
    phase::{PhaseProfile, PhaseProfileParams},
    terrain::{ScheduleParams, StiffnessSchedule},
};
use stiffness_scheduler_node::{amasc::DirectScheduler, frequency::FrequencyScheduler, phase::PhaseScheduler, terrain::TerrainScheduler};
use tendon_contract::{controller::Recorded, ns_to_time, Controller, Engine, Headed, Served};
use tendon_msgs::msg::{
    AmascImpedance, AmascState, CpgState, GaitCommand, HopperState, LegVariantCommand, StiffnessCommand, VirtualLegState,
};

const MS: i64 = 1_000_000;

fn engine<C: Controller>(params: serde_json::Value) -> Engine<C> {
    let p: Served<C> = serde_json::from_value(params).expect("params");
    Engine::<C>::new(p, &mut Recorded::default()).expect("engine")
}

fn stamped<T: Headed + Default>(t_ns: i64) -> T {
    let mut m = T::default();
    m.header_mut().stamp = ns_to_time(t_ns);
    m
}

/// Every output of one tick, type-erased.
fn outputs<C: Controller>(e: &mut Engine<C>, s: C::State) -> Vec<Box<dyn std::any::Any + Send>> {
    assert!(e.offer(s));
    e.complete().expect("tick").outputs.into_iter().map(|(_, m)| m).collect()
}

#[test]
fn direct_a_stiffness_command_sent_ahead_applies_at_its_stamp() {
    // No timed requests: only the live command.
    let mut e = engine::<DirectScheduler>(
        json!({"direct": {"time_s": [], "stiffness_n_per_m": [], "damping_n_s_per_m": [], "setpoint_m": [], "ramp_time_s": []}}),
    );
    let mut c: StiffnessCommand = stamped(5 * MS);
    c.joint = "knee".into();
    c.stiffness_n_per_m = 1200.0;
    c.damping_n_s_per_m = 38.0;
    e.push(0, Box::new(c));
    let mut requested = Vec::new();
    for k in 0..8i64 {
        let mut s: AmascState = stamped(k * MS);
        s.pretension_m = 0.08;
        let out = outputs(&mut e, s);
        let imp = out[0].downcast_ref::<AmascImpedance>().expect("impedance");
        assert_eq!(imp.header.stamp, ns_to_time(k * MS));
        requested.push((imp.requested_stiffness_n_per_m, imp.schedule_status.clone()));
    }
    for (k, (r, st)) in requested.iter().enumerate() {
        if k < 5 {
            assert!(r.is_nan() && st == "no_request", "t = {k} ms: {r} {st}");
        } else {
            assert_eq!((*r, st.as_str()), (1200.0, "in_range"), "t = {k} ms");
        }
    }
    assert_eq!(e.summary()["update_errors"].as_u64(), Some(0), "no request yet is not an error");
}

#[test]
fn phase_outputs_the_landing_profile_driven_by_the_ground_force() {
    let mut e = engine::<PhaseScheduler>(json!({"profile": "phase"}));
    let pp = PhaseProfileParams::default();
    let mut by_hand = PhaseProfile::default();
    for k in 0..400i64 {
        // Flight for 50 ms, then a stance load of 2 kN.
        let grf = if k < 50 { 0.0 } else { 2000.0 };
        let mut s: VirtualLegState = stamped(k * MS);
        s.ground_force_n = grf;
        let out = outputs(&mut e, s);
        let k_out = out[0].downcast_ref::<StiffnessCommand>().expect("stiffness").stiffness_n_per_m;
        assert_eq!(k_out, by_hand.step(&pp, k as f64 * 1e-3, grf).stiffness_n_per_m, "t = {k} ms");
    }
    let s = e.summary();
    assert_eq!((s["touchdowns"].as_u64(), s["touchdown_s"].as_f64()), (Some(1), Some(0.05)));
    assert_eq!(s["last_stiffness_n_per_m"].as_f64(), Some(pp.stance_stiffness_n_per_m), "ramp done after 0.35 s of stance");
}

#[test]
fn terrain_sets_the_leg_stiffness_at_lift_off_from_the_stance_fits() {
    let mut e = engine::<TerrainScheduler>(json!({"profile": "terrain"}));
    let tp = ScheduleParams::default();
    let mut by_hand = StiffnessSchedule::new();
    let k_start = by_hand.leg_stiffness_n_per_m(&tp);
    let mut ks = Vec::new();
    for k in 0..200i64 {
        let mut s: HopperState = stamped(k * MS);
        // A 100 ms stance on soft ground (20 kN/m, 200 N s/m) with a 3 kN/m knee, then flight.
        s.in_contact = (20..120).contains(&k);
        if s.in_contact {
            let ph = (k - 20) as f64 / 100.0 * std::f64::consts::PI;
            s.foot_penetration_m = 0.01 * ph.sin();
            s.foot_penetration_rate_m_per_s = 0.01 * ph.cos() * std::f64::consts::PI / 0.1;
            s.foot_normal_force_n = 20e3 * s.foot_penetration_m + 200.0 * s.foot_penetration_rate_m_per_s;
            s.knee_stiffness_n_per_m = 3000.0;
            s.knee_setpoint_m = 0.5;
            s.leg_extension_m = 0.5 - s.foot_normal_force_n / 3000.0;
            by_hand.stance_sample(&tp, s.foot_normal_force_n, s.foot_penetration_m, s.foot_penetration_rate_m_per_s);
            by_hand.leg_sample(3000.0 * (s.knee_setpoint_m - s.leg_extension_m), s.knee_setpoint_m - s.leg_extension_m, 3000.0);
        } else if k == 120 {
            by_hand.liftoff(&tp);
        }
        let out = outputs(&mut e, s);
        ks.push(out[0].downcast_ref::<StiffnessCommand>().expect("stiffness").stiffness_n_per_m);
    }
    assert!(ks[..120].iter().all(|k| *k == k_start), "unchanged through the stance");
    let k_after = by_hand.leg_stiffness_n_per_m(&tp);
    assert!(ks[120..].iter().all(|k| *k == k_after), "from lift-off on: {} vs {k_after}", ks[120]);
    assert_ne!(k_after, k_start, "soft ground changes the leg stiffness");
    assert_eq!(e.summary()["stances"].as_u64(), Some(1));
}

#[test]
fn frequency_chooses_the_sweep_tables_legs_once_f_is_steady_and_tells_the_cpg() {
    let mut e = engine::<FrequencyScheduler>(json!({"profile": "frequency", "frequency": {"initial_variant": "S1"}}));
    let table = FrequencySchedule::from_sweep_json(DEFAULT_SWEEP_TABLE_JSON).expect("table");
    let want = table.choose(3.0, Objective::Speed).expect("choice");
    let mut gait = None;
    let mut last = None;
    for k in 0..60i64 {
        let mut s: CpgState = stamped(k * 10 * MS);
        s.frequency_hz = 3.0;
        for m in outputs(&mut e, s) {
            if let Some(g) = m.downcast_ref::<GaitCommand>() {
                gait = Some((k, g.clone()));
            } else if let Some(l) = m.downcast_ref::<LegVariantCommand>() {
                last = Some(l.clone());
            }
        }
    }
    let label = format!("{:?}", want.variant);
    let last = last.expect("leg variant commands");
    assert_eq!(last.leg_variant, label);
    assert_eq!(last.predicted_speed_m_per_s, want.predicted_speed_m_per_s);
    if label != "S1" {
        let (k, g) = gait.expect("a Table I preset on the change");
        // Steady over the 0.3 s window first: the choice is at t = 0.3 s (tick 30).
        assert_eq!((k, g.frequency_hz, g.leg_variant.as_str(), g.use_table_i), (30, 3.0, label.as_str(), true));
    }
}
