//! The one place a Tendon node touches ros2-client: participant (domain, loopback), node (name,
//! namespace, remaps), typed parameters on the standard services, publishers/subscriptions with explicit
//! QoS, `/rosout`, `/clock`, and SIGINT/SIGTERM shutdown. Node binaries only wire topics to a law.

use std::{
    marker::PhantomData,
    sync::{
        atomic::{AtomicBool, Ordering},
        Arc,
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use ros2_client::{log::LogLevel, rosout, Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile, Subscription};
use rustdds::{
    mio1::{Events, Interest, Poll, Token},
    DomainParticipantBuilder,
};
use tendon_msgs::{rosgraph_msgs::msg::Clock as ClockMsg, RosMessage};

use crate::{
    args::RosArgs,
    clock::{time_to_ns, Clock, SimClock, WallClock},
    lockstep::{Inbox, Stamped, Upstream},
    names,
    params::{self, NodeParams, ParamShared},
    qos, RuntimeError,
};

pub use tendon_contract::lockstep::Wait;

/// A running node.
pub struct Runtime<P: NodeParams> {
    node: Node,
    _context: Context,
    namespace: String,
    name: String,
    remaps: Vec<(String, String)>,
    params: Arc<ParamShared<P>>,
    shutdown: Arc<AtomicBool>,
    poll: Poll,
    events: Events,
    next_token: usize,
    clock_sub: Option<Subscription<ClockMsg>>,
    sim_clock: SimClock,
    use_sim_time: bool,
    spinner: Option<JoinHandle<()>>,
    log_level: LogLevel,
    node_args: Vec<String>,
    ready_pub: Option<Pub<ReadyMsg>>,
    ready_sub: Option<Sub<ReadyMsg>>,
    ready_seen: std::collections::BTreeSet<String>,
    _p: PhantomData<P>,
}

type ReadyMsg = tendon_msgs::std_msgs::msg::String;

/// Where lockstep participants say "every reader and writer I need is matched, from my side".
pub const READY_TOPIC: &str = "/tendon/ready";

impl<P: NodeParams> std::fmt::Debug for Runtime<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runtime").field("node", &self.fully_qualified_name()).finish()
    }
}

/// A typed publisher on a resolved topic.
pub struct Pub<T: RosMessage> {
    pub(crate) inner: ros2_client::Publisher<T>,
    topic: String,
}

impl<T: RosMessage> std::fmt::Debug for Pub<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pub({}: {})", self.topic, T::TYPE_NAME)
    }
}

impl<T: RosMessage> Pub<T> {
    pub fn publish(&self, msg: T) -> Result<(), RuntimeError> {
        self.inner.publish(msg).map_err(|e| RuntimeError::Dds(format!("publish on {}: {e:?}", self.topic)))
    }
    pub fn topic(&self) -> &str {
        &self.topic
    }
    /// Matched subscriptions, as seen by this node's discovery.
    pub fn subscription_count<Q: NodeParams>(&self, rt: &Runtime<Q>) -> usize {
        self.inner.get_subscription_count(&rt.node)
    }
}

/// A typed subscription, registered with the node's poll loop.
pub struct Sub<T: RosMessage> {
    pub(crate) inner: Subscription<T>,
    topic: String,
    /// Samples that did not decode as `T` (truncated, a length past the payload, a wrong type under
    /// the same name): refused, counted, logged at 1, 2, 4, ….
    undecodable: std::sync::atomic::AtomicU64,
}

impl<T: RosMessage> std::fmt::Debug for Sub<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Sub({}: {})", self.topic, T::TYPE_NAME)
    }
}

