//! Raw CDR publish/subscribe for topics whose type is known only by name at run time (recorder,
//! player, `topic echo/pub/hz`). Built on rustdds directly through the node's participant, because
//! ros2-client's raw reader constructors are crate-private.
//!
//! Bytes are handled the way MCAP `cdr` channels store them: the 4-byte encapsulation header
//! (`00 01 00 00` for little-endian CDR) followed by the payload. The header's options bytes are
//! not passed on by rustdds, so a received sample always carries `00 00` there.
//!
//! Also here: QoS conversion between ros2-client [`QosProfile`], rustdds [`QosPolicies`] and
//! tendon_bag's [`QosProfileDesc`] (rosbag2's `offered_qos_profiles`), and the ROS ↔ DDS name
//! mangling (`/a/b` ↔ `rt/a/b`, `pkg/msg/T` ↔ `pkg::msg::dds_::T_`).
//!
//! Raw endpoints are not listed in the node's `ros_discovery_info` (ros2-client keeps that list
//! private), so `ros2 node info` does not show them; DDS discovery (`topic list/info`) does.

use std::collections::BTreeMap;

use ros2_client::qos::{Durability, History, Liveliness, Reliability, WhenFull};
use rustdds::{
    bytes::Bytes,
    dds::statusevents::{DataReaderStatus, DataWriterStatus, StatusEvented},
    dds::WriteError,
    no_key::{self, DeserializerAdapter, SerializerAdapter},
    policy, QosPolicies, RTPSEntity, RepresentationIdentifier, Timestamp, TopicKind, GUID,
};
use tendon_bag::{QosDuration, QosProfileDesc};

/// The QoS types raw endpoints take, re-exported so callers need not depend on ros2-client.
pub use ros2_client::{
    qos::{Durability as QosDurability, History as QosHistory, Reliability as QosReliability},
    QosProfile,
};

use crate::{node::Runtime, params::NodeParams, RuntimeError};

// ---------------------------------------------------------------------------------------------
// Names

/// `pkg/msg/Type` (or `pkg/srv/Type_Request`, `pkg/Type`) → DDS type name `pkg::msg::dds_::Type_`.
pub fn dds_type_name(ros_type: &str) -> Result<String, RuntimeError> {
    let parts: Vec<&str> = ros_type.split('/').collect();
    let bad = || RuntimeError::BadName { name: ros_type.to_string(), reason: "type must be pkg/msg/Type" };
    let (pkg, ns, name) = match parts.as_slice() {
        [p, n] => (*p, "msg", *n),
        [p, ns, n] => (*p, *ns, *n),
        _ => return Err(bad()),
    };
    if pkg.is_empty() || ns.is_empty() || name.is_empty() {
        return Err(bad());
    }
    Ok(format!("{pkg}::{ns}::dds_::{name}_"))
}

/// DDS type name `pkg::msg::dds_::Type_` → `pkg/msg/Type`; `None` for non-ROS types.
pub fn ros_type_name(dds_type: &str) -> Option<String> {
    let parts: Vec<&str> = dds_type.split("::").collect();
    match parts.as_slice() {
        [pkg, ns, "dds_", name] => {
            let name = name.strip_suffix('_').unwrap_or(name);
            Some(format!("{pkg}/{ns}/{name}"))
        }
        _ => None,
    }
}

/// ROS topic `/a/b` → DDS topic `rt/a/b`.
pub fn dds_topic_name(ros_topic: &str) -> String {
    format!("rt/{}", ros_topic.trim_start_matches('/'))
}

/// A DDS topic name split by its ROS prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DdsName {
    /// `rt/…`: a topic, as its ROS name (`/…`).
    Topic(String),
    /// `rq/…Request`: a service's request topic, as the ROS service name.
    Request(String),
    /// `rr/…Reply`: a service's reply topic, as the ROS service name.
    Reply(String),
    /// Anything else (DDS-only topics, `ros_discovery_info`).
    Other(String),
}

/// Classifies a DDS topic name (`rt/`, `rq/…Request`, `rr/…Reply`).
pub fn parse_dds_topic(dds: &str) -> DdsName {
    if let Some(t) = dds.strip_prefix("rt/") {
        DdsName::Topic(format!("/{t}"))
    } else if let Some(t) = dds.strip_prefix("rq/") {
        DdsName::Request(format!("/{}", t.strip_suffix("Request").unwrap_or(t)))
    } else if let Some(t) = dds.strip_prefix("rr/") {
        DdsName::Reply(format!("/{}", t.strip_suffix("Reply").unwrap_or(t)))
    } else {
        DdsName::Other(dds.to_string())
    }
}

