//! The adapter through the contract's engine, no DDS: what it declares, that each tick publishes what
//! the law gives for that state, the chained leg stiffness of t_k, stamped hop commands, and the
//! policy for bad input.

use raibert::{HopCommand, RaibertController};
use tendon_contract::{controller::Recorded, Answer, Engine, InputKind, OutputKind, Served};
use tendon_msgs::{
    msg::{AmascImpedance, HopCommand as HopCommandMsg, HopperCommand, HopperState, StiffnessCommand},
    ns_to_time,
    std_msgs::msg::Header,
};

use crate::hopper::{knee_spring, measurement, Knee, RaibertNode, RaibertNodeParams, StiffnessSource};

const MS: i64 = 1_000_000;
const HOP_IN: usize = 0;
const K_IN: usize = 1;

fn header(t_ns: i64) -> Header {
    Header { stamp: ns_to_time(t_ns), frame_id: String::new() }
}

/// In flight, 0.3 m above the ground, moving forward with the leg 0.1 rad off vertical.
fn flight(t_ns: i64) -> HopperState {
    HopperState {
        header: header(t_ns),
        knee: "amasc".into(),
        body_z_m: 1.3,
        body_vx_m_per_s: 0.5,
        body_vz_m_per_s: 0.4 - 9.81 * t_ns as f64 * 1e-9,
        com_z_m: 1.25,
        com_vx_m_per_s: 0.5,
        com_vz_m_per_s: 0.4 - 9.81 * t_ns as f64 * 1e-9,
        leg_length_m: 1.0,
        leg_angle_rad: 0.1,
        leg_angle_rate_rad_per_s: -0.2,
        knee_stiffness_n_per_m: 1.0e4,
        knee_tangent_stiffness_n_per_m: 1.0e4,
        knee_setpoint_m: 0.01,
        pretension_m: 0.08,
        ..Default::default()
    }
}

fn engine(node: RaibertNodeParams) -> (Engine<RaibertNode>, Recorded) {
    let mut rec = Recorded::default();
    let e = Engine::<RaibertNode>::new(Served { run: <RaibertNode as tendon_contract::Controller>::run_defaults(), node }, &mut rec)
        .expect("engine");
    (e, rec)
}

fn upstream_params() -> RaibertNodeParams {
    RaibertNodeParams { stiffness_source: StiffnessSource::Upstream, ..Default::default() }
}

fn tick(e: &mut Engine<RaibertNode>, s: HopperState) -> Answer {
    assert!(e.offer(s), "on the grid");
    assert!(!e.waiting(), "waits for {:?}", e.waiting_on());
    e.complete().expect("answer")
}

fn command(a: &Answer) -> &HopperCommand {
    a.outputs.iter().find_map(|(i, m)| if *i == 0 { m.downcast_ref() } else { None }).expect("a HopperCommand")
}

fn impedance(a: &Answer) -> Option<&AmascImpedance> {
    a.outputs.iter().find_map(|(i, m)| if *i == 1 { m.downcast_ref() } else { None })
}

fn leg_k(t_ns: i64, k: f64) -> Box<StiffnessCommand> {
    Box::new(StiffnessCommand {
        header: header(t_ns),
        joint: "knee".into(),
        stiffness_n_per_m: k,
        damping_n_s_per_m: 38.0,
        setpoint_m: 0.0,
        ramp_time_s: 0.0,
    })
}

fn hop(t_ns: i64, speed: f64, apex: f64) -> Box<HopCommandMsg> {
    Box::new(HopCommandMsg { header: header(t_ns), forward_speed_m_per_s: speed, apex_height_m: apex })
}

#[test]
fn declares_the_inputs_and_outputs_of_its_knee_and_stiffness_source() {
    let (_, rec) = engine(RaibertNodeParams::default());
    assert_eq!(rec.inputs, vec![("hop_command".to_string(), InputKind::CommandAtStamp)]);
    let outs: Vec<_> = rec.outputs.iter().map(|o| (o.topic.as_str(), o.kind, o.wait_for_reader)).collect();
    assert_eq!(outs, vec![("command", OutputKind::Answer, true), ("knee/impedance", OutputKind::Answer, true)]);

    let (_, rec) = engine(RaibertNodeParams { knee: Knee::Ideal, ..upstream_params() });
    assert_eq!(
        rec.inputs,
        vec![("hop_command".to_string(), InputKind::CommandAtStamp), ("leg_stiffness".to_string(), InputKind::Upstream)]
    );
    assert_eq!(rec.outputs.len(), 1, "no knee/impedance for the ideal knee");
}

