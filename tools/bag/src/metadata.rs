//! `metadata.yaml` (`rosbag2_bagfile_information`), read for versions 1..=9 and written in
//! rosbag2's yaml-cpp layout (key order and quoting of `rosbag2_storage/yaml.hpp`).

use std::collections::BTreeMap;
use std::path::Path;

use serde_yaml_ng::Value;

use crate::error::ReadError;
use crate::qos::{qos_from_yaml_value, qos_to_yaml_string, qos_yaml_block, QosProfileDesc};

/// Newest metadata version this crate writes (rosbag2 Kilted): QoS policies as names.
pub const METADATA_VERSION: u32 = 9;

#[derive(Debug, Clone, PartialEq)]
pub struct TopicMetadata {
    pub name: String,
    pub type_name: String,
    pub serialization_format: String,
    pub offered_qos_profiles: Vec<QosProfileDesc>,
    /// `RIHS01_...`, or empty when unknown (bags older than version 7).
    pub type_description_hash: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TopicInformation {
    pub topic_metadata: TopicMetadata,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FileInformation {
    pub path: String,
    pub starting_time_ns: u64,
    pub duration_ns: u64,
    pub message_count: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BagMetadata {
    pub version: u32,
    pub storage_identifier: String,
    pub duration_ns: u64,
    pub starting_time_ns: u64,
    pub message_count: u64,
    pub topics_with_message_count: Vec<TopicInformation>,
    pub compression_format: String,
    pub compression_mode: String,
    pub relative_file_paths: Vec<String>,
    pub files: Vec<FileInformation>,
    pub custom_data: BTreeMap<String, String>,
    pub ros_distro: String,
}

/// rosbag2 writes this start time for a bag without messages.
pub const NO_START: u64 = i64::MAX as u64;

/// A YAML scalar the way yaml-cpp emits it: plain when unambiguous, else double-quoted.
pub(crate) fn yaml_scalar(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-'))
        && !s.starts_with(['-', '.'])
        && !matches!(s.to_ascii_lowercase().as_str(), "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "y" | "n")
        && s.parse::<f64>().is_err();
    if plain {
        s.to_string()
    } else {
        // A JSON string is a valid YAML double-quoted scalar.
        serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
    }
}

impl BagMetadata {
    /// The body (without the `rosbag2_bagfile_information:` key), each line prefixed by `ind`.
    pub fn to_yaml_body(&self, ind: &str) -> String {
        let v = self.version;
        let mut o = String::new();
        let mut line = |s: String| {
            o.push_str(ind);
            o.push_str(&s);
            o.push('\n');
        };
        line(format!("version: {v}"));
        line(format!("storage_identifier: {}", yaml_scalar(&self.storage_identifier)));
        line("duration:".into());
        line(format!("  nanoseconds: {}", self.duration_ns));
        line("starting_time:".into());
        line(format!("  nanoseconds_since_epoch: {}", self.starting_time_ns));
        line(format!("message_count: {}", self.message_count));
        if self.topics_with_message_count.is_empty() {
            line("topics_with_message_count:".into());
            line("  []".into());
        } else {
            line("topics_with_message_count:".into());
            for t in &self.topics_with_message_count {
                let m = &t.topic_metadata;
                line("  - topic_metadata:".into());
                line(format!("      name: {}", yaml_scalar(&m.name)));
                line(format!("      type: {}", yaml_scalar(&m.type_name)));
                line(format!("      serialization_format: {}", yaml_scalar(&m.serialization_format)));
                if v >= 9 {
                    if m.offered_qos_profiles.is_empty() {
                        line("      offered_qos_profiles:".into());
                        line("        []".into());
                    } else {
                        line("      offered_qos_profiles:".into());
                        let block = qos_yaml_block(&m.offered_qos_profiles, "        ");
                        for l in block.lines() {
                            line(l.to_string());
                        }
                    }
                } else {
                    let s = qos_to_yaml_string(&m.offered_qos_profiles, v);
                    line(format!("      offered_qos_profiles: {}", yaml_scalar_quoted(&s)));
                }
                if v >= 7 {
                    line(format!("      type_description_hash: {}", yaml_scalar(&m.type_description_hash)));
                }
                line(format!("    message_count: {}", t.message_count));
            }
        }
        line(format!("compression_format: {}", yaml_scalar(&self.compression_format)));
        line(format!("compression_mode: {}", yaml_scalar(&self.compression_mode)));
        line("relative_file_paths:".into());
        for p in &self.relative_file_paths {
            line(format!("  - {}", yaml_scalar(p)));
        }
        if v >= 5 {
            line("files:".into());
            for f in &self.files {
                line(format!("  - path: {}", yaml_scalar(&f.path)));
                line("    starting_time:".into());
                line(format!("      nanoseconds_since_epoch: {}", f.starting_time_ns));
                line("    duration:".into());
                line(format!("      nanoseconds: {}", f.duration_ns));
                line(format!("    message_count: {}", f.message_count));
            }
        }
        if v >= 6 {
            if self.custom_data.is_empty() {
                line("custom_data: ~".into());
            } else {
                line("custom_data:".into());
                for (k, val) in &self.custom_data {
                    line(format!("  {}: {}", yaml_scalar(k), yaml_scalar(val)));
                }
            }
        }
        if v >= 8 {
            line(format!("ros_distro: {}", yaml_scalar(&self.ros_distro)));
        }
        o
    }

    /// The whole `metadata.yaml` text.
    pub fn to_yaml(&self) -> String {
        let mut s = String::from("rosbag2_bagfile_information:\n");
        s.push_str(&self.to_yaml_body("  "));
        s
    }

    /// Parses a `metadata.yaml` (any version 1..=9; missing newer fields get defaults).
    pub fn from_yaml(text: &str, path: &Path) -> Result<Self, ReadError> {
        let bad = |reason: String| ReadError::Metadata { path: path.to_path_buf(), reason };
        let root: Value = serde_yaml_ng::from_str(text).map_err(|e| bad(e.to_string()))?;
        let info = root.get("rosbag2_bagfile_information").ok_or_else(|| bad("no `rosbag2_bagfile_information` key".into()))?;
        Self::from_value(info).map_err(bad)
    }

    /// Parses the body (as in the MCAP `rosbag2` metadata record's `serialized_metadata`).
    pub fn from_value(info: &Value) -> Result<Self, String> {
        let u = |v: Option<&Value>| v.and_then(Value::as_u64).unwrap_or(0);
        let s = |v: Option<&Value>| v.and_then(Value::as_str).unwrap_or("").to_string();
        let version = info.get("version").and_then(Value::as_u64).ok_or("missing `version`")?;
        let version = u32::try_from(version).map_err(|_| "bad version".to_string())?;
        let mut topics = Vec::new();
        if let Some(Value::Sequence(items)) = info.get("topics_with_message_count") {
            for t in items {
                let m = t.get("topic_metadata").ok_or("topic without `topic_metadata`")?;
                topics.push(TopicInformation {
                    topic_metadata: TopicMetadata {
                        name: s(m.get("name")),
                        type_name: s(m.get("type")),
                        serialization_format: s(m.get("serialization_format")),
                        offered_qos_profiles: m.get("offered_qos_profiles").map(qos_from_yaml_value).unwrap_or_default(),
                        type_description_hash: s(m.get("type_description_hash")),
                    },
                    message_count: u(t.get("message_count")),
                });
            }
        }
        let relative_file_paths = match info.get("relative_file_paths") {
            Some(Value::Sequence(v)) => v.iter().filter_map(|x| x.as_str().map(String::from)).collect(),
            _ => Vec::new(),
        };
        let mut files = Vec::new();
        if let Some(Value::Sequence(v)) = info.get("files") {
            for f in v {
                files.push(FileInformation {
                    path: s(f.get("path")),
                    starting_time_ns: u(f.get("starting_time").and_then(|x| x.get("nanoseconds_since_epoch"))),
                    duration_ns: u(f.get("duration").and_then(|x| x.get("nanoseconds"))),
                    message_count: u(f.get("message_count")),
                });
            }
        }
        let mut custom_data = BTreeMap::new();
        if let Some(Value::Mapping(m)) = info.get("custom_data") {
            for (k, v) in m {
                if let (Some(k), Some(v)) = (k.as_str(), v.as_str()) {
                    custom_data.insert(k.to_string(), v.to_string());
                }
            }
        }
        Ok(Self {
            version,
            storage_identifier: s(info.get("storage_identifier")),
            duration_ns: u(info.get("duration").and_then(|x| x.get("nanoseconds"))),
            starting_time_ns: u(info.get("starting_time").and_then(|x| x.get("nanoseconds_since_epoch"))),
            message_count: u(info.get("message_count")),
            topics_with_message_count: topics,
            compression_format: s(info.get("compression_format")),
            compression_mode: s(info.get("compression_mode")),
            relative_file_paths,
            files,
            custom_data,
            ros_distro: s(info.get("ros_distro")),
        })
    }
}

/// yaml-cpp double-quotes a multi-line string; an empty one is `""`.
fn yaml_scalar_quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_v9_and_v8() {
        let md = BagMetadata {
            version: 9,
            storage_identifier: "mcap".into(),
            duration_ns: 5,
            starting_time_ns: 7,
            message_count: 3,
            topics_with_message_count: vec![TopicInformation {
                topic_metadata: TopicMetadata {
                    name: "/a b".into(),
                    type_name: "std_msgs/msg/String".into(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: vec![QosProfileDesc::default()],
                    type_description_hash: "RIHS01_00".into(),
                },
                message_count: 3,
            }],
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec!["x_0.mcap".into()],
            files: vec![FileInformation { path: "x_0.mcap".into(), starting_time_ns: 7, duration_ns: 5, message_count: 3 }],
            custom_data: BTreeMap::from([("k".to_string(), "v: w".to_string())]),
            ros_distro: "kilted".into(),
        };
        for v in [8, 9] {
            let mut m = md.clone();
            m.version = v;
            let text = m.to_yaml();
            let back = BagMetadata::from_yaml(&text, Path::new("x")).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back, m, "{text}");
        }
    }
}