/// Nanoseconds since the Unix epoch of an RTPS timestamp.
pub fn timestamp_to_ns(t: Timestamp) -> u64 {
    let ticks = t.to_ticks();
    let secs = ticks >> 32;
    let frac = ticks & 0xFFFF_FFFF;
    secs * 1_000_000_000 + ((frac * 1_000_000_000) >> 32)
}

/// An RTPS timestamp from nanoseconds since the Unix epoch.
pub fn ns_to_timestamp(ns: u64) -> Timestamp {
    let secs = ns / 1_000_000_000;
    let frac = ((ns % 1_000_000_000) << 32) / 1_000_000_000;
    Timestamp::from_ticks((secs << 32) | frac)
}

// ---------------------------------------------------------------------------------------------
// QoS conversion

const INFINITE_NS: i64 = 9_223_372_036_854_775_807;

fn desc_dur_to_std(d: QosDuration) -> Option<std::time::Duration> {
    // rosbag2 writes "infinite" as i64::MAX ns; zero means "unset" (rmw default = infinite).
    if d == QosDuration::INFINITE || d == QosDuration::ZERO || d.sec >= 0x7FFF_FFFF {
        None
    } else {
        Some(std::time::Duration::new(d.sec, d.nsec.min(999_999_999) as u32))
    }
}

fn std_to_desc_dur(d: Option<std::time::Duration>) -> QosDuration {
    match d {
        None => QosDuration::INFINITE,
        Some(d) => QosDuration { sec: d.as_secs(), nsec: u64::from(d.subsec_nanos()) },
    }
}

fn dds_dur_to_desc(d: rustdds::Duration) -> QosDuration {
    if d == rustdds::Duration::INFINITE {
        return QosDuration::INFINITE;
    }
    let ns = d.to_nanoseconds();
    if !(0..INFINITE_NS / 2).contains(&ns) {
        QosDuration::INFINITE
    } else {
        QosDuration { sec: (ns / 1_000_000_000) as u64, nsec: (ns % 1_000_000_000) as u64 }
    }
}

/// A ros2-client profile as rosbag2 describes it.
pub fn profile_to_desc(p: &QosProfile) -> QosProfileDesc {
    let (history, depth) = match p.history {
        History::KeepLast { depth } => (1, depth as u64),
        History::KeepAll => (2, 0),
    };
    QosProfileDesc {
        history,
        depth,
        reliability: match p.reliability {
            Reliability::Reliable { .. } => 1,
            Reliability::BestEffort => 2,
        },
        durability: match p.durability {
            Durability::TransientLocal => 1,
            Durability::Volatile => 2,
        },
        deadline: std_to_desc_dur(p.deadline),
        lifespan: std_to_desc_dur(p.lifespan),
        liveliness: match p.liveliness {
            Liveliness::Automatic => 1,
            Liveliness::ManualByTopic => 3,
        },
        liveliness_lease_duration: std_to_desc_dur(p.liveliness_lease),
        avoid_ros_namespace_conventions: false,
    }
}

/// A rosbag2 description as a ros2-client profile. "Unknown"/"system default" policies take
/// rclcpp's defaults (reliable, volatile, keep-last); a depth of 0 becomes `default_depth`.
pub fn desc_to_profile(d: &QosProfileDesc, default_depth: usize) -> QosProfile {
    let depth = if d.depth == 0 { default_depth } else { d.depth as usize };
    QosProfile {
        reliability: match d.reliability {
            2 => Reliability::BestEffort,
            _ => Reliability::Reliable { when_full: WhenFull::Wait(std::time::Duration::from_millis(100)) },
        },
        durability: match d.durability {
            1 => Durability::TransientLocal,
            _ => Durability::Volatile,
        },
        history: match d.history {
            2 => History::KeepAll,
            _ => History::KeepLast { depth: depth.max(1) },
        },
        deadline: desc_dur_to_std(d.deadline),
        lifespan: desc_dur_to_std(d.lifespan),
        liveliness: match d.liveliness {
            3 => Liveliness::ManualByTopic,
            _ => Liveliness::Automatic,
        },
        liveliness_lease: desc_dur_to_std(d.liveliness_lease_duration),
    }
}

