//! The one way to write a controller node.
//!
//! A node implements [`Controller`]: it declares its inputs and outputs in [`Controller::new`] (through
//! a [`Binder`]), and answers each tick in [`Controller::update`], a pure function of the tick, the
//! driving state and its inputs ([`Io`]). The [`Engine`] owns the rest and is the same for every node:
//! the tick grid, the lockstep match of upstream inputs stamped t_k (held between the upstream's own
//! ticks), the [`crate::policy`] for missing, late, non-finite and out-of-range input, the safe output
//! on a failed update, the counters and the summary. The DDS driver (`tendon_runtime::controller`) only
//! moves messages between topics and the engine, so an engine test here is a test of every node.

use std::{any::Any, collections::BTreeMap, collections::VecDeque, fmt, marker::PhantomData};

use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use serde_json::{json, Map, Value as Json};
use tendon_msgs::std_msgs::msg::Header;

use crate::{
    lockstep::{is_tick, period_ns, Due, TickGrid, MAX_RATE_HZ},
    policy::{non_finite_field, worth_logging, Fault, InputCounters, Policy},
    Headed, Msg, Stamped,
};

// ---------------------------------------------------------------------------------------------
// Parameters every controller has
// ---------------------------------------------------------------------------------------------

/// The runtime's parameters, served beside the node's own under the same names in every node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RunParams {
    /// Control rate, Hz: one answer per period, counted from the first state (the period is rounded
    /// to whole ns, at least 1 ns).
    #[schemars(range(max = MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0))]
    pub rate_hz: f64,
    /// Lockstep (reliable QoS, wait for inputs stamped t_k) or real time (best-effort, newest input).
    /// The QoS is fixed when the node starts.
    #[schemars(extend("readOnly" = true))]
    pub lockstep: bool,
    /// Wait this long (wall) for the plant and the node's peers before giving up, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub startup_timeout_s: f64,
    /// Chained lockstep: wait this long (wall) for an upstream input stamped t_k, then apply its policy, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub upstream_timeout_s: f64,
    /// Per input (the driving `state` included): what to use when it is missing or bad.
    pub inputs: BTreeMap<String, InputParams>,
    /// Real-time accounting (unused in lockstep).
    pub realtime: RealtimeParams,
}

/// One input's policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InputParams {
    /// What a tick uses when this input is missing, non-finite or out of range (see `policy`).
    pub policy: Policy,
    /// Upstream inputs: the rate the upstream ticks at, Hz; between its ticks the last value is held.
    /// 0 = it ticks with this node.
    #[schemars(range(min = 0.0))]
    pub rate_hz: f64,
}

/// Real-time hooks: command age and deadline accounting, the watchdog, and the loop thread's
/// scheduling (the same three names as every plant's `realtime.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RealtimeParams {
    /// An answer whose command age (its lateness against the best-case arrival of its state, on this
    /// node's monotonic clock) exceeds this counts as a deadline miss, s (0 = off).
    #[schemars(range(min = 0.0))]
    pub deadline_s: f64,
    /// No state for this long: publish the safe output (stamped with the wall clock), s (0 = off).
    #[schemars(range(min = 0.0))]
    pub watchdog_s: f64,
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

impl Default for RealtimeParams {
    fn default() -> Self {
        RealtimeParams { deadline_s: 0.0, watchdog_s: 0.0, thread_priority: 0, lock_memory: false, cpu_affinity: Vec::new() }
    }
}

impl RealtimeParams {
    /// What the loop thread asks of the OS.
    pub fn sched(&self) -> crate::realtime::SchedRequest {
        crate::realtime::SchedRequest {
            thread_priority: self.thread_priority,
            lock_memory: self.lock_memory,
            cpu_affinity: self.cpu_affinity.clone(),
        }
    }
}

impl RunParams {
    /// Lockstep at `rate_hz`, 30 s start-up, 1 s upstream timeout, a `state` input with policy `safe`.
    pub fn at(rate_hz: f64) -> Self {
        let mut inputs = BTreeMap::new();
        inputs.insert("state".to_string(), InputParams { policy: Policy::Safe, rate_hz: 0.0 });
        RunParams { rate_hz, lockstep: true, startup_timeout_s: 30.0, upstream_timeout_s: 1.0, inputs, realtime: RealtimeParams::default() }
    }

    /// Adds (or replaces) an input's default policy.
    pub fn input(mut self, name: &str, policy: Policy) -> Self {
        self.inputs.insert(name.to_string(), InputParams { policy, rate_hz: 0.0 });
        self
    }

    pub fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        for (k, v) in [("startup_timeout_s", self.startup_timeout_s), ("upstream_timeout_s", self.upstream_timeout_s)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be finite and > 0, got {v}"));
            }
        }
        for (name, i) in &self.inputs {
            if !(i.rate_hz.is_finite() && i.rate_hz >= 0.0) {
                return Err(format!("inputs.{name}.rate_hz must be finite and >= 0 (0 = every tick), got {}", i.rate_hz));
            }
        }
        for (k, v) in [("realtime.deadline_s", self.realtime.deadline_s), ("realtime.watchdog_s", self.realtime.watchdog_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{k} must be finite and >= 0 (0 = off), got {v}"));
            }
        }
        self.realtime.sched().validate()
    }

    /// ns per tick (validated).
    pub fn period_ns(&self) -> Result<i64, String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))
    }
}

/// The node's parameters as served: [`RunParams`] and the node's own struct, side by side under one
/// flat set of names (`rate_hz`, `inputs.state.policy`, `force_loop.kp_v_per_m`, …).
pub struct Served<C: Controller> {
    pub run: RunParams,
    pub node: C::Params,
}

impl<C: Controller> Clone for Served<C> {
    fn clone(&self) -> Self {
        Served { run: self.run.clone(), node: self.node.clone() }
    }
}
impl<C: Controller> fmt::Debug for Served<C> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Served").field("run", &self.run).field("node", &self.node).finish()
    }
}
impl<C: Controller> Default for Served<C> {
    fn default() -> Self {
        Served { run: C::run_defaults(), node: C::Params::default() }
    }
}

const RUN_KEYS: [&str; 6] = ["rate_hz", "lockstep", "startup_timeout_s", "upstream_timeout_s", "inputs", "realtime"];

