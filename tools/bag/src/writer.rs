//! [`BagWriter`]: a rosbag2-layout bag folder (`<name>_<i>.mcap` + `metadata.yaml`).
//!
//! Crash safety: the mcap crate writes a chunk's bytes only when the chunk is finished, so an
//! unfinished chunk is lost whole on SIGKILL. Chunks are therefore kept small
//! (`chunk_size_bytes`) and closed at least every `max_chunk_duration_ns` of message time
//! (`Writer::flush` finishes the chunk and flushes to the OS).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};

use crate::error::BagError;
use crate::metadata::{BagMetadata, FileInformation, TopicInformation, TopicMetadata, METADATA_VERSION, NO_START};
use crate::msgdef::{schema_text, type_hash, DefinitionSource, TypeName};
use crate::qos::{qos_to_yaml_string, QosProfileDesc};

/// A topic's id within a bag (equal to its MCAP channel id in every file of the bag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ChannelId(pub u16);

/// What a topic is; `type_description_hash: None` computes RIHS01 from the definitions.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub name: String,
    /// `pkg/msg/Type`
    pub type_name: String,
    pub serialization_format: String,
    pub offered_qos_profiles: Vec<QosProfileDesc>,
    pub type_description_hash: Option<String>,
}

impl TopicInfo {
    /// A CDR topic with rclcpp's default offered QoS and a computed type hash.
    pub fn new(name: &str, type_name: &str) -> Self {
        Self {
            name: name.into(),
            type_name: type_name.into(),
            serialization_format: "cdr".into(),
            offered_qos_profiles: vec![QosProfileDesc::default()],
            type_description_hash: None,
        }
    }
}

/// Chunk compression (MCAP chunk-level; rosbag2's `compression_mode` stays empty for it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkCompression {
    Zstd,
    Lz4,
    None,
}

#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    /// Target uncompressed chunk size. 100 KiB ≈ 80 ms of 10 topics × 1 kHz × 100 B (with
    /// MCAP record overhead), so a kill loses at most that much even between duration flushes.
    pub chunk_size_bytes: u64,
    /// Close the current chunk once it spans this much log time (ns; default 50 ms, so a killed writer
    /// loses at most 50 ms plus its tick period). 0 disables.
    pub max_chunk_duration_ns: u64,
    /// Start a new file once the current one reaches this size (`ros2 bag record -b`).
    pub max_bag_size_bytes: Option<u64>,
    /// Start a new file once the current one spans this much log time (`-d`).
    pub max_bag_duration_s: Option<f64>,
    pub compression: ChunkCompression,
    /// 9 (names for QoS policies, rosbag2 Kilted) or 8 (integers; Humble..Jazzy readers).
    pub metadata_version: u32,
    pub ros_distro: String,
    pub custom_data: BTreeMap<String, String>,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            chunk_size_bytes: 100 * 1024,
            max_chunk_duration_ns: 50_000_000,
            max_bag_size_bytes: None,
            max_bag_duration_s: None,
            compression: ChunkCompression::Zstd,
            metadata_version: METADATA_VERSION,
            ros_distro: std::env::var("ROS_DISTRO").unwrap_or_default(),
            custom_data: BTreeMap::new(),
        }
    }
}

/// The MCAP header `library` field.
pub const LIBRARY: &str = concat!("tendon-bag/", env!("CARGO_PKG_VERSION"), " (", "mcap-rust", ")");

#[derive(Debug)]
struct Topic {
    info: TopicInfo,
    hash: String,
    schema: String,
    schema_id: u16,
    given: u64,
    written: u64,
}

#[derive(Debug, Clone, Default)]
struct FileStats {
    start: Option<u64>,
    end: u64,
    count: u64,
}

/// Counts per topic: what `write` was given and what reached the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicCounts {
    pub topic: String,
    pub given: u64,
    pub written: u64,
}

pub struct BagWriter {
    dir: PathBuf,
    name: String,
    opts: WriterOptions,
    topics: Vec<Topic>,
    schema_ids: BTreeMap<String, u16>,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    file_probe: Option<File>,
    file_index: usize,
    files: Vec<FileInformation>,
    cur: FileStats,
    chunk_first_log_time: Option<u64>,
    since_size_check: u32,
    finished: Option<BagMetadata>,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("dir", &self.dir)
            .field("topics", &self.topics.len())
            .field("file_index", &self.file_index)
            .finish()
    }
}