/// What a discovered endpoint offers, as rosbag2 records it. SEDP carries no history, so it is
/// "unknown", depth 0 — exactly what `ros2 bag record` writes for a remote writer.
pub fn policies_to_desc(q: &QosPolicies) -> QosProfileDesc {
    let (history, depth) = match q.history() {
        Some(policy::History::KeepLast { depth }) => (1, depth.max(0) as u64),
        Some(policy::History::KeepAll) => (2, 0),
        None => (3, 0),
    };
    let (liveliness, lease) = match q.liveliness() {
        Some(policy::Liveliness::Automatic { lease_duration }) => (1, dds_dur_to_desc(lease_duration)),
        Some(policy::Liveliness::ManualByParticipant { lease_duration }) => (1, dds_dur_to_desc(lease_duration)),
        Some(policy::Liveliness::ManualByTopic { lease_duration }) => (3, dds_dur_to_desc(lease_duration)),
        None => (1, QosDuration::INFINITE),
    };
    QosProfileDesc {
        history,
        depth,
        reliability: match q.reliability() {
            Some(policy::Reliability::Reliable { .. }) => 1,
            // DDS default for a writer is reliable, for a reader best-effort; SEDP always sends it.
            Some(policy::Reliability::BestEffort) => 2,
            None => 3,
        },
        durability: match q.durability() {
            Some(policy::Durability::Volatile) | None => 2,
            Some(_) => 1,
        },
        deadline: q.deadline().map_or(QosDuration::INFINITE, |d| dds_dur_to_desc(d.0)),
        lifespan: q.lifespan().map_or(QosDuration::INFINITE, |l| dds_dur_to_desc(l.duration)),
        liveliness,
        liveliness_lease_duration: lease,
        avoid_ros_namespace_conventions: false,
    }
}

/// ros2-client profile → rustdds policies (ros2-client's own conversion).
pub fn profile_to_policies(p: &QosProfile) -> QosPolicies {
    QosPolicies::from(p)
}

/// rustdds policies → ros2-client profile (ros2-client's own conversion).
pub fn policies_to_profile(q: &QosPolicies) -> QosProfile {
    QosProfile::from(q)
}

/// The reader QoS a recorder should use for writers offering `offers`: reliable only if every
/// offer is reliable, transient-local only if every offer is (rosbag2's adaptation rule), with a
/// deep history so bursts are not overwritten before they are taken.
pub fn adapted_reader_profile(offers: &[QosProfileDesc], depth: usize) -> QosProfile {
    let all_reliable = !offers.is_empty() && offers.iter().all(|o| o.reliability != 2);
    let all_tl = !offers.is_empty() && offers.iter().all(|o| o.durability == 1);
    QosProfile {
        reliability: if all_reliable {
            Reliability::Reliable { when_full: WhenFull::Wait(std::time::Duration::from_millis(100)) }
        } else {
            Reliability::BestEffort
        },
        durability: if all_tl { Durability::TransientLocal } else { Durability::Volatile },
        history: History::KeepLast { depth: depth.max(1) },
        deadline: None,
        lifespan: None,
        liveliness: Liveliness::Automatic,
        liveliness_lease: None,
    }
}

// ---------------------------------------------------------------------------------------------
// Adapters

/// One sample's CDR bytes, encapsulation header included.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

/// Keeps the bytes; rebuilds the encapsulation header rustdds strips.
#[derive(Debug)]
pub struct RawDeserializer;

/// Decoder for [`RawDeserializer`].
#[derive(Debug, Clone, Copy)]
pub struct RawDecoder;

/// Never produced; the raw decoder cannot fail.
#[derive(Debug, thiserror::Error)]
#[error("raw CDR decoding cannot fail")]
pub struct RawDecodeError;

const RAW_ENCODINGS: &[RepresentationIdentifier] = &[
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
    RepresentationIdentifier::CDR2_LE,
    RepresentationIdentifier::CDR2_BE,
    RepresentationIdentifier::D_CDR2_LE,
    RepresentationIdentifier::D_CDR2_BE,
];

impl<'de> no_key::Decode<'de, RawCdr> for RawDecoder {
    type Error = RawDecodeError;
    fn decode_bytes(self, input: &'de [u8], encoding: RepresentationIdentifier) -> Result<RawCdr, Self::Error> {
        let mut v = Vec::with_capacity(input.len() + 4);
        v.extend_from_slice(&encoding.to_bytes());
        v.extend_from_slice(&[0, 0]);
        v.extend_from_slice(input);
        Ok(RawCdr(v))
    }
}