#[test]
fn parameters_are_served_flat_with_the_old_defaults() {
    // As the DDS runtime does: the defaults, flattened, with the launch config's values on top.
    let mut v = serde_json::to_value(Served::<RaibertNode>::default()).expect("defaults");
    v["rate_hz"] = 500.0.into();
    v["knee"] = "ideal".into();
    v["command"]["forward_speed_m_per_s"] = 1.0.into();
    let s: Served<RaibertNode> = serde_json::from_value(v).expect("parameters");
    assert_eq!((s.run.rate_hz, s.run.lockstep, s.run.startup_timeout_s, s.run.upstream_timeout_s), (500.0, true, 30.0, 1.0));
    assert_eq!(s.node.knee, Knee::Ideal);
    assert_eq!((s.node.command.forward_speed_m_per_s, s.node.command.apex_height_m), (1.0, 1.1));
    let policy = |n: &str| s.run.inputs[n].policy.name();
    assert_eq!((policy("state"), policy("hop_command"), policy("leg_stiffness")), ("safe", "hold_last", "hold_last"));
    assert_eq!(Served::<RaibertNode>::default().run.rate_hz, 1000.0);
}

/// Each tick answers with what the pure law gives for that state at dt = 1 ms, stamped t_k, and the
/// pretension x3* sent with it renders K*: K_eff(x3*) = K* (eq. 11 fit, inside the pretension range).
#[test]
fn each_tick_publishes_the_laws_output_for_its_state() {
    let p = RaibertNodeParams::default();
    let (mut e, _) = engine(p.clone());
    let mut law = RaibertController::new();
    for k in 0..5 {
        let s = flight(k * MS);
        let a = tick(&mut e, s.clone());
        let o = law.step_with_knee(&measurement(&s), &knee_spring(&s), &p.command, &p.controller, 1e-3).expect("law");
        let c = command(&a);
        assert_eq!(c.header.stamp, s.header.stamp);
        assert_eq!(
            (c.hip_torque_n_m, c.knee_stiffness_n_per_m, c.knee_setpoint_m),
            (o.hip_torque_n_m, o.knee_stiffness_n_per_m, o.knee_setpoint_m)
        );
        assert_eq!(
            (c.ideal_stiffness_n_per_m, c.ideal_setpoint_m, c.leg_angle_target_rad),
            (o.knee_stiffness_n_per_m, o.knee_setpoint_m, o.leg_angle_target_rad)
        );
        assert_eq!((c.phase.as_str(), c.commanded_speed_m_per_s, c.commanded_apex_height_m), ("flight", 0.0, 1.1));
        assert!(c.hip_torque_n_m != 0.0, "the leg is 0.1 rad off its target: a torque");
        let i = impedance(&a).expect("AMASC impedance");
        assert_eq!(
            (i.stiffness_n_per_m, i.damping_n_s_per_m, i.setpoint_m),
            (o.knee_stiffness_n_per_m, o.knee_damping_n_s_per_m, o.knee_setpoint_m)
        );
        // Before any ground estimate K* = K_s* = 1e4 N/m (the schedule's target).
        assert_eq!(i.requested_stiffness_n_per_m, 1.0e4);
        assert!(
            (i.scheduled_stiffness_n_per_m - 1.0e4).abs() < 1e-6 * 1.0e4,
            "K_eff(x3* = {}) = {}",
            i.pretension_target_m,
            i.scheduled_stiffness_n_per_m
        );
        assert!((0.04..=0.12).contains(&i.pretension_target_m));
        assert_eq!(i.achieved_stiffness_n_per_m, s.knee_stiffness_n_per_m);
    }
    assert_eq!(e.summary()["answered"], 5);
}

/// Chained lockstep: the tick t_k waits for the leg stiffness stamped t_k and uses it (in flight);
/// a NaN or missing one holds the last (counted: `upstream_missing` is the summary key the hopper
/// stack test reads).
#[test]
fn the_leg_stiffness_stamped_t_k_is_used_at_t_k_and_a_bad_one_is_held() {
    let (mut e, _) = engine(upstream_params());
    assert!(e.offer(flight(0)));
    assert!(e.waiting(), "waits for leg_stiffness at t = 0");
    assert_eq!(e.waiting_on(), vec!["leg_stiffness".to_string()]);
    e.push(K_IN, leg_k(0, 12_000.0));
    assert!(!e.waiting());
    let a0 = e.complete().expect("t0");
    assert_eq!(command(&a0).knee_stiffness_n_per_m, 12_000.0);
    assert_eq!(impedance(&a0).map(|i| i.stiffness_n_per_m), Some(12_000.0));
    // The one for t_1 is lost; the one for t_2 does not answer t_1: the wait times out, the last holds.
    e.push(K_IN, leg_k(2 * MS, 15_000.0));
    assert!(e.offer(flight(MS)));
    assert!(e.waiting());
    let a1 = e.complete().expect("t1");
    assert_eq!(command(&a1).knee_stiffness_n_per_m, 12_000.0);
    assert!(!a1.safe);
    let a2 = tick(&mut e, flight(2 * MS));
    assert_eq!(command(&a2).knee_stiffness_n_per_m, 15_000.0);

    e.push(K_IN, leg_k(3 * MS, f64::NAN));
    let a3 = tick(&mut e, flight(3 * MS));
    assert_eq!(command(&a3).knee_stiffness_n_per_m, 15_000.0, "NaN: the last good one holds");
    e.push(K_IN, leg_k(4 * MS, -5.0));
    let a4 = tick(&mut e, flight(4 * MS));
    assert_eq!(command(&a4).knee_stiffness_n_per_m, 15_000.0, "K <= 0: refused, the last holds");

    let s = e.summary();
    let k = &s["inputs"]["leg_stiffness"];
    assert_eq!(
        (k["used"].as_u64(), k["non_finite"].as_u64(), k["out_of_range"].as_u64(), k["missing"].as_u64(), k["held"].as_u64()),
        (Some(2), Some(1), Some(1), Some(1), Some(3))
    );
    assert_eq!(s["upstream_missing"], 1);
    assert_eq!(s["safe_ticks"], 0);
}

