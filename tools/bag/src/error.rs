//! One error enum per operation family, each variant carrying the data needed to act on it.

use std::path::PathBuf;

/// Resolving `.msg` definitions and computing schema texts / type hashes.
#[derive(Debug, thiserror::Error)]
pub enum DefinitionError {
    #[error("no definition found for `{type_name}` (needed by `{needed_by}`)")]
    Missing { type_name: String, needed_by: String },
    #[error("type name `{0}` is not of the form pkg/Type or pkg/msg/Type")]
    BadTypeName(String),
    #[error("`{type_name}` line {line}: cannot parse `{text}`: {reason}")]
    Parse { type_name: String, line: usize, text: String, reason: String },
    #[error("dependency cycle or depth > {max_depth} while resolving `{type_name}`")]
    TooDeep { type_name: String, max_depth: usize },
}

/// Creating and writing a bag.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("bag folder {path} exists and is not empty")]
    DirNotEmpty { path: PathBuf },
    #[error("bag path {path} has no usable folder name")]
    BadBagName { path: PathBuf },
    #[error("I/O on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("MCAP writer for {file}: {source}")]
    Mcap {
        file: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("topic `{topic}`: {source}")]
    Definition {
        topic: String,
        #[source]
        source: DefinitionError,
    },
    #[error("topic `{topic}` already added with type `{existing}`, now `{requested}`")]
    TopicTypeConflict { topic: String, existing: String, requested: String },
    #[error("unknown channel id {channel} (add_topic first)")]
    UnknownChannel { channel: u16 },
    #[error("bag already finished; write to topic `{topic}` refused")]
    Finished { topic: String },
    #[error("too many topics (MCAP channel ids are u16)")]
    TooManyTopics,
}

/// Opening and reading a bag.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path} does not exist")]
    NotFound { path: PathBuf },
    #[error("I/O on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: metadata.yaml: {reason}")]
    Metadata { path: PathBuf, reason: String },
    #[error("{path}: unsupported storage `{storage}` (only mcap)")]
    UnsupportedStorage { path: PathBuf, storage: String },
    #[error("{path}: no .mcap files")]
    NoFiles { path: PathBuf },
    #[error("{file} at offset {offset}: {reason}")]
    Corrupt { file: PathBuf, offset: u64, reason: String },
    #[error("topic regex `{pattern}`: {source}")]
    BadRegex {
        pattern: String,
        #[source]
        source: regex::Error,
    },
}

/// Rewriting damaged bags.
#[derive(Debug, thiserror::Error)]
pub enum RecoverError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("I/O on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("MCAP writer for {file}: {source}")]
    Mcap {
        file: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("rewritten {file} failed verification: expected {expected} messages, read {found}")]
    VerifyFailed { file: PathBuf, expected: u64, found: u64 },
}

/// Dynamic CDR decoding/encoding.
#[derive(Debug, thiserror::Error)]
pub enum DynamicError {
    #[error(transparent)]
    Definition(#[from] DefinitionError),
    #[error("type `{0}` not found in the schema text")]
    UnknownType(String),
    #[error("schema is IDL (`{0}`); only ros2msg is supported by the dynamic codec")]
    IdlUnsupported(String),
    #[error("CDR: buffer ends at byte {offset} while reading `{field}` (need {need} more)")]
    Truncated { field: String, offset: usize, need: usize },
    #[error("CDR: unknown encapsulation {0:#06x}")]
    Encapsulation(u16),
    #[error("CDR: `{field}`: {reason}")]
    Invalid { field: String, reason: String },
    #[error("unknown field(s) {fields:?} for `{type_name}`")]
    UnknownFields { type_name: String, fields: Vec<String> },
    #[error("field `{field}`: expected {expected}, got {got}")]
    WrongType { field: String, expected: String, got: String },
}