impl DeserializerAdapter<RawCdr> for RawDeserializer {
    type Error = RawDecodeError;
    type Decoded = RawCdr;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        RAW_ENCODINGS
    }
    fn transform_decoded(decoded: RawCdr) -> RawCdr {
        decoded
    }
}

impl no_key::DefaultDecoder<RawCdr> for RawDeserializer {
    type Decoder = RawDecoder;
    const DECODER: Self::Decoder = RawDecoder;
}

/// A payload whose header does not match the writer's encoding, or is too short.
#[derive(Debug, thiserror::Error)]
#[error("CDR payload: {0}")]
pub struct RawEncodeError(String);

/// Sends the payload after the 4-byte header unchanged; the writer adds a header for `BE`/LE.
#[derive(Debug)]
pub struct RawSerializer<const BE: bool>;

impl<const BE: bool> SerializerAdapter<RawCdr> for RawSerializer<BE> {
    type Error = RawEncodeError;
    fn output_encoding() -> RepresentationIdentifier {
        if BE {
            RepresentationIdentifier::CDR_BE
        } else {
            RepresentationIdentifier::CDR_LE
        }
    }
    fn to_bytes(value: &RawCdr) -> Result<Bytes, Self::Error> {
        if value.0.len() < 4 {
            return Err(RawEncodeError(format!("{} bytes, shorter than the 4-byte header", value.0.len())));
        }
        Ok(Bytes::copy_from_slice(&value.0[4..]))
    }
}

/// Byte order of a CDR payload from its encapsulation header (`00 00`/`00 02`… big-endian,
/// `00 01`/`00 03`… little-endian).
pub fn is_big_endian(cdr: &[u8]) -> bool {
    cdr.len() >= 2 && cdr[1] & 1 == 0
}

// ---------------------------------------------------------------------------------------------
// Subscription

/// One received sample.
#[derive(Debug, Clone)]
pub struct RawMessage {
    /// CDR bytes with the encapsulation header, as MCAP `cdr` channels store them.
    pub data: Vec<u8>,
    /// The writer's source timestamp (ns since the Unix epoch), if it sent one.
    pub source_timestamp_ns: Option<u64>,
    /// When this process's DDS stack received it (ns since the Unix epoch).
    pub receive_time_ns: u64,
    pub writer_guid: GUID,
    /// The writer's RTPS sequence number (1, 2, ...).
    pub sequence_number: i64,
}

/// Per-writer loss accounting (sequence gaps).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriterStats {
    pub received: u64,
    pub last_sequence: i64,
    /// Sequence numbers skipped (never delivered) after the first sample seen from this writer.
    pub gaps: u64,
}

/// A subscription that hands over raw CDR bytes, registered on the node's poll loop.
pub struct RawSubscription {
    reader: no_key::SimpleDataReader<RawCdr, RawDeserializer>,
    topic: String,
    type_name: String,
    qos: QosProfile,
    writers: BTreeMap<GUID, WriterStats>,
    matched: usize,
    sample_lost: u64,
    incompatible_qos: u64,
    writers_lost: u64,
}

impl std::fmt::Debug for RawSubscription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RawSubscription({}: {})", self.topic, self.type_name)
    }
}

impl RawSubscription {
    /// Subscribes to `topic` (resolved against the node's namespace and remaps) with type
    /// `pkg/msg/Type` and reader QoS `qos`, and registers it on the node's poll loop.
    pub fn new<P: NodeParams>(rt: &mut Runtime<P>, topic: &str, type_name: &str, qos: &QosProfile) -> Result<Self, RuntimeError> {
        let resolved = rt.resolve(topic)?;
        Self::new_dds(rt, &dds_topic_name(&resolved), &resolved, &dds_type_name(type_name)?, type_name, qos)
    }

