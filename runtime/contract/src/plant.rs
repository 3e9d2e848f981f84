//! The one way to write a plant node.
//!
//! A plant node implements [`Plant`]: it declares its outputs and command inputs in [`Plant::new`]
//! (through a [`Binder`]), says what a valid command does and what the safe command is, publishes its
//! state for a tick ([`Plant::publish`]) and integrates one plant step ([`Plant::step`]). The
//! [`PlantEngine`] owns the rest and is the same for every plant:
//!
//! * lockstep (default): publish the outputs for t_k, wait until every command input has delivered a
//!   message stamped t_k at its ticks (`command_rate_hz`), apply them, or after `lockstep.timeout_s`
//!   (wall) the input's safe command (`lockstep.safe_command`: `hold_last` keeps the last command,
//!   `zero` is the plant's own zero); integrate to t_{k+1} in `plant_rate_hz` sub-steps;
//! * real time: apply every command that arrived, in order, and step on the wall clock;
//! * a refused command (the adapter's `apply` says why) changes nothing, is counted and logged, and
//!   the safe command applies;
//! * the counters, `/diagnostics` content and the run summary.
//!
//! Pure: no DDS, no clock. The DDS driver (`tendon_runtime::plant`) moves messages and wall time
//! between topics and the engine, so an engine test here is a test of every plant's timing.

use std::{any::Any, fmt};

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use serde_json::{json, Map, Value as Json};
use tendon_msgs::{
    diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue},
    std_msgs::msg::Header,
};

use crate::{
    controller::LogLine,
    lockstep::{period_ns, Inbox},
    ns_to_time,
    realtime::PlantRt,
    Msg,
};

// ---------------------------------------------------------------------------------------------
// Parameters every plant node has
// ---------------------------------------------------------------------------------------------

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

/// Real time: the watchdog on every command input.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RealtimeLoopParams {
    /// A command input whose newest command is older than this many command periods
    /// (1/command_rate_hz) gets the watchdog's safe command every tick until a fresh one arrives. Age
    /// is counted on this process's monotonic clock from the command's arrival (never from the
    /// sender's stamp), to the plant tick.
    #[schemars(range(max = 1e6), extend("exclusiveMinimum" = 0.0))]
    pub max_command_age_periods: f64,
    /// What the watchdog applies while a command is too old (`zero`: the plant's zero command;
    /// `hold_last`: keep the last one, i.e. count and report only).
    pub watchdog_command: SafeCommand,
    /// SCHED_FIFO priority (ros2_control's name) of the loop thread and the DDS threads that feed it,
    /// 1–99; 0 = off (normal scheduling). Set before the loop starts; if refused, the node warns with
    /// the reason and goes on.
    #[schemars(range(min = 0, max = 99), extend("readOnly" = true))]
    pub thread_priority: i32,
    /// mlockall(MCL_CURRENT | MCL_FUTURE) before the loop starts, so no page fault stalls a tick.
    #[schemars(extend("readOnly" = true))]
    pub lock_memory: bool,
    /// CPUs the loop thread may run on (empty = any).
    #[schemars(range(max = 1023), extend("readOnly" = true))]
    pub cpu_affinity: Vec<u32>,
}

impl Default for RealtimeLoopParams {
    fn default() -> Self {
        RealtimeLoopParams {
            max_command_age_periods: 3.0,
            watchdog_command: SafeCommand::Zero,
            thread_priority: 0,
            lock_memory: false,
            cpu_affinity: Vec::new(),
        }
    }
}

impl RealtimeLoopParams {
    /// What the loop thread asks of the OS.
    pub fn sched(&self) -> crate::realtime::SchedRequest {
        crate::realtime::SchedRequest {
            thread_priority: self.thread_priority,
            lock_memory: self.lock_memory,
            cpu_affinity: self.cpu_affinity.clone(),
        }
    }
}

/// The timing parameters every plant node has (flat fields of each node's params struct, so
/// `ros2 param` shows the same names on each; [`loop_params!`](crate::loop_params) copies them).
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
    pub realtime: RealtimeLoopParams,
}

/// `loop_params!(self)`: the [`LoopParams`] of a plant node's params struct, copied from its flat
/// timing fields (`mode`, `plant_rate_hz`, `publish_rate_hz`, `command_rate_hz`, `clock_rate_hz`,
/// `sim_duration_s`, `lockstep`, `realtime`), so no plant writes the copy by hand.
#[macro_export]
macro_rules! loop_params {
    ($p:expr) => {
        $crate::plant::LoopParams {
            mode: $p.mode,
            plant_rate_hz: $p.plant_rate_hz,
            publish_rate_hz: $p.publish_rate_hz,
            command_rate_hz: $p.command_rate_hz,
            clock_rate_hz: $p.clock_rate_hz,
            sim_duration_s: $p.sim_duration_s,
            lockstep: $p.lockstep.clone(),
            realtime: $p.realtime.clone(),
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
    /// The periods, or what is wrong with the rates (no fallback: a bad rate is an error).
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
        let a = self.realtime.max_command_age_periods;
        if !(a.is_finite() && a > 0.0 && a <= 1e6) {
            return Err(format!("realtime.max_command_age_periods must be in (0, 1e6], got {a}"));
        }
        self.realtime.sched().validate()
    }
}

/// What a plant node's parameter struct provides (its fields are the node's parameters, flat).
/// `#[derive(JsonSchema)]` declares each parameter (see [`crate::schema`]); a plant reads its parameters
/// once, at start, so its struct is `#[schemars(extend("readOnly" = true))]`.
pub trait PlantParams: Serialize + DeserializeOwned + schemars::JsonSchema + Default + Clone + Send + Sync + fmt::Debug + 'static {
    /// The timing fields: `fn loop_params(&self) -> LoopParams { tendon_contract::loop_params!(self) }`.
    fn loop_params(&self) -> LoopParams;
    /// The node's own checks, with the value and the allowed range (the loop's are checked first).
    fn validate(&self) -> Result<(), String>;
}

/// Every check of a plant's parameters: the loop's, then the node's.
pub fn validate<P: PlantParams>(p: &P) -> Result<(), String> {
    p.loop_params().validate()?;
    p.validate()
}

// ---------------------------------------------------------------------------------------------
// The trait
// ---------------------------------------------------------------------------------------------

/// The tick whose outputs are being published.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlantTick {
    /// Simulated time t_k, ns.
    pub t_ns: i64,
    /// The outputs' stamp: t_k in lockstep, wall epoch + t_k in real time.
    pub stamp_ns: i64,
}

impl PlantTick {
    /// A header stamped with [`Self::stamp_ns`].
    pub fn header(&self, frame_id: &str) -> Header {
        Header { stamp: ns_to_time(self.stamp_ns), frame_id: frame_id.to_string() }
    }
    pub fn t_s(&self) -> f64 {
        self.t_ns as f64 * 1e-9
    }
}