/// Without an upstream value yet (policy hold_last, nothing good arrived), the controller's own K holds.
#[test]
fn without_any_leg_stiffness_yet_the_controller_keeps_its_own() {
    let (mut e, _) = engine(upstream_params());
    e.push(K_IN, leg_k(0, f64::INFINITY));
    let a = tick(&mut e, flight(0));
    // The schedule is off with an upstream source; K* is the first-hop value K_s* = 1e4 N/m.
    assert_eq!(command(&a).knee_stiffness_n_per_m, 1.0e4);
}

/// A hop command stamped ahead applies at the first tick t_k ≥ its stamp, never earlier; a refused
/// one (NaN, or an apex not above the 1 m leg) changes nothing and is counted.
#[test]
fn a_hop_command_stamped_ahead_applies_at_its_tick() {
    let (mut e, _) = engine(RaibertNodeParams::default());
    e.push(HOP_IN, hop(3 * MS, 1.0, 1.2));
    e.push(HOP_IN, hop(MS, f64::NAN, 1.2));
    e.push(HOP_IN, hop(2 * MS, 0.5, 0.9));
    let speeds: Vec<(f64, f64)> = (0..5)
        .map(|k| {
            let a = tick(&mut e, flight(k * MS));
            (command(&a).commanded_speed_m_per_s, command(&a).commanded_apex_height_m)
        })
        .collect();
    assert_eq!(speeds, vec![(0.0, 1.1), (0.0, 1.1), (0.0, 1.1), (1.0, 1.2), (1.0, 1.2)]);
    let s = e.summary();
    assert_eq!((s["inputs"]["hop_command"]["non_finite"].as_u64(), s["refused_hop_commands"].as_u64()), (Some(1), Some(1)));

    // A parameter set applies at the next tick.
    let mut p = e.params().clone();
    p.node.command = HopCommand { forward_speed_m_per_s: -0.5, ..p.node.command };
    e.params_changed(p);
    assert_eq!(command(&tick(&mut e, flight(5 * MS))).commanded_speed_m_per_s, -0.5);
}

/// A non-finite state answers the safe output: no hip torque, the knee spring held at the last good
/// step's K*, b*, x2*; before any good step, K_s* (and the measured set-point, 0 here: the state is unusable).
#[test]
fn a_bad_state_answers_zero_hip_torque_and_holds_the_knee() {
    let (mut e, _) = engine(RaibertNodeParams::default());
    let good = tick(&mut e, flight(0));
    let g = command(&good).clone();
    let mut bad = flight(MS);
    bad.body_vx_m_per_s = f64::NAN;
    let a = tick(&mut e, bad);
    assert!(a.safe);
    let c = command(&a);
    assert_eq!(c.hip_torque_n_m, 0.0);
    assert_eq!(
        (c.knee_stiffness_n_per_m, c.knee_setpoint_m, c.header.stamp.nanosec),
        (g.knee_stiffness_n_per_m, g.knee_setpoint_m, 1_000_000)
    );
    let i = impedance(&a).expect("impedance");
    assert_eq!(
        (i.stiffness_n_per_m, i.damping_n_s_per_m),
        (impedance(&good).map_or(0.0, |i| i.stiffness_n_per_m), impedance(&good).map_or(0.0, |i| i.damping_n_s_per_m))
    );
    // The safe output sees the state as it came: only v_x was bad, the knee stiffness was measured.
    assert_eq!(i.achieved_stiffness_n_per_m, flight(MS).knee_stiffness_n_per_m);
    // The law resumes at the next good state.
    let next = tick(&mut e, flight(2 * MS));
    assert!(!next.safe && command(&next).hip_torque_n_m != 0.0);
    let s = e.summary();
    assert_eq!(
        (s["safe_ticks"].as_u64(), s["inputs"]["state"]["non_finite"].as_u64(), s["answered"].as_u64()),
        (Some(1), Some(1), Some(3))
    );

    let (mut e, _) = engine(RaibertNodeParams::default());
    let mut bad = flight(0);
    bad.com_z_m = f64::INFINITY;
    let a = tick(&mut e, bad);
    let p = RaibertNodeParams::default().controller;
    let c = command(&a);
    // Before any step: the stiffness the first step would latch, the measured set-point (only com_z was bad).
    assert_eq!(
        (c.hip_torque_n_m, c.knee_stiffness_n_per_m, c.knee_setpoint_m),
        (0.0, p.schedule.target_series_stiffness_n_per_m, flight(0).knee_setpoint_m)
    );
    assert_eq!(impedance(&a).map(|i| i.damping_n_s_per_m), Some(p.knee_damping_n_s_per_m));
}
