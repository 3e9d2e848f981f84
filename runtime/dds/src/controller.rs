//! The DDS driver of a [`Controller`]: the only loop any controller node runs.
//!
//! It subscribes and publishes what the controller declared (QoS by mode and kind), waits at the start
//! for the plant, the answers' readers and the upstream writers, then feeds the pure
//! [`Engine`]: inputs as they arrive, each state, and in lockstep the wait (≤ `upstream_timeout_s`)
//! for upstream inputs stamped t_k. It publishes the answers, writes the engine's log lines, publishes
//! `/diagnostics` once a second (wall), and in real time applies the loop thread's scheduling
//! (`realtime.thread_priority`, `lock_memory`, `cpu_affinity`), feeds the real-time figures
//! ([`ControllerRt`]: tick jitter, command age, late and missing states, compute, deadline misses) on
//! this process's monotonic clock, and runs the watchdog. At the end it prints the summary.

use std::time::{Duration, Instant};

use tendon_contract::{
    realtime::ControllerRt, Backend, Controller, Engine, InputKind, InputSpec, LogLine, Msg, OutputKind, OutputSpec, Served,
};
use tendon_msgs::{
    diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue},
    std_msgs::msg::Header,
};

use crate::{
    ns_to_time,
    ports::{Input, Output},
    qos, NodeParams, Runtime,
};

impl<C: Controller> NodeParams for Served<C> {
    fn validate(&self) -> Result<(), String> {
        Served::validate(self)
    }
}

/// A controller binary's whole `main`: `fn main() { tendon_runtime::controller::main::<MyNode>("my_node") }`.
pub fn main<C: Controller>(exe: &str) {
    crate::run_main(exe, run::<C>);
}

/// Creates the declared subscriptions and publishers on a node.
struct Dds<'a, P: NodeParams> {
    rt: &'a mut Runtime<P>,
    inputs: Vec<(Box<dyn Input>, InputKind)>,
    outputs: Vec<(Box<dyn Output>, OutputSpec)>,
}

impl<P: NodeParams> Backend for Dds<'_, P> {
    fn subscribe<T: Msg>(&mut self, idx: usize, spec: &InputSpec<T>, lockstep: bool) -> Result<(), String> {
        debug_assert_eq!(idx, self.inputs.len());
        let q = match spec.kind {
            InputKind::Upstream if lockstep => qos::lockstep(),
            _ => qos::command(),
        };
        let sub = self.rt.subscription::<T>(&spec.topic, q).map_err(|e| e.to_string())?;
        self.inputs.push((Box::new(sub), spec.kind));
        Ok(())
    }
    fn advertise<T: Msg>(&mut self, idx: usize, spec: &OutputSpec, lockstep: bool) -> Result<(), String> {
        debug_assert_eq!(idx, self.outputs.len());
        let q = match spec.kind {
            OutputKind::Answer | OutputKind::Status if lockstep => qos::lockstep(),
            _ => qos::command(),
        };
        let p = self.rt.publisher::<T>(&spec.topic, q).map_err(|e| e.to_string())?;
        self.outputs.push((Box::new(p), spec.clone()));
        Ok(())
    }
}

/// ns since `t0` on the monotonic clock.
fn mono_ns(t0: Instant) -> i64 {
    i64::try_from(t0.elapsed().as_nanos()).unwrap_or(i64::MAX)
}

fn wall_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)
}