impl BagWriter {
    /// Creates the bag folder (it may exist only if empty) and its first file.
    pub fn create(dir: &Path, opts: WriterOptions) -> Result<Self, BagError> {
        let io = |source| BagError::Io { path: dir.to_path_buf(), source };
        if dir.exists() {
            let mut entries = std::fs::read_dir(dir).map_err(io)?;
            if entries.next().is_some() {
                return Err(BagError::DirNotEmpty { path: dir.to_path_buf() });
            }
        } else {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let name = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty())
            .ok_or_else(|| BagError::BadBagName { path: dir.to_path_buf() })?
            .to_string();
        let mut w = Self {
            dir: dir.to_path_buf(),
            name,
            opts,
            topics: Vec::new(),
            schema_ids: BTreeMap::new(),
            writer: None,
            file_probe: None,
            file_index: 0,
            files: Vec::new(),
            cur: FileStats::default(),
            chunk_first_log_time: None,
            since_size_check: 0,
            finished: None,
        };
        w.open_file()?;
        Ok(w)
    }

    fn file_name(&self, i: usize) -> String {
        format!("{}_{}.mcap", self.name, i)
    }

    fn current_path(&self) -> PathBuf {
        self.dir.join(self.file_name(self.file_index))
    }

    fn mcap_err(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap { file: self.current_path(), source }
    }

