//! [`Bag`]: opens a rosbag2 folder (metadata.yaml v1..=9), a folder of `.mcap` files without
//! metadata, or a single `.mcap`; reads split bags as one log-time-ordered stream; falls back to
//! a linear scan for files whose summary cannot be read (truncated, corrupt).

use std::collections::{BTreeMap, VecDeque};
use std::fmt;
use std::fs::File;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::sans_io::indexed_reader::{IndexedReadEvent, IndexedReader, IndexedReaderOptions, ReadOrder};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};

use crate::error::ReadError;
use crate::metadata::BagMetadata;
use crate::qos::{qos_from_yaml_str, QosProfileDesc};
use crate::scan::{scan_file, ScanResult};

/// One message as stored: CDR bytes including the 4-byte encapsulation header.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    pub topic: Arc<str>,
    pub type_name: Arc<str>,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub sequence: u32,
    pub data: Vec<u8>,
    pub qos: Arc<[QosProfileDesc]>,
}

/// Per-topic summary over all files.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSummary {
    pub name: String,
    pub type_name: String,
    pub serialization_format: String,
    pub message_count: u64,
    pub offered_qos_profiles: Vec<QosProfileDesc>,
    pub type_description_hash: String,
    /// The MCAP schema text (`ros2msg`), empty if the file had none.
    pub schema: String,
    pub schema_encoding: String,
}

