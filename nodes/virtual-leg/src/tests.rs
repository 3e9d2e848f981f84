//! The adapter through the contract's engine, no DDS: what it declares, the K each source gives at t_k
//! and the law's x_d* for it, stamped stiffness commands and their ramps, the chained scheduled
//! stiffness of t_k, and the policy for bad input.

use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegPlant};
use tendon_contract::{controller::Recorded, Answer, Controller, Engine, InputKind, OutputKind, Served};
use tendon_msgs::{
    msg::{StiffnessCommand, VirtualLegCommand, VirtualLegState},
    ns_to_time,
    std_msgs::msg::Header,
};
use virtual_leg::{StiffnessLaw, SurfaceFit, TorqueBalance};

use crate::leg::{leg_state, LegNodeParams, StiffnessParams, VirtualLegNode};

const MS: i64 = 1_000_000;
const CMD_IN: usize = 0;
const UP_IN: usize = 1;

fn header(t_ns: i64) -> Header {
    Header { stamp: ns_to_time(t_ns), frame_id: String::new() }
}

/// The 70 kg body standing at rest on the default legs with the actuator at 3 cm (the plant's own
/// sensors), stamped `t_ns`.
fn standing(t_ns: i64) -> VirtualLegState {
    let s = VirtualLegPlant::new_at_rest(VirtualLegParams::default(), 0.03).and_then(|p| p.state()).expect("plant state");
    assert!(s.in_contact);
    VirtualLegState {
        header: header(t_ns),
        leg: "left".into(),
        hip_height_m: s.hip_height_m,
        hip_velocity_m_per_s: s.hip_velocity_m_per_s,
        actuator_m: s.actuator_m,
        actuator_command_m: s.actuator_m,
        knee_angle_rad: s.knee_angle_rad,
        vseu_length_m: s.vseu_length_m,
        vseu_force_n: s.vseu_force_n,
        foot_force_n: s.foot_force_n,
        ground_force_n: s.ground_force_n,
        k_virtual_n_per_m: s.k_virtual_n_per_m,
        in_contact: s.in_contact,
    }
}

fn engine(node: LegNodeParams) -> (Engine<VirtualLegNode>, Recorded) {
    let mut rec = Recorded::default();
    let e = Engine::<VirtualLegNode>::new(Served { run: VirtualLegNode::run_defaults(), node }, &mut rec).expect("engine");
    (e, rec)
}

fn with_source(source: &str) -> LegNodeParams {
    LegNodeParams { stiffness: StiffnessParams { source: source.into(), ..Default::default() }, ..Default::default() }
}

fn tick(e: &mut Engine<VirtualLegNode>, s: VirtualLegState) -> Answer {
    assert!(e.offer(s), "on the grid");
    assert!(!e.waiting(), "waits for {:?}", e.waiting_on());
    e.complete().expect("answer")
}

fn command(a: &Answer) -> &VirtualLegCommand {
    a.outputs.iter().find_map(|(i, m)| if *i == 0 { m.downcast_ref() } else { None }).expect("VirtualLegCommand")
}

fn k_msg(t_ns: i64, k: f64, ramp_s: f64) -> Box<StiffnessCommand> {
    Box::new(StiffnessCommand {
        header: header(t_ns),
        joint: "left".into(),
        stiffness_n_per_m: k,
        damping_n_s_per_m: 0.0,
        setpoint_m: 0.0,
        ramp_time_s: ramp_s,
    })
}

fn tba() -> TorqueBalance {
    let m = VirtualLegParams::default();
    TorqueBalance::fit(&m.geometry, &m.vseu).expect("TBA fit")
}

#[test]
fn declares_the_stiffness_command_the_upstream_k_and_the_answer() {
    let (e, rec) = engine(LegNodeParams::default());
    assert_eq!(rec.inputs, vec![("stiffness_command".to_string(), InputKind::CommandAtStamp)]);
    let outs: Vec<_> = rec.outputs.iter().map(|o| (o.topic.as_str(), o.kind, o.wait_for_reader)).collect();
    assert_eq!(outs, vec![("command", OutputKind::Answer, true)]);
    let r = &e.params().run;
    assert_eq!(
        (r.rate_hz, r.upstream_timeout_s, r.inputs["state"].policy.name(), r.inputs["scheduled_stiffness"].policy.name()),
        (1000.0, 1.0, "safe", "hold_last")
    );
    let (_, rec) = engine(with_source("upstream"));
    assert_eq!(rec.inputs[1], ("scheduled_stiffness".to_string(), InputKind::Upstream));
}