impl<C: Controller> Serialize for Served<C> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error;
        let mut m = match serde_json::to_value(&self.run).map_err(S::Error::custom)? {
            Json::Object(m) => m,
            _ => return Err(S::Error::custom("run parameters are not an object")),
        };
        match serde_json::to_value(&self.node).map_err(S::Error::custom)? {
            Json::Object(n) => {
                for (k, v) in n {
                    if m.contains_key(&k) {
                        return Err(S::Error::custom(format!("node parameter '{k}' shadows a runtime parameter")));
                    }
                    m.insert(k, v);
                }
            }
            Json::Null => {}
            _ => return Err(S::Error::custom("node parameters are not a struct")),
        }
        Json::Object(m).serialize(s)
    }
}

impl<'de, C: Controller> Deserialize<'de> for Served<C> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let Json::Object(all) = Json::deserialize(d)? else { return Err(D::Error::custom("parameters must be a map")) };
        let (mut run, mut node) = (Map::new(), Map::new());
        for (k, v) in all {
            if RUN_KEYS.contains(&k.as_str()) {
                run.insert(k, v)
            } else {
                node.insert(k, v)
            };
        }
        // Keys the caller left out keep the node's defaults (partial maps come from tests and tools).
        let mut base = match serde_json::to_value(C::run_defaults()).map_err(D::Error::custom)? {
            Json::Object(m) => m,
            _ => Map::new(),
        };
        for (k, v) in run {
            match (base.get_mut(&k), v) {
                (Some(Json::Object(b)), Json::Object(o)) if k == "inputs" || k == "realtime" => {
                    for (ik, iv) in o {
                        match (b.get_mut(&ik), iv) {
                            (Some(Json::Object(bb)), Json::Object(oo)) => bb.extend(oo),
                            (_, iv) => {
                                b.insert(ik, iv);
                            }
                        }
                    }
                }
                (_, v) => {
                    base.insert(k, v);
                }
            }
        }
        let run = serde_json::from_value(Json::Object(base)).map_err(D::Error::custom)?;
        let mut node_base = serde_json::to_value(C::Params::default()).map_err(D::Error::custom)?;
        merge(&mut node_base, Json::Object(node));
        let node = serde_json::from_value(node_base).map_err(D::Error::custom)?;
        Ok(Served { run, node })
    }
}

/// Overlays `over` on `base`, object by object; a tagged enum whose `kind` changes is replaced whole
/// (the other variant's fields would be unknown to it).
fn merge(base: &mut Json, over: Json) {
    match (base, over) {
        (Json::Object(b), Json::Object(o)) => {
            let kind_changes = matches!((b.get("kind"), o.get("kind")), (Some(x), Some(y)) if x != y);
            if kind_changes {
                *b = o;
                return;
            }
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// One flat object: the runtime's properties and the node's, as [`Serialize`] lays them out.
impl<C: Controller> JsonSchema for Served<C> {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        format!("Served_{}", C::NAME).into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let run = RunParams::json_schema(generator).to_value();
        let node = C::Params::json_schema(generator).to_value();
        let mut props = Map::new();
        let mut required = Vec::new();
        for part in [&run, &node] {
            // A struct-wide `readOnly` (a node that reads its parameters once) stays on each of them.
            let read_only = part.get("readOnly") == Some(&Json::Bool(true));
            if let Some(p) = part.get("properties").and_then(Json::as_object) {
                // The node's own keys never shadow the runtime's (Serialize refuses that too).
                for (k, v) in p {
                    let mut v = v.clone();
                    if let (true, Some(m)) = (read_only, v.as_object_mut()) {
                        m.insert("readOnly".into(), Json::Bool(true));
                    }
                    props.entry(k.clone()).or_insert(v);
                }
            }
            // The node's own limits on a runtime parameter (a law that needs a lowest rate).
            if std::ptr::eq(part, &run) {
                for (k, extra) in C::run_schema() {
                    if let (Some(Json::Object(p)), Json::Object(e)) = (props.get_mut(k), extra) {
                        if e.contains_key("minimum") {
                            p.remove("exclusiveMinimum");
                        }
                        if e.contains_key("maximum") {
                            p.remove("exclusiveMaximum");
                        }
                        p.extend(e);
                    }
                }
            }
            if let Some(r) = part.get("required").and_then(Json::as_array) {
                required.extend(r.iter().cloned());
            }
        }
        let mut s = json!({ "type": "object", "properties": props, "required": required, "additionalProperties": false });
        if let (Some(d), Some(m)) = (node.get("description"), s.as_object_mut()) {
            m.insert("description".into(), d.clone());
        }
        Schema::try_from(s).unwrap_or_default()
    }
}

impl<C: Controller> Served<C> {
    pub fn validate(&self) -> Result<(), String> {
        self.run.validate()?;
        C::validate(&self.node, &self.run)
    }
}

// ---------------------------------------------------------------------------------------------
// The trait
// ---------------------------------------------------------------------------------------------

/// One tick: the driving state's stamp t_k and what the law needs of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// t_k, ns (the state's stamp; every answer carries it).
    pub t_ns: i64,
    /// The law's step: the period in lockstep, the measured gap in real time.
    pub dt_s: f64,
    /// Seconds since the first state.
    pub elapsed_s: f64,
    /// The state's header, to stamp answers with (`header: tick.header.clone()`).
    pub header: Header,
    /// 0 for the first answered tick.
    pub index: u64,
}

impl Tick {
    /// t_k in seconds (for logs and laws that use absolute time).
    pub fn t_s(&self) -> f64 {
        self.t_ns as f64 / 1e9
    }
}

/// A controller node: a message ↔ law adapter. Everything else is the runtime's.
pub trait Controller: Sized + Send + 'static {
    /// Default node name (a launch config may rename it), e.g. `sea_controller`.
    const NAME: &'static str;
    /// The driving input's topic; its messages set the ticks.
    const STATE_TOPIC: &'static str = "state";
    /// The node's own parameters (units in the names, `deny_unknown_fields`).
    /// `#[derive(JsonSchema)]` declares each one: doc comment = description, `range(..)`, `readOnly`,
    /// `x-unit` (see [`crate::schema`]).
    type Params: Serialize + DeserializeOwned + JsonSchema + Default + Clone + Send + Sync + fmt::Debug + 'static;
    /// The driving state (the plant's, or an upstream node's state topic).
    type State: Msg;

    /// Rate, timeouts and every input's default policy.
    fn run_defaults() -> RunParams;
    /// Says what is wrong with the parameters, with the value and the allowed range.
    fn validate(p: &Self::Params, run: &RunParams) -> Result<(), String>;
    /// The node's own limits on [`RunParams`], as JSON Schema keywords per parameter, so the
    /// declaration says what [`Self::validate`] refuses of them (e.g. `[("rate_hz", json!({"minimum": 20.0}))]`).
    fn run_schema() -> Vec<(&'static str, Json)> {
        Vec::new()
    }
    /// Declares inputs and outputs and builds the law.
    fn new<B: Backend>(p: &Self::Params, run: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String>;
    /// One tick. An `Err` is logged and counted, and the tick is answered with [`Self::safe_output`].
    fn update(&mut self, tick: &Tick, state: &Self::State, io: &mut Io<'_>) -> Result<(), String>;
    /// What to answer when the tick cannot be computed (bad state or input under policy `safe`, a failed
    /// update, the real-time watchdog). `state` is the tick's state as it came (it may hold the very
    /// non-finite or out-of-range value that caused this: check what you use); `None` for the watchdog.
    fn safe_output(&mut self, tick: &Tick, state: Option<&Self::State>, io: &mut Io<'_>);

    /// The node's range check of a state (non-finite values are the runtime's).
    fn check_state(&self, _state: &Self::State) -> Result<(), String> {
        Ok(())
    }
    /// New parameters were accepted (already validated); `Ok(Some(line))` is logged.
    fn params_changed(&mut self, _p: &Self::Params, _run: &RunParams) -> Result<Option<String>, String> {
        Ok(None)
    }
    /// One line said at start-up.
    fn describe(&self) -> String {
        String::new()
    }
    /// The node's own figures for the run summary (merged with the runtime's).
    fn summary(&self) -> Json {
        json!({})
    }
}

// ---------------------------------------------------------------------------------------------
// Inputs and outputs
// ---------------------------------------------------------------------------------------------

/// How an input takes part in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// Chained lockstep: the tick waits for the message stamped t_k (real time: the newest).
    Upstream,
    /// Live commands: every arrival, in order, handed to the next tick.
    Command,
    /// Commands that apply at the first tick t_k ≥ their header stamp (sent ahead = same tick every run).
    CommandAtStamp,
}

/// An input's declaration.
pub struct InputSpec<T> {
    /// Parameter key (`inputs.<name>`) and, unless [`Self::topic`] says otherwise, the topic.
    pub name: &'static str,
    pub topic: String,
    pub kind: InputKind,
    /// The node's range check: `Err(reason)` refuses the message (non-finite values need no check).
    pub check: Option<RangeCheck<T>>,
}

/// A node's range check on an input message: `Err(reason)` refuses it.
pub type RangeCheck<T> = fn(&T) -> Result<(), String>;

impl<T> fmt::Debug for InputSpec<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("InputSpec").field("name", &self.name).field("topic", &self.topic).field("kind", &self.kind).finish()
    }
}