/// How a file was read.
#[derive(Debug, Clone, PartialEq)]
pub enum FileState {
    /// Summary and indexes read; messages streamed chunk by chunk.
    Indexed,
    /// The seeking read failed; read linearly. `reason` says where it broke.
    Linear { reason: String, offset: u64, bytes_unreadable: u64, chunks_lost: u64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct FileSummary {
    pub path: PathBuf,
    pub size_bytes: u64,
    pub message_count: u64,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub library: String,
    pub chunk_compression: Vec<String>,
    pub state: FileState,
}

/// What `ros2 bag info` shows, plus per-file detail and warnings.
#[derive(Debug, Clone, PartialEq)]
pub struct BagInfo {
    pub path: PathBuf,
    pub metadata_version: Option<u32>,
    pub storage_identifier: String,
    pub ros_distro: String,
    pub compression_format: String,
    pub compression_mode: String,
    pub files: Vec<FileSummary>,
    pub size_bytes: u64,
    pub start_ns: Option<u64>,
    pub end_ns: Option<u64>,
    pub duration_ns: u64,
    pub message_count: u64,
    pub topics: Vec<TopicSummary>,
    pub warnings: Vec<String>,
}

/// Which messages to read.
#[derive(Debug, Clone, Default)]
pub struct MessageFilter {
    /// Exact topic names; `None` = all.
    pub topics: Option<Vec<String>>,
    /// Topics matching this regex (whole name) are also included.
    pub topic_regex: Option<String>,
    /// Skip messages earlier than bag start + this offset.
    pub start_offset_ns: u64,
    /// Stop after this absolute log time (inclusive).
    pub end_time_ns: Option<u64>,
}

#[derive(Debug, Clone)]
struct ChannelView {
    topic: Arc<str>,
    type_name: Arc<str>,
    qos: Arc<[QosProfileDesc]>,
}

#[derive(Debug)]
struct OpenedFile {
    summary: FileSummary,
    /// From the seeking read; `None` when the linear fallback was used.
    mcap_summary: Option<mcap::Summary>,
    channels: BTreeMap<u16, ChannelView>,
}

/// An opened bag.
#[derive(Debug)]
pub struct Bag {
    path: PathBuf,
    metadata: Option<BagMetadata>,
    files: Vec<OpenedFile>,
    info: BagInfo,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReadError + '_ {
    move |source| ReadError::Io { path: path.to_path_buf(), source }
}

/// The seeking read: footer → summary section. `Ok(None)` = valid file without summary.
pub(crate) fn read_summary(path: &Path) -> Result<Option<mcap::Summary>, String> {
    let mut file = File::open(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map_err(|e| e.to_string())?.len();
    let mut reader = SummaryReader::new_with_options(SummaryReaderOptions::default().with_file_size(len).with_record_length_limit(1 << 30));
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            SummaryReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need)).map_err(|e| e.to_string())?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to).map_err(|e| e.to_string())?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

/// Sorts `name_2.mcap` before `name_10.mcap`.
fn file_order_key(p: &Path) -> (String, u64, String) {
    let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("").to_string();
    let (base, idx) = match stem.rsplit_once('_') {
        Some((b, i)) if i.chars().all(|c| c.is_ascii_digit()) && !i.is_empty() => (b.to_string(), i.parse().unwrap_or(0)),
        _ => (stem.clone(), 0),
    };
    (base, idx, stem)
}

fn channel_view(topic: &str, schema_name: &str, metadata: &BTreeMap<String, String>) -> ChannelView {
    ChannelView {
        topic: topic.into(),
        type_name: schema_name.into(),
        qos: qos_from_yaml_str(metadata.get("offered_qos_profiles").map_or("", String::as_str)).into(),
    }
}

impl OpenedFile {
    fn open(path: &Path, warnings: &mut Vec<String>) -> Result<(Self, Vec<TopicSummary>), ReadError> {
        let size_bytes = std::fs::metadata(path).map_err(io_err(path))?.len();
        let seeking = read_summary(path);
        let summary_ok = match &seeking {
            // A summary without chunk indexes cannot be streamed by the indexed reader.
            Ok(Some(s)) => !s.chunk_indexes.is_empty() || s.stats.as_ref().is_some_and(|st| st.message_count == 0),
            _ => false,
        };
        let mut topics = Vec::new();
        if summary_ok {
            if let Ok(Some(s)) = seeking {
                let mut channels = BTreeMap::new();
                let counts = s.stats.as_ref().map(|st| st.channel_message_counts.clone()).unwrap_or_default();
                let mut ids: Vec<_> = s.channels.keys().copied().collect();
                ids.sort_unstable();
                for id in ids {
                    let Some(c) = s.channels.get(&id) else {
                        continue;
                    };
                    let (sname, senc, sdata) = c
                        .schema
                        .as_ref()
                        .map_or((String::new(), String::new(), Vec::new()), |sc| (sc.name.clone(), sc.encoding.clone(), sc.data.to_vec()));
                    channels.insert(id, channel_view(&c.topic, &sname, &c.metadata));
                    topics.push(TopicSummary {
                        name: c.topic.clone(),
                        type_name: sname,
                        serialization_format: c.message_encoding.clone(),
                        message_count: counts.get(&id).copied().unwrap_or(0),
                        offered_qos_profiles: qos_from_yaml_str(c.metadata.get("offered_qos_profiles").map_or("", String::as_str)),
                        type_description_hash: c.metadata.get("topic_type_hash").cloned().unwrap_or_default(),
                        schema: String::from_utf8_lossy(&sdata).into_owned(),
                        schema_encoding: senc,
                    });
                }
                let mut comp: Vec<String> = s.chunk_indexes.iter().map(|c| c.compression.clone()).collect();
                comp.sort();
                comp.dedup();
                let (start, end) = match &s.stats {
                    Some(st) if st.message_count > 0 => (Some(st.message_start_time), Some(st.message_end_time)),
                    _ => (None, None),
                };
                let library = header_library(path).unwrap_or_default();
                let summary = FileSummary {
                    path: path.to_path_buf(),
                    size_bytes,
                    message_count: s.stats.as_ref().map_or(0, |st| st.message_count),
                    start_ns: start,
                    end_ns: end,
                    library,
                    chunk_compression: comp,
                    state: FileState::Indexed,
                };
                return Ok((Self { summary, mcap_summary: Some(s), channels }, topics));
            }
        }
        let why = match seeking {
            Err(e) => e,
            Ok(None) => "no summary section".into(),
            Ok(Some(_)) => "summary without chunk indexes".into(),
        };
        let scan = scan_file(path, false)?;
        let (offset, reason) = scan.first_problem.clone().unwrap_or((scan.file_len, why.clone()));
        warnings.push(format!(
            "{}: read linearly ({why}): {} messages recovered, {} bytes unreadable, {} chunks lost (first problem at byte {offset}: {reason})",
            path.display(),
            scan.message_count,
            scan.bytes_unreadable,
            scan.chunks_lost
        ));
        let (channels, t) = views_from_scan(&scan);
        topics.extend(t);
        let summary = FileSummary {
            path: path.to_path_buf(),
            size_bytes,
            message_count: scan.message_count,
            start_ns: scan.start,
            end_ns: scan.start.map(|_| scan.end),
            library: scan.library.clone(),
            chunk_compression: Vec::new(),
            state: FileState::Linear { reason, offset, bytes_unreadable: scan.bytes_unreadable, chunks_lost: scan.chunks_lost },
        };
        Ok((Self { summary, mcap_summary: None, channels }, topics))
    }
}

fn views_from_scan(scan: &ScanResult) -> (BTreeMap<u16, ChannelView>, Vec<TopicSummary>) {
    let mut channels = BTreeMap::new();
    let mut topics = Vec::new();
    for (id, c) in &scan.channels {
        let schema = scan.schemas.get(&c.schema_id);
        let sname = schema.map_or("", |s| s.name.as_str());
        channels.insert(*id, channel_view(&c.topic, sname, &c.metadata));
        topics.push(TopicSummary {
            name: c.topic.clone(),
            type_name: sname.to_string(),
            serialization_format: c.message_encoding.clone(),
            message_count: scan.counts.get(id).copied().unwrap_or(0),
            offered_qos_profiles: qos_from_yaml_str(c.metadata.get("offered_qos_profiles").map_or("", String::as_str)),
            type_description_hash: c.metadata.get("topic_type_hash").cloned().unwrap_or_default(),
            schema: schema.map(|s| String::from_utf8_lossy(&s.data).into_owned()).unwrap_or_default(),
            schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
        });
    }
    (channels, topics)
}

fn header_library(path: &Path) -> Option<String> {
    let mut f = File::open(path).ok()?;
    let mut buf = vec![0u8; 4096];
    let n = f.read(&mut buf).ok()?;
    buf.truncate(n);
    let len = usize::try_from(u64::from_le_bytes(buf.get(9..17)?.try_into().ok()?)).ok()?;
    let body = buf.get(17..17 + len)?;
    match mcap::parse_record(0x01, body).ok()? {
        mcap::records::Record::Header(h) => Some(h.library),
        _ => None,
    }
}

/// Lists a bag's files: from metadata.yaml, else every `*.mcap` in the folder.
fn bag_files(path: &Path, warnings: &mut Vec<String>) -> Result<(PathBuf, Option<BagMetadata>, Vec<PathBuf>), ReadError> {
    if !path.exists() {
        return Err(ReadError::NotFound { path: path.to_path_buf() });
    }
    if path.is_file() {
        let root = path.parent().map(Path::to_path_buf).unwrap_or_default();
        return Ok((root, None, vec![path.to_path_buf()]));
    }
    let md_path = path.join("metadata.yaml");
    let metadata = if md_path.exists() {
        let text = std::fs::read_to_string(&md_path).map_err(io_err(&md_path))?;
        Some(BagMetadata::from_yaml(&text, &md_path)?)
    } else {
        None
    };
    let mut on_disk: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io_err(path))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap") && p.is_file())
        .collect();
    on_disk.sort_by_key(|p| file_order_key(p));
    let files = match &metadata {
        Some(md) => {
            if !md.storage_identifier.is_empty() && md.storage_identifier != "mcap" {
                return Err(ReadError::UnsupportedStorage { path: md_path, storage: md.storage_identifier.clone() });
            }
            let mut listed: Vec<PathBuf> = if md.relative_file_paths.is_empty() {
                md.files.iter().map(|f| path.join(&f.path)).collect()
            } else {
                md.relative_file_paths
                    .iter()
                    .map(|p| {
                        // Old rosbag2 stored paths including the bag folder name.
                        let direct = path.join(p);
                        if direct.exists() {
                            direct
                        } else {
                            Path::new(p).file_name().map_or(direct, |n| path.join(n))
                        }
                    })
                    .collect()
            };
            listed.retain(|p| {
                let ok = p.exists();
                if !ok {
                    warnings.push(format!("{}: listed in metadata.yaml but missing", p.display()));
                }
                ok
            });
            for p in &on_disk {
                if !listed.contains(p) {
                    warnings.push(format!("{}: not listed in metadata.yaml; read as well", p.display()));
                    listed.push(p.clone());
                }
            }
            listed
        }
        None => {
            warnings.push(format!("{}: no metadata.yaml; reading the {} .mcap file(s) found in the folder", path.display(), on_disk.len()));
            on_disk
        }
    };
    if files.is_empty() {
        return Err(ReadError::NoFiles { path: path.to_path_buf() });
    }
    Ok((path.to_path_buf(), metadata, files))
}

