//! The plant-node loop shared by every plant binary (SEA, AMASC, virtual leg, quadruped, ...).
//!
//! Lockstep (default): publish the outputs for t_k (and `/clock`), wait until every command input that
//! ticks at t_k has delivered a message stamped t_k (or apply its safe command after
//! `lockstep.timeout_s`), integrate to t_{k+1}. Real time: step on the wall clock and apply the newest
//! commands. A binary only supplies its physics ([`Plant`]) and its command inputs ([`Input`]); timing,
//! start-up, timeouts, diagnostics and the summary are here, so no plant re-implements them.
//!
//! Every plant node has the same timing parameters (flat, so `ros2 param` shows the same names on each):
//! `mode`, `plant_rate_hz`, `publish_rate_hz`, `command_rate_hz`, `clock_rate_hz`, `sim_duration_s`,
//! `lockstep.{timeout_s, safe_command, startup_timeout_s, startup_min_ready}` — see [`LoopParams`].

use std::time::{Duration, Instant};

/// `imposed_output.*` of the SEA plant node: x3(t) for `SeaLoad::Imposed` (seed 003 §4.3.3).
pub mod imposed;

use anyhow::bail;
use serde::{Deserialize, Serialize};
use tendon_msgs::{
    diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue},
    rosgraph_msgs::msg::Clock as ClockMsg,
    std_msgs::msg::Header,
    RosMessage,
};
use tendon_runtime::{
    lockstep::{period_ns, Inbox, Stamped},
    ns_to_time,
    qos::{self, QosProfile},
    Clock as _, NodeParams, Runtime, Sub, Wait, WallClock,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Reliable QoS; each step waits for the commands stamped t_k (deterministic runs).
    Lockstep,
    /// Best-effort QoS; steps on the wall clock with the newest commands.
    Realtime,
}

/// What the plant applies when a command is missing (timeout) or unusable (NaN, out of range).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SafeCommand {
    /// The last command that arrived.
    HoldLast,
    /// The plant's zero command (0 V, 0 torque, ...).
    Zero,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LockstepParams {
    /// Give up waiting for a command after this long (wall), s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub timeout_s: f64,
    /// What applies to a step whose command is missing after `timeout_s`, or unusable.
    pub safe_command: SafeCommand,
    /// Before t = 0: wait this long (wall) for the controllers and the `startup_min_ready` nodes, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub startup_timeout_s: f64,
    /// Nodes that must announce readiness on `/tendon/ready` before t = 0: the controllers, plus any
    /// recorder or probe that must not miss the first messages.
    pub startup_min_ready: usize,
}

impl Default for LockstepParams {
    fn default() -> Self {
        LockstepParams { timeout_s: 1.0, safe_command: SafeCommand::HoldLast, startup_timeout_s: 30.0, startup_min_ready: 1 }
    }
}

/// The timing parameters every plant node has (copied flat into each node's params struct).
#[derive(Debug, Clone)]
pub struct LoopParams {
    pub mode: Mode,
    /// Integration rate, Hz (fixed step 1/plant_rate_hz).
    pub plant_rate_hz: f64,
    /// Output and `/clock` publication rate, Hz; a divisor of plant_rate_hz.
    pub publish_rate_hz: f64,
    /// Rate of the command inputs, Hz; a divisor of publish_rate_hz.
    pub command_rate_hz: f64,
    /// `/clock` rate, Hz; a divisor of publish_rate_hz. Lockstep controllers use the state's stamp, so
    /// `/clock` only serves `use_sim_time` observers; at 1 kHz it halved the lockstep speed (every
    /// ros2-client node's spinner wakes for each `/clock` sample).
    pub clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s; 0 = run until stopped.
    pub sim_duration_s: f64,
    pub lockstep: LockstepParams,
}