/// A plant node: a message ↔ physics adapter. Timing, start-up, timeouts, diagnostics and the summary
/// are the runtime's.
pub trait Plant: Sized + 'static {
    /// Default node name (a launch config may rename it).
    const NAME: &'static str = "plant";
    type Params: PlantParams;

    /// Declares outputs and command inputs and builds the physics from validated parameters.
    fn new<B: Backend>(p: &Self::Params, b: &mut Binder<'_, Self, B>) -> Result<Self, String>;
    /// Publishes the outputs for `tick` (through `out`). An error is counted as a publish failure.
    fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String>;
    /// Integrates one plant step of `dt_s` with the commands applied so far.
    fn step(&mut self, dt_s: f64) -> Result<(), String>;
    /// `Some(reason)` ends the run early (exit 0), e.g. a robot that fell.
    fn finished(&self) -> Option<String> {
        None
    }
    /// What the node says at start-up (physics, parameters that matter).
    fn describe(&self) -> String {
        String::new()
    }
    /// Plant-specific figures merged into the node's `TENDON_SUMMARY`.
    fn summary(&self) -> Json {
        json!({})
    }
    /// What the plant has to say since the last call (read after commands are applied).
    fn drain_logs(&mut self) -> Vec<LogLine> {
        Vec::new()
    }
}

// ---------------------------------------------------------------------------------------------
// Declarations
// ---------------------------------------------------------------------------------------------

/// A typed handle to a declared output: the controller contract's, as plants publish the same way.
pub use crate::controller::Out;

/// Where declarations go: the DDS driver creates the subscription or publisher (QoS by mode), a test
/// backend records them.
pub trait Backend {
    fn subscribe<T: Msg>(&mut self, idx: usize, topic: &str, mode: Mode) -> Result<(), String>;
    fn advertise<T: Msg>(&mut self, idx: usize, topic: &str, mode: Mode) -> Result<(), String>;
}

/// A backend that only records the topics: for tests of a plant adapter without DDS.
#[derive(Debug, Default)]
pub struct Recorded {
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}
impl Backend for Recorded {
    fn subscribe<T: Msg>(&mut self, _: usize, topic: &str, _: Mode) -> Result<(), String> {
        self.inputs.push(topic.to_string());
        Ok(())
    }
    fn advertise<T: Msg>(&mut self, _: usize, topic: &str, _: Mode) -> Result<(), String> {
        self.outputs.push(topic.to_string());
        Ok(())
    }
}

/// What a valid command does to the plant; `Err(reason)` refuses it, and must then change nothing.
pub type ApplyFn<P, C> = fn(&mut P, &C) -> Result<(), String>;
/// The safe command (after a refused or, in lockstep, a missing command). `hold_last` usually does
/// nothing (the last command stays applied).
pub type SafeFn<P> = fn(&mut P, SafeCommand);

/// Declares a plant's outputs and command inputs (passed to [`Plant::new`]).
pub struct Binder<'a, P, B: Backend> {
    backend: &'a mut B,
    mode: Mode,
    inputs: Vec<Box<dyn AnyCommand<P>>>,
    outputs: Vec<String>,
}

impl<P, B: Backend> fmt::Debug for Binder<'_, P, B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Binder").field("inputs", &self.inputs.len()).field("outputs", &self.outputs).finish()
    }
}

impl<P: 'static, B: Backend> Binder<'_, P, B> {
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// An output topic (QoS: lockstep or sensor data, by mode).
    pub fn output<T: Msg>(&mut self, topic: &str) -> Result<Out<T>, String> {
        let idx = self.outputs.len();
        self.backend.advertise::<T>(idx, topic, self.mode)?;
        self.outputs.push(topic.to_string());
        Ok(Out::new(idx))
    }

    /// A command input (QoS: lockstep or command, by mode). In lockstep every input is waited for at
    /// each command tick.
    pub fn command<C: Msg>(&mut self, topic: &str, apply: ApplyFn<P, C>, safe: SafeFn<P>) -> Result<(), String> {
        let idx = self.inputs.len();
        self.backend.subscribe::<C>(idx, topic, self.mode)?;
        let lockstep = self.mode == Mode::Lockstep;
        self.inputs.push(Box::new(Command { topic: topic.to_string(), lockstep, inbox: Inbox::default(), fresh: Vec::new(), apply, safe }));
        Ok(())
    }
}

/// A tick's outputs as (output index, message), in publication order.
pub type Messages = Vec<(usize, Box<dyn Any + Send>)>;

/// The outputs of one tick, in publication order.
#[derive(Default)]
pub struct Outbox {
    msgs: Messages,
}

impl fmt::Debug for Outbox {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Outbox").field("messages", &self.msgs.len()).finish()
    }
}

impl Outbox {
    pub fn publish<T: Msg>(&mut self, h: &Out<T>, m: T) {
        self.msgs.push((h.idx, Box::new(m)));
    }
    /// (output index, message) in publication order.
    pub fn into_messages(self) -> Messages {
        self.msgs
    }
    /// The messages published on `h` (tests).
    pub fn messages<T: Msg>(&self, h: &Out<T>) -> Vec<&T> {
        self.msgs.iter().filter(|(i, _)| *i == h.idx).filter_map(|(_, m)| m.downcast_ref::<T>()).collect()
    }
}

// ---------------------------------------------------------------------------------------------
// Command inputs
// ---------------------------------------------------------------------------------------------

/// Result of one lockstep tick of one input.
#[derive(Debug, Clone, PartialEq)]
pub enum Applied {
    Ok,
    Missing,
    Refused(String),
}

trait AnyCommand<P> {
    fn topic(&self) -> &str;
    /// Queues an arrival; returns its stamp, ns.
    fn push(&mut self, m: Box<dyn Any + Send>) -> Result<i64, String>;
    fn has(&self, t_ns: i64) -> bool;
    /// Lockstep: applies the command stamped `t_ns`, or the safe command if it is missing or refused.
    fn apply_tick(&mut self, plant: &mut P, t_ns: i64, safe: SafeCommand) -> Applied;
    /// Real time: applies every arrival in order; returns the refusals and whether any was accepted
    /// (only an accepted command feeds the watchdog: a flood of refused ones must not keep it quiet).
    fn apply_all(&mut self, plant: &mut P, safe: SafeCommand) -> (Vec<String>, bool);
    /// The plant's safe command for this input.
    fn apply_safe(&mut self, plant: &mut P, safe: SafeCommand);
}

struct Command<P, C: Msg> {
    topic: String,
    lockstep: bool,
    /// Lockstep arrivals, matched by stamp.
    inbox: Inbox<C>,
    /// Real-time arrivals, in order.
    fresh: Vec<C>,
    apply: ApplyFn<P, C>,
    safe: SafeFn<P>,
}

impl<P, C: Msg> AnyCommand<P> for Command<P, C> {
    fn topic(&self) -> &str {
        &self.topic
    }
    fn push(&mut self, m: Box<dyn Any + Send>) -> Result<i64, String> {
        let m = *m.downcast::<C>().map_err(|_| format!("input {}: message of the wrong type", self.topic))?;
        let stamp = m.stamp_ns();
        // Lockstep matches stamps; real time applies in arrival order.
        if self.lockstep {
            self.inbox.push(m);
        } else {
            self.fresh.push(m);
        }
        Ok(stamp)
    }
    fn has(&self, t_ns: i64) -> bool {
        self.inbox.queue_has(t_ns)
    }
    fn apply_tick(&mut self, plant: &mut P, t_ns: i64, safe: SafeCommand) -> Applied {
        match self.inbox.take_for(t_ns) {
            Some(c) => match (self.apply)(plant, &c) {
                Ok(()) => Applied::Ok,
                Err(why) => {
                    (self.safe)(plant, safe);
                    Applied::Refused(why)
                }
            },
            None => {
                (self.safe)(plant, safe);
                Applied::Missing
            }
        }
    }
    fn apply_all(&mut self, plant: &mut P, safe: SafeCommand) -> (Vec<String>, bool) {
        let mut refused = Vec::new();
        let mut accepted = false;
        for c in std::mem::take(&mut self.fresh) {
            match (self.apply)(plant, &c) {
                Ok(()) => accepted = true,
                Err(why) => {
                    (self.safe)(plant, safe);
                    refused.push(why);
                }
            }
        }
        (refused, accepted)
    }
    fn apply_safe(&mut self, plant: &mut P, safe: SafeCommand) {
        (self.safe)(plant, safe);
    }
}

