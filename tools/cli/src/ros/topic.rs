//! `tendon topic list|echo|pub|hz`, after `ros2 topic`. Types known only by name are handled as raw
//! CDR (`tendon_runtime::raw`) and decoded/encoded from their `.msg` definitions
//! (`tendon_bag::dynamic`, definitions from [`super::defs`]).

use std::collections::VecDeque;
use std::io::Write;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand, ValueEnum};
use tendon_runtime::{
    discovery::{graph_of, TopicEntry},
    raw::{adapted_reader_profile, desc_to_profile, RawPublisher, RawSubscription},
    Runtime,
};

use tendon_bag::QosProfileDesc;

use super::{defs::message_type, secs, settle, tool_node, ToolError, ToolParams};

/// `tendon topic ...`
#[derive(Debug, Subcommand)]
pub enum TopicCmd {
    /// List topics (with -t, their types), like `ros2 topic list`.
    List(ListArgs),
    /// Print the messages on a topic, decoded, as YAML (or JSON lines).
    Echo(EchoArgs),
    /// Publish a message given as YAML.
    Pub(PubArgs),
    /// Print the rate at which a topic's messages arrive.
    Hz(HzArgs),
}

/// `tendon topic list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Also print each topic's type(s).
    #[arg(short = 't', long)]
    pub show_types: bool,
    /// Print only the number of topics.
    #[arg(short, long)]
    pub count_topics: bool,
    /// Also list hidden topics (a name part starting with '_').
    #[arg(long)]
    pub include_hidden_topics: bool,
    /// Time to listen for participants, s (see `tendon node list --help`).
    #[arg(long, default_value_t = 4.0, value_name = "SECONDS")]
    pub spin_time: f64,
}

/// Output format of `echo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// One YAML document per message, each followed by `---` (as `ros2 topic echo`).
    Yaml,
    /// One JSON object per line.
    Json,
}

/// `tendon topic echo`.
#[derive(Debug, Args)]
pub struct EchoArgs {
    pub topic: String,
    /// Message type (pkg/msg/Type); by default the type the publishers announce.
    #[arg(value_name = "TYPE")]
    pub type_name: Option<String>,
    /// Print one message and exit.
    #[arg(long, conflicts_with = "count")]
    pub once: bool,
    /// Print N messages and exit.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    #[arg(long, value_enum, default_value_t = Format::Yaml)]
    pub format: Format,
    /// Give up (exit 1) if no publisher appears / no message arrives within this time, s.
    #[arg(long, value_name = "SECONDS")]
    pub timeout: Option<f64>,
    /// Reader reliability. Best-effort by default: a reliable reader that falls behind makes a
    /// reliable keep-last writer block, and the lockstep plant treats that as fatal.
    #[arg(long, value_enum, default_value_t = ReliabilityArg::BestEffort)]
    pub qos_reliability: ReliabilityArg,
}

/// Reliability choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReliabilityArg {
    Reliable,
    BestEffort,
}

/// Durability choice for `pub`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DurabilityArg {
    Volatile,
    TransientLocal,
}