impl Bag {
    /// Opens a bag folder or a single `.mcap` file.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let mut warnings = Vec::new();
        let (root, metadata, paths) = bag_files(path, &mut warnings)?;
        let mut files = Vec::new();
        let mut topics: Vec<TopicSummary> = Vec::new();
        for p in &paths {
            let (f, ts) = OpenedFile::open(p, &mut warnings)?;
            for t in ts {
                match topics.iter_mut().find(|x| x.name == t.name) {
                    Some(x) => x.message_count += t.message_count,
                    None => topics.push(t),
                }
            }
            files.push(f);
        }
        // metadata.yaml order, QoS and hashes where the files have none; topics only it knows.
        if let Some(md) = &metadata {
            let mut ordered = Vec::new();
            for ti in &md.topics_with_message_count {
                let m = &ti.topic_metadata;
                let t = match topics.iter().position(|x| x.name == m.name) {
                    Some(i) => {
                        let mut t = topics.remove(i);
                        if t.offered_qos_profiles.is_empty() {
                            t.offered_qos_profiles = m.offered_qos_profiles.clone();
                        }
                        if t.type_description_hash.is_empty() {
                            t.type_description_hash = m.type_description_hash.clone();
                        }
                        if t.message_count != ti.message_count {
                            warnings.push(format!(
                                "topic {}: metadata.yaml says {} messages, files hold {}",
                                m.name, ti.message_count, t.message_count
                            ));
                        }
                        t
                    }
                    None => TopicSummary {
                        name: m.name.clone(),
                        type_name: m.type_name.clone(),
                        serialization_format: m.serialization_format.clone(),
                        message_count: 0,
                        offered_qos_profiles: m.offered_qos_profiles.clone(),
                        type_description_hash: m.type_description_hash.clone(),
                        schema: String::new(),
                        schema_encoding: String::new(),
                    },
                };
                ordered.push(t);
            }
            ordered.append(&mut topics);
            topics = ordered;
        }
        let start = files.iter().filter_map(|f| f.summary.start_ns).min();
        let end = files.iter().filter_map(|f| f.summary.end_ns).max();
        let info = BagInfo {
            path: path.to_path_buf(),
            metadata_version: metadata.as_ref().map(|m| m.version),
            storage_identifier: metadata.as_ref().map_or("mcap".into(), |m| {
                if m.storage_identifier.is_empty() {
                    "mcap".into()
                } else {
                    m.storage_identifier.clone()
                }
            }),
            ros_distro: metadata.as_ref().map(|m| m.ros_distro.clone()).unwrap_or_default(),
            compression_format: metadata.as_ref().map(|m| m.compression_format.clone()).unwrap_or_default(),
            compression_mode: metadata.as_ref().map(|m| m.compression_mode.clone()).unwrap_or_default(),
            size_bytes: files.iter().map(|f| f.summary.size_bytes).sum(),
            message_count: files.iter().map(|f| f.summary.message_count).sum(),
            duration_ns: match (start, end) {
                (Some(s), Some(e)) => e.saturating_sub(s),
                _ => 0,
            },
            start_ns: start,
            end_ns: end,
            files: files.iter().map(|f| f.summary.clone()).collect(),
            topics,
            warnings,
        };
        let _ = root;
        Ok(Self { path: path.to_path_buf(), metadata, files, info })
    }

    pub fn info(&self) -> &BagInfo {
        &self.info
    }

    pub fn metadata(&self) -> Option<&BagMetadata> {
        self.metadata.as_ref()
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Schema text and encoding of a topic (for the dynamic decoder).
    pub fn schema_for(&self, topic: &str) -> Option<(&str, &str)> {
        self.info.topics.iter().find(|t| t.name == topic).map(|t| (t.schema.as_str(), t.schema_encoding.as_str()))
    }

    /// Messages in log-time order across all files (files opened lazily as the stream reaches
    /// their start time, so a split bag needs one open file at a time when files do not overlap).
    pub fn messages(&self, filter: &MessageFilter) -> Result<Messages, ReadError> {
        let re = match &filter.topic_regex {
            Some(p) => Some(regex::Regex::new(&format!("^(?:{p})$")).map_err(|source| ReadError::BadRegex { pattern: p.clone(), source })?),
            None => None,
        };
        let selected = |topic: &str| -> bool {
            match (&filter.topics, &re) {
                (None, None) => true,
                (t, r) => t.as_ref().is_some_and(|l| l.iter().any(|x| x == topic)) || r.as_ref().is_some_and(|r| r.is_match(topic)),
            }
        };
        let start = self.info.start_ns.unwrap_or(0).saturating_add(filter.start_offset_ns);
        let end = filter.end_time_ns.unwrap_or(u64::MAX);
        let mut pending = VecDeque::new();
        for f in &self.files {
            let channels: BTreeMap<u16, ChannelView> =
                f.channels.iter().filter(|(_, c)| selected(&c.topic)).map(|(k, v)| (*k, v.clone())).collect();
            if channels.is_empty() {
                continue;
            }
            if f.summary.end_ns.is_some_and(|e| e < start) || f.summary.start_ns.is_some_and(|s| s > end) {
                continue;
            }
            pending.push_back(PendingFile {
                path: f.summary.path.clone(),
                start_ns: f.summary.start_ns,
                summary: f.mcap_summary.clone(),
                channels,
            });
        }
        Ok(Messages { pending, active: Vec::new(), start, end, failed: false, warnings: Vec::new() })
    }
}