impl<T> InputSpec<T> {
    fn new(name: &'static str, kind: InputKind) -> Self {
        InputSpec { name, topic: name.to_string(), kind, check: None }
    }
    pub fn upstream(name: &'static str) -> Self {
        Self::new(name, InputKind::Upstream)
    }
    pub fn command(name: &'static str) -> Self {
        Self::new(name, InputKind::Command)
    }
    pub fn command_at_stamp(name: &'static str) -> Self {
        Self::new(name, InputKind::CommandAtStamp)
    }
    pub fn topic(mut self, topic: &str) -> Self {
        self.topic = topic.to_string();
        self
    }
    pub fn check(mut self, f: fn(&T) -> Result<(), String>) -> Self {
        self.check = Some(f);
        self
    }
}

/// What an output is for; sets its QoS and whether the start waits for a reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// The tick's answer (stamped t_k): lockstep QoS in lockstep, command QoS in real time; the start
    /// waits for a reader.
    Answer,
    /// Per-tick status beside the answer: the answer's QoS, no wait.
    Status,
    /// Occasional commands to other nodes: command QoS, no wait.
    Event,
}

#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    pub topic: String,
    pub kind: OutputKind,
    pub wait_for_reader: bool,
}

impl OutputSpec {
    pub fn answer(topic: &str) -> Self {
        OutputSpec { topic: topic.into(), kind: OutputKind::Answer, wait_for_reader: true }
    }
    pub fn status(topic: &str) -> Self {
        OutputSpec { topic: topic.into(), kind: OutputKind::Status, wait_for_reader: false }
    }
    pub fn event(topic: &str) -> Self {
        OutputSpec { topic: topic.into(), kind: OutputKind::Event, wait_for_reader: false }
    }
    /// Start only once this output has a reader (or not).
    pub fn wait_for_reader(mut self, wait: bool) -> Self {
        self.wait_for_reader = wait;
        self
    }
}

/// A typed handle to a declared input.
pub struct In<T> {
    idx: usize,
    _t: PhantomData<fn() -> T>,
}
impl<T> Clone for In<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for In<T> {}
impl<T> fmt::Debug for In<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "In({})", self.idx)
    }
}

/// A typed handle to a declared output (a controller's or a plant's).
pub struct Out<T> {
    pub(crate) idx: usize,
    _t: PhantomData<fn() -> T>,
}

impl<T> Out<T> {
    pub(crate) fn new(idx: usize) -> Self {
        Out { idx, _t: PhantomData }
    }
}
impl<T> Clone for Out<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Out<T> {}
impl<T> fmt::Debug for Out<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Out({})", self.idx)
    }
}

/// Where declarations go: the DDS driver creates the subscription or publisher (typed), a test
/// backend records them.
pub trait Backend {
    fn subscribe<T: Msg>(&mut self, idx: usize, spec: &InputSpec<T>, lockstep: bool) -> Result<(), String>;
    fn advertise<T: Msg>(&mut self, idx: usize, spec: &OutputSpec, lockstep: bool) -> Result<(), String>;
}

/// A backend that only records what was declared: for tests of a node's adapter without DDS.
#[derive(Debug, Default)]
pub struct Recorded {
    pub inputs: Vec<(String, InputKind)>,
    pub outputs: Vec<OutputSpec>,
}
impl Backend for Recorded {
    fn subscribe<T: Msg>(&mut self, _: usize, spec: &InputSpec<T>, _: bool) -> Result<(), String> {
        self.inputs.push((spec.topic.clone(), spec.kind));
        Ok(())
    }
    fn advertise<T: Msg>(&mut self, _: usize, spec: &OutputSpec, _: bool) -> Result<(), String> {
        self.outputs.push(spec.clone());
        Ok(())
    }
}

/// Declares a controller's inputs and outputs (passed to [`Controller::new`]).
pub struct Binder<'a, B: Backend> {
    backend: &'a mut B,
    run: &'a RunParams,
    slots: Vec<Box<dyn AnySlot>>,
    outputs: Vec<OutputSpec>,
}

