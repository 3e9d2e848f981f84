//! The controller engine, driven without DDS: the tick grid, the lockstep match of upstream inputs,
//! the per-input policy (hold_last / zero / safe) for missing, late, non-finite and out-of-range input,
//! commands at their stamp, the safe output on a failed update, and the counters.
#![allow(clippy::expect_used, reason = "test helpers: a failed expect is the test failing")]

use serde::{Deserialize, Serialize};
use serde_json::json;
use tendon_contract::{
    controller::Recorded, ns_to_time, Backend, Binder, Controller, Engine, In, InputKind, InputSpec, Io, LogLine, Out, OutputSpec, Policy,
    RunParams, Served, Tick,
};
use tendon_msgs::msg::{ForceCommand, SeaCommand, SeaState, StiffnessCommand};

const MS: i64 = 1_000_000;

/// u = gain · (F_ref − k x), F_ref from the upstream `force_command`; `stiffness_command`s at their stamp
/// set k. Refuses a state whose deflection is beyond ±0.1 m (out of range) and fails an update when
/// asked to (`fail_at_ns`).
#[derive(Debug)]
struct Toy {
    gain: f64,
    k: f64,
    force: In<ForceCommand>,
    stiffness: In<StiffnessCommand>,
    out: Out<SeaCommand>,
    fail_at_ns: Option<i64>,
    safe_sent: u64,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize, tendon_contract::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct ToyParams {
    gain: f64,
    fail_at_ns: Option<i64>,
}

impl Controller for Toy {
    const NAME: &'static str = "toy";
    type Params = ToyParams;
    type State = SeaState;

