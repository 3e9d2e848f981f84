//! Tendon's offline bag support: writes and reads bags exactly as rosbag2 lays them out
//! (a folder of `<name>_<i>.mcap` files, MCAP profile `ros2`, `ros2msg` schemas, CDR payloads,
//! and a `metadata.yaml`), recovers truncated/corrupt files, and decodes/encodes CDR
//! dynamically from `.msg` definitions. No DDS here: recorder/player nodes wire that.

pub mod dynamic;
pub mod error;
pub mod metadata;
pub mod msgdef;
pub mod qos;
pub mod reader;
pub mod recover;
mod scan;
pub mod writer;

pub use error::{BagError, DefinitionError, DynamicError, ReadError, RecoverError};
pub use metadata::{BagMetadata, FileInformation, TopicInformation, TopicMetadata, METADATA_VERSION};
pub use msgdef::{schema_text, type_hash, BuiltinSource, ChainSource, DefinitionSource, DirSource, MapSource, TypeName};
pub use qos::{QosDuration, QosProfileDesc};
pub use reader::{Bag, BagInfo, BagMessage, FileState, FileSummary, MessageFilter, Messages, TopicSummary};
pub use recover::{recover, FileOutcome, FileRecovery, RecoveryReport};
pub use writer::{BagWriter, ChannelId, ChunkCompression, TopicCounts, TopicInfo, WriterOptions};