/// Schedule 20 kN/m at 0 s → 10 kN/m at 10 ms: at t = 4 ms, K = 20 − 10 · 0.4 = 16 kN/m, and x_d* is
/// TBA's for 16 kN/m at the measured knee angle (SFA's at the VSEU length with law sfa).
#[test]
fn the_schedule_gives_k_at_t_k_and_the_law_gives_x_d_for_it() {
    let schedule =
        StiffnessParams { schedule_times_s: vec![0.0, 0.01], schedule_stiffness_n_per_m: vec![20e3, 10e3], ..Default::default() };
    let (mut e, _) = engine(LegNodeParams { stiffness: schedule.clone(), ..Default::default() });
    let first = 2_000 * MS; // elapsed time counts from the first state
    let mut a = tick(&mut e, standing(first));
    for k in 1..=4 {
        a = tick(&mut e, standing(first + k * MS));
    }
    let s = standing(first + 4 * MS);
    let c = command(&a);
    assert!((c.stiffness_n_per_m - 16e3).abs() < 1e-9, "K {}", c.stiffness_n_per_m);
    assert_eq!(c.actuator_setpoint_m, tba().x_d_star_m(c.stiffness_n_per_m, s.knee_angle_rad).expect("TBA"));
    assert_eq!((c.header.stamp.clone(), c.law.as_str(), c.phase.as_str(), c.leg.as_str()), (s.header.stamp.clone(), "tba", "none", "left"));
    // A softer leg needs a different x_d* than the stiffer one at the same posture.
    let c0 = command(&tick(&mut engine(LegNodeParams { stiffness: schedule.clone(), ..Default::default() }).0, standing(0))).clone();
    assert!((c0.stiffness_n_per_m - 20e3).abs() < 1e-9 && c0.actuator_setpoint_m != c.actuator_setpoint_m);

    let (mut e, _) = engine(LegNodeParams { law: "sfa".into(), stiffness: schedule, ..Default::default() });
    let c = command(&tick(&mut e, standing(0))).clone();
    let m = VirtualLegParams::default();
    let sfa = SurfaceFit::fit(&m.geometry, &m.vseu).expect("SFA fit");
    assert_eq!(c.actuator_setpoint_m, StiffnessLaw::SurfaceFit(&sfa).x_d_star_m(20e3, &leg_state(&standing(0))).expect("SFA"));
}

/// The position law holds its set point and reports no stiffness (NaN, as the message says).
#[test]
fn the_position_law_holds_its_set_point() {
    let (mut e, _) = engine(LegNodeParams { law: "position".into(), ..Default::default() });
    let c = command(&tick(&mut e, standing(0))).clone();
    assert_eq!(c.actuator_setpoint_m, 0.024);
    assert!(c.stiffness_n_per_m.is_nan());
}

/// A command stamped 3 ms ahead (5 kN/m over 10 ms) applies at t = 3 ms and ramps linearly from the
/// 20 kN/m in force: 12.5 kN/m at 8 ms, 5 kN/m from 13 ms. Out of range: clamped; NaN or a negative
/// ramp: refused by the input policy, the override in force stays.
#[test]
fn a_stiffness_command_applies_at_its_stamp_and_ramps() {
    let (mut e, _) = engine(LegNodeParams::default());
    e.push(CMD_IN, k_msg(3 * MS, 5e3, 0.01));
    let ks: Vec<f64> = (0..16).map(|k| command(&tick(&mut e, standing(k * MS))).stiffness_n_per_m).collect();
    let want = |t_ms: f64| if t_ms < 3.0 { 20e3 } else { 20e3 - 15e3 * ((t_ms - 3.0) / 10.0).min(1.0) };
    for (k, got) in ks.iter().enumerate() {
        assert!((got - want(k as f64)).abs() < 1e-6, "t = {k} ms: K {got}, want {}", want(k as f64));
    }
    e.push(CMD_IN, k_msg(0, f64::NAN, 0.0));
    e.push(CMD_IN, k_msg(0, 8e3, -1.0));
    assert_eq!(command(&tick(&mut e, standing(16 * MS))).stiffness_n_per_m, 5e3);
    e.push(CMD_IN, k_msg(0, 100e3, 0.0));
    assert_eq!(command(&tick(&mut e, standing(17 * MS))).stiffness_n_per_m, 60e3, "clamped to max_stiffness_n_per_m");
    let s = e.summary();
    let c = &s["inputs"]["stiffness_command"];
    assert_eq!(
        (c["non_finite"].as_u64(), c["out_of_range"].as_u64(), s["refused_stiffness_commands"].as_u64()),
        (Some(1), Some(1), Some(2))
    );
}