/// `tendon topic pub`.
#[derive(Debug, Args)]
pub struct PubArgs {
    pub topic: String,
    /// Message type, pkg/msg/Type.
    #[arg(value_name = "TYPE")]
    pub type_name: String,
    /// The message as YAML, e.g. '{data: hello}'; missing fields are zero/empty.
    #[arg(value_name = "YAML", default_value = "{}", allow_hyphen_values = true)]
    pub values: String,
    /// Publish once and exit.
    #[arg(long, conflicts_with = "times")]
    pub once: bool,
    /// Publish N times and exit.
    #[arg(long, short = 't', value_name = "N")]
    pub times: Option<u64>,
    /// Publishing rate, Hz.
    #[arg(long, short = 'r', default_value_t = 1.0, value_name = "HZ")]
    pub rate: f64,
    /// Wait for this many matched subscriptions before publishing (default 1 with --once/--times, else 0).
    #[arg(long, short = 'w', value_name = "N")]
    pub wait_matching_subscriptions: Option<usize>,
    /// Longest wait for those subscriptions, s (then exit 1).
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    pub max_wait_time_s: f64,
    #[arg(long, value_enum, default_value_t = ReliabilityArg::Reliable)]
    pub qos_reliability: ReliabilityArg,
    #[arg(long, value_enum, default_value_t = DurabilityArg::Volatile)]
    pub qos_durability: DurabilityArg,
    /// History depth (keep-last).
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub qos_depth: usize,
    /// Do not print each published message.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `tendon topic hz`.
#[derive(Debug, Args)]
pub struct HzArgs {
    pub topic: String,
    /// Number of most recent intervals the statistics use.
    #[arg(long, short = 'w', default_value_t = 10000, value_name = "N")]
    pub window: usize,
    /// Stop after this long (from the first message), s; by default run until Ctrl-C.
    #[arg(long, value_name = "SECONDS")]
    pub duration_s: Option<f64>,
    /// Give up (exit 1) if no publisher appears / no message arrives within this time, s.
    #[arg(long, value_name = "SECONDS")]
    pub timeout: Option<f64>,
}

pub fn run(cmd: &TopicCmd) -> Result<(), ToolError> {
    match cmd {
        TopicCmd::List(a) => list(a),
        TopicCmd::Echo(a) => echo(a),
        TopicCmd::Pub(a) => publish(a),
        TopicCmd::Hz(a) => hz(a),
    }
}

fn is_hidden(topic: &str) -> bool {
    topic.split('/').any(|t| t.starts_with('_'))
}

/// `name [type, type]` lines for `ros2 topic list -t`.
pub fn format_list(topics: &[(String, Vec<String>)], show_types: bool) -> String {
    let mut out = String::new();
    for (name, types) in topics {
        if show_types {
            out.push_str(&format!("{name} [{}]\n", types.join(", ")));
        } else {
            out.push_str(&format!("{name}\n"));
        }
    }
    out
}

fn list(a: &ListArgs) -> Result<(), ToolError> {
    let min = secs("--spin-time", a.spin_time)?;
    let max = min + Duration::from_secs(1);
    let mut rt = tool_node()?;
    let topics = settle(
        &mut rt,
        min,
        Duration::from_millis(500),
        max,
        |rt| {
            graph_of(rt)
                .topics
                .into_iter()
                .map(|t| {
                    let mut types = t.type_names;
                    types.sort();
                    (t.name, types)
                })
                .collect::<Vec<_>>()
        },
        |_| true,
    );
    let shown: Vec<(String, Vec<String>)> = topics.into_iter().filter(|(n, _)| a.include_hidden_topics || !is_hidden(n)).collect();
    if a.count_topics {
        println!("{}", shown.len());
    } else {
        print!("{}", format_list(&shown, a.show_types));
    }
    Ok(())
}

/// Waits until `topic` has a publisher; `None` on timeout or Ctrl-C.
fn wait_for_publisher(rt: &mut Runtime<ToolParams>, topic: &str, timeout: Option<Duration>) -> Option<TopicEntry> {
    let start = Instant::now();
    loop {
        if let Some(t) = graph_of(rt).topic(topic) {
            if !t.publishers.is_empty() {
                // Others of the same topic are usually announced within a few ms of the first.
                rt.spin_once(Duration::from_millis(100));
                return graph_of(rt).topic(topic).cloned();
            }
        }
        if rt.shutdown_requested() || timeout.is_some_and(|t| start.elapsed() >= t) {
            return None;
        }
        rt.spin_once(Duration::from_millis(50));
    }
}

/// The type to use on `entry`: `given`, else the one type its publishers announce.
fn pick_type(topic: &str, entry: &TopicEntry, given: Option<&str>) -> Result<String, ToolError> {
    let announced: Vec<&String> = entry.publishers.iter().map(|p| &p.type_name).collect();
    if let Some(g) = given {
        let full = tendon_bag::TypeName::parse(g).map(|t| t.full()).unwrap_or_else(|_| g.to_string());
        if !announced.is_empty() && !announced.iter().any(|t| **t == full) {
            eprintln!("[warn] {topic}: publishers announce {announced:?}, not {full}; nothing may match");
        }
        return Ok(full);
    }
    let mut types: Vec<&String> = announced;
    types.sort();
    types.dedup();
    match types.as_slice() {
        [one] => Ok((*one).clone()),
        [] => Err(ToolError::graph(format!("{topic}: no publisher announces a type"))),
        many => Err(ToolError::input(format!("{topic} has publishers of several types {many:?}: give the type"))),
    }
}

/// Best-effort, volatile, keep-last 1000: matches every writer and never holds one back.
fn best_effort_reader() -> QosProfileDesc {
    QosProfileDesc { depth: 1000, reliability: 2, durability: 2, ..QosProfileDesc::default() }
}

fn resolve(rt: &Runtime<ToolParams>, topic: &str) -> Result<String, ToolError> {
    rt.resolve(topic).map_err(ToolError::input)
}

fn echo(a: &EchoArgs) -> Result<(), ToolError> {
    let timeout = a.timeout.map(|t| secs("--timeout", t)).transpose()?;
    let limit = if a.once { Some(1) } else { a.count };
    let mut mtype = a.type_name.as_deref().map(message_type).transpose()?;
    let mut rt = tool_node()?;
    let topic = resolve(&rt, &a.topic)?;
    let start = Instant::now();
    let Some(entry) = wait_for_publisher(&mut rt, &topic, timeout) else {
        if rt.shutdown_requested() {
            return Ok(());
        }
        return Err(ToolError::graph(format!("no publisher on {topic} within {:.1} s", start.elapsed().as_secs_f64())));
    };
    let type_name = pick_type(&topic, &entry, a.type_name.as_deref())?;
    let mt = match mtype.take() {
        Some(m) => m,
        None => message_type(&type_name)?,
    };
    let qos = match a.qos_reliability {
        ReliabilityArg::BestEffort => desc_to_profile(&best_effort_reader(), 10),
        ReliabilityArg::Reliable => adapted_reader_profile(&entry.offered_qos(), 1000),
    };
    let mut sub = RawSubscription::new(&mut rt, &topic, &type_name, &qos)?;
    let mut printed: u64 = 0;
    let stdout = std::io::stdout();
    while !rt.shutdown_requested() && limit.is_none_or(|n| printed < n) {
        if printed == 0 && timeout.is_some_and(|t| start.elapsed() >= t) {
            return Err(ToolError::graph(format!(
                "no message on {topic} within {:.1} s (publishers: {})",
                start.elapsed().as_secs_f64(),
                entry.publishers.len()
            )));
        }
        rt.spin_once(Duration::from_millis(50));
        while let Some(m) = sub.take() {
            let v = match mt.decode(&m.data) {
                Ok(v) => v,
                Err(e) => {
                    eprintln!("[warn] {topic}: cannot decode a {}-byte sample as {type_name}: {e}", m.data.len());
                    continue;
                }
            };
            let text = match a.format {
                Format::Yaml => serde_yaml_ng::to_string(&v).map(|y| format!("{y}---\n")).map_err(|e| e.to_string()),
                Format::Json => serde_json::to_string(&v).map(|j| format!("{j}\n")).map_err(|e| e.to_string()),
            };
            let text = text.map_err(|e| ToolError::graph(format!("formatting a {type_name}: {e}")))?;
            let mut out = stdout.lock();
            // A closed pipe (`| head`) ends the echo quietly.
            if out.write_all(text.as_bytes()).and_then(|_| out.flush()).is_err() {
                return Ok(());
            }
            printed += 1;
            if limit.is_some_and(|n| printed >= n) {
                break;
            }
        }
    }
    Ok(())
}

fn publish(a: &PubArgs) -> Result<(), ToolError> {
    // Everything about the input is checked before DDS starts.
    let mt = message_type(&a.type_name)?;
    let cdr = mt.encode_yaml(&a.values).map_err(|e| ToolError::input(format!("message for {}: {e}", mt.root())))?;
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(ToolError::input(format!("--rate must be a finite number > 0, got {}", a.rate)));
    }
    if a.times == Some(0) {
        return Err(ToolError::input("--times must be at least 1"));
    }
    if a.qos_depth == 0 {
        return Err(ToolError::input("--qos-depth must be at least 1"));
    }
    let max_wait = secs("--max-wait-time-s", a.max_wait_time_s)?;
    let times = if a.once { Some(1) } else { a.times };
    let wait_n = a.wait_matching_subscriptions.unwrap_or(if times.is_some() { 1 } else { 0 });
    let type_name = mt.root().to_string();
    let shown = serde_json::to_string(&mt.decode(&cdr).map_err(|e| ToolError::input(e.to_string()))?).unwrap_or_default();