impl<B: Backend> fmt::Debug for Binder<'_, B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Binder").field("inputs", &self.slots.len()).field("outputs", &self.outputs).finish()
    }
}

impl<B: Backend> Binder<'_, B> {
    pub fn lockstep(&self) -> bool {
        self.run.lockstep
    }

    /// Declares an input; its policy is `inputs.<name>` of the run parameters, which must list it.
    pub fn input<T: Msg>(&mut self, spec: InputSpec<T>) -> Result<In<T>, String> {
        let ip = *self.run.inputs.get(spec.name).ok_or(format!(
            "input '{}' has no `inputs.{}` entry in the node's run defaults (every input needs a policy)",
            spec.name, spec.name
        ))?;
        let idx = self.slots.len();
        self.backend.subscribe(idx, &spec, self.run.lockstep)?;
        let period_ns = if ip.rate_hz > 0.0 {
            period_ns(ip.rate_hz).ok_or(format!("inputs.{}.rate_hz {} gives no period", spec.name, ip.rate_hz))?
        } else {
            0
        };
        self.slots.push(Box::new(Slot::<T>::new(spec, ip.policy, period_ns)));
        Ok(In { idx, _t: PhantomData })
    }

    pub fn output<T: Msg>(&mut self, spec: OutputSpec) -> Result<Out<T>, String> {
        let idx = self.outputs.len();
        self.backend.advertise::<T>(idx, &spec, self.run.lockstep)?;
        self.outputs.push(spec);
        Ok(Out::new(idx))
    }
}

// ---------------------------------------------------------------------------------------------
// Input slots: the policy, per input
// ---------------------------------------------------------------------------------------------

/// Log lines the driver writes (stderr and `/rosout`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LogLine {
    Info(String),
    Warn(String),
}

trait AnySlot: Send {
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
    fn name(&self) -> &str;
    fn kind(&self) -> InputKind;
    fn policy(&self) -> Policy;
    fn set_policy(&mut self, p: Policy, period_ns: i64);
    fn counters(&self) -> &InputCounters;
    /// An arrival (the driver's message, type-erased).
    fn push(&mut self, m: Box<dyn Any + Send>, lockstep: bool, logs: &mut Vec<LogLine>) -> Result<(), String>;
    /// Does the tick t_k wait for this input, and has it what it waits for?
    fn waits_at(&self, t_ns: i64) -> bool;
    fn ready_at(&self, t_ns: i64) -> bool;
    /// Settles the value for t_k; `false` = the policy asks for the safe output.
    fn resolve(&mut self, t_ns: i64, header: &Header, lockstep: bool, logs: &mut Vec<LogLine>) -> bool;
    /// A command under policy `safe` was refused since the last tick.
    fn take_safe_request(&mut self) -> bool;
}

struct Slot<T: Msg> {
    spec: InputSpec<T>,
    policy: Policy,
    /// Upstream's own period (0 = every tick of the consumer).
    period_ns: i64,
    /// Upstream arrivals not yet consumed, with their stamps; a faulty one is kept as its fault so the
    /// tick knows it came (and does not wait out the timeout).
    queue: VecDeque<(i64, Result<T, Fault>)>,
    /// Commands for the next tick, in arrival order.
    fresh: Vec<T>,
    due: Due<T>,
    /// The upstream value the tick uses (after policy).
    current: Option<T>,
    last_good: Option<T>,
    /// Ticks given up on (missing), to count a later arrival for them as late.
    given_up: VecDeque<i64>,
    safe_requested: bool,
    counters: InputCounters,
}

impl<T: Msg> Slot<T> {
    fn new(spec: InputSpec<T>, policy: Policy, period_ns: i64) -> Self {
        Slot {
            spec,
            policy,
            period_ns,
            queue: VecDeque::new(),
            fresh: Vec::new(),
            due: Due::default(),
            current: None,
            last_good: None,
            given_up: VecDeque::new(),
            safe_requested: false,
            counters: InputCounters::default(),
        }
    }

    fn classify(&self, m: T) -> Result<T, Fault> {
        if let Some(f) = non_finite_field(&m) {
            return Err(Fault::NonFinite(f));
        }
        if let Some(check) = self.spec.check {
            check(&m).map_err(Fault::OutOfRange)?;
        }
        Ok(m)
    }

    fn zero(header: &Header) -> T {
        // The zero message carries the tick's stamp, so downstream matching still holds.
        let mut z = T::default();
        *z.header_mut() = header.clone();
        z
    }

    fn log_fault(&mut self, f: &Fault, stamp_ns: i64, what: &str, logs: &mut Vec<LogLine>) {
        self.counters.count(f);
        let n = self.counters.seen(f);
        if worth_logging(n) {
            logs.push(LogLine::Warn(format!(
                "input {} ({}): {f} at t = {:.6} s; policy {}: {what} ({n} {} so far)",
                self.spec.name,
                self.spec.topic,
                stamp_ns as f64 / 1e9,
                self.policy.name(),
                f.kind()
            )));
        }
    }
}

impl<T: Msg> AnySlot for Slot<T> {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
    fn name(&self) -> &str {
        self.spec.name
    }
    fn kind(&self) -> InputKind {
        self.spec.kind
    }
    fn policy(&self) -> Policy {
        self.policy
    }
    fn set_policy(&mut self, p: Policy, period_ns: i64) {
        self.policy = p;
        self.period_ns = period_ns;
    }
    fn counters(&self) -> &InputCounters {
        &self.counters
    }

    fn push(&mut self, m: Box<dyn Any + Send>, lockstep: bool, logs: &mut Vec<LogLine>) -> Result<(), String> {
        let m = *m.downcast::<T>().map_err(|_| format!("input {}: message of the wrong type", self.spec.name))?;
        self.counters.received += 1;
        let stamp = m.stamp_ns();
        let r = self.classify(m);
        match self.spec.kind {
            InputKind::Upstream => {
                if lockstep && self.given_up.contains(&stamp) {
                    self.counters.late += 1;
                    if worth_logging(self.counters.late) {
                        logs.push(LogLine::Warn(format!(
                            "input {}: the message for t = {:.6} s came after its tick was given up on; dropped ({} late so far)",
                            self.spec.name,
                            stamp as f64 / 1e9,
                            self.counters.late
                        )));
                    }
                } else {
                    self.queue.push_back((stamp, r));
                }
            }
            InputKind::Command | InputKind::CommandAtStamp => match r {
                Ok(m) => {
                    self.counters.used += 1;
                    self.last_good = Some(m.clone());
                    if self.spec.kind == InputKind::Command {
                        self.fresh.push(m);
                    } else {
                        self.due.push(stamp, m);
                    }
                }
                Err(f) => {
                    let what = match self.policy {
                        Policy::HoldLast => {
                            self.counters.held += 1;
                            "ignored, the last command stays in effect"
                        }
                        Policy::Zero => {
                            self.counters.zeroed += 1;
                            let z = Self::zero(&Header { stamp: crate::ns_to_time(stamp), frame_id: String::new() });
                            if self.spec.kind == InputKind::Command {
                                self.fresh.push(z);
                            } else {
                                self.due.push(stamp, z);
                            }
                            "replaced by the zero command"
                        }
                        Policy::Safe => {
                            self.safe_requested = true;
                            "ignored; the next tick answers with the safe output"
                        }
                    };
                    self.log_fault(&f, stamp, what, logs);
                }
            },
        }
        Ok(())
    }