impl<T: RosMessage> Sub<T> {
    /// Next received message, if any. A sample that does not deserialize is refused: counted
    /// ([`Self::undecodable`]), logged with the decoder's reason at 1, 2, 4, … (a rogue writer at
    /// 1 kHz must not flood the log) and skipped, so malformed input never stops the loop.
    pub fn take(&self) -> Option<T> {
        loop {
            match self.inner.take() {
                Ok(Some((m, _))) => return Some(m),
                Ok(None) => return None,
                Err(e) => {
                    let n = self.undecodable.fetch_add(1, Ordering::Relaxed) + 1;
                    if n.is_power_of_two() {
                        eprintln!(
                            "[warn] refused an undecodable sample on {} ({}): {e}; {n} so far (logged at 1, 2, 4, ...)",
                            self.topic,
                            T::TYPE_NAME
                        );
                    }
                }
            }
        }
    }
    /// Samples refused so far because they did not decode (see [`Self::take`]).
    pub fn undecodable(&self) -> u64 {
        self.undecodable.load(Ordering::Relaxed)
    }
    pub fn topic(&self) -> &str {
        &self.topic
    }
    pub fn publisher_count<Q: NodeParams>(&self, rt: &Runtime<Q>) -> usize {
        self.inner.get_publisher_count(&rt.node)
    }
}

/// `ROS_DOMAIN_ID` (ros2-client ignores it, NOTES pitfall 1).
pub fn domain_id() -> Result<u16, RuntimeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => s.trim().parse::<u16>().ok().filter(|d| *d <= 232).ok_or(RuntimeError::BadDomain(s)),
    }
}

/// A participant on `ROS_DOMAIN_ID`, with the interfaces and peers of [`crate::network`]
/// (`ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_STATIC_PEERS`, `TENDON_DDS_NETWORKS`).
pub fn context() -> Result<Context, RuntimeError> {
    let (net, warnings) = crate::network::settings()?;
    for w in warnings {
        eprintln!("[warn] {w}");
    }
    let dp =
        net.apply(DomainParticipantBuilder::new(domain_id()?)).build().map_err(|e| RuntimeError::Dds(format!("participant: {e:?}")))?;
    Context::from_domain_participant(dp).map_err(|e| RuntimeError::Dds(format!("context: {e:?}")))
}

/// Parameter overrides in the order given: (dotted name, value).
type Overrides = Vec<(String, serde_json::Value)>;

/// The node's name, namespace, fully qualified name and parameter overrides (params files, then `-p`).
fn overrides(default_name: &str, args: &RosArgs) -> Result<(String, String, String, Overrides), RuntimeError> {
    let name = args.node_name.clone().unwrap_or_else(|| default_name.to_string());
    names::validate_node_name(&name)?;
    let namespace = names::normalize_namespace(args.namespace.as_deref().unwrap_or("/"))?;
    let fqn = if namespace == "/" { format!("/{name}") } else { format!("{namespace}/{name}") };
    let mut overrides = Vec::new();
    for f in &args.params_files {
        overrides.extend(params::params_file_entries(f, &fqn)?);
    }
    for (k, v) in &args.params {
        let y: serde_yaml_ng::Value = serde_yaml_ng::from_str(v).map_err(|e| RuntimeError::BadArgs(format!("-p {k}:={v}: {e}")))?;
        overrides.push((k.clone(), params::yaml_to_json(&y).map_err(RuntimeError::BadArgs)?));
    }
    Ok((name, namespace, fqn, overrides))
}

/// The value the process arguments give parameter `key` (the last override wins), before any node
/// exists: for a binary whose node type depends on a parameter (the scheduler's `profile`).
pub fn param_override_from_env(default_name: &str, key: &str) -> Result<Option<serde_json::Value>, RuntimeError> {
    let args = RosArgs::parse(std::env::args().skip(1))?;
    let (_, _, _, ov) = overrides(default_name, &args)?;
    Ok(ov.into_iter().rev().find(|(k, _)| k == key).map(|(_, v)| v))
}

