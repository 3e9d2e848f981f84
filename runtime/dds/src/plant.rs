//! The DDS driver of a [`Plant`]: the only loop any plant node runs.
//!
//! It creates the topics the plant declared (QoS by mode: lockstep needs every sample, reliable and
//! transient-local; real time wants the newest, sensor data / command), publishes `/clock` and
//! `/diagnostics`, and in lockstep waits at the start until every command input's writer is matched
//! and `lockstep.startup_min_ready` nodes said ready. Then per tick: the outputs for t_k, `/clock`,
//! the wait (≤ `lockstep.timeout_s`) for the commands stamped t_k, the pure [`PlantEngine`]'s apply
//! and integration. At the end it prints the summary.

use std::{
    fmt,
    time::{Duration, Instant},
};

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use tendon_contract::{
    plant::{validate, Backend, End, Mode, Plant, PlantEngine},
    schemars::{self, JsonSchema},
    LogLine, Msg,
};
use tendon_msgs::{diagnostic_msgs::msg::DiagnosticArray, rosgraph_msgs::msg::Clock as ClockMsg};

use crate::{
    ns_to_time,
    ports::{Input, Output},
    qos, Clock as _, NodeParams, Runtime, Wait, WallClock,
};

/// A plant binary's whole `main`: `fn main() { tendon_runtime::plant::main::<MyPlant>("my_plant") }`.
pub fn main<P: Plant>(exe: &str) {
    crate::run_main(exe, run::<P>);
}

/// A plant's parameters as served: its own struct, unchanged (the loop's fields are part of it).
pub struct Served<P: Plant>(pub P::Params);

impl<P: Plant> Clone for Served<P> {
    fn clone(&self) -> Self {
        Served(self.0.clone())
    }
}
impl<P: Plant> fmt::Debug for Served<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}
impl<P: Plant> Default for Served<P> {
    fn default() -> Self {
        Served(P::Params::default())
    }
}
impl<P: Plant> Serialize for Served<P> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}
impl<'de, P: Plant> Deserialize<'de> for Served<P> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        P::Params::deserialize(d).map(Served)
    }
}
/// The plant's own declaration, unchanged.
impl<P: Plant> JsonSchema for Served<P> {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        P::Params::schema_name()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        P::Params::json_schema(generator)
    }
}
impl<P: Plant> NodeParams for Served<P> {
    fn validate(&self) -> Result<(), String> {
        validate(&self.0)
    }
}

/// Creates the declared subscriptions and publishers on the node.
struct Dds<'a, Q: NodeParams> {
    rt: &'a mut Runtime<Q>,
    inputs: Vec<Box<dyn Input>>,
    outputs: Vec<Box<dyn Output>>,
}

impl<Q: NodeParams> Backend for Dds<'_, Q> {
    fn subscribe<T: Msg>(&mut self, idx: usize, topic: &str, mode: Mode) -> Result<(), String> {
        debug_assert_eq!(idx, self.inputs.len());
        let q = match mode {
            Mode::Lockstep => qos::lockstep(),
            Mode::Realtime => qos::command(),
        };
        let sub = self.rt.subscription::<T>(topic, q).map_err(|e| e.to_string())?;
        self.inputs.push(Box::new(sub));
        Ok(())
    }
    fn advertise<T: Msg>(&mut self, idx: usize, topic: &str, mode: Mode) -> Result<(), String> {
        debug_assert_eq!(idx, self.outputs.len());
        let q = match mode {
            Mode::Lockstep => qos::lockstep(),
            Mode::Realtime => qos::sensor_data(),
        };
        let p = self.rt.publisher::<T>(topic, q).map_err(|e| e.to_string())?;
        self.outputs.push(Box::new(p));
        Ok(())
    }
}

/// ns since `wall0` on the monotonic clock.
fn mono_ns(wall0: Instant) -> i64 {
    i64::try_from(wall0.elapsed().as_nanos()).unwrap_or(i64::MAX)
}

/// The q-quantile of `v` (sorted in place), µs.
fn quantile_us(v: &mut [u64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable();
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i.min(v.len() - 1)] as f64 / 1e3
}