    /// As [`Self::new`] but on an explicit DDS topic and type name (services' `rq/`/`rr/` topics).
    pub fn new_dds<P: NodeParams>(
        rt: &mut Runtime<P>,
        dds_topic: &str,
        ros_name: &str,
        dds_type: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> Result<Self, RuntimeError> {
        let dp = rt.context().domain_participant();
        let policies = profile_to_policies(qos);
        let t = dp
            .create_topic(dds_topic.to_string(), dds_type.to_string(), &policies, TopicKind::NoKey)
            .map_err(|e| RuntimeError::Dds(format!("topic {dds_topic}: {e:?}")))?;
        let sub = dp.create_subscriber(&policies).map_err(|e| RuntimeError::Dds(format!("subscriber {dds_topic}: {e:?}")))?;
        let mut reader = sub
            .create_simple_datareader_no_key::<RawCdr, RawDeserializer>(&t, Some(policies))
            .map_err(|e| RuntimeError::Dds(format!("reader {dds_topic}: {e:?}")))?;
        rt.register(&mut reader)?;
        Ok(Self {
            reader,
            topic: ros_name.to_string(),
            type_name: type_name.to_string(),
            qos: qos.clone(),
            writers: BTreeMap::new(),
            matched: 0,
            sample_lost: 0,
            incompatible_qos: 0,
            writers_lost: 0,
        })
    }

    /// Next sample, if any; updates the per-writer gap counts.
    pub fn take(&mut self) -> Option<RawMessage> {
        self.reader.drain_read_notifications();
        loop {
            match self.reader.try_take_one() {
                Ok(Some(dcc)) => {
                    let seq = i64::from(dcc.sequence_number);
                    let w = self.writers.entry(dcc.writer_guid).or_default();
                    if w.received > 0 && seq > w.last_sequence + 1 {
                        w.gaps += (seq - w.last_sequence - 1) as u64;
                    }
                    w.received += 1;
                    w.last_sequence = w.last_sequence.max(seq);
                    return Some(RawMessage {
                        source_timestamp_ns: dcc.source_timestamp().map(timestamp_to_ns),
                        // When rustdds received it, not when we took it (the recorder batches takes).
                        receive_time_ns: timestamp_to_ns(dcc.receive_instant),
                        writer_guid: dcc.writer_guid,
                        sequence_number: seq,
                        data: dcc.into_value().0,
                    });
                }
                Ok(None) => return None,
                Err(e) => eprintln!("[error] dropping unreadable sample on {}: {e:?}", self.topic),
            }
        }
    }

    /// Drains DDS status events (matches, lost samples, incompatible QoS). Call it from the loop.
    pub fn poll_status(&mut self) {
        while let Some(s) = self.reader.try_recv_status() {
            if std::env::var_os("TENDON_RAW_DEBUG").is_some() {
                eprintln!("[debug] {}: {s:?}", self.topic);
            }
            match s {
                DataReaderStatus::SubscriptionMatched { current, .. } => {
                    self.matched = current.count().max(0) as usize;
                    if current.count_change() < 0 {
                        self.writers_lost += u64::from(current.count_change().unsigned_abs());
                    }
                }
                DataReaderStatus::SampleLost { count } => self.sample_lost = count.count().max(0) as u64,
                DataReaderStatus::RequestedIncompatibleQos { count, .. } => {
                    self.incompatible_qos = count.count().max(0) as u64;
                }
                _ => {}
            }
        }
    }

    /// Writers matched from this reader's side (from `SubscriptionMatched` events; call
    /// [`Self::poll_status`] first).
    pub fn publisher_count(&self) -> usize {
        self.matched
    }
    /// Samples lost: DDS `SampleLost` plus sequence gaps per writer (whichever is larger; they
    /// count the same losses when both see them).
    pub fn drops(&self) -> u64 {
        let gaps: u64 = self.writers.values().map(|w| w.gaps).sum();
        gaps.max(self.sample_lost)
    }
    pub fn incompatible_qos_count(&self) -> u64 {
        self.incompatible_qos
    }
    /// Writers that went away (unmatched) so far. rustdds discards the samples of a reliable writer
    /// that this reader had received but not yet taken when the writer left, without a sequence gap.
    pub fn writers_lost(&self) -> u64 {
        self.writers_lost
    }
    pub fn writer_stats(&self) -> &BTreeMap<GUID, WriterStats> {
        &self.writers
    }
    pub fn topic(&self) -> &str {
        &self.topic
    }
    pub fn type_name(&self) -> &str {
        &self.type_name
    }
    pub fn qos(&self) -> &QosProfile {
        &self.qos
    }
    pub fn guid(&self) -> GUID {
        self.reader.guid()
    }
}

// ---------------------------------------------------------------------------------------------
// Publication

enum RawWriter {
    Le(no_key::DataWriter<RawCdr, RawSerializer<false>>),
    Be(no_key::DataWriter<RawCdr, RawSerializer<true>>),
}

/// A writer that sends given CDR bytes unchanged.
pub struct RawPublisher {
    writer: RawWriter,
    topic: String,
    type_name: String,
    matched: usize,
}

impl std::fmt::Debug for RawPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RawPublisher({}: {})", self.topic, self.type_name)
    }
}