/// Source `phase_profile`: 10 kN/m in flight; contact (GRF ≥ 30 N) at t = 5 ms starts the 0.2 s ramp
/// to 20 kN/m: 15 kN/m at t = 105 ms.
#[test]
fn the_phase_profile_ramps_from_the_contact_tick() {
    let (mut e, _) = engine(with_source("phase_profile"));
    let mut last = None;
    for k in 0..=105 {
        let mut s = standing(k * MS);
        if k < 5 {
            s.ground_force_n = 0.0;
        }
        let c = command(&tick(&mut e, s)).clone();
        match k {
            0..=4 => assert_eq!((c.stiffness_n_per_m, c.phase.as_str()), (10e3, "flight")),
            5 => assert_eq!((c.stiffness_n_per_m, c.phase.as_str()), (10e3, "landing")),
            _ => {}
        }
        last = Some(c);
    }
    let c = last.expect("t = 105 ms");
    assert!((c.stiffness_n_per_m - 15e3).abs() < 1e-6, "K {}", c.stiffness_n_per_m);
    assert_eq!(e.summary()["touchdown_s"].as_f64(), Some(0.005));
}

/// Chained lockstep: the tick waits for the K stamped t_k and uses it (clamped to the range); a NaN or
/// missing one holds the last; before any good one there is no K: the law refuses and x_d holds.
#[test]
fn the_scheduled_stiffness_stamped_t_k_is_used_at_t_k() {
    let (mut e, _) = engine(with_source("upstream"));
    // t0: nothing good yet (NaN): no K, x_d* = the measured x_d.
    e.push(UP_IN, k_msg(0, f64::NAN, 0.0));
    let a0 = tick(&mut e, standing(0));
    assert!(command(&a0).stiffness_n_per_m.is_nan());
    assert_eq!(command(&a0).actuator_setpoint_m, standing(0).actuator_m);
    assert!(e.offer(standing(MS)));
    assert!(e.waiting());
    e.push(UP_IN, k_msg(MS, 12e3, 0.0));
    assert!(!e.waiting());
    let c1 = command(&e.complete().expect("t1")).clone();
    assert_eq!((c1.stiffness_n_per_m, c1.phase.as_str()), (12e3, "upstream"));
    assert_eq!(c1.actuator_setpoint_m, tba().x_d_star_m(12e3, standing(MS).knee_angle_rad).expect("TBA"));
    // t2: missing (the wait timed out); t3: 100 kN/m, clamped.
    assert!(e.offer(standing(2 * MS)));
    assert_eq!(command(&e.complete().expect("t2")).stiffness_n_per_m, 12e3);
    e.push(UP_IN, k_msg(3 * MS, 100e3, 0.0));
    assert_eq!(command(&tick(&mut e, standing(3 * MS))).stiffness_n_per_m, 60e3);
    let s = e.summary();
    assert_eq!((s["upstream_timeouts"].as_u64(), s["upstream_refused"].as_u64(), s["law_failures"].as_u64()), (Some(1), Some(1), Some(1)));
}

/// A non-finite state answers the safe output: the actuator is not moved (the last x_d* sent), and
/// the tick is counted.
#[test]
fn a_bad_state_does_not_move_the_actuator() {
    let (mut e, _) = engine(LegNodeParams::default());
    let good = command(&tick(&mut e, standing(0))).clone();
    let mut bad = standing(MS);
    bad.knee_angle_rad = f64::NAN;
    let a = tick(&mut e, bad);
    assert!(a.safe);
    let c = command(&a);
    assert_eq!(
        (c.actuator_setpoint_m, c.stiffness_n_per_m, c.header.stamp.nanosec),
        // The safe output sees the state as it came: only the knee angle was bad, the actuator's
        // measured position is held.
        (standing(MS).actuator_m, good.stiffness_n_per_m, 1_000_000)
    );
    let s = e.summary();
    assert_eq!(
        (s["safe_ticks"].as_u64(), s["inputs"]["state"]["non_finite"].as_u64(), s["commands_sent"].as_u64()),
        (Some(1), Some(1), Some(2))
    );
}