/// `impl_loop_params!(MyPlantParams)` gives a plant node's params struct `fn loop_params(&self) -> LoopParams`,
/// copied from its flat timing fields (`mode`, `plant_rate_hz`, `publish_rate_hz`, `command_rate_hz`,
/// `clock_rate_hz`, `sim_duration_s`, `lockstep`), so no plant writes the copy by hand.
#[macro_export]
macro_rules! impl_loop_params {
    ($t:ty) => {
        impl $t {
            fn loop_params(&self) -> $crate::LoopParams {
                $crate::LoopParams {
                    mode: self.mode,
                    plant_rate_hz: self.plant_rate_hz,
                    publish_rate_hz: self.publish_rate_hz,
                    command_rate_hz: self.command_rate_hz,
                    clock_rate_hz: self.clock_rate_hz,
                    sim_duration_s: self.sim_duration_s,
                    lockstep: self.lockstep.clone(),
                }
            }
        }
    };
}

/// Periods in integer ns, checked to divide each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Periods {
    pub plant_ns: i64,
    pub publish_ns: i64,
    pub command_ns: i64,
    pub clock_ns: i64,
}

impl LoopParams {
    pub fn periods(&self) -> Result<Periods, String> {
        let p = |r: f64, n: &str| period_ns(r).ok_or(format!("{n} must be finite and > 0, got {r}"));
        let plant_ns = p(self.plant_rate_hz, "plant_rate_hz")?;
        let publish_ns = p(self.publish_rate_hz, "publish_rate_hz")?;
        let command_ns = p(self.command_rate_hz, "command_rate_hz")?;
        let clock_ns = p(self.clock_rate_hz, "clock_rate_hz")?;
        if publish_ns % plant_ns != 0 {
            return Err(format!("publish_rate_hz {} must divide plant_rate_hz {}", self.publish_rate_hz, self.plant_rate_hz));
        }
        if command_ns % publish_ns != 0 {
            return Err(format!("command_rate_hz {} must divide publish_rate_hz {}", self.command_rate_hz, self.publish_rate_hz));
        }
        if clock_ns % publish_ns != 0 {
            return Err(format!("clock_rate_hz {} must divide publish_rate_hz {}", self.clock_rate_hz, self.publish_rate_hz));
        }
        Ok(Periods { plant_ns, publish_ns, command_ns, clock_ns })
    }

    pub fn validate(&self) -> Result<(), String> {
        self.periods()?;
        if !(self.sim_duration_s.is_finite() && self.sim_duration_s >= 0.0) {
            return Err(format!("sim_duration_s must be finite and >= 0, got {}", self.sim_duration_s));
        }
        let l = &self.lockstep;
        if !(l.timeout_s > 0.0 && l.timeout_s.is_finite() && l.startup_timeout_s > 0.0 && l.startup_timeout_s.is_finite()) {
            return Err(format!("lockstep timeouts must be finite and > 0, got {} and {}", l.timeout_s, l.startup_timeout_s));
        }
        Ok(())
    }

    /// QoS of the plant's outputs and of its command inputs for this mode: lockstep needs every
    /// sample (reliable, transient-local); real time wants the newest (sensor data / command).
    pub fn qos(&self) -> (QosProfile, QosProfile) {
        match self.mode {
            Mode::Lockstep => (qos::lockstep(), qos::lockstep()),
            Mode::Realtime => (qos::sensor_data(), qos::command()),
        }
    }
}

/// The physics side of a plant node. The plant owns its output publishers.
pub trait Plant {
    /// Publishes the outputs for the tick at simulated time `t_ns`, stamped `stamp_ns` (= t_ns in
    /// lockstep, wall epoch + t_ns in real time). An error is counted as a publish failure.
    fn publish(&mut self, t_ns: i64, stamp_ns: i64) -> Result<(), String>;
    /// Integrates one plant step of `dt_s` with the commands applied so far.
    fn step(&mut self, dt_s: f64) -> Result<(), String>;
    /// `Some(reason)` ends the run early (exit 0), e.g. a robot that fell.
    fn finished(&self) -> Option<String> {
        None
    }
    /// Plant-specific figures merged into the node's `TENDON_SUMMARY`.
    fn summary(&self) -> serde_json::Value {
        serde_json::json!({})
    }
}

type ApplyFn<X, C> = Box<dyn FnMut(&mut X, &C, i64) -> Result<(), String>>;
type SafeFn<X> = Box<dyn FnMut(&mut X, SafeCommand)>;