    fn waits_at(&self, t_ns: i64) -> bool {
        self.spec.kind == InputKind::Upstream && (self.period_ns == 0 || is_tick(t_ns, self.period_ns))
    }

    fn ready_at(&self, t_ns: i64) -> bool {
        self.queue.iter().any(|(s, _)| *s == t_ns)
    }

    fn resolve(&mut self, t_ns: i64, header: &Header, lockstep: bool, logs: &mut Vec<LogLine>) -> bool {
        if self.spec.kind != InputKind::Upstream {
            return true;
        }
        let got = if lockstep {
            if !self.waits_at(t_ns) {
                // Between the upstream's ticks: its last value holds (not a fault).
                return true;
            }
            // Older entries are ticks of the upstream this node does not answer at; newer ones stay
            // (arrival order need not be stamp order).
            self.queue.retain(|(s, _)| *s >= t_ns);
            let at = self.queue.iter().position(|(s, _)| *s == t_ns);
            at.and_then(|i| self.queue.remove(i)).map(|(_, r)| r)
        } else {
            // Real time: the newest arrival, if any came since the last tick; else the last holds.
            let newest = self.queue.drain(..).last();
            match newest {
                None => return true,
                Some((_, r)) => Some(r),
            }
        };
        let fault = match got {
            Some(Ok(m)) => {
                self.counters.used += 1;
                self.last_good = Some(m.clone());
                self.current = Some(m);
                return true;
            }
            Some(Err(f)) => f,
            None => {
                self.given_up.push_back(t_ns);
                if self.given_up.len() > 64 {
                    self.given_up.pop_front();
                }
                Fault::Missing
            }
        };
        let (ok, what) = match self.policy {
            Policy::HoldLast => {
                self.counters.held += 1;
                // Before any good message there is nothing to hold: the node sees `None` and keeps its
                // own start-up behaviour (e.g. hold the leg where it is).
                self.current = self.last_good.clone();
                (
                    true,
                    if self.last_good.is_some() {
                        "holding the last good message"
                    } else {
                        "none yet: the node keeps its start-up behaviour"
                    },
                )
            }
            Policy::Zero => {
                self.counters.zeroed += 1;
                self.current = Some(Self::zero(header));
                (true, "using the zero message")
            }
            Policy::Safe => {
                self.counters.safe += 1;
                (false, "answering with the safe output")
            }
        };
        self.log_fault(&fault, t_ns, what, logs);
        ok
    }

    fn take_safe_request(&mut self) -> bool {
        if self.safe_requested {
            self.counters.safe += 1;
        }
        std::mem::take(&mut self.safe_requested)
    }
}

// ---------------------------------------------------------------------------------------------
// What update sees
// ---------------------------------------------------------------------------------------------

/// A tick's inputs and outputs.
pub struct Io<'a> {
    slots: &'a mut [Box<dyn AnySlot>],
    outputs: &'a mut Vec<(usize, Box<dyn Any + Send>)>,
    logs: &'a mut Vec<LogLine>,
    t_ns: i64,
}

impl fmt::Debug for Io<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Io").field("t_ns", &self.t_ns).field("outputs", &self.outputs.len()).finish()
    }
}

impl Io<'_> {
    fn slot<T: Msg>(&self, h: &In<T>) -> Option<&Slot<T>> {
        self.slots.get(h.idx).and_then(|s| s.as_any().downcast_ref::<Slot<T>>())
    }
    fn slot_mut<T: Msg>(&mut self, h: &In<T>) -> Option<&mut Slot<T>> {
        self.slots.get_mut(h.idx).and_then(|s| s.as_any_mut().downcast_mut::<Slot<T>>())
    }

    /// An upstream input's value for this tick (the message stamped t_k, or what its policy put in its
    /// place); `None` while nothing good has arrived (policy `hold_last`, or real time).
    pub fn upstream<T: Msg>(&self, h: &In<T>) -> Option<&T> {
        self.slot(h).and_then(|s| s.current.as_ref())
    }

    /// A command input's arrivals for this tick, in order: every checked arrival since the last tick
    /// ([`InputKind::Command`]), or those whose stamp is ≤ t_k ([`InputKind::CommandAtStamp`]).
    pub fn take<T: Msg>(&mut self, h: &In<T>) -> Vec<T> {
        let t = self.t_ns;
        match self.slot_mut(h) {
            Some(s) if s.spec.kind == InputKind::CommandAtStamp => s.due.take_due(t).into_iter().map(|(_, m)| m).collect(),
            Some(s) => std::mem::take(&mut s.fresh),
            None => Vec::new(),
        }
    }

    /// The last good message of any input.
    pub fn latest<T: Msg>(&self, h: &In<T>) -> Option<&T> {
        self.slot(h).and_then(|s| s.last_good.as_ref())
    }

    /// An input's counts so far, this tick's settlement included: for a node that reports a figure of
    /// its own from them (e.g. a summary key its tests read) or reacts to a fault in its law.
    pub fn counters<T: Msg>(&self, h: &In<T>) -> Option<&InputCounters> {
        self.slot(h).map(|s| &s.counters)
    }

    pub fn publish<T: Msg>(&mut self, h: &Out<T>, m: T) {
        self.outputs.push((h.idx, Box::new(m)));
    }

    pub fn info(&mut self, msg: impl Into<String>) {
        self.logs.push(LogLine::Info(msg.into()));
    }
    pub fn warn(&mut self, msg: impl Into<String>) {
        self.logs.push(LogLine::Warn(msg.into()));
    }
}

// ---------------------------------------------------------------------------------------------
// The engine
// ---------------------------------------------------------------------------------------------

