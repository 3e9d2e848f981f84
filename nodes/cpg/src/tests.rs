//! The adapter through the contract's engine, no DDS: what it declares, that each tick publishes the
//! CPG's output at t_k and then steps it by 1/rate_hz, the scheduled switch and gait commands, and
//! that a bad state does not stop the open-loop oscillator.

use std::f64::consts::PI;

use cpg::{Cpg, CpgParams, Gait, GaitCommand as CpgGaitCommand};
use tendon_contract::{controller::Recorded, Answer, Controller, Engine, InputKind, OutputKind, Served};
use tendon_msgs::{
    msg::{CpgState, GaitCommand, QuadrupedState},
    ns_to_time,
    sensor_msgs::msg::JointState,
    std_msgs::msg::Header,
};

use crate::gait::{CpgNode, CpgNodeParams, SwitchParams, JOINT_NAMES};

const MS: i64 = 1_000_000;
/// 100 Hz.
const TICK: i64 = 10 * MS;
const GAIT_IN: usize = 0;

fn header(t_ns: i64) -> Header {
    Header { stamp: ns_to_time(t_ns), frame_id: String::new() }
}

fn state(t_ns: i64) -> QuadrupedState {
    QuadrupedState { header: header(t_ns), leg_variant: "S1".into(), body_z_m: 0.2, ..Default::default() }
}

fn engine(node: CpgNodeParams) -> (Engine<CpgNode>, Recorded) {
    let mut rec = Recorded::default();
    let e = Engine::<CpgNode>::new(Served { run: CpgNode::run_defaults(), node }, &mut rec).expect("engine");
    (e, rec)
}

fn tick(e: &mut Engine<CpgNode>, s: QuadrupedState) -> Answer {
    assert!(e.offer(s), "on the grid");
    e.complete().expect("answer")
}

fn joints(a: &Answer) -> &JointState {
    a.outputs.iter().find_map(|(i, m)| if *i == 0 { m.downcast_ref() } else { None }).expect("JointState")
}

fn status(a: &Answer) -> &CpgState {
    a.outputs.iter().find_map(|(i, m)| if *i == 1 { m.downcast_ref() } else { None }).expect("CpgState")
}

fn gait_command(gait: &str, duty: f64) -> Box<GaitCommand> {
    Box::new(GaitCommand {
        header: header(0),
        gait: gait.into(),
        use_table_i: true,
        leg_variant: "S1".into(),
        frequency_hz: -1.0,
        duty_factor: duty,
        knee_retraction_timing_fraction: -1.0,
        ..Default::default()
    })
}

/// Wrapped phase difference a − b in (−π, π].
fn dphi(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    if d > PI {
        d - 2.0 * PI
    } else {
        d
    }
}

#[test]
fn declares_the_gait_command_the_joint_answer_and_the_phase_status() {
    let (e, rec) = engine(CpgNodeParams::default());
    assert_eq!(rec.inputs, vec![("gait_command".to_string(), InputKind::Command)]);
    let outs: Vec<_> = rec.outputs.iter().map(|o| (o.topic.as_str(), o.kind, o.wait_for_reader)).collect();
    assert_eq!(outs, vec![("joint_command", OutputKind::Answer, true), ("cpg_state", OutputKind::Status, false)]);
    let r = &e.params().run;
    assert_eq!((r.rate_hz, r.inputs["state"].policy.name(), r.inputs["gait_command"].policy.name()), (100.0, "hold_last", "hold_last"));
}

#[test]
fn a_rate_whose_step_exceeds_the_cpgs_longest_is_refused() {
    let mut run = CpgNode::run_defaults();
    run.rate_hz = 10.0; // 0.1 s > cpg::MAX_DT_S = 0.05 s
    let e = Engine::<CpgNode>::new(Served { run, node: CpgNodeParams::default() }, &mut Recorded::default());
    assert!(e.is_err_and(|e| e.contains("below 20 Hz")));
}