    fn run_defaults() -> RunParams {
        RunParams::at(1000.0).input("force_command", Policy::HoldLast).input("stiffness_command", Policy::HoldLast)
    }
    fn validate(p: &ToyParams, _: &RunParams) -> Result<(), String> {
        if p.gain.is_finite() {
            Ok(())
        } else {
            Err(format!("gain must be finite, got {}", p.gain))
        }
    }
    fn new<B: Backend>(p: &ToyParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        Ok(Toy {
            gain: p.gain,
            k: 1000.0,
            force: b.input(InputSpec::upstream("force_command"))?,
            stiffness: b.input(InputSpec::command_at_stamp("stiffness_command").check(|c: &StiffnessCommand| {
                if c.stiffness_n_per_m > 0.0 {
                    Ok(())
                } else {
                    Err(format!("stiffness {} N/m must be > 0", c.stiffness_n_per_m))
                }
            }))?,
            out: b.output(OutputSpec::answer("command"))?,
            fail_at_ns: p.fail_at_ns,
            safe_sent: 0,
        })
    }
    fn check_state(&self, s: &SeaState) -> Result<(), String> {
        if s.spring_deflection_m.abs() <= 0.1 {
            Ok(())
        } else {
            Err(format!("deflection {} m beyond ±0.1 m", s.spring_deflection_m))
        }
    }
    fn update(&mut self, tick: &Tick, s: &SeaState, io: &mut Io<'_>) -> Result<(), String> {
        if self.fail_at_ns == Some(tick.t_ns) {
            return Err("asked to fail".into());
        }
        for c in io.take(&self.stiffness) {
            self.k = c.stiffness_n_per_m;
        }
        let f_ref = io.upstream(&self.force).map_or(0.0, |f| f.force_n);
        let u = self.gain * (f_ref - self.k * s.spring_deflection_m);
        io.publish(
            &self.out,
            SeaCommand { header: tick.header.clone(), motor_command_v: u, force_reference_n: f_ref, ..SeaCommand::default() },
        );
        Ok(())
    }
    fn safe_output(&mut self, tick: &Tick, _: Option<&SeaState>, io: &mut Io<'_>) {
        self.safe_sent += 1;
        io.publish(
            &self.out,
            SeaCommand { header: tick.header.clone(), motor_command_v: 0.0, force_reference_n: f64::NAN, ..SeaCommand::default() },
        );
    }
    fn summary(&self) -> serde_json::Value {
        json!({ "safe_sent": self.safe_sent })
    }
}

fn state(t_ns: i64, x: f64) -> SeaState {
    let mut s = SeaState::default();
    s.header.stamp = ns_to_time(t_ns);
    s.spring_deflection_m = x;
    s
}
fn force(t_ns: i64, f: f64) -> Box<ForceCommand> {
    let mut c = ForceCommand::default();
    c.header.stamp = ns_to_time(t_ns);
    c.force_n = f;
    Box::new(c)
}
fn stiffness(t_ns: i64, k: f64) -> Box<StiffnessCommand> {
    let mut c = StiffnessCommand::default();
    c.header.stamp = ns_to_time(t_ns);
    c.stiffness_n_per_m = k;
    Box::new(c)
}

fn engine(params: serde_json::Value) -> (Engine<Toy>, Recorded) {
    let mut b = Recorded::default();
    let p: Served<Toy> = serde_json::from_value(params).expect("params");
    let e = Engine::<Toy>::new(p, &mut b).expect("engine");
    (e, b)
}

/// One tick: offer the state, return the command (None: the state was off the grid).
fn tick(e: &mut Engine<Toy>, s: SeaState) -> Option<(SeaCommand, bool, Vec<LogLine>)> {
    if !e.offer(s) {
        return None;
    }
    let a = e.complete().expect("a pending tick");
    let (_, m) = a.outputs.into_iter().next().expect("one output");
    Some((*m.downcast::<SeaCommand>().expect("SeaCommand"), a.safe, a.logs))
}

const FORCE: usize = 0;
const STIFF: usize = 1;

#[test]
fn declarations_reach_the_backend_with_their_kinds() {
    let (_, b) = engine(json!({"gain": 2.0}));
    assert_eq!(
        b.inputs,
        vec![("force_command".to_string(), InputKind::Upstream), ("stiffness_command".to_string(), InputKind::CommandAtStamp)]
    );
    assert_eq!(b.outputs, vec![OutputSpec::answer("command")]);
}

#[test]
fn upstream_stamped_t_k_is_waited_for_and_used_at_t_k_only() {
    let (mut e, _) = engine(json!({"gain": 2.0}));
    // The t = 1 ms reference arrives before the t = 0 one: matching is by stamp, not arrival.
    e.push(FORCE, force(MS, 30.0));
    assert!(e.offer(state(0, 0.001)));
    assert!(e.waiting(), "no reference stamped 0 yet");
    assert_eq!(e.waiting_on(), vec!["force_command".to_string()]);
    e.push(FORCE, force(0, 10.0));
    assert!(!e.waiting());
    let a = e.complete().expect("tick");
    let c = a.outputs[0].1.downcast_ref::<SeaCommand>().expect("cmd").clone();
    // u = 2 (10 − 1000 · 0.001) = 18 V, stamped t_k = 0.
    assert_eq!(c.motor_command_v, 18.0);
    assert_eq!(c.header.stamp, ns_to_time(0));
    let (c, safe, _) = tick(&mut e, state(MS, 0.0)).expect("tick");
    assert_eq!((c.motor_command_v, c.force_reference_n, safe), (60.0, 30.0, false));
}

#[test]
fn states_off_the_grid_are_not_answered_and_dt_is_the_period() {
    let (mut e, _) = engine(json!({"gain": 1.0, "rate_hz": 500.0}));
    for t in [0, MS, 2 * MS, 3 * MS, 4 * MS] {
        e.push(FORCE, force(t, 0.0));
    }
    let answered: Vec<bool> = [0, MS, 2 * MS, 3 * MS, 4 * MS].iter().map(|&t| tick(&mut e, state(t, 0.0)).is_some()).collect();
    assert_eq!(answered, vec![true, false, true, false, true], "500 Hz answers every other 1 kHz state");
    let s = e.summary();
    assert_eq!((s["ticks"].as_u64(), s["off_grid_states"].as_u64()), (Some(3), Some(2)));
}

#[test]
fn missing_upstream_holds_the_last_good_message_counts_it_and_a_late_one_is_dropped() {
    let (mut e, _) = engine(json!({"gain": 1.0}));
    e.push(FORCE, force(0, 5.0));
    assert_eq!(tick(&mut e, state(0, 0.0)).map(|c| c.0.force_reference_n), Some(5.0));
    // Nothing for t = 1 ms: the driver times out and completes the tick anyway.
    assert!(e.offer(state(MS, 0.0)) && e.waiting());
    let a = e.complete().expect("tick");
    assert!(!a.safe);
    assert_eq!(a.outputs[0].1.downcast_ref::<SeaCommand>().map(|c| c.force_reference_n), Some(5.0), "held");
    assert!(a.logs.iter().any(|l| matches!(l, LogLine::Warn(w) if w.contains("missing") && w.contains("hold_last"))), "{:?}", a.logs);
    // Its message arrives after the tick was given up on: late, not used for the next tick.
    e.push(FORCE, force(MS, 99.0));
    e.push(FORCE, force(2 * MS, 7.0));
    assert_eq!(tick(&mut e, state(2 * MS, 0.0)).map(|c| c.0.force_reference_n), Some(7.0));
    let i = &e.summary()["inputs"]["force_command"];
    assert_eq!(
        (i["received"].as_u64(), i["used"].as_u64(), i["missing"].as_u64(), i["held"].as_u64(), i["late"].as_u64()),
        (Some(3), Some(2), Some(1), Some(1), Some(1))
    );
}

#[test]
fn policies_for_a_non_finite_upstream_hold_zero_or_safe() {
    for (policy, want_ref, want_safe) in [("hold_last", Some(4.0), false), ("zero", Some(0.0), false), ("safe", None, true)] {
        let (mut e, _) = engine(json!({"gain": 1.0, "inputs": {"force_command": {"policy": policy}}}));
        e.push(FORCE, force(0, 4.0));
        tick(&mut e, state(0, 0.0)).expect("tick 0");
        e.push(FORCE, force(MS, f64::NAN));
        assert!(e.offer(state(MS, 0.0)));
        assert!(!e.waiting(), "a faulty message for t_k still ends the wait ({policy})");
        let a = e.complete().expect("tick 1");
        let c = a.outputs[0].1.downcast_ref::<SeaCommand>().expect("cmd");
        assert_eq!(a.safe, want_safe, "{policy}");
        match want_ref {
            Some(f) => assert_eq!(c.force_reference_n, f, "{policy}"),
            None => assert!(c.force_reference_n.is_nan() && c.motor_command_v == 0.0, "{policy}: the safe output"),
        }
        assert!(a.logs.iter().any(|l| matches!(l, LogLine::Warn(w) if w.contains("non-finite force_n"))), "{policy}: {:?}", a.logs);
        let i = &e.summary()["inputs"]["force_command"];
        assert_eq!(i["non_finite"].as_u64(), Some(1), "{policy}");
        let consequence = match policy {
            "hold_last" => "held",
            "zero" => "zeroed",
            _ => "safe",
        };
        assert_eq!(i[consequence].as_u64(), Some(1), "{policy}");
    }
}

#[test]
fn commands_apply_at_their_stamp_and_an_out_of_range_one_is_refused_with_its_reason() {
    let (mut e, _) = engine(json!({"gain": 1.0}));
    for t in 0..4 {
        e.push(FORCE, force(t * MS, 0.0));
    }
    // Sent ahead: applies at t = 2 ms exactly, however early it came.
    e.push(STIFF, stiffness(2 * MS, 2000.0));
    e.push(STIFF, stiffness(MS, -5.0));
    let logs = e.drain_logs();
    assert!(logs.iter().any(|l| matches!(l, LogLine::Warn(w) if w.contains("out of range") && w.contains("must be > 0"))), "{logs:?}");
    let u: Vec<f64> = (0..4).map(|t| tick(&mut e, state(t * MS, 0.001)).expect("tick").0.motor_command_v).collect();
    assert_eq!(u, vec![-1.0, -1.0, -2.0, -2.0]);
    assert_eq!(e.summary()["inputs"]["stiffness_command"]["out_of_range"].as_u64(), Some(1));
}

#[test]
fn a_bad_state_and_a_failed_update_answer_with_the_safe_output() {
    let (mut e, _) = engine(json!({"gain": 1.0, "fail_at_ns": 2 * MS}));
    for t in 0..4 {
        e.push(FORCE, force(t * MS, 1.0));
    }
    let (c0, s0, _) = tick(&mut e, state(0, f64::INFINITY)).expect("tick");
    assert!(s0 && c0.motor_command_v == 0.0, "non-finite state: safe");
    let (_, s1, l1) = tick(&mut e, state(MS, 0.5)).expect("tick");
    assert!(s1 && l1.iter().any(|l| matches!(l, LogLine::Warn(w) if w.contains("beyond ±0.1 m"))), "out-of-range state: safe");
    let (_, s2, l2) = tick(&mut e, state(2 * MS, 0.0)).expect("tick");
    assert!(s2 && l2.iter().any(|l| matches!(l, LogLine::Warn(w) if w.contains("asked to fail"))), "failed update: safe");
    let (c3, s3, _) = tick(&mut e, state(3 * MS, 0.0)).expect("tick");
    assert!(!s3 && c3.motor_command_v == 1.0);
    let s = e.summary();
    assert_eq!((s["safe_ticks"].as_u64(), s["update_errors"].as_u64(), s["safe_sent"].as_u64()), (Some(3), Some(1), Some(3)));
    assert_eq!((s["inputs"]["state"]["non_finite"].as_u64(), s["inputs"]["state"]["out_of_range"].as_u64()), (Some(1), Some(1)));
}

#[test]
fn a_state_under_hold_last_reuses_the_last_good_state() {
    let (mut e, _) = engine(json!({"gain": 1.0, "inputs": {"state": {"policy": "hold_last"}}}));
    e.push(FORCE, force(0, 0.0));
    e.push(FORCE, force(MS, 0.0));
    assert_eq!(tick(&mut e, state(0, 0.002)).map(|c| c.0.motor_command_v), Some(-2.0));
    let (c, safe, _) = tick(&mut e, state(MS, f64::NAN)).expect("tick");
    assert_eq!((c.motor_command_v, safe), (-2.0, false), "x = 2 mm held");
}

#[test]
fn an_upstream_at_a_lower_rate_is_waited_for_on_its_own_ticks_and_held_between() {
    let (mut e, _) = engine(json!({"gain": 1.0, "inputs": {"force_command": {"policy": "hold_last", "rate_hz": 500.0}}}));
    e.push(FORCE, force(0, 3.0));
    e.push(FORCE, force(2 * MS, 6.0));
    let mut refs = Vec::new();
    for t in 0..4 {
        assert!(e.offer(state(t * MS, 0.0)));
        assert!(!e.waiting(), "t = {t} ms: the 500 Hz upstream has its message or does not tick");
        let a = e.complete().expect("tick");
        refs.push(a.outputs[0].1.downcast_ref::<SeaCommand>().map(|c| c.force_reference_n));
    }
    assert_eq!(refs, vec![Some(3.0), Some(3.0), Some(6.0), Some(6.0)]);
    assert_eq!(e.summary()["inputs"]["force_command"]["missing"].as_u64(), Some(0));
}

#[test]
fn served_parameters_are_one_flat_set_and_bad_ones_are_refused() {
    let p: Served<Toy> =
        serde_json::from_value(json!({"gain": 3.0, "rate_hz": 250.0, "inputs": {"force_command": {"policy": "zero"}}})).expect("params");
    assert_eq!((p.node.gain, p.run.rate_hz), (3.0, 250.0));
    assert_eq!(p.run.inputs["force_command"].policy, Policy::Zero);
    assert_eq!(p.run.inputs["stiffness_command"].policy, Policy::HoldLast, "unset inputs keep the node's defaults");
    let v = serde_json::to_value(&p).expect("serialize");
    assert_eq!((v["gain"].as_f64(), v["rate_hz"].as_f64(), v["lockstep"].as_bool()), (Some(3.0), Some(250.0), Some(true)));
    assert!(serde_json::from_value::<Served<Toy>>(json!({"gian": 1.0})).is_err(), "unknown node key");
    assert!(serde_json::from_value::<Served<Toy>>(json!({"inputs": {"force_command": {"policy": "maybe"}}})).is_err(), "unknown policy");
    let bad: Served<Toy> = serde_json::from_value(json!({"rate_hz": 0.0})).expect("parses");
    assert!(bad.validate().unwrap_err().contains("rate_hz"));
    let mut b = Recorded::default();
    let nan_gain: Served<Toy> = Served { run: Toy::run_defaults(), node: ToyParams { gain: f64::NAN, fail_at_ns: None } };
    assert!(Engine::<Toy>::new(nan_gain, &mut b).unwrap_err().contains("gain must be finite"));
}