    fn open_file(&mut self) -> Result<(), BagError> {
        let path = self.current_path();
        let file = File::create(&path).map_err(|source| BagError::Io { path: path.clone(), source })?;
        self.file_probe = file.try_clone().ok();
        let compression = match self.opts.compression {
            ChunkCompression::Zstd => Some(mcap::Compression::Zstd),
            ChunkCompression::Lz4 => Some(mcap::Compression::Lz4),
            ChunkCompression::None => None,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(compression)
            .chunk_size(Some(self.opts.chunk_size_bytes.max(1)))
            // Small chunks: zstd's worker threads cost more than they win.
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(|e| self.mcap_err(e))?;
        // Same ids in every file, so a ChannelId stays valid across splits.
        for t in &self.topics {
            writer
                .add_schema_with_id(t.schema_id, &t.info.type_name, "ros2msg", t.schema.as_bytes())
                .map_err(|e| BagError::Mcap { file: path.clone(), source: e })?;
        }
        for (i, t) in self.topics.iter().enumerate() {
            let meta = self.channel_metadata(t);
            writer
                .add_channel_with_id(channel_id_of(i), t.schema_id, &t.info.name, &t.info.serialization_format, &meta)
                .map_err(|e| BagError::Mcap { file: path.clone(), source: e })?;
        }
        self.writer = Some(writer);
        self.cur = FileStats::default();
        self.chunk_first_log_time = None;
        self.write_metadata_record()?;
        Ok(())
    }

    fn channel_metadata(&self, t: &Topic) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos_to_yaml_string(&t.info.offered_qos_profiles, self.opts.metadata_version)),
            ("topic_type_hash".to_string(), t.hash.clone()),
        ])
    }

    /// Registers a topic: its schema (full dependency closure from `defs`) and channel.
    pub fn add_topic(&mut self, topic: &TopicInfo, defs: &dyn DefinitionSource) -> Result<ChannelId, BagError> {
        if let Some(i) = self.topics.iter().position(|t| t.info.name == topic.name) {
            let existing = &self.topics[i].info.type_name;
            if *existing != topic.type_name {
                return Err(BagError::TopicTypeConflict {
                    topic: topic.name.clone(),
                    existing: existing.clone(),
                    requested: topic.type_name.clone(),
                });
            }
            return Ok(ChannelId(channel_id_of(i)));
        }
        if self.finished.is_some() {
            return Err(BagError::Finished { topic: topic.name.clone() });
        }
        if self.topics.len() >= usize::from(u16::MAX - 1) {
            return Err(BagError::TooManyTopics);
        }
        let def_err = |source| BagError::Definition { topic: topic.name.clone(), source };
        let type_name = TypeName::parse(&topic.type_name).map_err(def_err)?.full();
        let schema = schema_text(&type_name, defs).map_err(def_err)?;
        let hash = match &topic.type_description_hash {
            Some(h) => h.clone(),
            None => type_hash(&type_name, defs).map_err(def_err)?,
        };
        self.add_topic_with_schema(topic, &schema, &hash)
    }

    /// Registers a topic whose schema text and type hash are already known (e.g. copied from
    /// another bag). The type name is stored as given when it does not parse.
    pub fn add_topic_with_schema(&mut self, topic: &TopicInfo, schema: &str, hash: &str) -> Result<ChannelId, BagError> {
        if let Some(i) = self.topics.iter().position(|t| t.info.name == topic.name) {
            return Ok(ChannelId(channel_id_of(i)));
        }
        if self.finished.is_some() {
            return Err(BagError::Finished { topic: topic.name.clone() });
        }
        if self.topics.len() >= usize::from(u16::MAX - 1) {
            return Err(BagError::TooManyTopics);
        }
        // Store the canonical pkg/msg/Type name, as rosbag2 does.
        let mut info = topic.clone();
        if let Ok(t) = TypeName::parse(&topic.type_name) {
            info.type_name = t.full();
        }
        let schema = schema.to_string();
        let hash = hash.to_string();
        let next_schema = u16::try_from(self.schema_ids.len() + 1).map_err(|_| BagError::TooManyTopics)?;
        let schema_id = *self.schema_ids.entry(info.type_name.clone()).or_insert(next_schema);
        let t = Topic { info, hash, schema, schema_id, given: 0, written: 0 };
        let id = channel_id_of(self.topics.len());
        let meta = self.channel_metadata(&t);
        let path = self.current_path();
        let w = self.writer.as_mut().ok_or(BagError::Finished { topic: topic.name.clone() })?;
        w.add_schema_with_id(schema_id, &t.info.type_name, "ros2msg", t.schema.as_bytes())
            .map_err(|source| BagError::Mcap { file: path.clone(), source })?;
        w.add_channel_with_id(id, schema_id, &t.info.name, &t.info.serialization_format, &meta)
            .map_err(|source| BagError::Mcap { file: path, source })?;
        self.topics.push(t);
        Ok(ChannelId(id))
    }

    /// Writes one serialized message (CDR including its 4-byte encapsulation header).
    pub fn write(
        &mut self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr_bytes: &[u8],
        sequence: u32,
    ) -> Result<(), BagError> {
        let idx = usize::from(channel.0)
            .checked_sub(1)
            .filter(|i| *i < self.topics.len())
            .ok_or(BagError::UnknownChannel { channel: channel.0 })?;
        self.topics[idx].given += 1;
        if self.finished.is_some() {
            return Err(BagError::Finished { topic: self.topics[idx].info.name.clone() });
        }
        self.maybe_split(log_time_ns)?;
        let header = MessageHeader { channel_id: channel.0, sequence, log_time: log_time_ns, publish_time: publish_time_ns };
        let path = self.current_path();
        let w = self.writer.as_mut().ok_or(BagError::Finished { topic: self.topics[idx].info.name.clone() })?;
        w.write_to_known_channel(&header, cdr_bytes).map_err(|source| BagError::Mcap { file: path, source })?;
        self.topics[idx].written += 1;
        let c = &mut self.cur;
        c.start = Some(c.start.map_or(log_time_ns, |s| s.min(log_time_ns)));
        c.end = c.end.max(log_time_ns);
        c.count += 1;
        let first = *self.chunk_first_log_time.get_or_insert(log_time_ns);
        if self.opts.max_chunk_duration_ns > 0 && log_time_ns.saturating_sub(first) >= self.opts.max_chunk_duration_ns {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and hands its bytes to the OS (survives SIGKILL, not power loss).
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.chunk_first_log_time = None;
        let path = self.current_path();
        if let Some(w) = self.writer.as_mut() {
            w.flush().map_err(|source| BagError::Mcap { file: path, source })?;
        }
        Ok(())
    }

    /// For a recorder's timer: flushes when the open chunk's first message is older than
    /// `max_chunk_duration_ns` at `now_log_time_ns`, so a quiet topic cannot hold data back.
    pub fn tick(&mut self, now_log_time_ns: u64) -> Result<(), BagError> {
        match self.chunk_first_log_time {
            Some(first) if now_log_time_ns.saturating_sub(first) >= self.opts.max_chunk_duration_ns => self.flush(),
            _ => Ok(()),
        }
    }

    fn maybe_split(&mut self, log_time_ns: u64) -> Result<(), BagError> {
        if self.cur.count == 0 {
            return Ok(());
        }
        let mut split = false;
        if let (Some(max_s), Some(start)) = (self.opts.max_bag_duration_s, self.cur.start) {
            let max_ns = (max_s * 1e9) as u64;
            split |= log_time_ns.saturating_sub(start) >= max_ns;
        }
        if let Some(max_b) = self.opts.max_bag_size_bytes {
            self.since_size_check += 1;
            // A metadata syscall per message would cost more than the write; sample.
            if self.since_size_check >= 256 {
                self.since_size_check = 0;
                let len = self.file_probe.as_ref().and_then(|f| f.metadata().ok()).map_or(0, |m| m.len());
                split |= len >= max_b;
            }
        }
        if split {
            self.close_file()?;
            self.file_index += 1;
            self.open_file()?;
        }
        Ok(())
    }

    fn metadata(&self) -> BagMetadata {
        let mut files = self.files.clone();
        if self.writer.is_some() {
            files.push(self.cur_file_info());
        }
        let start = files.iter().filter(|f| f.message_count > 0).map(|f| f.starting_time_ns).min();
        let end = files.iter().filter(|f| f.message_count > 0).map(|f| f.starting_time_ns + f.duration_ns).max();
        BagMetadata {
            version: self.opts.metadata_version,
            storage_identifier: "mcap".into(),
            duration_ns: match (start, end) {
                (Some(s), Some(e)) => e - s,
                _ => 0,
            },
            starting_time_ns: start.unwrap_or(NO_START),
            message_count: self.topics.iter().map(|t| t.written).sum(),
            topics_with_message_count: self
                .topics
                .iter()
                .map(|t| TopicInformation {
                    topic_metadata: TopicMetadata {
                        name: t.info.name.clone(),
                        type_name: t.info.type_name.clone(),
                        serialization_format: t.info.serialization_format.clone(),
                        offered_qos_profiles: t.info.offered_qos_profiles.clone(),
                        type_description_hash: t.hash.clone(),
                    },
                    message_count: t.written,
                })
                .collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: files.iter().map(|f| f.path.clone()).collect(),
            files,
            custom_data: self.opts.custom_data.clone(),
            ros_distro: self.opts.ros_distro.clone(),
        }
    }

    fn cur_file_info(&self) -> FileInformation {
        FileInformation {
            path: self.file_name(self.file_index),
            starting_time_ns: self.cur.start.unwrap_or(NO_START),
            duration_ns: self.cur.start.map_or(0, |s| self.cur.end - s),
            message_count: self.cur.count,
        }
    }

    fn write_metadata_record(&mut self) -> Result<(), BagError> {
        let body = self.metadata().to_yaml_body("");
        let record = Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), body.trim_end().to_string())]),
        };
        let path = self.current_path();
        if let Some(w) = self.writer.as_mut() {
            w.write_metadata(&record).map_err(|source| BagError::Mcap { file: path, source })?;
        }
        Ok(())
    }

    fn close_file(&mut self) -> Result<(), BagError> {
        if self.writer.is_none() {
            return Ok(());
        }
        self.write_metadata_record()?;
        let info = self.cur_file_info();
        let path = self.current_path();
        // Recorded before finishing so a failed finish is not retried into a duplicate entry.
        self.files.push(info);
        self.file_probe = None;
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(|source| BagError::Mcap { file: path.clone(), source })?;
            let buf = w.into_inner();
            let file = buf.into_inner().map_err(|e| BagError::Io { path: path.clone(), source: e.into_error() })?;
            file.sync_all().map_err(|source| BagError::Io { path, source })?;
        }
        Ok(())
    }

    /// Counts per topic (given vs written); a difference is a drop.
    pub fn counts(&self) -> Vec<TopicCounts> {
        self.topics.iter().map(|t| TopicCounts { topic: t.info.name.clone(), given: t.given, written: t.written }).collect()
    }

    /// The bag folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes the summary/footer of the last file and `metadata.yaml`. Idempotent.
    pub fn finish(&mut self) -> Result<BagMetadata, BagError> {
        if let Some(m) = &self.finished {
            return Ok(m.clone());
        }
        self.close_file()?;
        let md = self.metadata();
        let path = self.dir.join("metadata.yaml");
        let tmp = self.dir.join(".metadata.yaml.tmp");
        let io = |source| BagError::Io { path: path.clone(), source };
        std::fs::write(&tmp, md.to_yaml()).map_err(io)?;
        std::fs::rename(&tmp, &path).map_err(io)?;
        self.finished = Some(md.clone());
        Ok(md)
    }
}

fn channel_id_of(topic_index: usize) -> u16 {
    // Ids start at 1 like rosbag2's; add_topic bounds the count below u16::MAX.
    u16::try_from(topic_index + 1).unwrap_or(u16::MAX)
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        if self.finished.is_none() {
            if let Err(e) = self.finish() {
                log::error!("bag {}: finish on drop failed: {e}", self.dir.display());
            }
        }
    }
}
