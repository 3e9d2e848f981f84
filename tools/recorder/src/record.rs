//! The recorder: discovers topics at run time, subscribes to those selected (all, a list, a
//! regex, minus an exclude regex) with a raw CDR reader whose QoS is adapted to the writers'
//! offers, and writes every sample unchanged into a [`BagWriter`]. Channel QoS is what the
//! discovered writers offered; the type hash is computed by tendon_bag from the definitions.
//!
//! Timing: log time = receive time (what `ros2 bag record` stores), never earlier than the topic's
//! previous log time, publish time = the writer's source timestamp. A reliable reader withholds a
//! sample received after a lost one until the lost one is repaired; stamped with its own receive
//! time it would sort before the repaired one, and every reader that orders by log time (mcap,
//! Foxglove, `tendon bag`) would show the topic out of order. Durability: tendon_bag closes a chunk at least every 50 ms of log time and
//! `tick` is called every loop, so a SIGKILL loses at most the last 50 ms plus one loop period.
//!
//! Drops: per writer, sequence numbers skipped between received samples (a reliable writer that
//! overwrote unacknowledged samples, or best-effort loss), plus writes the bag refused. rustdds 0.15.1
//! also discarded, without a gap, the samples a reader held but had not taken when their reliable
//! writer left; the vendored patch keeps them (third_party/rustdds/TENDON_PATCH.md,
//! tests/tests/dds_delivery.rs). The guard for that loss stays: when a writer leaves while the
//! recorder is more than 20 ms behind, it warns and reports `suspected_tail_loss` ≈ receive rate ×
//! backlog (an estimate, kept apart from `drops`).

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
    time::{Duration, Instant},
};

use anyhow::{bail, Context, Result};
use clap::Args;
use regex::Regex;
use serde::{Deserialize, Serialize};
use tendon_bag::{BagWriter, ChannelId, TopicInfo, WriterOptions};
use tendon_runtime::{
    discovery,
    raw::{adapted_reader_profile, RawSubscription},
    NodeParams, Runtime,
};

use crate::defs::Definitions;

/// The recorder has no ROS parameters; everything is a command-line flag (the launcher's
/// `record:` section turns into these flags).
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RecorderParams {}