/// One command input of a plant: a subscription, what a valid command does to the plant, and what the
/// safe command is. `apply` returns `Err(reason)` for a command it refuses (it must then change nothing);
/// the loop counts and logs it and applies the safe command.
pub struct Input<X, C: RosMessage + Stamped> {
    sub: Sub<C>,
    inbox: Inbox<C>,
    apply: ApplyFn<X, C>,
    safe: SafeFn<X>,
}

impl<X, C: RosMessage + Stamped> std::fmt::Debug for Input<X, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Input").field("topic", &self.sub.topic()).finish()
    }
}

impl<X, C: RosMessage + Stamped> Input<X, C> {
    /// Subscribes `topic` with the mode's command QoS.
    pub fn new<P: NodeParams>(
        rt: &mut Runtime<P>,
        lp: &LoopParams,
        topic: &str,
        apply: impl FnMut(&mut X, &C, i64) -> Result<(), String> + 'static,
        safe: impl FnMut(&mut X, SafeCommand) + 'static,
    ) -> anyhow::Result<Self> {
        let sub = rt.subscription::<C>(topic, lp.qos().1)?;
        Ok(Input { sub, inbox: Inbox::default(), apply: Box::new(apply), safe: Box::new(safe) })
    }
}

/// What the loop needs of an input, whatever its message type.
pub trait CommandInput<X, P: NodeParams> {
    fn topic(&self) -> &str;
    fn publisher_count(&self, rt: &Runtime<P>) -> usize;
    /// Moves everything received into the inbox.
    fn drain(&mut self);
    fn has(&self, t_ns: i64) -> bool;
    /// Lockstep: applies the command stamped `t_ns` (or the safe command if missing/refused).
    fn apply_tick(&mut self, plant: &mut X, t_ns: i64, safe: SafeCommand, waited: bool) -> Applied;
    /// Real time: applies every queued command in order; returns the refused ones.
    fn apply_all(&mut self, plant: &mut X, t_ns: i64, safe: SafeCommand) -> Vec<String>;
}

/// Result of one lockstep tick of one input.
#[derive(Debug, Clone, PartialEq)]
pub enum Applied {
    Ok,
    Missing,
    Refused(String),
}

impl<X, C: RosMessage + Stamped, P: NodeParams> CommandInput<X, P> for Input<X, C> {
    fn topic(&self) -> &str {
        self.sub.topic()
    }
    fn publisher_count(&self, rt: &Runtime<P>) -> usize {
        self.sub.publisher_count(rt)
    }
    fn drain(&mut self) {
        while let Some(c) = self.sub.take() {
            self.inbox.push(c);
        }
    }
    fn has(&self, t_ns: i64) -> bool {
        self.inbox.queue_has(t_ns)
    }
    fn apply_tick(&mut self, plant: &mut X, t_ns: i64, safe: SafeCommand, waited: bool) -> Applied {
        match self.inbox.take_for(t_ns) {
            Some(c) => match (self.apply)(plant, &c, t_ns) {
                Ok(()) => Applied::Ok,
                Err(why) => {
                    (self.safe)(plant, safe);
                    Applied::Refused(why)
                }
            },
            None => {
                if waited {
                    (self.safe)(plant, safe);
                }
                Applied::Missing
            }
        }
    }
    fn apply_all(&mut self, plant: &mut X, t_ns: i64, safe: SafeCommand) -> Vec<String> {
        let mut refused = Vec::new();
        while let Some(c) = self.sub.take() {
            if let Err(why) = (self.apply)(plant, &c, t_ns) {
                (self.safe)(plant, safe);
                refused.push(why);
            }
        }
        refused
    }
}