/// The answer to t_k is the CPG's output at t_k (then it steps by 10 ms), as the law run alone gives
/// it; states between the 100 Hz ticks (a 1 kHz plant) are not answered. At the Table I trot's
/// equilibrium every phase advances by 2π f dt = 2π · 4 Hz · 10 ms per tick, diagonal legs together.
#[test]
fn each_tick_publishes_the_cpgs_output_at_t_k() {
    let p = CpgNodeParams::default();
    let (mut e, _) = engine(p.clone());
    let (gait, target) = p.targets().expect("targets");
    assert_eq!(gait, Gait::Trot);
    let mut law = Cpg::new(&target, &CpgGaitCommand { gait }).expect("cpg");
    let mut last: Option<[f64; 4]> = None;
    for k in 0..20 {
        for off in 1..10 {
            if k > 0 {
                assert!(!e.offer(state(k * TICK - off * MS)), "off the 100 Hz grid");
            }
        }
        let a = tick(&mut e, state(k * TICK));
        let out = law.output();
        let (j, st) = (joints(&a), status(&a));
        assert_eq!(j.header.stamp, ns_to_time(k * TICK));
        assert_eq!(j.name, JOINT_NAMES.to_vec());
        assert_eq!(j.position, out.joint_commands_rad().to_vec());
        assert_eq!((st.phases_rad, st.joint_commands_rad, st.gait.as_str()), (out.phases_rad, out.joint_commands_rad(), "trot"));
        if let Some(l) = last {
            for (i, (&now, &before)) in st.phases_rad.iter().zip(l.iter()).enumerate() {
                assert!((dphi(now, before) - 2.0 * PI * 4.0 * 0.01).abs() < 1e-9, "leg {i}: {before} -> {now}");
            }
        }
        // Trot: FL with RR, FR with RL, the two pairs half a cycle apart.
        assert!(dphi(st.phases_rad[0], st.phases_rad[3]).abs() < 1e-9 && dphi(st.phases_rad[1], st.phases_rad[2]).abs() < 1e-9);
        assert!((dphi(st.phases_rad[0], st.phases_rad[1]).abs() - PI).abs() < 1e-9);
        last = Some(st.phases_rad);
        law.try_step(&target, &CpgGaitCommand { gait }, 0.01).expect("step");
    }
    assert_eq!(e.summary()["commands_sent"], 20);
}

/// `switch.at_s = 0.05`: the targets change at the tick t = 50 ms (counted from the first state, here
/// 1 s), not one tick earlier; the gait in `cpg_state` is the target gait.
#[test]
fn the_scheduled_switch_happens_at_its_tick() {
    let p = CpgNodeParams { switch: SwitchParams { at_s: 0.05, gait: "pronk".into(), frequency_hz: 2.0 }, ..Default::default() };
    let (mut e, _) = engine(p);
    let t0 = 1_000 * MS;
    let gaits: Vec<String> = (0..7).map(|k| status(&tick(&mut e, state(t0 + k * TICK))).gait.clone()).collect();
    assert_eq!(gaits, ["trot", "trot", "trot", "trot", "trot", "pronk", "pronk"]);
    let s = e.summary();
    assert_eq!((s["gait"].as_str(), s["gait_switches"].as_u64()), (Some("pronk"), Some(1)));
    // Eq. (6): f moves from 4 toward 2 Hz at α_p = 10 /s from the switch tick on.
    let f = status(&tick(&mut e, state(t0 + 7 * TICK))).frequency_hz;
    let alpha_p = CpgParams::PAPER_SMOOTHING_RATE_PER_S;
    // Eq. (6) is linear: after 20 ms, f = 2 + (4 − 2) e^{−α_p · 0.02 s}.
    assert!((f - (2.0 + 2.0 * (-alpha_p * 0.02f64).exp())).abs() < 1e-12, "f = {f} Hz after two 10 ms steps toward 2 Hz");
}