/// Runs controller `C` as a node until shutdown (SIGINT/SIGTERM, or the plant's end in lockstep).
pub fn run<C: Controller>() -> anyhow::Result<()> {
    let mut rt = Runtime::<Served<C>>::from_env(C::NAME)?;
    let params = rt.params().get();
    let lockstep = params.run.lockstep;
    let startup = Duration::from_secs_f64(params.run.startup_timeout_s);
    let state_q = if lockstep { qos::lockstep() } else { qos::sensor_data() };
    let state_sub = rt.subscription::<C::State>(C::STATE_TOPIC, state_q)?;
    let mut dds = Dds { rt: &mut rt, inputs: Vec::new(), outputs: Vec::new() };
    let mut engine = Engine::<C>::new(params, &mut dds).map_err(anyhow::Error::msg)?;
    let (inputs, outputs) = (dds.inputs, dds.outputs);
    let diag_pub = rt.publisher::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    let said = engine.describe();
    rt.info(&format!(
        "{} at {} Hz ({}), {} -> {}{}",
        C::NAME,
        engine.params().run.rate_hz,
        if lockstep { "lockstep" } else { "real time" },
        state_sub.topic(),
        outputs.iter().map(|(o, _)| o.topic().to_string()).collect::<Vec<_>>().join(", "),
        if said.is_empty() { String::new() } else { format!("; {said}") }
    ));

    // Start once the plant's state writer, the answers' readers and the upstream writers are matched
    // from this side (a reader that has not matched yet would miss what comes first).
    let started = rt.wait_until(startup, |rt| {
        let n = rt.node_ref();
        state_sub.publisher_count(rt) >= 1
            && outputs.iter().all(|(o, s)| !s.wait_for_reader || o.readers(n) >= 1)
            && inputs.iter().all(|(i, k)| *k != InputKind::Upstream || i.publishers(n) >= 1)
    });
    match started {
        crate::Wait::Ready => rt.announce_ready()?,
        crate::Wait::Shutdown => return Ok(()),
        crate::Wait::Timeout => {
            let n = rt.node_ref();
            let mut missing = Vec::new();
            if state_sub.publisher_count(&rt) == 0 {
                missing.push(format!("no publisher on {}", state_sub.topic()));
            }
            for (o, s) in &outputs {
                if s.wait_for_reader && o.readers(n) == 0 {
                    missing.push(format!("no reader on {}", o.topic()));
                }
            }
            for (i, k) in &inputs {
                if *k == InputKind::Upstream && i.publishers(n) == 0 {
                    missing.push(format!("no upstream publisher on {}", i.topic()));
                }
            }
            return Err(crate::RuntimeError::StartupTimeout { missing: missing.join(", "), waited_s: startup.as_secs_f64() }.into());
        }
    }

    // Real time: the loop thread's scheduling, once, before the loop; a refusal is a warning.
    let sched_req = engine.params().run.realtime.sched();
    let sched = (!lockstep && !sched_req.is_off()).then(|| crate::sched::apply(&sched_req));
    if let Some(o) = &sched {
        for w in o.warnings() {
            rt.warn(&w);
        }
        rt.info(&format!("scheduling: {}", o.summary()["obtained"]));
    }

    let node = rt.fully_qualified_name();
    let mut seen_version = rt.params().version();
    let mut figures = ControllerRt::default();
    let mut watchdog_fires = 0u64;
    let mono0 = Instant::now();
    let mut publish_failures = 0u64;
    let mut last_diag = Instant::now();
    let mut last_state_wall = Instant::now();
    // The state stopped (plant dead, stalled or cut off): said once per episode, with why and since when.
    let mut quiet = Quiet::default();
    let upstream_timeout = |e: &Engine<C>| Duration::from_secs_f64(e.params().run.upstream_timeout_s);

    let pump = |engine: &mut Engine<C>| {
        for (i, (inp, _)) in inputs.iter().enumerate() {
            inp.drain(i, &mut |idx, m| engine.push(idx, m));
        }
    };
    let write_logs = |rt: &Runtime<Served<C>>, logs: Vec<LogLine>| {
        for l in logs {
            match l {
                LogLine::Info(s) => rt.info(&s),
                LogLine::Warn(s) => rt.warn(&s),
            }
        }
    };

    'run: while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        if rt.params().version() != seen_version {
            seen_version = rt.params().version();
            let logs = engine.params_changed(rt.params().get());
            write_logs(&rt, logs);
        }
        pump(&mut engine);
        write_logs(&rt, engine.drain_logs());
        while let Some(s) = state_sub.take() {
            last_state_wall = Instant::now();
            if let Some(line) = quiet.state_arrived(state_sub.topic()) {
                rt.info(&line);
            }
            let stamp_ns = tendon_msgs::Stamped::stamp_ns(&s);
            if !engine.offer(s) {
                continue;
            }
            if !lockstep {
                figures.state(stamp_ns, mono_ns(mono0), engine.params().run.period_ns().unwrap_or(0));
            }
            if engine.waiting() {
                let timeout = upstream_timeout(&engine);
                let w = rt.wait_until(timeout, |_| {
                    pump(&mut engine);
                    !engine.waiting()
                });
                if w == crate::Wait::Shutdown {
                    break 'run;
                }
            }
            let Some(ans) = engine.complete() else { continue };
            write_logs(&rt, ans.logs);
            for (idx, m) in ans.outputs {
                if let Some((o, _)) = outputs.get(idx) {
                    // A reader that cannot keep up makes a reliable publish fail: count, warn, go on (the
                    // plant's timeout path covers the missing answer).
                    if let Err(e) = o.publish_any(m) {
                        publish_failures += 1;
                        if publish_failures.is_power_of_two() {
                            rt.warn(&format!(
                                "answer for t = {:.6} s not published on {}: {e} ({publish_failures} so far)",
                                ans.t_ns as f64 / 1e9,
                                o.topic()
                            ));
                        }
                    }
                }
            }
            if !lockstep {
                let deadline_ns = (engine.params().run.realtime.deadline_s * 1e9).round() as i64;
                figures.answered(mono_ns(mono0), deadline_ns);
            }
        }
        if !lockstep {
            let wd = engine.params().run.realtime.watchdog_s;
            let silent = last_state_wall.elapsed().as_secs_f64();
            if wd > 0.0 && silent > wd {
                watchdog_fires += 1;
                quiet.fires += 1;
                let ans = engine.watchdog(wall_ns(), silent);
                // Fires 1, 2, 4, … of an episode (the episode's own line says how long it lasts).
                if quiet.fires.is_power_of_two() {
                    write_logs(&rt, ans.logs);
                }
                for (idx, m) in ans.outputs {
                    if let Some((o, _)) = outputs.get(idx) {
                        let _ = o.publish_any(m);
                    }
                }
                last_state_wall = Instant::now();
            }
        }
        let p = &engine.params().run;
        let what = if !lockstep && p.realtime.watchdog_s > 0.0 {
            format!("publishing the safe output every realtime.watchdog_s = {} s", p.realtime.watchdog_s)
        } else {
            "no commands until it returns (this controller answers states only)".to_string()
        };
        if let Some(line) = quiet.check(state_sub.topic(), quiet_after_s(lockstep, p), &what) {
            rt.warn(&line);
        }
        if last_diag.elapsed() >= Duration::from_secs(1) {
            last_diag = Instant::now();
            let t = engine.pending_t_ns().unwrap_or_else(|| if lockstep { 0 } else { wall_ns() });
            if diag_pub.publish(diagnostics(&node, t, &engine, &figures, watchdog_fires, publish_failures)).is_err() {
                publish_failures += 1;
            }
        }
    }
    let _ = diag_pub.publish(diagnostics(&node, 0, &engine, &figures, watchdog_fires, publish_failures));
    let mut summary = engine.summary();
    if let Some(m) = summary.as_object_mut() {
        m.insert("publish_failures".into(), publish_failures.into());
        // Refused before the engine saw them (Sub::take logs each kind's reason at 1, 2, 4, ...).
        let undecodable = state_sub.undecodable() + inputs.iter().map(|(i, _)| i.undecodable()).sum::<u64>();
        m.insert("undecodable_samples".into(), undecodable.into());
        m.insert("state_silences".into(), quiet.episodes.into());
        if !lockstep {
            let mut r = figures.summary();
            if let Some(o) = r.as_object_mut() {
                o.insert("watchdog_fires".into(), watchdog_fires.into());
            }
            m.insert("realtime".into(), r);
            // As the plant's: what the loop thread asked of the OS and what it got.
            if let Some(sc) = &sched {
                m.insert("scheduling".into(), sc.summary());
            }
        }
    }
    rt.summary(&summary);
    Ok(())
}