/// What one tick (or a watchdog) produced, for the driver to publish and log.
pub struct Answer {
    pub t_ns: i64,
    /// (output index, message) in publication order.
    pub outputs: Vec<(usize, Box<dyn Any + Send>)>,
    pub logs: Vec<LogLine>,
    /// Answered with the safe output.
    pub safe: bool,
}

impl fmt::Debug for Answer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Answer")
            .field("t_ns", &self.t_ns)
            .field("outputs", &self.outputs.len())
            .field("logs", &self.logs)
            .field("safe", &self.safe)
            .finish()
    }
}

struct Pending<S> {
    tick: Tick,
    state: S,
    fault: Option<Fault>,
}

/// Runs a [`Controller`] tick by tick; pure (the driver brings messages and wall time).
pub struct Engine<C: Controller> {
    ctrl: C,
    params: Served<C>,
    grid: TickGrid,
    slots: Vec<Box<dyn AnySlot>>,
    outputs: Vec<OutputSpec>,
    pending: Option<Pending<C::State>>,
    state_counters: InputCounters,
    last_state: Option<C::State>,
    logs: Vec<LogLine>,
    ticks: u64,
    off_grid: u64,
    safe_ticks: u64,
    update_errors: u64,
}

impl<C: Controller> fmt::Debug for Engine<C> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Engine").field("node", &C::NAME).field("ticks", &self.ticks).finish()
    }
}

impl<C: Controller> Engine<C> {
    /// Validates the parameters, lets the controller declare its ports on `backend`, builds it.
    pub fn new<B: Backend>(params: Served<C>, backend: &mut B) -> Result<Self, String> {
        params.validate()?;
        let period = params.run.period_ns()?;
        let mut b = Binder { backend, run: &params.run, slots: Vec::new(), outputs: Vec::new() };
        let ctrl = C::new(&params.node, &params.run, &mut b)?;
        let (slots, outputs) = (b.slots, b.outputs);
        if !params.run.inputs.contains_key("state") {
            return Err("the run defaults have no `inputs.state` entry".into());
        }
        Ok(Engine {
            ctrl,
            grid: TickGrid::new(period, params.run.lockstep),
            params,
            slots,
            outputs,
            pending: None,
            state_counters: InputCounters::default(),
            last_state: None,
            logs: Vec::new(),
            ticks: 0,
            off_grid: 0,
            safe_ticks: 0,
            update_errors: 0,
        })
    }

    pub fn controller(&self) -> &C {
        &self.ctrl
    }
    pub fn params(&self) -> &Served<C> {
        &self.params
    }
    pub fn outputs(&self) -> &[OutputSpec] {
        &self.outputs
    }
    pub fn lockstep(&self) -> bool {
        self.params.run.lockstep
    }
    pub fn describe(&self) -> String {
        self.ctrl.describe()
    }

    /// Names and topics of the upstream inputs (the start waits for their publishers).
    pub fn upstream_topics(&self) -> Vec<(usize, String)> {
        self.slots.iter().enumerate().filter(|(_, s)| s.kind() == InputKind::Upstream).map(|(i, s)| (i, s.name().to_string())).collect()
    }

    /// An arrival on input `idx` (the driver's message, boxed).
    pub fn push(&mut self, idx: usize, m: Box<dyn Any + Send>) {
        let lockstep = self.params.run.lockstep;
        match self.slots.get_mut(idx) {
            Some(s) => {
                if let Err(e) = s.push(m, lockstep, &mut self.logs) {
                    self.logs.push(LogLine::Warn(e));
                }
            }
            None => self.logs.push(LogLine::Warn(format!("no input {idx}"))),
        }
    }

    /// Log lines from arrivals (faulty commands), to write now.
    pub fn drain_logs(&mut self) -> Vec<LogLine> {
        std::mem::take(&mut self.logs)
    }

    /// A state arrived: `true` if it starts a tick (it is on the grid), which [`Self::complete`] ends.
    pub fn offer(&mut self, s: C::State) -> bool {
        let t_ns = s.stamp_ns();
        self.state_counters.received += 1;
        let Some(dt_s) = self.grid.accept(t_ns) else {
            self.off_grid += 1;
            return false;
        };
        let header = s.header().clone();
        let tick = Tick { t_ns, dt_s, elapsed_s: self.grid.elapsed_s(t_ns), header, index: self.ticks };
        let fault = match non_finite_field(&s) {
            Some(f) => Some(Fault::NonFinite(f)),
            None => self.ctrl.check_state(&s).err().map(Fault::OutOfRange),
        };
        self.pending = Some(Pending { tick, state: s, fault });
        true
    }

    /// The pending tick's t_k, if one is open.
    pub fn pending_t_ns(&self) -> Option<i64> {
        self.pending.as_ref().map(|p| p.tick.t_ns)
    }

    /// Lockstep: does the open tick still wait for an upstream input stamped t_k?
    pub fn waiting(&self) -> bool {
        let Some(p) = &self.pending else { return false };
        self.params.run.lockstep && self.slots.iter().any(|s| s.waits_at(p.tick.t_ns) && !s.ready_at(p.tick.t_ns))
    }

    /// Names of the inputs the open tick waits for.
    pub fn waiting_on(&self) -> Vec<String> {
        let Some(p) = &self.pending else { return Vec::new() };
        self.slots.iter().filter(|s| s.waits_at(p.tick.t_ns) && !s.ready_at(p.tick.t_ns)).map(|s| s.name().to_string()).collect()
    }