impl RawPublisher {
    /// A little-endian CDR writer on `topic` (resolved against the node) with type `pkg/msg/Type`.
    pub fn new<P: NodeParams>(rt: &Runtime<P>, topic: &str, type_name: &str, qos: &QosProfile) -> Result<Self, RuntimeError> {
        Self::with_byte_order(rt, topic, type_name, qos, false)
    }

    /// As [`Self::new`], choosing the byte order the payloads are in (see [`is_big_endian`]).
    pub fn with_byte_order<P: NodeParams>(
        rt: &Runtime<P>,
        topic: &str,
        type_name: &str,
        qos: &QosProfile,
        big_endian: bool,
    ) -> Result<Self, RuntimeError> {
        let resolved = rt.resolve(topic)?;
        Self::new_dds(rt, &dds_topic_name(&resolved), &resolved, &dds_type_name(type_name)?, type_name, qos, big_endian)
    }

    /// On an explicit DDS topic and type name (service topics).
    pub fn new_dds<P: NodeParams>(
        rt: &Runtime<P>,
        dds_topic: &str,
        ros_name: &str,
        dds_type: &str,
        type_name: &str,
        qos: &QosProfile,
        big_endian: bool,
    ) -> Result<Self, RuntimeError> {
        let dp = rt.context().domain_participant();
        let policies = profile_to_policies(qos);
        let t = dp
            .create_topic(dds_topic.to_string(), dds_type.to_string(), &policies, TopicKind::NoKey)
            .map_err(|e| RuntimeError::Dds(format!("topic {dds_topic}: {e:?}")))?;
        let p = dp.create_publisher(&policies).map_err(|e| RuntimeError::Dds(format!("publisher {dds_topic}: {e:?}")))?;
        let err = |e| RuntimeError::Dds(format!("writer {dds_topic}: {e:?}"));
        let writer = if big_endian {
            RawWriter::Be(p.create_datawriter_no_key(&t, Some(policies)).map_err(err)?)
        } else {
            RawWriter::Le(p.create_datawriter_no_key(&t, Some(policies)).map_err(err)?)
        };
        Ok(Self { writer, topic: ros_name.to_string(), type_name: type_name.to_string(), matched: 0 })
    }

    /// Publishes `cdr` (header included) with the current time as source timestamp.
    pub fn publish(&self, cdr: &[u8]) -> Result<(), RuntimeError> {
        self.publish_at(cdr, timestamp_to_ns(Timestamp::now()))
    }

    /// Publishes `cdr` (header included) with the given source timestamp (ns since the epoch).
    pub fn publish_at(&self, cdr: &[u8], source_timestamp_ns: u64) -> Result<(), RuntimeError> {
        if cdr.len() < 4 {
            return Err(RuntimeError::Dds(format!("publish on {}: {} bytes, no CDR header", self.topic, cdr.len())));
        }
        let be = is_big_endian(cdr);
        let ts = Some(ns_to_timestamp(source_timestamp_ns));
        let data = RawCdr(cdr.to_vec());
        let r = match &self.writer {
            RawWriter::Le(w) if !be => w.write(data, ts),
            RawWriter::Be(w) if be => w.write(data, ts),
            _ => return Err(RuntimeError::Dds(format!("publish on {}: payload byte order differs from the writer's", self.topic))),
        };
        r.map_err(|e| match e {
            // Flow control, not a failure: the caller may retry (the sample was not sent).
            WriteError::WouldBlock { .. } => RuntimeError::WouldBlock { topic: self.topic.clone() },
            e => RuntimeError::Dds(format!("publish on {}: {e:?}", self.topic)),
        })
    }

    /// Drains writer status events; returns the matched-reader count.
    pub fn subscription_count(&mut self) -> usize {
        loop {
            let s = match &self.writer {
                RawWriter::Le(w) => w.try_recv_status(),
                RawWriter::Be(w) => w.try_recv_status(),
            };
            match s {
                Some(DataWriterStatus::PublicationMatched { current, .. }) => {
                    self.matched = current.count().max(0) as usize;
                }
                Some(_) => {}
                None => return self.matched,
            }
        }
    }