impl<P: NodeParams> Runtime<P> {
    /// Starts a node from the process arguments (the ROS 2 `--ros-args` protocol).
    ///
    /// `--describe-params[=markdown|json|check]` (before `--ros-args`) prints the node's parameter
    /// declaration instead, without opening DDS, and exits: `markdown` (the default) is the section of
    /// `docs/parameters.md`, `json` the [`params::ParamDecl`]s, `check` probes each declared range
    /// against `validate()` (exit 1 on a disagreement).
    pub fn from_env(default_name: &str) -> Result<Self, RuntimeError> {
        let args = RosArgs::parse(std::env::args().skip(1))?;
        if let Some(mode) = args.node_args.iter().find_map(|a| params::describe_flag(a)) {
            let exe = std::env::args().next().unwrap_or_default();
            let exe = std::path::Path::new(&exe).file_name().map_or(exe.clone(), |f| f.to_string_lossy().into_owned());
            std::process::exit(params::describe_main::<P>(&exe, default_name, mode));
        }
        Self::new(default_name, args)
    }

    pub fn new(default_name: &str, args: RosArgs) -> Result<Self, RuntimeError> {
        let (name, namespace, fqn, mut overrides) = overrides(default_name, &args)?;
        // use_sim_time belongs to ros2-client's own store; take it out of the typed set.
        let mut use_sim_time = false;
        overrides.retain(|(k, v)| {
            if k == "use_sim_time" {
                use_sim_time = v.as_bool().unwrap_or(false);
                false
            } else {
                true
            }
        });
        let shared = ParamShared::<P>::build(&fqn, overrides)?;

        let mut opts = NodeOptions::new().enable_rosout(true).start_parameter_services(true);
        for (k, v) in shared.declarations() {
            opts = opts.declare_parameter(&k, v);
        }
        opts = opts.declare_parameter("use_sim_time", ros2_client::ParameterValue::Boolean(use_sim_time));
        let (v, a, d) = (Arc::clone(&shared), Arc::clone(&shared), Arc::clone(&shared));
        let sim_time = params::use_sim_time_decl(use_sim_time);
        let sim_time_check = sim_time.clone();
        opts = opts
            .parameter_validator(Box::new(move |name, value| {
                if name == "use_sim_time" {
                    let value = params::to_json(value);
                    return if v.declaring() { sim_time_check.check(&value) } else { sim_time_check.check_set(&value) };
                }
                v.check(name, value).map(|_| ())
            }))
            // What describe_parameters answers (third_party/ros2-client/TENDON_PATCH.md): the same
            // declarations the validator checks against.
            .parameter_describer(Box::new(move |name, _| {
                if name == "use_sim_time" {
                    return Some(params::descriptor(&sim_time));
                }
                d.descriptor(name)
            }))
            .parameter_set_action(Box::new(move |name, value| {
                if name == "use_sim_time" {
                    return Ok(());
                }
                a.apply(name, value)
            }));

        let context = context()?;
        let node_name = NodeName::new(&namespace, &name)
            .map_err(|e| RuntimeError::BadName { name: fqn.clone(), reason: leak_reason(format!("{e:?}")) })?;
        shared.set_declaring(true);
        let node = context.new_node(node_name, opts);
        shared.set_declaring(false);
        let mut node = node.map_err(|e| RuntimeError::Dds(format!("node {fqn}: {e:?}")))?;
        let spinner = node.spinner().map_err(|e| RuntimeError::Dds(format!("spinner: {e:?}")))?;
        let spinner = std::thread::Builder::new()
            .name("ros-spinner".into())
            .spawn(move || {
                if let Err(e) = futures::executor::block_on(spinner.spin()) {
                    eprintln!("[error] spinner stopped: {e:?}");
                }
            })
            .map_err(|e| RuntimeError::Dds(format!("spinner thread: {e}")))?;

        let shutdown = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, Arc::clone(&shutdown)).map_err(|e| RuntimeError::Dds(format!("signal handler: {e}")))?;
        }
        let poll = Poll::new().map_err(|e| RuntimeError::Dds(format!("poll: {e}")))?;
        let log_level = match args.log_level.as_deref() {
            Some("debug") | Some("DEBUG") => LogLevel::Debug,
            Some("warn") | Some("WARN") => LogLevel::Warn,
            Some("error") | Some("ERROR") => LogLevel::Error,
            _ => LogLevel::Info,
        };
        let mut rt = Runtime {
            node,
            _context: context,
            namespace,
            name,
            remaps: args.remaps,
            params: shared,
            shutdown,
            poll,
            events: Events::with_capacity(64),
            next_token: 1,
            clock_sub: None,
            sim_clock: SimClock::default(),
            use_sim_time,
            spinner: Some(spinner),
            log_level,
            node_args: args.node_args,
            ready_pub: None,
            ready_sub: None,
            ready_seen: Default::default(),
            _p: PhantomData,
        };
        if use_sim_time {
            // Read /clock as rosgraph_msgs/Clock ourselves: ros2-client's own /clock reader uses the
            // wrong type name (NOTES pitfall 5), so it never matches a real ROS 2 clock publisher.
            let mut sub = rt.raw_subscription::<ClockMsg>("/clock", qos::clock())?;
            let t = rt.token();
            rt.poll.registry().register(&mut sub, t, Interest::READABLE).map_err(|e| RuntimeError::Dds(format!("register /clock: {e}")))?;
            rt.clock_sub = Some(sub);
        }
        Ok(rt)
    }

    fn token(&mut self) -> Token {
        self.next_token += 1;
        Token(self.next_token)
    }

    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn namespace(&self) -> &str {
        &self.namespace
    }
    pub fn fully_qualified_name(&self) -> String {
        self.node.fully_qualified_name()
    }
    /// Arguments that were not ROS arguments.
    pub fn node_args(&self) -> &[String] {
        &self.node_args
    }
    /// The ros2-client node, for runtime modules (raw pub/sub, graph queries, parameter clients) that need
    /// more than the typed API. Node binaries should not need it.
    pub fn ros_node(&mut self) -> &mut Node {
        &mut self.node
    }
    /// The ros2-client context (the DDS participant).
    /// The ros2-client node (match counts of type-erased ports).
    pub fn node_ref(&self) -> &Node {
        &self.node
    }

    pub fn context(&self) -> &Context {
        &self._context
    }
    /// Registers any mio source (e.g. a raw reader) with this node's poll loop.
    pub fn register(&mut self, source: &mut impl rustdds::mio1::event::Source) -> Result<(), RuntimeError> {
        let t = self.token();
        self.poll.registry().register(source, t, Interest::READABLE).map_err(|e| RuntimeError::Dds(format!("register: {e}")))
    }
    pub fn params(&self) -> &Arc<ParamShared<P>> {
        &self.params
    }
    pub fn use_sim_time(&self) -> bool {
        self.use_sim_time
    }
    /// Sim time (from `/clock`) when `use_sim_time`, else wall time.
    pub fn clock(&self) -> Arc<dyn Clock> {
        if self.use_sim_time {
            Arc::new(self.sim_clock.clone())
        } else {
            Arc::new(WallClock)
        }
    }

    /// Resolves a topic name against namespace, node name and remaps.
    pub fn resolve(&self, topic: &str) -> Result<String, RuntimeError> {
        names::remap(topic, &self.namespace, &self.name, &self.remaps)
    }

    fn topic<T: RosMessage>(&self, resolved: &str, qos: &QosProfile) -> Result<rustdds::Topic, RuntimeError> {
        let name = Name::parse(resolved)
            .map_err(|e| RuntimeError::BadName { name: resolved.to_string(), reason: leak_reason(format!("{e:?}")) })?;
        self.node
            .create_topic(&name, MessageTypeName::new(T::PACKAGE, T::NAME), qos)
            .map_err(|e| RuntimeError::Dds(format!("topic {resolved}: {e:?}")))
    }

    pub fn publisher<T: RosMessage>(&mut self, topic: &str, qos: QosProfile) -> Result<Pub<T>, RuntimeError> {
        let resolved = self.resolve(topic)?;
        let t = self.topic::<T>(&resolved, &qos)?;
        let inner = self.node.create_publisher(&t, Some(qos)).map_err(|e| RuntimeError::Dds(format!("publisher {resolved}: {e:?}")))?;
        Ok(Pub { inner, topic: resolved })
    }

    fn raw_subscription<T: RosMessage>(&mut self, topic: &str, qos: QosProfile) -> Result<Subscription<T>, RuntimeError> {
        let resolved = self.resolve(topic)?;
        let t = self.topic::<T>(&resolved, &qos)?;
        self.node.create_subscription(&t, Some(qos)).map_err(|e| RuntimeError::Dds(format!("subscription {resolved}: {e:?}")))
    }

    pub fn subscription<T: RosMessage>(&mut self, topic: &str, qos: QosProfile) -> Result<Sub<T>, RuntimeError> {
        let resolved = self.resolve(topic)?;
        let mut inner = self.raw_subscription::<T>(&resolved, qos)?;
        let t = self.token();
        self.poll
            .registry()
            .register(&mut inner, t, Interest::READABLE)
            .map_err(|e| RuntimeError::Dds(format!("register {resolved}: {e}")))?;
        Ok(Sub { inner, topic: resolved, undecodable: Default::default() })
    }

    pub fn shutdown_requested(&self) -> bool {
        self.shutdown.load(Ordering::SeqCst)
    }
    /// Asks the loop to end (as SIGINT would).
    pub fn request_shutdown(&self) {
        self.shutdown.store(true, Ordering::SeqCst);
    }

    /// Blocks until some subscription has news or `timeout` passes (at most 50 ms at a time, so a signal
    /// is noticed). Updates the sim clock from `/clock`.
    pub fn spin_once(&mut self, timeout: Duration) {
        let t = timeout.min(Duration::from_millis(50));
        if let Err(e) = self.poll.poll(&mut self.events, Some(t)) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                eprintln!("[error] poll: {e}");
            }
        }
        if let Some(sub) = &self.clock_sub {
            while let Ok(Some((c, _))) = sub.take() {
                self.sim_clock.set_ns(time_to_ns(&c.clock));
            }
        }
    }

    /// Polls until `cond` holds, `timeout` passes, or shutdown is requested. `cond` is checked first,
    /// so data already waiting is never missed.
    pub fn wait_until(&mut self, timeout: Duration, mut cond: impl FnMut(&Self) -> bool) -> Wait {
        let deadline = Instant::now() + timeout;
        loop {
            if cond(self) {
                return Wait::Ready;
            }
            if self.shutdown_requested() {
                return Wait::Shutdown;
            }
            let now = Instant::now();
            if now >= deadline {
                return Wait::Timeout;
            }
            self.spin_once(deadline - now);
        }
    }

    /// Chained lockstep: drains `sub` into `inbox` until the message stamped `t_ns` is queued
    /// (≤ `timeout`, wall), then takes it ([`Inbox::after_wait`]). On [`Upstream::Missing`] the caller
    /// holds `inbox.last` and logs in its own words.
    pub fn wait_for_stamped<T: RosMessage + Stamped>(
        &mut self,
        sub: &Sub<T>,
        inbox: &mut Inbox<T>,
        t_ns: i64,
        timeout: Duration,
    ) -> Upstream<T> {
        let w = self.wait_until(timeout, |_| {
            while let Some(m) = sub.take() {
                inbox.push(m);
            }
            inbox.queue_has(t_ns)
        });
        inbox.after_wait(w, t_ns)
    }

    /// The start-up every lockstep node does: wait (≤ `timeout`) until `peers_ready` (its plant,
    /// its consumers), then [`Self::announce_ready`]. `Ok(true)`: go on; `Ok(false)`: shutdown was
    /// requested meanwhile; a timeout is [`RuntimeError::StartupTimeout`] with `missing()`'s words.
    pub fn start_when(
        &mut self,
        timeout: Duration,
        peers_ready: impl FnMut(&Self) -> bool,
        missing: impl FnOnce() -> String,
    ) -> Result<bool, RuntimeError> {
        match self.wait_until(timeout, peers_ready) {
            Wait::Ready => self.announce_ready().map(|()| true),
            Wait::Shutdown => Ok(false),
            Wait::Timeout => Err(RuntimeError::StartupTimeout { missing: missing(), waited_s: timeout.as_secs_f64() }),
        }
    }

    /// Logs to stderr (the launcher prefixes the node name) and to `/rosout`.
    pub fn log(&self, level: LogLevel, msg: &str) {
        if (level as u8) < (self.log_level as u8) {
            return;
        }
        let tag = match level {
            LogLevel::Debug => "debug",
            LogLevel::Info => "info",
            LogLevel::Warn => "warn",
            LogLevel::Error => "error",
            LogLevel::Fatal => "fatal",
        };
        eprintln!("[{tag}] {msg}");
        rosout!(self.node, level, "{}", msg);
    }
    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg)
    }
    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg)
    }
    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg)
    }

    /// Tells the lockstep plant this node is ready: call it once every subscription this node needs has
    /// matched its publishers *from the reader's side* ([`Sub::publisher_count`]). The writer side alone
    /// is not enough: a writer can see a reader before the reader sees the writer, and what it sends in
    /// between can be lost to that reader.
    pub fn announce_ready(&mut self) -> Result<(), RuntimeError> {
        if self.ready_pub.is_none() {
            self.ready_pub = Some(self.publisher::<ReadyMsg>(READY_TOPIC, qos::ready())?);
        }
        let me = self.fully_qualified_name();
        if let Some(p) = &self.ready_pub {
            p.publish(ReadyMsg { data: me })?;
        }
        Ok(())
    }

    /// Waits until `n` distinct other nodes have announced readiness, plus `TENDON_EXTRA_READY`
    /// more: the launcher sets it to the number of recorders it starts, so a lockstep plant
    /// waits for them without its config knowing.
    pub fn wait_for_ready(&mut self, n: usize, timeout: Duration) -> Result<Wait, RuntimeError> {
        let n = n + extra_ready()?;
        if self.ready_sub.is_none() {
            self.ready_sub = Some(self.subscription::<ReadyMsg>(READY_TOPIC, qos::ready())?);
        }
        let sub = self.ready_sub.take();
        let mut seen = std::mem::take(&mut self.ready_seen);
        let w = self.wait_until(timeout, |_| {
            if let Some(s) = &sub {
                while let Some(m) = s.take() {
                    seen.insert(m.data);
                }
            }
            seen.len() >= n
        });
        self.ready_sub = sub;
        self.ready_seen = seen;
        Ok(w)
    }

    /// Nodes that announced readiness so far.
    pub fn ready_nodes(&self) -> Vec<String> {
        self.ready_seen.iter().cloned().collect()
    }

    /// Prints one `TENDON_SUMMARY {json}` line for the launcher's end-of-run summary.
    pub fn summary(&self, v: &serde_json::Value) {
        println!("TENDON_SUMMARY {v}");
    }
}

impl<P: NodeParams> Drop for Runtime<P> {
    fn drop(&mut self) {
        self.node.stop_spinner();
        if let Some(h) = self.spinner.take() {
            let _ = h.join();
        }
    }
}

/// `TENDON_EXTRA_READY` (unset or empty = 0).
pub fn extra_ready() -> Result<usize, RuntimeError> {
    match std::env::var("TENDON_EXTRA_READY") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => s.trim().parse().map_err(|_| RuntimeError::BadArgs(format!("TENDON_EXTRA_READY '{s}' is not a count"))),
    }
}

// NameError carries no Display; keep its debug text in a 'static for the error variant.
fn leak_reason(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}