    /// Ends the open tick: settles every input by its policy, runs the update (or the safe output).
    pub fn complete(&mut self) -> Option<Answer> {
        let Pending { tick, state: raw, fault } = self.pending.take()?;
        let lockstep = self.params.run.lockstep;
        let mut logs = std::mem::take(&mut self.logs);
        let mut outputs = Vec::new();

        // The driving state, by its own policy.
        let state_policy = self.params.run.inputs.get("state").map_or(Policy::Safe, |i| i.policy);
        let state = match fault {
            None => {
                self.state_counters.used += 1;
                self.last_state = Some(raw.clone());
                Ok(raw.clone())
            }
            Some(f) => {
                self.state_counters.count(&f);
                let n = self.state_counters.seen(&f);
                let (s, what) = match (state_policy, &self.last_state) {
                    (Policy::HoldLast, Some(l)) => {
                        self.state_counters.held += 1;
                        (Ok(l.clone()), "holding the last good state")
                    }
                    (Policy::Zero, _) | (Policy::HoldLast, None) => {
                        self.state_counters.zeroed += 1;
                        (Ok(Slot::<C::State>::zero(&tick.header)), "using the zero state")
                    }
                    (Policy::Safe, _) => {
                        self.state_counters.safe += 1;
                        (Err(()), "answering with the safe output")
                    }
                };
                if worth_logging(n) {
                    logs.push(LogLine::Warn(format!(
                        "input state ({}): {f} at t = {:.6} s; policy {}: {what} ({n} {} so far)",
                        C::STATE_TOPIC,
                        tick.t_s(),
                        state_policy.name(),
                        f.kind()
                    )));
                }
                s
            }
        };

        let mut inputs_ok = true;
        for s in self.slots.iter_mut() {
            inputs_ok &= s.resolve(tick.t_ns, &tick.header, lockstep, &mut logs);
            inputs_ok &= !s.take_safe_request();
        }

        let mut safe = true;
        if let (Ok(s), true) = (&state, inputs_ok) {
            let mut io = Io { slots: &mut self.slots, outputs: &mut outputs, logs: &mut logs, t_ns: tick.t_ns };
            match self.ctrl.update(&tick, s, &mut io) {
                Ok(()) => safe = false,
                Err(e) => {
                    self.update_errors += 1;
                    outputs.clear();
                    if worth_logging(self.update_errors) {
                        logs.push(LogLine::Warn(format!(
                            "update at t = {:.6} s failed ({e}); answering with the safe output ({} failed so far)",
                            tick.t_s(),
                            self.update_errors
                        )));
                    }
                }
            }
        }
        if safe {
            self.safe_ticks += 1;
            // The safe output sees the tick's state as it came (it may hold the bad value).
            let st = Some(&raw);
            let mut io = Io { slots: &mut self.slots, outputs: &mut outputs, logs: &mut logs, t_ns: tick.t_ns };
            self.ctrl.safe_output(&tick, st, &mut io);
        }
        self.ticks += 1;
        Some(Answer { t_ns: tick.t_ns, outputs, logs, safe })
    }

    /// The real-time watchdog fired: the safe output for a tick stamped `t_ns` (wall time).
    pub fn watchdog(&mut self, t_ns: i64, silent_s: f64) -> Answer {
        let mut logs = vec![LogLine::Warn(format!("watchdog: no state for {silent_s:.3} s; publishing the safe output"))];
        let header = Header { stamp: crate::ns_to_time(t_ns), frame_id: String::new() };
        let tick = Tick { t_ns, dt_s: 0.0, elapsed_s: self.grid.elapsed_s(t_ns), header, index: self.ticks };
        let mut outputs = Vec::new();
        let mut io = Io { slots: &mut self.slots, outputs: &mut outputs, logs: &mut logs, t_ns };
        self.ctrl.safe_output(&tick, None, &mut io);
        self.safe_ticks += 1;
        Answer { t_ns, outputs, logs, safe: true }
    }

    /// New parameters (already validated by the parameter server). `lockstep` cannot change at run
    /// time (QoS is fixed at start): the parameter server refuses it as read-only.
    pub fn params_changed(&mut self, p: Served<C>) -> Vec<LogLine> {
        let mut logs = Vec::new();
        match p.run.period_ns() {
            Ok(per) => self.grid.period_ns = per,
            Err(e) => logs.push(LogLine::Warn(e)),
        }
        for s in self.slots.iter_mut() {
            if let Some(ip) = p.run.inputs.get(s.name()) {
                let per = if ip.rate_hz > 0.0 { period_ns(ip.rate_hz).unwrap_or(0) } else { 0 };
                if s.policy() != ip.policy {
                    logs.push(LogLine::Info(format!("input {}: policy {} -> {}", s.name(), s.policy().name(), ip.policy.name())));
                }
                s.set_policy(ip.policy, per);
            }
        }
        match self.ctrl.params_changed(&p.node, &p.run) {
            Ok(Some(line)) => logs.push(LogLine::Info(line)),
            Ok(None) => {}
            Err(e) => logs.push(LogLine::Warn(format!("parameters not applied by the node: {e}"))),
        }
        self.params = p;
        logs
    }

    /// Counters as (key, value) pairs, for `/diagnostics`.
    pub fn diagnostics(&self) -> Vec<(String, String)> {
        let mut v = vec![
            ("ticks".to_string(), self.ticks.to_string()),
            ("safe_ticks".to_string(), self.safe_ticks.to_string()),
            ("update_errors".to_string(), self.update_errors.to_string()),
            ("off_grid_states".to_string(), self.off_grid.to_string()),
        ];
        let mut add = |name: &str, c: &InputCounters| {
            for (k, n) in [
                ("received", c.received),
                ("missing", c.missing),
                ("late", c.late),
                ("non_finite", c.non_finite),
                ("out_of_range", c.out_of_range),
            ] {
                v.push((format!("{name}.{k}"), n.to_string()));
            }
        };
        add("state", &self.state_counters);
        for s in &self.slots {
            add(s.name(), s.counters());
        }
        v
    }

    /// Anything counted that is not a clean run (for the diagnostics level).
    pub fn faults(&self) -> u64 {
        let f = |c: &InputCounters| c.missing + c.late + c.non_finite + c.out_of_range;
        self.update_errors + f(&self.state_counters) + self.slots.iter().map(|s| f(s.counters())).sum::<u64>()
    }

    /// The run summary: the runtime's counts (`ticks`, `safe_ticks`, `update_errors`, `inputs`) and the
    /// node's own figures.
    pub fn summary(&self) -> Json {
        let mut inputs = Map::new();
        inputs.insert("state".into(), serde_json::to_value(&self.state_counters).unwrap_or(Json::Null));
        for s in &self.slots {
            inputs.insert(s.name().into(), serde_json::to_value(s.counters()).unwrap_or(Json::Null));
        }
        let mut m = Map::new();
        m.insert("ticks".into(), json!(self.ticks));
        m.insert("safe_ticks".into(), json!(self.safe_ticks));
        m.insert("update_errors".into(), json!(self.update_errors));
        m.insert("off_grid_states".into(), json!(self.off_grid));
        m.insert("inputs".into(), Json::Object(inputs));
        if let Json::Object(own) = self.ctrl.summary() {
            m.extend(own);
        }
        Json::Object(m)
    }
}

#[cfg(test)]
mod io_counters_tests {
    //! [`Io::counters`]: what a node's update sees of an input's counts.
    use super::*;
    use tendon_msgs::msg::{ForceCommand, SeaState};

    /// Records, at every tick, the upstream input's counts as the update sees them.
    struct Probe {
        up: In<ForceCommand>,
        out: Out<ForceCommand>,
        seen: Vec<InputCounters>,
    }