impl NodeParams for RecorderParams {
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// `bag_recorder` / `tendon bag record` flags (close to `ros2 bag record`).
#[derive(Debug, Clone, Args, PartialEq)]
pub struct RecordArgs {
    /// Record every topic discovered (now and later).
    #[arg(long, short = 'a')]
    pub all: bool,
    /// Record these topics (waits for them to appear).
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    pub topics: Vec<String>,
    /// Positional topics (same as --topics).
    #[arg(value_name = "TOPIC")]
    pub positional_topics: Vec<String>,
    /// Record topics whose name matches this regex (whole name).
    #[arg(long, short = 'e', value_name = "RE")]
    pub regex: Option<String>,
    /// Do not record topics matching this regex (applies to --all and --regex).
    #[arg(long, short = 'x', value_name = "RE")]
    pub exclude: Option<String>,
    /// Also record hidden topics (a path component starting with `_`).
    #[arg(long)]
    pub include_hidden_topics: bool,
    /// Bag folder (default bags/<launch name or 'tendon'>_<UTC time>).
    #[arg(long, short = 'o', value_name = "DIR", conflicts_with = "output_dir")]
    pub output: Option<PathBuf>,
    /// Create the bag as `<DIR>/<launch name or 'tendon'>_<UTC time>`.
    #[arg(long, value_name = "DIR")]
    pub output_dir: Option<PathBuf>,
    /// Split into a new file once the current one reaches this many bytes.
    #[arg(long, short = 'b', value_name = "BYTES")]
    pub max_bag_size: Option<u64>,
    /// Split into a new file once the current one spans this many seconds.
    #[arg(long, short = 'd', value_name = "SECONDS")]
    pub max_bag_duration: Option<f64>,
    /// With --all/--regex: how long to let discovery settle before announcing readiness.
    #[arg(long, default_value_t = 1.0, value_name = "SECONDS")]
    pub discovery_settle_s: f64,
    /// Announce readiness anyway after this long (with a warning naming what is missing).
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS")]
    pub ready_timeout_s: f64,
    /// How often to look for new topics.
    #[arg(long, default_value_t = 0.1, value_name = "SECONDS")]
    pub discovery_period_s: f64,
    /// Reader history depth (samples buffered per topic between two takes).
    #[arg(long, default_value_t = 10_000)]
    pub reader_depth: usize,
    /// metadata.yaml version (9 = Kilted names, 8 = integers for Humble..Jazzy readers).
    #[arg(long, default_value_t = tendon_bag::METADATA_VERSION)]
    pub metadata_version: u32,
    /// Stop by itself after this many wall-clock seconds.
    #[arg(long, value_name = "SECONDS")]
    pub duration_s: Option<f64>,
}

impl Default for RecordArgs {
    fn default() -> Self {
        Self {
            all: false,
            topics: Vec::new(),
            positional_topics: Vec::new(),
            regex: None,
            exclude: None,
            include_hidden_topics: false,
            output: None,
            output_dir: None,
            max_bag_size: None,
            max_bag_duration: None,
            discovery_settle_s: 1.0,
            ready_timeout_s: 30.0,
            discovery_period_s: 0.1,
            reader_depth: 10_000,
            metadata_version: tendon_bag::METADATA_VERSION,
            duration_s: None,
        }
    }
}

/// Which topics to record.
#[derive(Debug, Clone)]
pub struct Selection {
    pub all: bool,
    /// Explicit topics, resolved (absolute).
    pub topics: Vec<String>,
    pub regex: Option<Regex>,
    pub exclude: Option<Regex>,
    pub include_hidden: bool,
}

impl Selection {
    pub fn from_args(a: &RecordArgs) -> Result<Self> {
        let whole = |re: &str| Regex::new(&format!("^(?:{re})$")).with_context(|| format!("bad regex '{re}'"));
        let mut topics: Vec<String> =
            a.topics.iter().chain(&a.positional_topics).map(|t| if t.starts_with('/') { t.clone() } else { format!("/{t}") }).collect();
        topics.dedup();
        let s = Self {
            all: a.all,
            topics,
            regex: a.regex.as_deref().map(whole).transpose()?,
            exclude: a.exclude.as_deref().map(whole).transpose()?,
            include_hidden: a.include_hidden_topics,
        };
        if !s.all && s.topics.is_empty() && s.regex.is_none() {
            bail!("nothing to record: give --all, --topics T.., or --regex RE");
        }
        Ok(s)
    }

    /// Whether `topic` is selected.
    pub fn wants(&self, topic: &str) -> bool {
        if self.topics.iter().any(|t| t == topic) {
            return true;
        }
        let hidden = topic.split('/').any(|c| c.starts_with('_'));
        if hidden && !self.include_hidden {
            return false;
        }
        let picked = self.all || self.regex.as_ref().is_some_and(|r| r.is_match(topic));
        picked && !self.exclude.as_ref().is_some_and(|x| x.is_match(topic))
    }

    /// Only an explicit list: readiness means "every listed topic matched".
    pub fn explicit_only(&self) -> bool {
        !self.all && self.regex.is_none()
    }
}

/// `<parent>/<name>_<YYYY_MM_DD-HH_MM_SS>` (UTC), the name from `TENDON_LAUNCH_NAME` or `tendon`;
/// `_1`, `_2`, ... appended when that exists (two runs in one second). The folder is created here
/// (atomically, so concurrent recorders never share one); `BagWriter::create` accepts it empty.
pub fn bag_dir_in(parent: &Path) -> Result<PathBuf> {
    let name = std::env::var("TENDON_LAUNCH_NAME").ok().filter(|s| !s.is_empty()).unwrap_or_else(|| "tendon".into());
    let stamp = chrono::Utc::now().format("%Y_%m_%d-%H_%M_%S");
    std::fs::create_dir_all(parent).with_context(|| format!("cannot create bag folder {}", parent.display()))?;
    for i in 0..1000 {
        let dir = if i == 0 { parent.join(format!("{name}_{stamp}")) } else { parent.join(format!("{name}_{stamp}_{i}")) };
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("cannot create bag {}", dir.display())),
        }
    }
    bail!("no free bag name {name}_{stamp}_N in {}", parent.display())
}

/// What one recorded topic ended with.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TopicResult {
    pub topic: String,
    pub type_name: String,
    pub messages: u64,
    pub drops: u64,
    /// Estimated samples lost when a writer left while the recorder was behind (see module doc).
    pub suspected_tail_loss: u64,
    pub publishers: usize,
}