    let mut rt = tool_node()?;
    let topic = resolve(&rt, &a.topic)?;
    let profile = desc_to_profile(
        &QosProfileDesc {
            depth: a.qos_depth as u64,
            reliability: if a.qos_reliability == ReliabilityArg::BestEffort { 2 } else { 1 },
            durability: if a.qos_durability == DurabilityArg::TransientLocal { 1 } else { 2 },
            ..QosProfileDesc::default()
        },
        10,
    );
    let mut publisher = RawPublisher::new(&rt, &topic, &type_name, &profile)?;
    if wait_n > 0 {
        let start = Instant::now();
        while publisher.subscription_count() < wait_n {
            if rt.shutdown_requested() {
                return Ok(());
            }
            if start.elapsed() >= max_wait {
                return Err(ToolError::graph(format!(
                    "{topic}: {} of {wait_n} subscriptions matched within {:.1} s",
                    publisher.subscription_count(),
                    max_wait.as_secs_f64()
                )));
            }
            rt.spin_once(Duration::from_millis(20));
        }
        // The writer matched the reader; give the reader a moment to match the writer too, or the
        // first samples can be dropped on its side (NOTES pitfall 3).
        std::thread::sleep(Duration::from_millis(300));
    }
    let period = Duration::from_secs_f64(1.0 / a.rate);
    let mut next = Instant::now();
    let mut sent: u64 = 0;
    while !rt.shutdown_requested() && times.is_none_or(|n| sent < n) {
        publisher.publish(&cdr)?;
        sent += 1;
        if !a.quiet {
            println!("publishing #{sent}: {shown}");
        }
        if times.is_some_and(|n| sent >= n) {
            break;
        }
        next += period;
        let now = Instant::now();
        if next > now {
            rt.spin_once(next - now);
            // spin_once returns early on news; sleep what is left.
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
        }
    }
    if a.qos_reliability == ReliabilityArg::Reliable && wait_n > 0 && !publisher.wait_for_acknowledgments(Duration::from_secs(5)) {
        eprintln!("[warn] {topic}: not every subscription acknowledged the last sample within 5 s");
    }
    Ok(())
}