// ---------------------------------------------------------------------------------------------
// The engine
// ---------------------------------------------------------------------------------------------

/// The loop's counters (on `/diagnostics` and in the summary).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PlantCounters {
    /// Publish ticks integrated.
    pub ticks: u64,
    /// Lockstep command ticks that ran out of `lockstep.timeout_s`.
    pub timeouts: u64,
    /// Commands refused by the adapter.
    pub rejected: u64,
    /// Samples on the command inputs that did not decode (the driver counts them; refused before
    /// the engine sees them).
    pub undecodable: u64,
    /// Output (or `/clock`, `/diagnostics`) publications that failed.
    pub publish_failures: u64,
    /// Real time: ticks at which an input's newest command was older than the maximum age (one per
    /// input and tick), each given the watchdog's safe command.
    pub stale_ticks: u64,
    /// Real time: times an input went stale (a fresh command ends each).
    pub watchdog_trips: u64,
}

/// A stale episode this many maximum ages long is logged even if its start was not (a dead sender,
/// not a late sample).
const LONG_STALE_PERIODS: i64 = 10;

/// Real time: the watchdog's view of one input.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Freshness {
    /// Monotonic time of the newest arrival, ns (None: none yet, and the watchdog is not armed: before
    /// its first command a plant runs on its initial, zero, command).
    last_arrival_ns: Option<i64>,
    /// Stale since this monotonic time, ns.
    stale_since_ns: Option<i64>,
    /// This episode was logged (at its start, or once it had lasted [`LONG_STALE_PERIODS`] max ages).
    logged: bool,
}

/// The n-th refused command's log line: 1, 2, 4, … (a rogue or broken sender at 1 kHz must not
/// flood the log; every refusal is counted).
fn refusal_log(n: u64, topic: &str, t_s: f64, why: &str, safe: SafeCommand) -> Option<LogLine> {
    n.is_power_of_two().then(|| {
        LogLine::Warn(format!(
            "refused command on {topic} at t = {t_s:.6} s ({why}); applying {safe:?} ({n} refused so far, logged at 1, 2, 4, ...)"
        ))
    })
}

/// Real time: one input as the figures see it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct RtInput {
    /// A command arrived since this input's last command tick.
    fresh: bool,
    /// Has had a command (missing commands are counted from then on).
    armed: bool,
    /// t_k of the newest arrival (None: unmatched stamp) and of the command in effect.
    newest_t_ns: Option<i64>,
    /// When its first command arrived (monotonic, ns).
    first_arrival_ns: Option<i64>,
    in_effect_t_ns: Option<i64>,
}

/// Why the run ends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum End {
    /// `sim_duration_s` reached.
    Duration,
    /// [`Plant::finished`] said so.
    Finished(String),
}

/// Runs a [`Plant`] tick by tick; pure (the driver brings messages and wall time).
pub struct PlantEngine<P: Plant> {
    plant: P,
    lp: LoopParams,
    per: Periods,
    inputs: Vec<Box<dyn AnyCommand<P>>>,
    outputs: Vec<String>,
    counters: PlantCounters,
    /// Index of the current publish tick: t_k = k · publish period.
    k: i64,
    finished: Option<String>,
    /// Real time: per input, its arrivals as the watchdog sees them.
    freshness: Vec<Freshness>,
    /// Real time: per input, its arrivals as the figures see them, and the figures.
    rt_inputs: Vec<RtInput>,
    rt: PlantRt,
    /// stamp − t_k of the outputs (the wall epoch in real time), to read a command's t_k.
    stamp_offset_ns: i64,
}

impl<P: Plant> fmt::Debug for PlantEngine<P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PlantEngine").field("k", &self.k).field("counters", &self.counters).finish()
    }
}

impl<P: Plant> PlantEngine<P> {
    /// Validates the parameters (loop, then the node's), lets the plant declare its ports on
    /// `backend`, builds it.
    pub fn new<B: Backend>(params: &P::Params, backend: &mut B) -> Result<Self, String> {
        validate(params)?;
        let lp = params.loop_params();
        let per = lp.periods()?;
        let mut b = Binder { backend, mode: lp.mode, inputs: Vec::new(), outputs: Vec::new() };
        let plant = P::new(params, &mut b)?;
        let (inputs, outputs) = (b.inputs, b.outputs);
        let freshness = vec![Freshness::default(); inputs.len()];
        let rt_inputs = vec![RtInput::default(); inputs.len()];
        Ok(PlantEngine {
            plant,
            lp,
            per,
            inputs,
            outputs,
            counters: PlantCounters::default(),
            k: 0,
            finished: None,
            freshness,
            rt_inputs,
            rt: PlantRt::default(),
            stamp_offset_ns: 0,
        })
    }