    impl Controller for Probe {
        const NAME: &'static str = "probe";
        type Params = ();
        type State = SeaState;
        fn run_defaults() -> RunParams {
            RunParams::at(1000.0).input("force_command", Policy::HoldLast)
        }
        fn validate(_: &(), _: &RunParams) -> Result<(), String> {
            Ok(())
        }
        fn new<B: Backend>(_: &(), _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
            Ok(Probe { up: b.input(InputSpec::upstream("force_command"))?, out: b.output(OutputSpec::answer("out"))?, seen: Vec::new() })
        }
        fn update(&mut self, t: &Tick, _: &SeaState, io: &mut Io<'_>) -> Result<(), String> {
            self.seen.push(io.counters(&self.up).cloned().unwrap_or_default());
            let f = io.upstream(&self.up).map_or(f64::NAN, |m| m.force_n);
            io.publish(&self.out, ForceCommand { header: t.header.clone(), joint: String::new(), force_n: f });
            Ok(())
        }
        fn safe_output(&mut self, _: &Tick, _: Option<&SeaState>, _: &mut Io<'_>) {}
    }

    fn state(t_ns: i64) -> SeaState {
        SeaState { header: Header { stamp: crate::ns_to_time(t_ns), frame_id: String::new() }, ..Default::default() }
    }
    fn force(t_ns: i64, f: f64) -> Box<ForceCommand> {
        Box::new(ForceCommand {
            header: Header { stamp: crate::ns_to_time(t_ns), frame_id: String::new() },
            joint: String::new(),
            force_n: f,
        })
    }

    #[test]
    fn the_update_sees_this_ticks_missing_and_non_finite_counts() {
        let mut e = Engine::<Probe>::new(Served::default(), &mut Recorded::default()).expect("engine");
        // t0: the upstream answer is there; t1: none (given up on); t2: NaN.
        e.push(0, force(0, 5.0));
        assert!(e.offer(state(0)));
        let a0 = e.complete().expect("t0");
        e.offer(state(1_000_000));
        assert!(e.waiting());
        e.complete().expect("t1");
        e.push(0, force(2_000_000, f64::NAN));
        e.offer(state(2_000_000));
        assert!(!e.waiting());
        let a2 = e.complete().expect("t2");
        let seen = &e.controller().seen;
        assert_eq!(
            seen.iter().map(|c| (c.used, c.missing, c.non_finite, c.held)).collect::<Vec<_>>(),
            vec![(1, 0, 0, 0), (1, 1, 0, 1), (1, 1, 1, 2)]
        );
        // Held both times: the 5 N of t0.
        let f = |a: &Answer| a.outputs[0].1.downcast_ref::<ForceCommand>().map(|m| m.force_n);
        assert_eq!((f(&a0), f(&a2)), (Some(5.0), Some(5.0)));
    }
}

#[cfg(test)]
mod served_schema_tests {
    use super::*;
    use crate::schema::{declarations, range_mismatches, Bound, Kind};
    use tendon_msgs::msg::SeaState;

    /// A node with one parameter of its own.
    #[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct GainParams {
        /// Force-loop gain, V/N.
        #[schemars(range(min = 0.0, max = 0.5))]
        kp_v_per_n: f64,
    }
    impl Default for GainParams {
        fn default() -> Self {
            GainParams { kp_v_per_n: 0.1 }
        }
    }

    struct Gain;
    impl Controller for Gain {
        const NAME: &'static str = "gain";
        type Params = GainParams;
        type State = SeaState;
        fn run_defaults() -> RunParams {
            RunParams::at(1000.0).input("force_command", Policy::HoldLast)
        }
        fn validate(p: &GainParams, _: &RunParams) -> Result<(), String> {
            if (0.0..=0.5).contains(&p.kp_v_per_n) {
                Ok(())
            } else {
                Err(format!("kp_v_per_n must be in [0, 0.5], got {}", p.kp_v_per_n))
            }
        }
        fn new<B: Backend>(_: &GainParams, _: &RunParams, _: &mut Binder<'_, B>) -> Result<Self, String> {
            Ok(Gain)
        }
        fn update(&mut self, _: &Tick, _: &SeaState, _: &mut Io<'_>) -> Result<(), String> {
            Ok(())
        }
        fn safe_output(&mut self, _: &Tick, _: Option<&SeaState>, _: &mut Io<'_>) {}
    }

    #[test]
    fn served_declares_the_runtime_and_the_node_parameters_under_one_flat_set() {
        let d = declarations(&Served::<Gain>::default()).unwrap_or_else(|e| panic!("{e}"));
        let names: Vec<&str> = d.iter().map(|d| d.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "inputs.force_command.policy",
                "inputs.force_command.rate_hz",
                "inputs.state.policy",
                "inputs.state.rate_hz",
                "kp_v_per_n",
                "lockstep",
                "rate_hz",
                "realtime.cpu_affinity",
                "realtime.deadline_s",
                "realtime.lock_memory",
                "realtime.thread_priority",
                "realtime.watchdog_s",
                "startup_timeout_s",
                "upstream_timeout_s",
            ]
        );
        let by = |n: &str| d.iter().find(|d| d.name == n).unwrap_or_else(|| panic!("{n}"));
        // lockstep: read-only (the QoS is fixed at start), and the same check refuses a set.
        assert!(by("lockstep").read_only);
        assert!(by("lockstep").check_set(&Json::Bool(false)).is_err());
        assert!(!by("rate_hz").read_only);
        // rate_hz: (0, 2e9] Hz, from period_ns (a whole number of ns, at least 1).
        assert_eq!(
            (by("rate_hz").min, by("rate_hz").max),
            (Some(Bound { value: 0.0, exclusive: true }), Some(Bound { value: 2e9, exclusive: false }))
        );
        assert_eq!(by("kp_v_per_n").unit.as_deref(), Some("V/N"));
        let pol = by("inputs.state.policy");
        assert_eq!((pol.kind, pol.default.as_str()), (Kind::String, Some("safe")));
        assert_eq!(pol.choices.iter().map(|c| c.value.as_str()).collect::<Vec<_>>(), ["hold_last", "zero", "safe"]);
        assert!(pol.choices.iter().all(|c| !c.description.is_empty()));
        assert_eq!(by("inputs.force_command.policy").default.as_str(), Some("hold_last"));
        // The declared ranges are validate()'s: every bound probed at its edge.
        assert_eq!(range_mismatches(&Served::<Gain>::default(), Served::validate), Ok(vec![]));
    }
}