    /// Waits up to `timeout` until all sent samples are acknowledged (reliable writers).
    pub fn wait_for_acknowledgments(&self, timeout: std::time::Duration) -> bool {
        let d = timeout;
        match &self.writer {
            RawWriter::Le(w) => w.wait_for_acknowledgments(d).unwrap_or(false),
            RawWriter::Be(w) => w.wait_for_acknowledgments(d).unwrap_or(false),
        }
    }

    pub fn topic(&self) -> &str {
        &self.topic
    }
    pub fn type_name(&self) -> &str {
        &self.type_name
    }
    pub fn guid(&self) -> GUID {
        match &self.writer {
            RawWriter::Le(w) => w.guid(),
            RawWriter::Be(w) => w.guid(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_round_trip() {
        assert_eq!(dds_type_name("std_msgs/msg/String").ok().as_deref(), Some("std_msgs::msg::dds_::String_"));
        assert_eq!(dds_type_name("std_msgs/String").ok().as_deref(), Some("std_msgs::msg::dds_::String_"));
        assert!(dds_type_name("String").is_err());
        assert_eq!(ros_type_name("std_srvs::srv::dds_::Trigger_Request_").as_deref(), Some("std_srvs/srv/Trigger_Request"));
        assert_eq!(ros_type_name("DCPSParticipant"), None);
        assert_eq!(parse_dds_topic("rt/sea/state"), DdsName::Topic("/sea/state".into()));
        assert_eq!(parse_dds_topic("rq/plant/get_parametersRequest"), DdsName::Request("/plant/get_parameters".into()));
        assert_eq!(parse_dds_topic("rr/plant/get_parametersReply"), DdsName::Reply("/plant/get_parameters".into()));
    }

    #[test]
    fn timestamps_round_trip_within_a_nanosecond() {
        for ns in [0u64, 1, 999_999_999, 1_765_000_000_123_456_789] {
            let back = timestamp_to_ns(ns_to_timestamp(ns));
            assert!(back.abs_diff(ns) <= 1, "{ns} -> {back}");
        }
    }

    #[test]
    fn qos_profile_survives_desc_round_trip() {
        for p in [crate::qos::command(), crate::qos::sensor_data(), crate::qos::lockstep(), crate::qos::ready()] {
            let d = profile_to_desc(&p);
            let back = desc_to_profile(&d, 10);
            assert_eq!(back.durability, p.durability);
            assert_eq!(back.history, p.history);
            assert_eq!(matches!(back.reliability, Reliability::BestEffort), matches!(p.reliability, Reliability::BestEffort));
            let via_dds = policies_to_desc(&profile_to_policies(&p));
            assert_eq!(via_dds.reliability, d.reliability);
            assert_eq!(via_dds.durability, d.durability);
            assert_eq!(via_dds.depth, d.depth);
        }
    }

    #[test]
    fn adapted_reader_is_best_effort_if_any_offer_is() {
        let rel = profile_to_desc(&crate::qos::command());
        let be = profile_to_desc(&crate::qos::sensor_data());
        assert!(matches!(adapted_reader_profile(&[rel], 100).reliability, Reliability::Reliable { .. }));
        assert!(matches!(adapted_reader_profile(&[rel, be], 100).reliability, Reliability::BestEffort));
        let tl = profile_to_desc(&crate::qos::lockstep());
        assert_eq!(adapted_reader_profile(&[tl], 100).durability, Durability::TransientLocal);
        assert_eq!(adapted_reader_profile(&[tl, rel], 100).durability, Durability::Volatile);
    }

    #[test]
    fn raw_decoder_rebuilds_the_header() {
        let r = no_key::Decode::decode_bytes(RawDecoder, &[1, 2, 3], RepresentationIdentifier::CDR_LE);
        assert_eq!(r.ok(), Some(RawCdr(vec![0, 1, 0, 0, 1, 2, 3])));
        assert!(!is_big_endian(&[0, 1, 0, 0]));
        assert!(is_big_endian(&[0, 0, 0, 0]));
        let b = <RawSerializer<false> as SerializerAdapter<RawCdr>>::to_bytes(&RawCdr(vec![0, 1, 0, 0, 9]));
        assert_eq!(b.ok().map(|b| b.to_vec()), Some(vec![9]));
    }
}