#[derive(Debug)]
struct PendingFile {
    path: PathBuf,
    start_ns: Option<u64>,
    summary: Option<mcap::Summary>,
    channels: BTreeMap<u16, ChannelView>,
}

enum Source {
    Indexed { file: File, reader: Box<IndexedReader>, buf: Vec<u8> },
    Buffered(VecDeque<crate::scan::RawMessage>),
}

struct ActiveFile {
    path: PathBuf,
    channels: BTreeMap<u16, ChannelView>,
    source: Source,
    head: Option<BagMessage>,
    start: u64,
    end: u64,
    /// Log time of the last message handed out and how many had that time, so a switch to
    /// the linear fallback mid-file resumes exactly after it.
    last: Option<(u64, usize)>,
    warning: Option<String>,
}

impl ActiveFile {
    fn open(p: PendingFile, start: u64, end: u64) -> Result<Self, ReadError> {
        let source = match &p.summary {
            Some(s) => {
                let opts = IndexedReaderOptions::new()
                    .with_order(ReadOrder::LogTime)
                    .starting_at(start)
                    .ending_at(end)
                    .with_record_length_limit(1 << 30);
                let reader = IndexedReader::new_with_options(s, opts).map_err(|e| ReadError::Corrupt {
                    file: p.path.clone(),
                    offset: 0,
                    reason: e.to_string(),
                })?;
                Source::Indexed { file: File::open(&p.path).map_err(io_err(&p.path))?, reader: Box::new(reader), buf: Vec::new() }
            }
            None => Self::buffered(&p.path, start, end)?,
        };
        let mut a = Self { path: p.path, channels: p.channels, source, head: None, start, end, last: None, warning: None };
        a.advance()?;
        Ok(a)
    }