    pub fn plant(&self) -> &P {
        &self.plant
    }
    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }
    pub fn loop_params(&self) -> &LoopParams {
        &self.lp
    }
    pub fn periods(&self) -> Periods {
        self.per
    }
    pub fn counters(&self) -> &PlantCounters {
        &self.counters
    }
    pub fn input_topics(&self) -> Vec<String> {
        self.inputs.iter().map(|i| i.topic().to_string()).collect()
    }
    pub fn output_topics(&self) -> &[String] {
        &self.outputs
    }
    pub fn describe(&self) -> String {
        self.plant.describe()
    }

    /// t_k of the current tick, ns.
    pub fn t_ns(&self) -> i64 {
        self.k * self.per.publish_ns
    }

    /// The outputs for the current tick. An `Err` is counted as a publish failure (the driver logs it).
    pub fn outputs(&mut self, stamp_ns: i64) -> Result<Messages, String> {
        let tick = PlantTick { t_ns: self.t_ns(), stamp_ns };
        self.stamp_offset_ns = stamp_ns - tick.t_ns;
        let mut out = Outbox::default();
        match self.plant.publish(&tick, &mut out) {
            Ok(()) => Ok(out.into_messages()),
            Err(e) => {
                self.counters.publish_failures += 1;
                Err(e)
            }
        }
    }

    /// A publication by the driver failed (a reliable reader that cannot keep up): count it, go on.
    pub fn publish_failed(&mut self) {
        self.counters.publish_failures += 1;
    }

    /// Is `/clock` published at this tick?
    pub fn clock_due(&self) -> bool {
        self.t_ns() % self.per.clock_ns == 0
    }

    /// Does the run end at this tick (after its outputs are published)?
    pub fn end(&mut self) -> Option<End> {
        let end_ns = (self.lp.sim_duration_s * 1e9).round() as i64;
        if end_ns > 0 && self.t_ns() >= end_ns {
            return Some(End::Duration);
        }
        let why = self.plant.finished()?;
        self.finished = Some(why.clone());
        Some(End::Finished(why))
    }

    /// Lockstep: does this tick wait for commands stamped t_k?
    pub fn waits(&self) -> bool {
        self.lp.mode == Mode::Lockstep && self.t_ns() % self.per.command_ns == 0
    }

    /// An arrival on input `idx` (the driver's message, boxed).
    pub fn push(&mut self, idx: usize, m: Box<dyn Any + Send>) -> Result<(), String> {
        match self.inputs.get_mut(idx) {
            Some(i) => i.push(m).map(|_| ()),
            None => Err(format!("no command input {idx}")),
        }
    }

    /// The driver's count of undecodable samples on the command inputs so far (summary, diagnostics).
    pub fn set_undecodable(&mut self, n: u64) {
        self.counters.undecodable = n;
    }

    /// Real time: an arrival on input `idx` at `now_mono_ns` (the driver's monotonic clock, 0 at the
    /// loop's start = t_0's scheduled time), for the figures ([`crate::realtime`]).
    pub fn arrive(&mut self, idx: usize, m: Box<dyn Any + Send>, now_mono_ns: i64) -> Result<(), String> {
        let stamp = match self.inputs.get_mut(idx) {
            Some(i) => i.push(m)?,
            None => return Err(format!("no command input {idx}")),
        };
        // Its t_k: on the grid of the ticks published so far, else unmatched.
        let t = stamp - self.stamp_offset_ns;
        let tick = (t >= 0 && t <= self.t_ns() && t % self.per.publish_ns == 0).then(|| (t / self.per.publish_ns, t));
        let Some(r) = self.rt_inputs.get_mut(idx) else { return Ok(()) };
        // Answers to states older than the input's first arrival by more than a period were queued
        // before the link worked (discovery): start-up backlog, counted apart from late ones.
        let first = *r.first_arrival_ns.get_or_insert(now_mono_ns);
        match tick {
            Some((_, t)) if t + self.per.command_ns < first => self.rt.backlog += 1,
            _ => self.rt.arrived(tick, now_mono_ns, self.per.command_ns),
        }
        r.newest_t_ns = tick.map(|(_, t)| t);
        Ok(())
    }

    /// Real time: this tick starts at `now_mono_ns` (its scheduled time is t_k).
    pub fn tick_started(&mut self, now_mono_ns: i64) {
        self.rt.tick_started(self.t_ns(), now_mono_ns);
    }

    /// Real time: this tick's outputs went out at `now_mono_ns`.
    pub fn published(&mut self, now_mono_ns: i64) {
        self.rt.published(self.k, now_mono_ns);
    }

    /// Real time: this tick's work (outputs, apply, integration) is done at `now_mono_ns`.
    pub fn tick_done(&mut self, now_mono_ns: i64) {
        self.rt.tick_done(now_mono_ns);
    }

    /// The real-time figures so far.
    pub fn realtime(&self) -> &PlantRt {
        &self.rt
    }

    /// Lockstep: has every input a command stamped `stamp_ns` queued?
    pub fn ready(&self, stamp_ns: i64) -> bool {
        self.inputs.iter().all(|i| i.has(stamp_ns))
    }

    /// Lockstep: the wait for this tick's commands ran out of `lockstep.timeout_s`.
    pub fn timed_out(&mut self) {
        self.counters.timeouts += 1;
    }

    /// Lockstep: applies each input's command stamped `stamp_ns` (the safe command for a missing or
    /// refused one); returns what to log.
    pub fn apply_tick(&mut self, stamp_ns: i64) -> Vec<LogLine> {
        let safe = self.lp.lockstep.safe_command;
        let t_s = self.t_ns() as f64 * 1e-9;
        let mut logs = Vec::new();
        for i in self.inputs.iter_mut() {
            match i.apply_tick(&mut self.plant, stamp_ns, safe) {
                Applied::Ok => {}
                Applied::Missing => logs.push(LogLine::Warn(format!(
                    "no command stamped t = {t_s:.6} s on {} within {} s; applying {safe:?} (timeouts so far: {})",
                    i.topic(),
                    self.lp.lockstep.timeout_s,
                    self.counters.timeouts
                ))),
                Applied::Refused(why) => {
                    self.counters.rejected += 1;
                    if let Some(l) = refusal_log(self.counters.rejected, i.topic(), t_s, &why, safe) {
                        logs.push(l);
                    }
                }
            }
        }
        logs.extend(self.plant.drain_logs());
        logs
    }

    /// Real time: applies every command that arrived, in order, then the watchdog: an input whose
    /// newest command arrived more than `realtime.max_command_age_periods` command periods before
    /// `now_mono_ns` (the driver's monotonic clock; the arrivals were taken just before this call)
    /// gets `realtime.watchdog_command`, is counted, and is logged when it goes stale and when a
    /// fresh command returns. Returns what to log.
    pub fn apply_arrivals(&mut self, now_mono_ns: i64) -> Vec<LogLine> {
        let safe = self.lp.lockstep.safe_command;
        let t_s = self.t_ns() as f64 * 1e-9;
        let max_age_ns = (self.lp.realtime.max_command_age_periods * self.per.command_ns as f64).round() as i64;
        let wd = self.lp.realtime.watchdog_command;
        let command_tick = self.t_ns() % self.per.command_ns == 0;
        let mut logs = Vec::new();
        for ((i, f), r) in self.inputs.iter_mut().zip(self.freshness.iter_mut()).zip(self.rt_inputs.iter_mut()) {
            let (refused, arrived) = i.apply_all(&mut self.plant, safe);
            if arrived {
                r.fresh = true;
                r.in_effect_t_ns = r.newest_t_ns;
            }
            if command_tick {
                // Counted from the input's first command on, that tick included.
                r.armed |= r.fresh;
                if r.armed {
                    self.rt.command_tick(r.fresh, r.in_effect_t_ns, now_mono_ns);
                }
                r.fresh = false;
            }
            for why in refused {
                self.counters.rejected += 1;
                if let Some(l) = refusal_log(self.counters.rejected, i.topic(), t_s, &why, safe) {
                    logs.push(l);
                }
            }
            if arrived {
                f.last_arrival_ns = Some(now_mono_ns);
                if let Some(since) = f.stale_since_ns.take() {
                    if std::mem::take(&mut f.logged) {
                        logs.push(LogLine::Info(format!(
                            "fresh command on {} at t = {t_s:.6} s after {:.3} s stale: watchdog cleared",
                            i.topic(),
                            (now_mono_ns - since) as f64 * 1e-9
                        )));
                    }
                }
            } else if let Some(last) = f.last_arrival_ns.filter(|&last| now_mono_ns - last > max_age_ns) {
                i.apply_safe(&mut self.plant, wd);
                self.counters.stale_ticks += 1;
                let age_s = (now_mono_ns - last) as f64 * 1e-9;
                let why = |what: String| {
                    LogLine::Warn(format!(
                        "watchdog: {what}: newest command on {} is {age_s:.3} s old at t = {t_s:.6} s (max {} periods = {:.3} s); \
                         applying {wd:?} until a fresh one arrives",
                        i.topic(),
                        self.lp.realtime.max_command_age_periods,
                        max_age_ns as f64 * 1e-9
                    ))
                };
                if f.stale_since_ns.is_none() {
                    f.stale_since_ns = Some(now_mono_ns);
                    self.counters.watchdog_trips += 1;
                    // Late samples trip it often on a busy host: log trips 1, 2, 4, … (all are counted).
                    let n = self.counters.watchdog_trips;
                    if n.is_power_of_two() {
                        f.logged = true;
                        logs.push(why(format!("trip {n} (logged at 1, 2, 4, …)")));
                    }
                } else if !f.logged && now_mono_ns - last > LONG_STALE_PERIODS * max_age_ns {
                    f.logged = true;
                    logs.push(why(format!("trip {} lasts", self.counters.watchdog_trips)));
                }
            }
        }
        logs.extend(self.plant.drain_logs());
        logs
    }

    /// Real time: the inputs the watchdog holds stale now.
    pub fn stale_inputs(&self) -> Vec<&str> {
        self.inputs.iter().zip(&self.freshness).filter(|(_, f)| f.stale_since_ns.is_some()).map(|(i, _)| i.topic()).collect()
    }

    /// Integrates to t_{k+1}: publish period / plant period steps of the plant period.
    pub fn advance(&mut self) -> Result<(), String> {
        let substeps = self.per.publish_ns / self.per.plant_ns;
        let dt_s = self.per.plant_ns as f64 * 1e-9;
        for _ in 0..substeps {
            self.plant.step(dt_s).map_err(|e| format!("plant step at t = {:.6} s failed: {e}", self.t_ns() as f64 * 1e-9))?;
        }
        self.counters.ticks += 1;
        self.k += 1;
        Ok(())
    }

    /// The `/diagnostics` message: the loop's counters, stamped `stamp_ns`.
    pub fn diagnostics(&self, stamp_ns: i64, node: &str, sim_per_wall: f64) -> DiagnosticArray {
        let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
        let c = &self.counters;
        let stale = self.stale_inputs();
        // ERROR while the watchdog holds an input (REP 107 levels: 0 OK, 1 WARN, 2 ERROR).
        let level = if !stale.is_empty() {
            2
        } else if c.timeouts > 0 || c.rejected > 0 || c.undecodable > 0 || c.publish_failures > 0 {
            1
        } else {
            0
        };
        let message = match level {
            0 => "ok".to_string(),
            1 => "controller answers missing or rejected".to_string(),
            _ => format!("watchdog: no fresh command on {} (applying {:?})", stale.join(", "), self.lp.realtime.watchdog_command),
        };
        let mut values = vec![
            kv("ticks", c.ticks.to_string()),
            kv("command_timeouts", c.timeouts.to_string()),
            kv("rejected_commands", c.rejected.to_string()),
            kv("publish_failures", c.publish_failures.to_string()),
            kv("stale_command_ticks", c.stale_ticks.to_string()),
            kv("watchdog_trips", c.watchdog_trips.to_string()),
            kv("sim_seconds_per_wall_second", format!("{sim_per_wall:.3}")),
        ];
        // Only when there is bad input or in real time: clean lockstep bags stay as they were.
        if self.lp.mode == Mode::Realtime || c.undecodable > 0 {
            values.insert(3, kv("undecodable_samples", c.undecodable.to_string()));
        }
        // Real time only: lockstep bags record `/diagnostics` and stay as they were.
        if self.lp.mode == Mode::Realtime {
            values.extend(self.rt.key_values().into_iter().map(|(k, v)| KeyValue { key: k, value: v }));
        }
        DiagnosticArray {
            header: Header { stamp: ns_to_time(stamp_ns), frame_id: String::new() },
            status: vec![DiagnosticStatus { level, name: format!("{node}: lockstep"), message, hardware_id: node.to_string(), values }],
        }
    }

    /// Simulated time so far, s.
    pub fn simulated_s(&self) -> f64 {
        self.t_ns() as f64 * 1e-9
    }

    /// The run summary: `wall` (the driver's wall-clock figures), the loop's counts, then the plant's
    /// own figures (a plant key replaces a loop key of the same name).
    pub fn summary(&self, wall: Map<String, Json>) -> Json {
        let mut m = wall;
        m.insert("simulated_s".into(), json!(self.simulated_s()));
        m.insert("command_timeouts".into(), json!(self.counters.timeouts));
        m.insert("rejected_commands".into(), json!(self.counters.rejected));
        m.insert("undecodable_samples".into(), json!(self.counters.undecodable));
        m.insert("publish_failures".into(), json!(self.counters.publish_failures));
        if self.lp.mode == Mode::Realtime {
            m.insert("stale_command_ticks".into(), json!(self.counters.stale_ticks));
            m.insert("watchdog_trips".into(), json!(self.counters.watchdog_trips));
            m.insert("realtime".into(), self.rt.summary());
        }
        m.insert("finished".into(), json!(self.finished));
        if let Json::Object(extra) = self.plant.summary() {
            m.extend(extra);
        }
        Json::Object(m)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking
mod tests {
    use super::*;
    use tendon_msgs::msg::{SeaCommand, SeaState};

    /// x' = u: a command applied for a tick moves x by u · (publish period).
    #[derive(Debug)]
    struct Integrator {
        x: f64,
        u: f64,
        steps: u64,
        state: Out<SeaState>,
        stop_at_x: f64,
    }

    #[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
    struct Params {
        mode: Mode,
        plant_rate_hz: f64,
        publish_rate_hz: f64,
        command_rate_hz: f64,
        clock_rate_hz: f64,
        sim_duration_s: f64,
        lockstep: LockstepParams,
        realtime: RealtimeLoopParams,
        stop_at_x: f64,
    }
    impl Default for Params {
        fn default() -> Self {
            Params {
                mode: Mode::Lockstep,
                plant_rate_hz: 5000.0,
                publish_rate_hz: 1000.0,
                command_rate_hz: 500.0,
                clock_rate_hz: 100.0,
                sim_duration_s: 0.01,
                lockstep: LockstepParams::default(),
                realtime: RealtimeLoopParams::default(),
                stop_at_x: f64::INFINITY,
            }
        }
    }
    impl PlantParams for Params {
        fn loop_params(&self) -> LoopParams {
            crate::loop_params!(self)
        }
        fn validate(&self) -> Result<(), String> {
            if self.stop_at_x.is_nan() {
                return Err("stop_at_x is NaN".into());
            }
            Ok(())
        }
    }

    impl Integrator {
        fn apply(&mut self, c: &SeaCommand) -> Result<(), String> {
            if !c.motor_command_v.is_finite() {
                return Err(format!("non-finite {}", c.motor_command_v));
            }
            self.u = c.motor_command_v;
            Ok(())
        }
        fn safe(&mut self, s: SafeCommand) {
            if s == SafeCommand::Zero {
                self.u = 0.0;
            }
        }
    }

    impl Plant for Integrator {
        type Params = Params;
        fn new<B: Backend>(p: &Params, b: &mut Binder<'_, Self, B>) -> Result<Self, String> {
            let state = b.output::<SeaState>("state")?;
            b.command::<SeaCommand>("command", Self::apply, Self::safe)?;
            Ok(Integrator { x: 0.0, u: 0.0, steps: 0, state, stop_at_x: p.stop_at_x })
        }
        fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String> {
            out.publish(&self.state, SeaState { header: tick.header("j"), output_position_m: self.x, ..SeaState::default() });
            Ok(())
        }
        fn step(&mut self, dt_s: f64) -> Result<(), String> {
            self.x += self.u * dt_s;
            self.steps += 1;
            Ok(())
        }
        fn finished(&self) -> Option<String> {
            (self.x >= self.stop_at_x).then(|| format!("x = {}", self.x))
        }
        fn summary(&self) -> Json {
            json!({ "final_x": self.x, "simulated_s": "the plant's" })
        }
    }

    fn cmd(t_ns: i64, u: f64) -> Box<dyn Any + Send> {
        let mut c = SeaCommand { motor_command_v: u, ..SeaCommand::default() };
        c.header.stamp = ns_to_time(t_ns);
        Box::new(c)
    }

    fn engine(p: Params) -> (PlantEngine<Integrator>, Recorded) {
        let mut rec = Recorded::default();
        let e = PlantEngine::<Integrator>::new(&p, &mut rec).expect("engine");
        (e, rec)
    }

    const MS: i64 = 1_000_000;

    #[test]
    fn declares_its_topics_and_checks_the_loop_before_the_node() {
        let (e, rec) = engine(Params::default());
        assert_eq!(rec.outputs, ["state"]);
        assert_eq!(rec.inputs, ["command"]);
        assert_eq!(e.periods(), Periods { plant_ns: 200_000, publish_ns: MS, command_ns: 2 * MS, clock_ns: 10 * MS });
        let bad = |p: Params| PlantEngine::<Integrator>::new(&p, &mut Recorded::default()).map(|_| ()).unwrap_err();
        // No silent 1 kHz fallback: a bad rate is an error naming it.
        assert_eq!(bad(Params { plant_rate_hz: 0.0, ..Params::default() }), "plant_rate_hz must be finite and > 0, got 0");
        assert_eq!(bad(Params { publish_rate_hz: f64::NAN, ..Params::default() }), "publish_rate_hz must be finite and > 0, got NaN");
        assert_eq!(bad(Params { command_rate_hz: 300.0, ..Params::default() }), "command_rate_hz 300 must divide publish_rate_hz 1000");
        assert_eq!(
            bad(Params { plant_rate_hz: 0.0, stop_at_x: f64::NAN, ..Params::default() }),
            "plant_rate_hz must be finite and > 0, got 0",
            "the loop is checked first"
        );
        assert_eq!(bad(Params { stop_at_x: f64::NAN, ..Params::default() }), "stop_at_x is NaN");
    }

    #[test]
    fn lockstep_applies_the_command_stamped_t_k_for_the_whole_tick_in_substeps() {
        let (mut e, _) = engine(Params::default());
        assert!(e.waits(), "t = 0 is a command tick");
        assert!(!e.ready(0));
        e.push(0, cmd(0, 2.0)).expect("push");
        e.push(0, cmd(2 * MS, 9.0)).expect("push"); // for a later tick: stays queued
        assert!(e.ready(0));
        assert!(e.apply_tick(0).is_empty());
        assert_eq!(e.plant().u, 2.0);
        e.advance().expect("step");
        // 5 sub-steps of 0.2 ms at u = 2: x = 2 · 1 ms.
        assert_eq!(e.plant().steps, 5);
        assert!((e.plant().x - 2e-3).abs() < 1e-15, "x = {}", e.plant().x);
        // t = 1 ms is not a command tick (500 Hz): u holds, no wait.
        assert_eq!(e.t_ns(), MS);
        assert!(!e.waits());
        e.advance().expect("step");
        assert!((e.plant().x - 4e-3).abs() < 1e-15);
        assert!(e.waits());
        assert!(e.ready(2 * MS), "the early command is still queued");
        assert_eq!(e.counters().ticks, 2);
    }

    #[test]
    fn a_missing_command_takes_the_safe_path_zero_or_hold_last() {
        for (safe, u_after) in [(SafeCommand::Zero, 0.0), (SafeCommand::HoldLast, 3.0)] {
            let p = Params {
                command_rate_hz: 1000.0,
                lockstep: LockstepParams { safe_command: safe, ..LockstepParams::default() },
                ..Params::default()
            };
            let (mut e, _) = engine(p);
            e.push(0, cmd(0, 3.0)).expect("push");
            e.apply_tick(0);
            e.advance().expect("step");
            // Nothing for t = 1 ms: the driver timed out.
            assert!(!e.ready(MS));
            e.timed_out();
            let logs = e.apply_tick(MS);
            assert_eq!(e.plant().u, u_after, "{safe:?}");
            assert_eq!(e.counters().timeouts, 1);
            assert_eq!(
                logs,
                [LogLine::Warn(format!("no command stamped t = 0.001000 s on command within 1 s; applying {safe:?} (timeouts so far: 1)"))]
            );
        }
    }

    #[test]
    fn a_non_finite_command_is_refused_counted_and_the_safe_command_applies() {
        let p = Params { lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() }, ..Params::default() };
        let (mut e, _) = engine(p);
        e.push(0, cmd(0, 1.0)).expect("push");
        e.apply_tick(0);
        e.advance().expect("step");
        e.advance().expect("step");
        e.push(0, cmd(2 * MS, f64::NAN)).expect("push");
        let logs = e.apply_tick(2 * MS);
        assert_eq!(e.plant().u, 0.0);
        assert_eq!(e.counters().rejected, 1);
        assert_eq!(
            logs,
            [LogLine::Warn(
                "refused command on command at t = 0.002000 s (non-finite NaN); applying Zero (1 refused so far, logged at 1, 2, 4, ...)"
                    .into()
            )]
        );
        let d = e.diagnostics(2 * MS, "/plant", 1.0);
        assert_eq!(d.status[0].level, 1);
        assert_eq!(d.status[0].values[2].value, "1");
    }

    #[test]
    fn stale_commands_are_dropped_and_the_outputs_carry_t_k() {
        let (mut e, _) = engine(Params::default());
        e.push(0, cmd(0, 1.0)).expect("push");
        e.apply_tick(0);
        e.advance().expect("step");
        e.advance().expect("step");
        // A late answer for t = 0 and the one for t = 2 ms: only the latter applies.
        e.push(0, cmd(0, 7.0)).expect("push");
        e.push(0, cmd(2 * MS, 4.0)).expect("push");
        e.apply_tick(2 * MS);
        assert_eq!(e.plant().u, 4.0);
        let out = e.outputs(2 * MS).expect("outputs");
        assert_eq!(out.len(), 1);
        let s = out[0].1.downcast_ref::<SeaState>().expect("a SeaState");
        assert_eq!(crate::time_to_ns(&s.header.stamp), 2 * MS);
        assert!((s.output_position_m - 2e-3).abs() < 1e-15);
    }

    #[test]
    fn real_time_applies_every_arrival_in_order() {
        let p = Params { mode: Mode::Realtime, ..Params::default() };
        let (mut e, _) = engine(p);
        assert!(!e.waits());
        e.push(0, cmd(123, 1.0)).expect("push");
        e.push(0, cmd(5, f64::INFINITY)).expect("push");
        e.push(0, cmd(7, 6.0)).expect("push");
        let logs = e.apply_arrivals(0);
        assert_eq!(e.plant().u, 6.0, "the newest arrival wins, whatever its stamp");
        assert_eq!(logs.len(), 1);
        assert_eq!(e.counters().rejected, 1);
        assert!(e.apply_arrivals(0).is_empty());
    }

    /// A rogue writer flooding NaN commands (real time, safe command `hold_last`): every one is
    /// refused and counted, the last good command stays, only refusals 1, 2, 4, 8 are logged, and
    /// the refusals do not feed the watchdog: 3 periods after the last good command it trips.
    #[test]
    fn refused_commands_keep_the_last_good_one_are_logged_sparsely_and_do_not_feed_the_watchdog() {
        const MS: i64 = 1_000_000;
        let p = Params { mode: Mode::Realtime, command_rate_hz: 1000.0, ..Params::default() };
        let (mut e, _) = engine(p);
        e.push(0, cmd(0, 2.0)).expect("push");
        assert!(e.apply_arrivals(0).is_empty());
        let mut refusals_logged = 0;
        let mut watchdog_logged = 0;
        for k in 1..=10 {
            e.push(0, cmd(0, f64::NAN)).expect("push");
            for l in e.apply_arrivals(k * MS) {
                match l {
                    LogLine::Warn(w) if w.starts_with("refused command") => refusals_logged += 1,
                    LogLine::Warn(w) if w.starts_with("watchdog") => watchdog_logged += 1,
                    other => panic!("unexpected {other:?}"),
                }
            }
            if k <= 3 {
                assert_eq!(e.plant().u, 2.0, "{k} ms: the last good command holds");
            } else {
                assert_eq!(e.plant().u, 0.0, "{k} ms: only NaN for > 3 ms: the watchdog's zero");
            }
        }
        assert_eq!(e.counters().rejected, 10);
        assert_eq!(refusals_logged, 4, "1, 2, 4, 8");
        assert_eq!((e.counters().watchdog_trips, watchdog_logged), (1, 1));
        e.set_undecodable(3);
        let d = e.diagnostics(0, "p", 1.0);
        assert!(d.status[0].values.iter().any(|kv| kv.key == "undecodable_samples" && kv.value == "3"));
        assert_eq!(e.summary(Map::new())["undecodable_samples"], 3);
    }

    /// The watchdog on a fake monotonic clock: command period 2 ms (500 Hz), max age 3 periods =
    /// 6 ms. Within 6 ms of the last arrival the command holds; beyond it the safe command (zero)
    /// applies every tick, counted once as a trip, `/diagnostics` is ERROR naming the input; a fresh
    /// command clears it (back to OK) and applies. Age is the arrival's, not the stamp's: a command
    /// stamped an hour ago that just arrived is fresh.
    #[test]
    fn real_time_watchdog_zeroes_a_stale_command_until_a_fresh_one_arrives() {
        const MS: i64 = 1_000_000;
        let p = Params { mode: Mode::Realtime, sim_duration_s: 1.0, ..Params::default() };
        let (mut e, _) = engine(p);
        // Not armed before the first command: the plant runs on its initial zero.
        assert!(e.apply_arrivals(-100 * MS).is_empty());
        assert_eq!(e.counters().watchdog_trips, 0);
        e.push(0, cmd(0, 2.0)).expect("push");
        assert!(e.apply_arrivals(0).is_empty());
        assert_eq!(e.plant().u, 2.0);
        for now in [1, 3, 6] {
            assert!(e.apply_arrivals(now * MS).is_empty(), "{now} ms: not yet stale");
            assert_eq!(e.plant().u, 2.0);
        }
        assert_eq!(e.diagnostics(0, "p", 1.0).status[0].level, 0);
        let logs = e.apply_arrivals(7 * MS);
        assert_eq!(e.plant().u, 0.0, "7 ms > 6 ms: the watchdog's zero");
        assert!(
            matches!(&logs[..], [LogLine::Warn(w)] if w.contains("watchdog") && w.contains("command") && w.contains("0.007 s old")),
            "{logs:?}"
        );
        assert!(e.apply_arrivals(8 * MS).is_empty(), "logged once per episode");
        assert_eq!((e.counters().stale_ticks, e.counters().watchdog_trips), (2, 1));
        let d = e.diagnostics(0, "p", 1.0);
        assert_eq!(d.status[0].level, 2);
        assert!(d.status[0].message.contains("command"), "{}", d.status[0].message);
        assert_eq!(e.stale_inputs(), vec!["command"]);
        // A fresh arrival with an ancient stamp (another host's wall clock): fresh by arrival.
        e.push(0, cmd(-3_600_000 * MS, 5.0)).expect("push");
        let logs = e.apply_arrivals(20 * MS);
        assert_eq!(e.plant().u, 5.0);
        assert!(matches!(&logs[..], [LogLine::Info(i)] if i.contains("watchdog cleared") && i.contains("0.013 s stale")), "{logs:?}");
        assert_eq!(e.diagnostics(0, "p", 1.0).status[0].level, 0);
        assert!(e.stale_inputs().is_empty());
        assert!(e.apply_arrivals(26 * MS).is_empty(), "6 ms after the fresh one: still fresh");
        e.apply_arrivals(27 * MS);
        assert_eq!((e.plant().u, e.counters().watchdog_trips), (0.0, 2));
        let s = e.summary(Map::new());
        assert_eq!((s["stale_command_ticks"].as_u64(), s["watchdog_trips"].as_u64()), (Some(3), Some(2)));
        // Trips are logged at 1, 2, 4, …: trip 2 and its end were; trip 3 is counted silently until it
        // lasts 10 maximum ages (a dead sender, not a late sample), then logged once, and its end too.
        e.push(0, cmd(0, 1.0)).expect("push");
        assert!(matches!(&e.apply_arrivals(30 * MS)[..], [LogLine::Info(i)] if i.contains("watchdog cleared")));
        assert!(e.apply_arrivals(37 * MS).is_empty(), "trip 3: counted, not logged");
        assert_eq!(e.counters().watchdog_trips, 3);
        assert!(e.apply_arrivals(90 * MS).is_empty(), "60 ms old: not yet 10 maximum ages");
        let logs = e.apply_arrivals(91 * MS);
        assert!(matches!(&logs[..], [LogLine::Warn(w)] if w.contains("trip 3 lasts") && w.contains("0.061 s old")), "{logs:?}");
        assert!(e.apply_arrivals(100 * MS).is_empty(), "logged once");
        e.push(0, cmd(0, 1.0)).expect("push");
        assert!(matches!(&e.apply_arrivals(110 * MS)[..], [LogLine::Info(i)] if i.contains("after 0.073 s stale")));
    }

    /// The real-time figures through the engine, at 1 kHz with commands at 1 kHz, on a scripted
    /// monotonic clock (wall stamps start at an epoch of 1.7e18 ns): every tick starts 10 µs late and is
    /// done 40 µs later; the answer to t_j arrives 300 µs after t_j (285 µs after its state went out),
    /// except t_5's (at t_5 + 1.2 ms: late, applied at tick 7), t_8's (never) and t_19's (after the
    /// end); at tick 12 a command with an off-grid stamp arrives too (unmatched).
    #[test]
    fn real_time_figures_count_late_missing_and_ages_through_the_engine() {
        const US: i64 = 1_000;
        const EPOCH: i64 = 1_700_000_000 * 1_000_000_000;
        let p = Params { mode: Mode::Realtime, command_rate_hz: 1000.0, sim_duration_s: 1.0, ..Params::default() };
        let (mut e, _) = engine(p);
        let arrival = |j: i64| match j {
            5 => Some(5 * MS + 1200 * US),
            8 => None,
            _ => Some(j * MS + 300 * US),
        };
        let mut drained = 0i64;
        for k in 0..20i64 {
            let start = k * MS + 10 * US;
            e.tick_started(start);
            e.outputs(EPOCH + k * MS).expect("outputs");
            e.published(start + 5 * US);
            let apply_at = start + 20 * US;
            // Answers that came before this tick's apply, in stamp order.
            while drained < k {
                match arrival(drained) {
                    Some(at) if at <= apply_at => e.arrive(0, cmd(EPOCH + drained * MS, 1.0), at).expect("arrive"),
                    Some(_) => break,
                    None => {}
                }
                drained += 1;
            }
            if k == 12 {
                e.arrive(0, cmd(EPOCH + 12 * MS + 1, 1.0), start + 15 * US).expect("arrive");
            }
            e.apply_arrivals(apply_at);
            e.advance().expect("advance");
            e.tick_done(start + 40 * US);
        }
        let rt = e.realtime();
        // t_0..t_18 answered but for t_8: 18 matched; t_5's 1.2 ms > one period.
        assert_eq!((rt.commands, rt.late, rt.unmatched), (18, 1, 1));
        // Command ticks from tick 1 (t_0's answer) to 19: 19; nothing fresh at tick 6 (t_5 still on
        // its way) and tick 9 (t_8 lost).
        assert_eq!((rt.command_ticks, rt.missing), (19, 2));
        let s = e.summary(Map::new());
        let r = &s["realtime"];
        assert_eq!(r["late_commands"], json!(1));
        assert!((r["late_fraction"].as_f64().expect("late") - 1.0 / 18.0).abs() < 1e-12);
        assert!((r["missing_fraction"].as_f64().expect("missing") - 2.0 / 19.0).abs() < 1e-12);
        assert_eq!((r["tick_jitter"]["count"].clone(), r["tick_jitter"]["max_us"].clone()), (json!(20), json!(10.0)));
        assert_eq!((r["compute"]["p50_us"].clone(), r["compute"]["max_us"].clone()), (json!(40.0), json!(40.0)));
        assert_eq!(r["command_round_trip"]["count"], json!(18));
        assert_eq!(r["command_round_trip"]["p50_us"], json!(285.0));
        assert_eq!(r["command_round_trip"]["max_us"], json!(1185.0));
        // Age at apply (t_k + 30 µs) of the command in effect: t_{k−1}'s, 1030 µs; ticks 6 and 9 hold
        // t_{k−2}'s (2030 µs); tick 12's newest is the unmatched one (no age): 18 samples.
        assert_eq!(r["command_age"]["count"], json!(18));
        assert_eq!(r["command_age"]["p50_us"], json!(1030.0));
        assert_eq!(r["command_age"]["max_us"], json!(2030.0));
        // Real time only: the same figures as /diagnostics key-values.
        let d = e.diagnostics(EPOCH, "p", 1.0);
        let kv = |k: &str| d.status[0].values.iter().find(|v| v.key == k).map(|v| v.value.clone());
        assert_eq!((kv("late_commands"), kv("missing_commands")), (Some("1".into()), Some("2".into())));
        assert_eq!(kv("command_age.p50_us"), Some("1030.0".into()));
        assert_eq!(r["backlog_commands"], json!(0));

        // Start-up backlog: the input's first arrival (at 5.5 ms) brings answers to t_1 and t_2, queued
        // while the link was matching: backlog, not late; t_5's (0.5 ms after the first) counts.
        let p = Params { mode: Mode::Realtime, command_rate_hz: 1000.0, sim_duration_s: 1.0, ..Params::default() };
        let (mut e, _) = engine(p);
        for k in 0..6 {
            e.outputs(EPOCH + k * MS).expect("outputs");
            if k < 5 {
                e.advance().expect("advance");
            }
        }
        for j in [1, 2, 5] {
            e.arrive(0, cmd(EPOCH + j * MS, 1.0), 5 * MS + 500 * US).expect("arrive");
        }
        assert_eq!((e.realtime().backlog, e.realtime().commands, e.realtime().late), (2, 1, 0));
    }

    /// `watchdog_command: hold_last` keeps the last command (count and report only); a maximum age
    /// of 0 or NaN is refused.
    #[test]
    fn real_time_watchdog_hold_last_and_bad_ages() {
        const MS: i64 = 1_000_000;
        let rt = RealtimeLoopParams { watchdog_command: SafeCommand::HoldLast, ..RealtimeLoopParams::default() };
        let (mut e, _) = engine(Params { mode: Mode::Realtime, realtime: rt, ..Params::default() });
        e.push(0, cmd(0, 2.0)).expect("push");
        e.apply_arrivals(0);
        e.apply_arrivals(100 * MS);
        assert_eq!((e.plant().u, e.counters().watchdog_trips), (2.0, 1));
        for bad in [0.0, -1.0, f64::NAN, 2e6] {
            let rt = RealtimeLoopParams { max_command_age_periods: bad, ..RealtimeLoopParams::default() };
            let err = PlantEngine::<Integrator>::new(&Params { realtime: rt, ..Params::default() }, &mut Recorded::default()).unwrap_err();
            assert!(err.contains("max_command_age_periods"), "{bad}: {err}");
        }
    }

    #[test]
    fn the_run_ends_at_sim_duration_or_when_the_plant_is_finished() {
        let (mut e, _) = engine(Params { sim_duration_s: 0.002, command_rate_hz: 1000.0, ..Params::default() });
        let mut ends = Vec::new();
        for k in 0..5 {
            if let Some(end) = e.end() {
                ends.push((k, end));
                break;
            }
            e.push(0, cmd(e.t_ns(), 0.0)).expect("push");
            e.apply_tick(e.t_ns());
            e.advance().expect("step");
        }
        assert_eq!(ends, [(2, End::Duration)], "t = 2 ms is published, then the run ends");

        let (mut e, _) = engine(Params { sim_duration_s: 0.0, command_rate_hz: 1000.0, stop_at_x: 2.5e-3, ..Params::default() });
        let mut k = 0;
        let why = loop {
            if let Some(End::Finished(why)) = e.end() {
                break why;
            }
            e.push(0, cmd(e.t_ns(), 1.0)).expect("push");
            e.apply_tick(e.t_ns());
            e.advance().expect("step");
            k += 1;
            assert!(k < 10, "never finished");
        };
        assert_eq!(k, 3, "x = 1 mm per tick reaches 2.5 mm after 3 ticks");
        assert!(why.starts_with("x = 0.003"), "{why}");
        let s = e.summary(Map::new());
        assert_eq!(s["finished"], json!(why));
        assert_eq!(s["command_timeouts"], json!(0));
        assert_eq!(s["simulated_s"], json!("the plant's"), "a plant key replaces the loop's");
        assert!((s["final_x"].as_f64().unwrap_or(0.0) - 3e-3).abs() < 1e-15);
    }

    #[test]
    fn clock_ticks_at_its_own_rate() {
        let (mut e, _) = engine(Params { command_rate_hz: 1000.0, ..Params::default() });
        let mut clock = Vec::new();
        for _ in 0..25 {
            if e.clock_due() {
                clock.push(e.t_ns() / MS);
            }
            e.push(0, cmd(e.t_ns(), 0.0)).expect("push");
            e.apply_tick(e.t_ns());
            e.advance().expect("step");
        }
        assert_eq!(clock, [0, 10, 20]);
    }
}