#[derive(Debug, Default)]
struct Stats {
    ticks: u64,
    timeouts: u64,
    rejected: u64,
    publish_failures: u64,
    /// Wall time from publishing the outputs for t_k to holding every command for t_k, ns.
    round_trip_ns: Vec<u64>,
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

fn diagnostics(t_ns: i64, node: &str, st: &Stats, speed: f64) -> DiagnosticArray {
    let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
    let level = if st.timeouts > 0 || st.rejected > 0 || st.publish_failures > 0 { 1 } else { 0 };
    DiagnosticArray {
        header: Header { stamp: ns_to_time(t_ns), frame_id: String::new() },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{node}: lockstep"),
            message: if level == 0 { "ok".into() } else { "controller answers missing or rejected".into() },
            hardware_id: node.to_string(),
            values: vec![
                kv("ticks", st.ticks.to_string()),
                kv("command_timeouts", st.timeouts.to_string()),
                kv("rejected_commands", st.rejected.to_string()),
                kv("publish_failures", st.publish_failures.to_string()),
                kv("sim_seconds_per_wall_second", format!("{speed:.3}")),
            ],
        }],
    }
}

/// Runs the plant until `sim_duration_s`, `plant.finished()` or shutdown; prints the summary
/// (loop figures merged with `plant.summary()`).
pub fn run_plant<X: Plant, P: NodeParams>(
    rt: &mut Runtime<P>,
    lp: &LoopParams,
    plant: &mut X,
    inputs: &mut [Box<dyn CommandInput<X, P>>],
) -> anyhow::Result<()> {
    lp.validate().map_err(anyhow::Error::msg)?;
    let per = lp.periods().map_err(anyhow::Error::msg)?;
    let substeps = per.publish_ns / per.plant_ns;
    let dt_s = per.plant_ns as f64 * 1e-9;
    let clock_pub = rt.publisher::<ClockMsg>("/clock", qos::clock())?;
    let diag_pub = rt.publisher::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    let node = rt.fully_qualified_name();
    let safe = lp.lockstep.safe_command;

    if lp.mode == Mode::Lockstep {
        // Start only once every controller's writer is matched (our side) and every expected node says
        // its side is matched too, so no one misses t_0.
        let timeout = Duration::from_secs_f64(lp.lockstep.startup_timeout_s);
        let n = lp.lockstep.startup_min_ready;
        let w = rt.wait_until(timeout, |rt| inputs.iter().all(|i| i.publisher_count(rt) >= 1));
        let w = if w == Wait::Ready { rt.wait_for_ready(n, timeout)? } else { w };
        match w {
            Wait::Ready => rt.info(&format!("lockstep start: ready {:?}", rt.ready_nodes())),
            Wait::Shutdown => return Ok(()),
            Wait::Timeout => {
                let missing: Vec<String> = inputs.iter().filter(|i| i.publisher_count(rt) == 0).map(|i| i.topic().to_string()).collect();
                bail!(
                    "no controller on {} or fewer than {n} ready nodes (have {:?}) after {} s",
                    if missing.is_empty() { "(all inputs matched)".to_string() } else { missing.join(", ") },
                    rt.ready_nodes(),
                    lp.lockstep.startup_timeout_s
                )
            }
        }
    }

    let end_ns = (lp.sim_duration_s * 1e9).round() as i64;
    let mut stats = Stats::default();
    let wall0 = Instant::now();
    let wall_epoch_ns = WallClock.now_ns();
    let mut next_diag_ns = 0i64;
    let mut k: i64 = 0;
    let mut finished = None;
    loop {
        let t_ns = k * per.publish_ns;
        let stamp_ns = match lp.mode {
            Mode::Lockstep => t_ns,
            Mode::Realtime => {
                let target = wall0 + Duration::from_nanos(u64::try_from(t_ns).unwrap_or(0));
                while Instant::now() < target && !rt.shutdown_requested() {
                    rt.spin_once(target.saturating_duration_since(Instant::now()));
                }
                wall_epoch_ns + t_ns
            }
        };
        if rt.shutdown_requested() {
            break;
        }
        let published_at = Instant::now();
        // A reader that cannot keep up makes a reliable publish fail (WouldBlock): count it, go on. In
        // lockstep the controller then misses t_k and the timeout/safe-command path takes over.
        if let Err(e) = plant.publish(t_ns, stamp_ns) {
            stats.publish_failures += 1;
            rt.warn(&format!("outputs for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9));
        }
        if t_ns % per.clock_ns == 0 && clock_pub.publish(ClockMsg { clock: ns_to_time(stamp_ns) }).is_err() {
            stats.publish_failures += 1;
        }
        if t_ns >= next_diag_ns {
            let speed = t_ns as f64 * 1e-9 / wall0.elapsed().as_secs_f64().max(1e-9);
            if diag_pub.publish(diagnostics(stamp_ns, &node, &stats, speed)).is_err() {
                stats.publish_failures += 1;
            }
            next_diag_ns += 1_000_000_000;
        }
        if end_ns > 0 && t_ns >= end_ns {
            break;
        }
        if let Some(why) = plant.finished() {
            rt.info(&format!("plant finished at t = {:.6} s: {why}", t_ns as f64 * 1e-9));
            finished = Some(why);
            break;
        }

        match lp.mode {
            Mode::Lockstep if t_ns % per.command_ns == 0 => {
                let w = rt.wait_until(Duration::from_secs_f64(lp.lockstep.timeout_s), |_| {
                    inputs.iter_mut().all(|i| {
                        i.drain();
                        i.has(stamp_ns)
                    })
                });
                match w {
                    Wait::Ready => stats.round_trip_ns.push(u64::try_from(published_at.elapsed().as_nanos()).unwrap_or(u64::MAX)),
                    Wait::Shutdown => break,
                    Wait::Timeout => stats.timeouts += 1,
                }
                for i in inputs.iter_mut() {
                    match i.apply_tick(plant, stamp_ns, safe, true) {
                        Applied::Ok => {}
                        Applied::Missing => rt.warn(&format!(
                            "no command stamped t = {:.6} s on {} within {} s; applying {safe:?} (timeouts so far: {})",
                            t_ns as f64 * 1e-9,
                            i.topic(),
                            lp.lockstep.timeout_s,
                            stats.timeouts
                        )),
                        Applied::Refused(why) => {
                            stats.rejected += 1;
                            rt.warn(&format!(
                                "refused command on {} at t = {:.6} s ({why}); applying {safe:?}",
                                i.topic(),
                                t_ns as f64 * 1e-9
                            ));
                        }
                    }
                }
            }
            Mode::Lockstep => {}
            Mode::Realtime => {
                for i in inputs.iter_mut() {
                    for why in i.apply_all(plant, stamp_ns, safe) {
                        stats.rejected += 1;
                        rt.warn(&format!("refused command on {} at t = {:.6} s ({why}); applying {safe:?}", i.topic(), t_ns as f64 * 1e-9));
                    }
                }
            }
        }
        for _ in 0..substeps {
            if let Err(e) = plant.step(dt_s) {
                bail!("plant step at t = {:.6} s failed: {e}", t_ns as f64 * 1e-9);
            }
        }
        stats.ticks += 1;
        k += 1;
    }

    let wall_s = wall0.elapsed().as_secs_f64();
    let sim_s = (k * per.publish_ns) as f64 * 1e-9;
    let speed = sim_s / wall_s.max(1e-9);
    let t_end_ns = match lp.mode {
        Mode::Lockstep => k * per.publish_ns,
        Mode::Realtime => wall_epoch_ns + k * per.publish_ns,
    };
    if diag_pub.publish(diagnostics(t_end_ns, &node, &stats, speed)).is_err() {
        stats.publish_failures += 1;
    }
    let mut summary = serde_json::json!({
        "simulated_s": sim_s,
        "wall_s": wall_s,
        "lockstep_speed_x_realtime": speed,
        "round_trip_p50_us": quantile_us(&mut stats.round_trip_ns, 0.5),
        "round_trip_p99_us": quantile_us(&mut stats.round_trip_ns, 0.99),
        "command_timeouts": stats.timeouts,
        "rejected_commands": stats.rejected,
        "publish_failures": stats.publish_failures,
        "finished": finished,
    });
    if let (Some(m), serde_json::Value::Object(extra)) = (summary.as_object_mut(), plant.summary()) {
        m.extend(extra);
    }
    rt.summary(&summary);
    rt.info(&format!("done: {sim_s:.3} s simulated in {wall_s:.3} s ({speed:.2}x real time), {} timeouts", stats.timeouts));
    // Give reliable writers a moment to deliver the last samples before the participant goes away.
    let _ = rt.wait_until(Duration::from_millis(200), |_| false);
    Ok(())
}