    fn buffered(path: &Path, start: u64, end: u64) -> Result<Source, ReadError> {
        let scan = scan_file(path, true)?;
        let mut msgs: Vec<_> = scan.messages.into_iter().filter(|m| m.header.log_time >= start && m.header.log_time <= end).collect();
        msgs.sort_by_key(|m| m.header.log_time);
        Ok(Source::Buffered(msgs.into()))
    }

    /// A chunk failed mid-stream: continue from a linear scan after the last message given out.
    fn fall_back(&mut self, err: &ReadError) -> Result<(), ReadError> {
        let mut src = Self::buffered(&self.path, self.start, self.end)?;
        if let (Source::Buffered(q), Some((t, n))) = (&mut src, self.last) {
            while q.front().is_some_and(|m| m.header.log_time < t) {
                q.pop_front();
            }
            let mut skip = n;
            while skip > 0 && q.front().is_some_and(|m| m.header.log_time == t) {
                q.pop_front();
                skip -= 1;
            }
        }
        self.warning = Some(format!("{}: indexed read failed ({err}); continued linearly", self.path.display()));
        self.source = src;
        Ok(())
    }

    fn note_emitted(&mut self, t: u64) {
        self.last = match self.last {
            Some((lt, n)) if lt == t => Some((t, n + 1)),
            _ => Some((t, 1)),
        };
    }