/// Rate statistics over a window of arrival intervals, as `ros2 topic hz` prints them.
#[derive(Debug, Clone, PartialEq)]
pub struct RateStats {
    pub rate_hz: f64,
    pub min_s: f64,
    pub max_s: f64,
    pub std_dev_s: f64,
    /// Intervals in the window.
    pub window: usize,
}

/// Statistics of `intervals_s` (mean rate = 1 / mean interval); `None` if empty.
pub fn rate_stats(intervals_s: &VecDeque<f64>) -> Option<RateStats> {
    let n = intervals_s.len();
    if n == 0 {
        return None;
    }
    let mean = intervals_s.iter().sum::<f64>() / n as f64;
    let var = intervals_s.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    Some(RateStats {
        rate_hz: if mean > 0.0 { 1.0 / mean } else { f64::INFINITY },
        min_s: intervals_s.iter().copied().fold(f64::INFINITY, f64::min),
        max_s: intervals_s.iter().copied().fold(0.0, f64::max),
        std_dev_s: var.sqrt(),
        window: n,
    })
}

fn hz(a: &HzArgs) -> Result<(), ToolError> {
    if a.window < 1 {
        return Err(ToolError::input("--window must be at least 1"));
    }
    let timeout = a.timeout.map(|t| secs("--timeout", t)).transpose()?;
    let duration = a.duration_s.map(|t| secs("--duration-s", t)).transpose()?;
    let mut rt = tool_node()?;
    let topic = resolve(&rt, &a.topic)?;
    let start = Instant::now();
    let Some(entry) = wait_for_publisher(&mut rt, &topic, timeout) else {
        if rt.shutdown_requested() {
            return Ok(());
        }
        return Err(ToolError::graph(format!("no publisher on {topic} within {:.1} s", start.elapsed().as_secs_f64())));
    };
    let type_name = pick_type(&topic, &entry, None)?;
    // Sensor-data QoS, as `ros2 topic hz`: a measuring tool must never slow the publisher down.
    let mut sub = RawSubscription::new(&mut rt, &topic, &type_name, &desc_to_profile(&best_effort_reader(), 10))?;
    let mut intervals: VecDeque<f64> = VecDeque::new();
    let mut last: Option<u64> = None;
    let mut first: Option<Instant> = None;
    let mut next_print = Instant::now() + Duration::from_secs(1);
    let print = |intervals: &VecDeque<f64>| {
        if let Some(s) = rate_stats(intervals) {
            println!(
                "average rate: {:.3}\n\tmin: {:.6}s max: {:.6}s std dev: {:.6}s window: {}",
                s.rate_hz,
                s.min_s,
                s.max_s,
                s.std_dev_s,
                s.window + 1
            );
        }
    };
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(20));
        // The writer's source timestamp: DDS hands samples over in bursts, so take times would
        // measure this loop, not the publisher (ros2 topic hz has the same effect with callbacks).
        while let Some(m) = sub.take() {
            let t_ns = m.source_timestamp_ns.unwrap_or(m.receive_time_ns);
            first.get_or_insert_with(Instant::now);
            if let Some(l) = last {
                intervals.push_back(t_ns.saturating_sub(l) as f64 * 1e-9);
                while intervals.len() > a.window {
                    intervals.pop_front();
                }
            }
            last = Some(t_ns);
        }
        let now = Instant::now();
        if first.is_none() && timeout.is_some_and(|t| start.elapsed() >= t) {
            return Err(ToolError::graph(format!("no message on {topic} within {:.1} s", start.elapsed().as_secs_f64())));
        }
        if now >= next_print {
            print(&intervals);
            next_print = now + Duration::from_secs(1);
        }
        if let (Some(d), Some(f)) = (duration, first) {
            if now - f >= d {
                print(&intervals);
                break;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_stats_of_a_steady_100_hz_stream() {
        let v: VecDeque<f64> = std::iter::repeat_n(0.01, 99).collect();
        let s = rate_stats(&v).map(|s| (s.rate_hz, s.std_dev_s, s.window));
        let Some((r, sd, w)) = s else { panic!("no stats") };
        assert!((r - 100.0).abs() < 1e-9 && sd < 1e-12 && w == 99);
        assert_eq!(rate_stats(&VecDeque::new()), None);
    }

    #[test]
    fn list_format_matches_ros2_topic_list_t() {
        let t = vec![
            ("/clock".to_string(), vec!["builtin_interfaces/msg/Time".to_string(), "rosgraph_msgs/msg/Clock".to_string()]),
            ("/sea/state".to_string(), vec!["tendon_msgs/msg/SeaState".to_string()]),
        ];
        assert_eq!(
            format_list(&t, true),
            "/clock [builtin_interfaces/msg/Time, rosgraph_msgs/msg/Clock]\n/sea/state [tendon_msgs/msg/SeaState]\n"
        );
        assert_eq!(format_list(&t, false), "/clock\n/sea/state\n");
        assert!(is_hidden("/_private/x") && !is_hidden("/sea/state"));
    }
}