/// Runs plant `P` as a node until `sim_duration_s`, `Plant::finished` or shutdown; prints the summary.
pub fn run<P: Plant>() -> anyhow::Result<()> {
    let mut rt = Runtime::<Served<P>>::from_env(P::NAME)?;
    let params = rt.params().get().0;
    let mut dds = Dds { rt: &mut rt, inputs: Vec::new(), outputs: Vec::new() };
    let mut eng = PlantEngine::<P>::new(&params, &mut dds).map_err(anyhow::Error::msg)?;
    let (inputs, outputs) = (dds.inputs, dds.outputs);
    let said = eng.describe();
    if !said.is_empty() {
        rt.info(&said);
    }
    let lp = eng.loop_params().clone();
    let clock_pub = rt.publisher::<ClockMsg>("/clock", qos::clock())?;
    let diag_pub = rt.publisher::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    let node = rt.fully_qualified_name();

    if lp.mode == Mode::Lockstep {
        // Start only once every controller's writer is matched (our side) and every expected node says
        // its side is matched too, so no one misses t_0.
        let timeout = Duration::from_secs_f64(lp.lockstep.startup_timeout_s);
        let n = lp.lockstep.startup_min_ready;
        let w = rt.wait_until(timeout, |rt| inputs.iter().all(|i| i.publishers(rt.node_ref()) >= 1));
        let w = if w == Wait::Ready { rt.wait_for_ready(n, timeout)? } else { w };
        match w {
            Wait::Ready => rt.info(&format!("lockstep start: ready {:?}", rt.ready_nodes())),
            Wait::Shutdown => return Ok(()),
            Wait::Timeout => {
                let missing: Vec<String> =
                    inputs.iter().filter(|i| i.publishers(rt.node_ref()) == 0).map(|i| i.topic().to_string()).collect();
                anyhow::bail!(
                    "no controller on {} or fewer than {n} ready nodes (have {:?}) after {} s",
                    if missing.is_empty() { "(all inputs matched)".to_string() } else { missing.join(", ") },
                    rt.ready_nodes(),
                    lp.lockstep.startup_timeout_s
                )
            }
        }
    }

    let write_logs = |rt: &Runtime<Served<P>>, logs: Vec<LogLine>| {
        for l in logs {
            match l {
                LogLine::Info(s) => rt.info(&s),
                LogLine::Warn(s) => rt.warn(&s),
            }
        }
    };
    // Every input is drained (no short cut), so after a timeout each applies what it has.
    let pump = |eng: &mut PlantEngine<P>| {
        for (i, inp) in inputs.iter().enumerate() {
            inp.drain(i, &mut |idx, m| {
                if let Err(e) = eng.push(idx, m) {
                    eprintln!("[warn] {e}");
                }
            });
        }
        eng.set_undecodable(inputs.iter().map(|i| i.undecodable()).sum());
    };

    // Real time: every arrival is taken as it comes (also while waiting for the next tick), with its
    // time on this process's monotonic clock (0 = t_0's scheduled time) for the figures.
    let pump_rt = |eng: &mut PlantEngine<P>, wall0: Instant| {
        for (i, inp) in inputs.iter().enumerate() {
            inp.drain(i, &mut |idx, m| {
                if let Err(e) = eng.arrive(idx, m, mono_ns(wall0)) {
                    eprintln!("[warn] {e}");
                }
            });
        }
        eng.set_undecodable(inputs.iter().map(|i| i.undecodable()).sum());
    };

    // The loop thread's scheduling, once, before the loop (ros2_control's thread_priority,
    // lock_memory, cpu_affinity); a refusal is a warning, not an end.
    let sched_req = lp.realtime.sched();
    let sched = (!sched_req.is_off()).then(|| crate::sched::apply(&sched_req));
    if let Some(o) = &sched {
        for w in o.warnings() {
            rt.warn(&w);
        }
        rt.info(&format!("scheduling: {}", o.summary()["obtained"]));
    }
    let timer = match lp.mode {
        Mode::Realtime => Some(crate::sched::TickTimer::new(&mut rt).map_err(anyhow::Error::msg)?),
        Mode::Lockstep => None,
    };

    let mut round_trip_ns: Vec<u64> = Vec::new();
    let wall0 = Instant::now();
    let wall_epoch_ns = WallClock.now_ns();
    let mut next_diag_ns = 0i64;
    loop {
        let t_ns = eng.t_ns();
        let stamp_ns = match (lp.mode, &timer) {
            (Mode::Realtime, Some(timer)) => {
                let target = wall0 + Duration::from_nanos(u64::try_from(t_ns).unwrap_or(0));
                loop {
                    pump_rt(&mut eng, wall0);
                    let now = Instant::now();
                    if now >= target || rt.shutdown_requested() {
                        break;
                    }
                    // The timerfd wakes the poll on time; arrivals wake it before.
                    timer.arm(target - now);
                    rt.spin_once(target - now + Duration::from_millis(1));
                }
                eng.tick_started(mono_ns(wall0));
                wall_epoch_ns + t_ns
            }
            _ => t_ns,
        };
        if rt.shutdown_requested() {
            break;
        }
        let published_at = Instant::now();
        // A reader that cannot keep up makes a reliable publish fail (WouldBlock): count it, go on. In
        // lockstep the controller then misses t_k and the timeout/safe-command path takes over.
        match eng.outputs(stamp_ns) {
            // The engine counted the plant's own failure.
            Err(e) => rt.warn(&format!("outputs for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9)),
            Ok(msgs) => {
                let sent = msgs.into_iter().try_for_each(|(idx, m)| match outputs.get(idx) {
                    Some(o) => o.publish_any(m),
                    None => Err(format!("no output {idx}")),
                });
                if let Err(e) = sent {
                    eng.publish_failed();
                    rt.warn(&format!("outputs for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9));
                }
            }
        }
        if lp.mode == Mode::Realtime {
            eng.published(mono_ns(wall0));
        }
        if eng.clock_due() && clock_pub.publish(ClockMsg { clock: ns_to_time(stamp_ns) }).is_err() {
            eng.publish_failed();
        }
        if t_ns >= next_diag_ns {
            let speed = t_ns as f64 * 1e-9 / wall0.elapsed().as_secs_f64().max(1e-9);
            if diag_pub.publish(eng.diagnostics(stamp_ns, &node, speed)).is_err() {
                eng.publish_failed();
            }
            next_diag_ns += 1_000_000_000;
        }
        match eng.end() {
            Some(End::Duration) => break,
            Some(End::Finished(why)) => {
                rt.info(&format!("plant finished at t = {:.6} s: {why}", t_ns as f64 * 1e-9));
                break;
            }
            None => {}
        }

        if eng.waits() {
            let w = rt.wait_until(Duration::from_secs_f64(lp.lockstep.timeout_s), |_| {
                pump(&mut eng);
                eng.ready(stamp_ns)
            });
            match w {
                Wait::Ready => round_trip_ns.push(u64::try_from(published_at.elapsed().as_nanos()).unwrap_or(u64::MAX)),
                Wait::Shutdown => break,
                Wait::Timeout => eng.timed_out(),
            }
            let logs = eng.apply_tick(stamp_ns);
            write_logs(&rt, logs);
        } else if lp.mode == Mode::Realtime {
            pump_rt(&mut eng, wall0);
            // The watchdog's clock: this process's monotonic time, taken right after the arrivals.
            let logs = eng.apply_arrivals(mono_ns(wall0));
            write_logs(&rt, logs);
        }
        eng.advance().map_err(anyhow::Error::msg)?;
        if lp.mode == Mode::Realtime {
            eng.tick_done(mono_ns(wall0));
        }
    }

    let wall_s = wall0.elapsed().as_secs_f64();
    let sim_s = eng.simulated_s();
    let speed = sim_s / wall_s.max(1e-9);
    let t_end_ns = match lp.mode {
        Mode::Lockstep => eng.t_ns(),
        Mode::Realtime => wall_epoch_ns + eng.t_ns(),
    };
    if diag_pub.publish(eng.diagnostics(t_end_ns, &node, speed)).is_err() {
        eng.publish_failed();
    }
    let mut wall = serde_json::Map::new();
    wall.insert("wall_s".into(), wall_s.into());
    wall.insert("lockstep_speed_x_realtime".into(), speed.into());
    wall.insert("round_trip_p50_us".into(), quantile_us(&mut round_trip_ns, 0.5).into());
    wall.insert("round_trip_p99_us".into(), quantile_us(&mut round_trip_ns, 0.99).into());
    wall.insert("round_trip_max_us".into(), quantile_us(&mut round_trip_ns, 1.0).into());
    if let Some(o) = &sched {
        wall.insert("scheduling".into(), o.summary());
    }
    rt.summary(&eng.summary(wall));
    rt.info(&format!("done: {sim_s:.3} s simulated in {wall_s:.3} s ({speed:.2}x real time), {} timeouts", eng.counters().timeouts));
    // Give reliable writers a moment to deliver the last samples before the participant goes away.
    let _ = rt.wait_until(Duration::from_millis(200), |_| false);
    Ok(())
}