    fn make(&self, header: &mcap::records::MessageHeader, data: &[u8]) -> Option<BagMessage> {
        let c = self.channels.get(&header.channel_id)?;
        Some(BagMessage {
            topic: c.topic.clone(),
            type_name: c.type_name.clone(),
            log_time_ns: header.log_time,
            publish_time_ns: header.publish_time,
            sequence: header.sequence,
            data: data.to_vec(),
            qos: c.qos.clone(),
        })
    }

    /// Loads the next selected message into `head` (None at end).
    fn advance(&mut self) -> Result<(), ReadError> {
        match self.advance_inner() {
            Err(e) if matches!(self.source, Source::Indexed { .. }) => {
                self.fall_back(&e)?;
                self.advance_inner()
            }
            r => r,
        }
    }

    fn advance_inner(&mut self) -> Result<(), ReadError> {
        self.head = None;
        loop {
            match &mut self.source {
                Source::Buffered(q) => {
                    let Some(m) = q.pop_front() else {
                        return Ok(());
                    };
                    if let Some(bm) = self.make(&m.header, &m.data) {
                        self.head = Some(bm);
                        return Ok(());
                    }
                }
                Source::Indexed { file, reader, buf } => {
                    let corrupt = |reason: String, path: &Path| ReadError::Corrupt { file: path.to_path_buf(), offset: 0, reason };
                    let Some(ev) = reader.next_event() else {
                        return Ok(());
                    };
                    match ev.map_err(|e| corrupt(e.to_string(), &self.path))? {
                        IndexedReadEvent::ReadChunkRequest { offset, length } => {
                            file.seek(std::io::SeekFrom::Start(offset)).map_err(io_err(&self.path))?;
                            buf.resize(length, 0);
                            file.read_exact(buf).map_err(io_err(&self.path))?;
                            reader.insert_chunk_record_data(offset, buf).map_err(|e| ReadError::Corrupt {
                                file: self.path.clone(),
                                offset,
                                reason: e.to_string(),
                            })?;
                        }
                        IndexedReadEvent::Message { header, data } => {
                            let c = self.channels.get(&header.channel_id);
                            if let Some(c) = c {
                                self.head = Some(BagMessage {
                                    topic: c.topic.clone(),
                                    type_name: c.type_name.clone(),
                                    log_time_ns: header.log_time,
                                    publish_time_ns: header.publish_time,
                                    sequence: header.sequence,
                                    data: data.to_vec(),
                                    qos: c.qos.clone(),
                                });
                                return Ok(());
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Iterator returned by [`Bag::messages`].
pub struct Messages {
    pending: VecDeque<PendingFile>,
    active: Vec<ActiveFile>,
    start: u64,
    end: u64,
    failed: bool,
    warnings: Vec<String>,
}

impl Messages {
    /// Files that switched to the linear fallback mid-stream (a chunk failed to decode).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

impl fmt::Debug for Messages {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Messages({} pending files, {} open)", self.pending.len(), self.active.len())
    }
}

impl Iterator for Messages {
    type Item = Result<BagMessage, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        loop {
            let min_head = self.active.iter().enumerate().filter_map(|(i, a)| a.head.as_ref().map(|h| (h.log_time_ns, i))).min();
            // Open the next file if nothing is open, or if it may start before the current head.
            let open_next = match (self.pending.front(), min_head) {
                (None, _) => false,
                (Some(_), None) => true,
                (Some(p), Some((t, _))) => p.start_ns.is_none_or(|s| s <= t),
            };
            if open_next {
                let Some(p) = self.pending.pop_front() else {
                    continue;
                };
                match ActiveFile::open(p, self.start, self.end) {
                    Ok(a) => self.active.push(a),
                    Err(e) => {
                        self.failed = true;
                        return Some(Err(e));
                    }
                }
                continue;
            }
            let (_, i) = min_head?;
            let a = &mut self.active[i];
            let msg = a.head.take();
            if let Some(m) = &msg {
                a.note_emitted(m.log_time_ns);
            }
            if let Err(e) = a.advance() {
                self.failed = true;
                return Some(Err(e));
            }
            if let Some(w) = a.warning.take() {
                self.warnings.push(w);
            }
            if a.head.is_none() {
                self.active.remove(i);
            }
            return msg.map(Ok);
        }
    }
}

/// `ros2 bag info`'s size format.
fn format_size(bytes: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{:.1} {}", v, units[u])
    }
}

/// UTC calendar date from days since 1970-01-01 (Howard Hinnant's civil_from_days).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

/// `Apr  2 2020 22:23:55.112411371 (1585866235.112411371)`, in UTC.
pub fn format_time(ns: u64) -> String {
    const MON: [&str; 12] = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
    let secs = ns / 1_000_000_000;
    let nanos = ns % 1_000_000_000;
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{} {:>2} {} {:02}:{:02}:{:02}.{:09} ({}.{:09})",
        MON[(m as usize).saturating_sub(1) % 12],
        d,
        y,
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60,
        nanos,
        secs,
        nanos
    )
}

fn is_service_event(topic: &str) -> bool {
    topic.ends_with("/_service_event")
}

impl fmt::Display for BagInfo {
    /// The layout of `ros2 bag info` (Jazzy/Kilted), times in UTC.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const W: usize = 19;
        writeln!(f)?;
        for (i, file) in self.files.iter().enumerate() {
            let name = file.path.file_name().map_or_else(|| file.path.display().to_string(), |n| n.to_string_lossy().into_owned());
            if i == 0 {
                writeln!(f, "{:<W$}{}", "Files:", name)?;
            } else {
                writeln!(f, "{:<W$}{}", "", name)?;
            }
        }
        writeln!(f, "{:<W$}{}", "Bag size:", format_size(self.size_bytes))?;
        writeln!(f, "{:<W$}{}", "Storage id:", self.storage_identifier)?;
        writeln!(f, "{:<W$}{}", "ROS Distro:", if self.ros_distro.is_empty() { "unknown" } else { &self.ros_distro })?;
        writeln!(f, "{:<W$}{}.{:09}s", "Duration:", self.duration_ns / 1_000_000_000, self.duration_ns % 1_000_000_000)?;
        if let (Some(s), Some(e)) = (self.start_ns, self.end_ns) {
            writeln!(f, "{:<W$}{}", "Start:", format_time(s))?;
            writeln!(f, "{:<W$}{}", "End:", format_time(e))?;
        }
        writeln!(f, "{:<W$}{}", "Messages:", self.message_count)?;
        let (services, topics): (Vec<_>, Vec<_>) = self.topics.iter().partition(|t| is_service_event(&t.name));
        if topics.is_empty() {
            writeln!(f, "Topic information: ")?;
        }
        for (i, t) in topics.iter().enumerate() {
            let label = if i == 0 { "Topic information: " } else { "" };
            writeln!(
                f,
                "{:<W$}Topic: {} | Type: {} | Count: {} | Serialization Format: {}",
                label, t.name, t.type_name, t.message_count, t.serialization_format
            )?;
        }
        writeln!(f, "{:<W$}{}", "Service:", services.len())?;
        if services.is_empty() {
            writeln!(f, "Service information: ")?;
        }
        for (i, t) in services.iter().enumerate() {
            let label = if i == 0 { "Service information: " } else { "" };
            let name = t.name.trim_end_matches("/_service_event");
            let ty = t.type_name.trim_end_matches("_Event");
            writeln!(
                f,
                "{:<W$}Service: {} | Type: {} | Event Count: {} | Serialization Format: {}",
                label, name, ty, t.message_count, t.serialization_format
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_time_like_ros2_bag_info() {
        assert_eq!(format_time(1_585_866_235_112_411_371), "Apr  2 2020 22:23:55.112411371 (1585866235.112411371)");
        assert_eq!(format_size(12_880), "12.6 KiB");
    }
}