/// A gait command applies at the next tick; a NaN one takes the input policy (ignored, counted) and
/// an invalid one (duty factor 1.5) is refused by the node, both keeping the gait.
#[test]
fn gait_commands_apply_at_the_next_tick_and_bad_ones_change_nothing() {
    let (mut e, _) = engine(CpgNodeParams::default());
    tick(&mut e, state(0));
    e.push(GAIT_IN, gait_command("pronk", f64::NAN));
    e.push(GAIT_IN, gait_command("pronk", 1.5));
    assert_eq!(status(&tick(&mut e, state(TICK))).gait, "trot");
    e.push(GAIT_IN, gait_command("pronk", -1.0));
    let a = tick(&mut e, state(2 * TICK));
    assert_eq!(status(&a).gait, "pronk");
    let s = e.summary();
    assert_eq!(
        (s["inputs"]["gait_command"]["non_finite"].as_u64(), s["refused_gait_commands"].as_u64(), s["gait_switches"].as_u64()),
        (Some(1), Some(1), Some(1))
    );
}

/// The state only ticks the open-loop CPG: a NaN state is counted and held, and the answers are
/// exactly those of a clean run.
#[test]
fn a_bad_state_does_not_stop_the_oscillator() {
    let (mut clean, _) = engine(CpgNodeParams::default());
    let (mut e, _) = engine(CpgNodeParams::default());
    for k in 0..5 {
        let mut s = state(k * TICK);
        if k == 2 {
            s.body_z_m = f64::NAN;
        }
        let a = tick(&mut e, s);
        let c = tick(&mut clean, state(k * TICK));
        assert!(!a.safe);
        assert_eq!(joints(&a).position, joints(&c).position);
    }
    let s = e.summary();
    assert_eq!(
        (s["inputs"]["state"]["non_finite"].as_u64(), s["inputs"]["state"]["held"].as_u64(), s["safe_ticks"].as_u64()),
        (Some(1), Some(1), Some(0))
    );
}

/// The safe output (watchdog) holds the present joint angles and does not advance the CPG.
#[test]
fn the_safe_output_holds_the_joints_without_stepping() {
    let (mut e, _) = engine(CpgNodeParams::default());
    tick(&mut e, state(0));
    let before = joints(&tick(&mut e, state(TICK))).position.clone();
    let w = e.watchdog(5 * TICK, 0.5);
    assert!(w.safe);
    let held = w.outputs.iter().find_map(|(i, m)| if *i == 0 { m.downcast_ref::<JointState>() } else { None }).expect("joints");
    // The CPG stepped once after t_1's answer: the watchdog repeats that next output, then t_2 does too.
    let next = joints(&tick(&mut e, state(2 * TICK))).position.clone();
    assert_eq!(held.position, next);
    assert_ne!(held.position, before);
}

/// `coupling: fast_switch` is the shipped preset: α_φ = 2.55 on the start and the switch targets,
/// with Table I's rows otherwise unchanged; "" leaves `cpg.phase_coupling_gain_per_s` as given; an
/// unknown name is refused with the choices.
#[test]
fn coupling_preset_sets_alpha_phi_on_every_target() {
    let fast = CpgNodeParams {
        coupling: "fast_switch".into(),
        switch: SwitchParams { at_s: 1.0, gait: "pronk".into(), frequency_hz: 2.0 },
        ..CpgNodeParams::default()
    };
    let (_, t) = fast.targets().expect("targets");
    assert_eq!(t.phase_coupling_gain_per_s, CpgParams::FAST_SWITCH_PHASE_COUPLING_GAIN_PER_S);
    assert_eq!(t.phase_coupling_gain_per_s, 2.55);
    let (_, g, s) = fast.switch_targets().expect("switch").expect("a switch");
    assert_eq!(g, Gait::Pronk);
    assert_eq!(s.phase_coupling_gain_per_s, 2.55);
    let plain = CpgNodeParams::default();
    let (_, t0) = plain.targets().expect("targets");
    assert_eq!(t0.phase_coupling_gain_per_s, 1.0);
    // The preset only changes α_φ: the rest of Table I's trot row is the same.
    assert_eq!(CpgParams { phase_coupling_gain_per_s: 1.0, ..t }, t0);
    let bad = CpgNodeParams { coupling: "quick".into(), ..CpgNodeParams::default() };
    let e = bad.targets().expect_err("unknown preset");
    assert!(e.contains("quick") && e.contains("fast_switch"), "{e}");
}