/// The run's outcome (also printed as the `TENDON_SUMMARY` line).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RecordSummary {
    pub bag: PathBuf,
    pub topics: Vec<TopicResult>,
    /// Topics seen but not recorded, with the reason (unknown type, type conflict, ...).
    pub skipped: BTreeMap<String, String>,
    pub total_messages: u64,
    pub total_drops: u64,
    pub total_suspected_tail_loss: u64,
    pub files: usize,
}

impl RecordSummary {
    /// The launcher's summary object: `bag`, `messages.<topic>`, `drops`, ...
    pub fn to_json(&self) -> serde_json::Value {
        let msgs: serde_json::Map<String, serde_json::Value> =
            self.topics.iter().map(|t| (t.topic.clone(), serde_json::Value::from(t.messages))).collect();
        let drops: serde_json::Map<String, serde_json::Value> =
            self.topics.iter().filter(|t| t.drops > 0).map(|t| (t.topic.clone(), serde_json::Value::from(t.drops))).collect();
        let mut v = serde_json::json!({
            "bag": self.bag.display().to_string(),
            "messages": msgs,
            "total_messages": self.total_messages,
            "drops": self.total_drops,
            "files": self.files,
        });
        if !drops.is_empty() {
            v["drops_per_topic"] = serde_json::Value::Object(drops);
        }
        if self.total_suspected_tail_loss > 0 {
            v["suspected_tail_loss"] = serde_json::Value::from(self.total_suspected_tail_loss);
        }
        if !self.skipped.is_empty() {
            v["skipped"] = serde_json::to_value(&self.skipped).unwrap_or_default();
        }
        v
    }
}

struct Recorded {
    sub: RawSubscription,
    channel: ChannelId,
    messages: u64,
    write_errors: u64,
    drops_logged: u64,
    /// How far behind the newest sample of the last drain was (now − receive time), ns.
    backlog_ns: u64,
    /// Receive rate over the last full ~1 s window, Hz, and the window being counted.
    rate_hz: f64,
    window_start_ns: u64,
    window_count: u64,
    writers_lost_seen: u64,
    suspected_tail_loss: u64,
    /// Log time of the last message written on this topic, ns.
    last_log_ns: u64,
}

fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// Runs the recorder on `rt` until shutdown is requested (SIGINT/SIGTERM) or `duration_s`.
pub fn run<P: NodeParams>(rt: &mut Runtime<P>, args: &RecordArgs) -> Result<RecordSummary> {
    let sel = Selection::from_args(args)?;
    let sel = Selection { topics: sel.topics.iter().map(|t| rt.resolve(t)).collect::<Result<_, _>>()?, ..sel };
    let dir = match (&args.output, &args.output_dir) {
        (Some(o), _) => o.clone(),
        (None, Some(d)) => bag_dir_in(d)?,
        (None, None) => bag_dir_in(Path::new("bags"))?,
    };
    let opts = WriterOptions {
        max_bag_size_bytes: args.max_bag_size,
        max_bag_duration_s: args.max_bag_duration,
        metadata_version: args.metadata_version,
        ..WriterOptions::default()
    };
    if let Some(d) = args.max_bag_duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--max-bag-duration must be a positive number of seconds, got {d}");
        }
    }
    let mut writer = BagWriter::create(&dir, opts).with_context(|| format!("cannot create bag {}", dir.display()))?;
    let defs = Definitions::discover();
    rt.info(&format!(
        "recording into {} ({})",
        dir.display(),
        if sel.explicit_only() { format!("topics {:?}", sel.topics) } else { "discovering topics".into() }
    ));

    let started = Instant::now();
    let period = Duration::from_secs_f64(args.discovery_period_s.max(0.01));
    let mut last_discovery: Option<Instant> = None;
    let mut recorded: BTreeMap<String, Recorded> = BTreeMap::new();
    let mut skipped: BTreeMap<String, String> = BTreeMap::new();
    let mut announced = false;
    let settle = Duration::from_secs_f64(args.discovery_settle_s.max(0.0));
    let ready_timeout = Duration::from_secs_f64(args.ready_timeout_s.max(0.0));
    let stop_at = args.duration_s.map(|d| started + Duration::from_secs_f64(d.max(0.0)));

    let drain = |rt: &mut Runtime<P>, recorded: &mut BTreeMap<String, Recorded>, writer: &mut BagWriter| -> u64 {
        let mut n = 0;
        for r in recorded.values_mut() {
            let mut newest_rx = None;
            while let Some(m) = r.sub.take() {
                n += 1;
                newest_rx = Some(m.receive_time_ns);
                if r.window_count == 0 {
                    r.window_start_ns = m.receive_time_ns;
                }
                r.window_count += 1;
                let span = m.receive_time_ns.saturating_sub(r.window_start_ns);
                if span >= 1_000_000_000 {
                    r.rate_hz = r.window_count as f64 / (span as f64 * 1e-9);
                    r.window_count = 0;
                }
                let publish = m.source_timestamp_ns.unwrap_or(m.receive_time_ns);
                let seq = (m.sequence_number & 0xFFFF_FFFF) as u32;
                // Delivered after the samples before it: logged no earlier than them.
                let log_ns = m.receive_time_ns.max(r.last_log_ns);
                r.last_log_ns = log_ns;
                match writer.write(r.channel, log_ns, publish, &m.data, seq) {
                    Ok(()) => r.messages += 1,
                    Err(e) => {
                        r.write_errors += 1;
                        if r.write_errors == 1 {
                            rt.error(&format!("{}: write failed: {e}", r.sub.topic()));
                        }
                    }
                }
            }
            r.backlog_ns = newest_rx.map_or(0, |rx| now_ns().saturating_sub(rx));
            r.sub.poll_status();
            // A writer left while we were behind: what it had delivered but we had not taken is gone
            // without a trace (rustdds forgets a lost reliable writer's samples), so estimate it.
            if r.sub.writers_lost() > r.writers_lost_seen {
                r.writers_lost_seen = r.sub.writers_lost();
                if r.backlog_ns > 20_000_000 {
                    let est = (r.rate_hz * r.backlog_ns as f64 * 1e-9).round() as u64;
                    r.suspected_tail_loss += est;
                    rt.warn(&format!(
                        "{}: a writer left while the recorder was {:.0} ms behind; about {est} of its last samples may be lost",
                        r.sub.topic(),
                        r.backlog_ns as f64 * 1e-6
                    ));
                }
            }
            let d = r.sub.drops();
            if d > r.drops_logged {
                rt.warn(&format!("{}: {} sample(s) lost (sequence gaps), {} so far", r.sub.topic(), d - r.drops_logged, d));
                r.drops_logged = d;
            }
        }
        n
    };

    loop {
        if rt.shutdown_requested() || stop_at.is_some_and(|t| Instant::now() >= t) {
            break;
        }
        if last_discovery.is_none_or(|t| t.elapsed() >= period) {
            last_discovery = Some(Instant::now());
            let g = discovery::graph_of(rt);
            for t in g.published_topics() {
                if recorded.contains_key(&t.name) || skipped.contains_key(&t.name) || !sel.wants(&t.name) {
                    continue;
                }
                // Writers decide the type: readers may differ (ros2-client's own /clock reader
                // uses builtin_interfaces/msg/Time, NOTES pitfall 5).
                let mut writer_types: Vec<&str> = t.publishers.iter().map(|p| p.type_name.as_str()).collect();
                writer_types.sort_unstable();
                writer_types.dedup();
                if writer_types.len() > 1 {
                    let why = format!("type conflict between writers: {writer_types:?}");
                    rt.warn(&format!("not recording {}: {why}", t.name));
                    skipped.insert(t.name.clone(), why);
                    continue;
                }
                let type_name = writer_types.first().copied().unwrap_or_default().to_string();
                let offers = t.offered_qos();
                let info = TopicInfo {
                    name: t.name.clone(),
                    type_name: type_name.clone(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: offers.clone(),
                    type_description_hash: None,
                };
                let channel = match writer.add_topic(&info, &defs.source()) {
                    Ok(c) => c,
                    Err(e) => {
                        let why = format!("{e}");
                        rt.warn(&format!("not recording {}: {why}", t.name));
                        skipped.insert(t.name.clone(), why);
                        continue;
                    }
                };
                let qos = adapted_reader_profile(&offers, args.reader_depth);
                match RawSubscription::new(rt, &t.name, &type_name, &qos) {
                    Ok(sub) => {
                        rt.info(&format!("recording {} [{type_name}] from {} writer(s)", t.name, t.publishers.len()));
                        recorded.insert(
                            t.name.clone(),
                            Recorded {
                                sub,
                                channel,
                                messages: 0,
                                write_errors: 0,
                                drops_logged: 0,
                                backlog_ns: 0,
                                rate_hz: 0.0,
                                window_start_ns: 0,
                                window_count: 0,
                                writers_lost_seen: 0,
                                suspected_tail_loss: 0,
                                last_log_ns: 0,
                            },
                        );
                    }
                    Err(e) => {
                        rt.warn(&format!("not recording {}: {e}", t.name));
                        skipped.insert(t.name.clone(), e.to_string());
                    }
                }
            }
            if !announced {
                let matched = |name: &str| recorded.get(name).is_some_and(|r| r.sub.publisher_count() >= 1);
                let ready = if sel.explicit_only() {
                    sel.topics.iter().all(|t| matched(t))
                } else {
                    started.elapsed() >= settle && recorded.keys().all(|t| matched(t))
                };
                let timed_out = started.elapsed() >= ready_timeout;
                if ready || timed_out {
                    if !ready {
                        let missing: Vec<&String> = sel.topics.iter().filter(|t| !matched(t)).collect();
                        rt.warn(&format!(
                            "announcing ready after {:.1} s without a matched writer on {missing:?}",
                            ready_timeout.as_secs_f64()
                        ));
                    }
                    rt.announce_ready()?;
                    announced = true;
                    rt.info(&format!("ready: recording {} topic(s)", recorded.len()));
                }
            }
        }
        // Take as soon as data arrives: a rustdds reliable reader can no longer take samples of a
        // writer that has gone (its reliability marker is dropped), so a writer that exits right
        // after its last sample would lose it to a sleeping recorder. The short sleep after a
        // drain batches bursts (per-sample wake-ups slow a lockstep loop on two cores).
        rt.spin_once(Duration::from_millis(10));
        drain(rt, &mut recorded, &mut writer);
        std::thread::sleep(Duration::from_micros(500));
        if let Err(e) = writer.tick(now_ns()) {
            rt.error(&format!("bag flush failed: {e}"));
        }
    }
    // In-flight samples: keep taking until 100 ms pass without one (at most 1 s).
    let end = Instant::now() + Duration::from_secs(1);
    let mut quiet_since = Instant::now();
    while Instant::now() < end && quiet_since.elapsed() < Duration::from_millis(100) {
        std::thread::sleep(Duration::from_millis(5));
        if drain(rt, &mut recorded, &mut writer) > 0 {
            quiet_since = Instant::now();
        }
    }
    let md = writer.finish().with_context(|| format!("finishing bag {}", dir.display()))?;
    let topics: Vec<TopicResult> = recorded
        .values()
        .map(|r| TopicResult {
            topic: r.sub.topic().to_string(),
            type_name: r.sub.type_name().to_string(),
            messages: r.messages,
            drops: r.sub.drops() + r.write_errors,
            suspected_tail_loss: r.suspected_tail_loss,
            publishers: r.sub.publisher_count(),
        })
        .collect();
    let summary = RecordSummary {
        bag: absolute(&dir),
        total_messages: topics.iter().map(|t| t.messages).sum(),
        total_drops: topics.iter().map(|t| t.drops).sum(),
        total_suspected_tail_loss: topics.iter().map(|t| t.suspected_tail_loss).sum(),
        topics,
        skipped,
        files: md.relative_file_paths.len(),
    };
    rt.info(&format!(
        "bag {} finished: {} messages on {} topics, {} dropped",
        summary.bag.display(),
        summary.total_messages,
        summary.topics.len(),
        summary.total_drops
    ));
    Ok(summary)
}

fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sel(args: RecordArgs) -> Selection {
        Selection::from_args(&args).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn selection_rules() {
        let s = sel(RecordArgs { all: true, exclude: Some("/sea/.*".into()), ..Default::default() });
        assert!(s.wants("/clock"));
        assert!(!s.wants("/sea/state"));
        assert!(!s.wants("/_hidden/x"));
        let s = sel(RecordArgs { regex: Some("/sea/(state|command)".into()), ..Default::default() });
        assert!(s.wants("/sea/state") && !s.wants("/sea/state2") && !s.wants("/clock"));
        let s = sel(RecordArgs { topics: vec!["clock".into()], ..Default::default() });
        assert!(s.wants("/clock") && !s.wants("/sea/state") && s.explicit_only());
        assert!(Selection::from_args(&RecordArgs::default()).is_err());
        assert!(Selection::from_args(&RecordArgs { regex: Some("(".into()), ..Default::default() }).is_err());
    }
}