/// How long without a state counts as the state having stopped, s: the watchdog's time when it is on
/// (real time), else twice the upstream timeout (a lockstep plant may wait one timeout for a late
/// peer before its next state, so one is normal).
fn quiet_after_s(lockstep: bool, p: &tendon_contract::controller::RunParams) -> f64 {
    if !lockstep && p.realtime.watchdog_s > 0.0 {
        p.realtime.watchdog_s
    } else {
        2.0 * p.upstream_timeout_s
    }
}

/// Episodes of no state: the first state arms it; each silence longer than the limit is logged
/// once when it starts and once when the state returns.
#[derive(Debug, Default)]
struct Quiet {
    /// The newest state's arrival (the watchdog's own timer restarts at each fire; this does not).
    last: Option<Instant>,
    /// Logged as stopped (this episode).
    since: Option<Instant>,
    episodes: u64,
    /// Watchdog fires in this episode.
    fires: u64,
}

impl Quiet {
    fn state_arrived(&mut self, topic: &str) -> Option<String> {
        self.last = Some(Instant::now());
        self.fires = 0;
        let since = self.since.take()?;
        Some(format!("state on {topic} is back after {:.3} s without", since.elapsed().as_secs_f64()))
    }
    fn check(&mut self, topic: &str, after_s: f64, what: &str) -> Option<String> {
        let last = self.last?;
        let silent_s = last.elapsed().as_secs_f64();
        if self.since.is_some() || silent_s <= after_s {
            return None;
        }
        self.since = Some(last);
        self.episodes += 1;
        Some(format!(
            "stopped commanding: no state on {topic} for {silent_s:.3} s (the plant died, stalled or is cut off); {what} \
             (silence {})",
            self.episodes
        ))
    }
}

fn diagnostics<C: Controller>(
    node: &str,
    t_ns: i64,
    e: &Engine<C>,
    figures: &ControllerRt,
    watchdog_fires: u64,
    publish_failures: u64,
) -> DiagnosticArray {
    let kv = |k: String, v: String| KeyValue { key: k, value: v };
    let faults = e.faults() + publish_failures + figures.deadline_misses + watchdog_fires;
    let mut values: Vec<KeyValue> = e.diagnostics().into_iter().map(|(k, v)| kv(k, v)).collect();
    values.push(kv("publish_failures".into(), publish_failures.to_string()));
    // Real time only: lockstep bags record `/diagnostics` and stay as they were.
    if !e.lockstep() {
        values.extend(figures.key_values().into_iter().map(|(k, v)| kv(k, v)));
        values.push(kv("watchdog_fires".into(), watchdog_fires.to_string()));
    }
    DiagnosticArray {
        header: Header { stamp: ns_to_time(t_ns), frame_id: String::new() },
        status: vec![DiagnosticStatus {
            level: u8::from(faults > 0),
            name: format!("{node}: controller"),
            message: if faults == 0 { "ok".into() } else { "inputs missing, late or bad, or answers not published (see values)".into() },
            hardware_id: node.to_string(),
            values,
        }],
    }
}
