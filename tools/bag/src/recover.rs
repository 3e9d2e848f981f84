//! `recover(bag_dir)`: rewrites every `.mcap` whose seeking read fails into a valid file holding
//! all complete messages, then rewrites `metadata.yaml`. A new file is written beside the old
//! one, verified by a seeking read, and renamed over it; the damaged original is kept as
//! `<file>.damaged`, never deleted.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::Metadata;

use crate::error::{ReadError, RecoverError};
use crate::metadata::{BagMetadata, FileInformation, TopicInformation, TopicMetadata, METADATA_VERSION, NO_START};
use crate::reader::{read_summary, Bag};
use crate::scan::scan_file;
use crate::writer::LIBRARY;

/// What happened to one file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileOutcome {
    /// Seeking read worked; left untouched.
    Intact,
    /// Rewritten; the damaged original was kept at `damaged_copy`.
    Rewritten { damaged_copy: PathBuf },
    /// Nothing recoverable (no schema/channel/message); left untouched.
    Unrecoverable,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileRecovery {
    pub path: PathBuf,
    pub outcome: FileOutcome,
    pub messages_recovered: u64,
    pub bytes_unreadable: u64,
    pub chunks_lost: u64,
    /// Where and why the file stopped being readable.
    pub first_problem: Option<(u64, String)>,
}

/// Totals over a bag, plus what the old metadata.yaml expected (if it existed).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoveryReport {
    pub files: Vec<FileRecovery>,
    pub messages_recovered: u64,
    pub bytes_unreadable: u64,
    pub messages_expected: Option<u64>,
    pub metadata_rewritten: bool,
}

fn mcap_err(file: &Path) -> impl FnOnce(mcap::McapError) -> RecoverError + '_ {
    move |source| RecoverError::Mcap { file: file.to_path_buf(), source }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RecoverError + '_ {
    move |source| RecoverError::Io { path: path.to_path_buf(), source }
}

/// Rewrites one damaged file; returns (messages, bytes unreadable, chunks lost, first problem).
fn rewrite(path: &Path) -> Result<(FileOutcome, FileRecovery), RecoverError> {
    let scan = scan_file(path, true)?;
    let mut rec = FileRecovery {
        path: path.to_path_buf(),
        outcome: FileOutcome::Unrecoverable,
        messages_recovered: scan.message_count,
        bytes_unreadable: scan.bytes_unreadable,
        chunks_lost: scan.chunks_lost,
        first_problem: scan.first_problem.clone(),
    };
    if scan.channels.is_empty() && scan.schemas.is_empty() {
        return Ok((FileOutcome::Unrecoverable, rec));
    }
    let tmp = path.with_extension("mcap.recovering");
    {
        let file = File::create(&tmp).map_err(io_err(&tmp))?;
        let mut w = mcap::WriteOptions::new()
            .profile(if scan.profile.is_empty() { "ros2" } else { scan.profile.as_str() })
            .library(format!("{LIBRARY} recover; was {}", scan.library))
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(mcap_err(&tmp))?;
        for (id, s) in &scan.schemas {
            w.add_schema_with_id(*id, &s.name, &s.encoding, &s.data).map_err(mcap_err(&tmp))?;
        }
        for (id, c) in &scan.channels {
            let sid = if scan.schemas.contains_key(&c.schema_id) { c.schema_id } else { 0 };
            w.add_channel_with_id(*id, sid, &c.topic, &c.message_encoding, &c.metadata).map_err(mcap_err(&tmp))?;
        }
        for (name, meta) in &scan.metadata {
            w.write_metadata(&Metadata { name: name.clone(), metadata: meta.clone() }).map_err(mcap_err(&tmp))?;
        }
        for m in &scan.messages {
            if scan.channels.contains_key(&m.header.channel_id) {
                w.write_to_known_channel(&m.header, &m.data).map_err(mcap_err(&tmp))?;
            }
        }
        w.finish().map_err(mcap_err(&tmp))?;
        let f = w.into_inner().into_inner().map_err(|e| RecoverError::Io { path: tmp.clone(), source: e.into_error() })?;
        f.sync_all().map_err(io_err(&tmp))?;
    }
    // Verify before touching the original.
    let expected = scan.messages.iter().filter(|m| scan.channels.contains_key(&m.header.channel_id)).count() as u64;
    let found = match read_summary(&tmp) {
        Ok(Some(s)) => s.stats.map_or(0, |st| st.message_count),
        _ => 0,
    };
    if found != expected {
        return Err(RecoverError::VerifyFailed { file: tmp, expected, found });
    }
    let damaged = path.with_extension("mcap.damaged");
    std::fs::rename(path, &damaged).map_err(io_err(path))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))?;
    rec.messages_recovered = expected;
    rec.outcome = FileOutcome::Rewritten { damaged_copy: damaged };
    Ok((rec.outcome.clone(), rec))
}

/// Makes every file of `bag_dir` readable and rewrites `metadata.yaml` from the files.
pub fn recover(bag_dir: &Path) -> Result<RecoveryReport, RecoverError> {
    if !bag_dir.is_dir() {
        return Err(ReadError::NotFound { path: bag_dir.to_path_buf() }.into());
    }
    let md_path = bag_dir.join("metadata.yaml");
    let old_md = if md_path.exists() {
        let text = std::fs::read_to_string(&md_path).map_err(io_err(&md_path))?;
        BagMetadata::from_yaml(&text, &md_path).ok()
    } else {
        None
    };
    let mut paths: Vec<PathBuf> = std::fs::read_dir(bag_dir)
        .map_err(io_err(bag_dir))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap") && p.is_file())
        .collect();
    paths.sort_by_key(|p| {
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("").to_string();
        let idx = stem.rsplit_once('_').and_then(|(_, i)| i.parse::<u64>().ok()).unwrap_or(0);
        (idx, stem)
    });
    let mut files = Vec::new();
    for p in &paths {
        // Finished (footer + summary readable) and every chunk decodes with the counted messages.
        let intact = match read_summary(p) {
            Ok(Some(s)) => {
                let scan = scan_file(p, false)?;
                scan.first_problem.is_none() && s.stats.is_none_or(|st| st.message_count == scan.message_count)
            }
            _ => false,
        };
        if intact {
            files.push(FileRecovery {
                path: p.clone(),
                outcome: FileOutcome::Intact,
                messages_recovered: 0,
                bytes_unreadable: 0,
                chunks_lost: 0,
                first_problem: None,
            });
        } else {
            let (_, rec) = rewrite(p)?;
            files.push(rec);
        }
    }
    // Rebuild metadata.yaml from what the (now valid) files hold.
    let usable: Vec<PathBuf> = files.iter().filter(|f| f.outcome != FileOutcome::Unrecoverable).map(|f| f.path.clone()).collect();
    let mut metadata_rewritten = false;
    if !usable.is_empty() {
        let mut file_infos = Vec::new();
        let mut topics: Vec<TopicInformation> = Vec::new();
        for p in &usable {
            let bag = Bag::open(p)?;
            let info = bag.info();
            file_infos.push(FileInformation {
                path: p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                starting_time_ns: info.start_ns.unwrap_or(NO_START),
                duration_ns: info.duration_ns,
                message_count: info.message_count,
            });
            for t in &info.topics {
                match topics.iter_mut().find(|x| x.topic_metadata.name == t.name) {
                    Some(x) => x.message_count += t.message_count,
                    None => topics.push(TopicInformation {
                        topic_metadata: TopicMetadata {
                            name: t.name.clone(),
                            type_name: t.type_name.clone(),
                            serialization_format: t.serialization_format.clone(),
                            offered_qos_profiles: t.offered_qos_profiles.clone(),
                            type_description_hash: t.type_description_hash.clone(),
                        },
                        message_count: t.message_count,
                    }),
                }
            }
        }
        // Keep QoS that only the old metadata knew (old bags without channel metadata).
        if let Some(md) = &old_md {
            for t in &mut topics {
                if let Some(o) = md.topics_with_message_count.iter().find(|o| o.topic_metadata.name == t.topic_metadata.name) {
                    if t.topic_metadata.offered_qos_profiles.is_empty() {
                        t.topic_metadata.offered_qos_profiles = o.topic_metadata.offered_qos_profiles.clone();
                    }
                }
            }
        }
        let with_msgs: Vec<&FileInformation> = file_infos.iter().filter(|f| f.message_count > 0).collect();
        let start = with_msgs.iter().map(|f| f.starting_time_ns).min();
        let end = with_msgs.iter().map(|f| f.starting_time_ns + f.duration_ns).max();
        let md = BagMetadata {
            version: old_md.as_ref().map_or(METADATA_VERSION, |m| m.version.max(5)),
            storage_identifier: "mcap".into(),
            duration_ns: match (start, end) {
                (Some(s), Some(e)) => e - s,
                _ => 0,
            },
            starting_time_ns: start.unwrap_or(NO_START),
            message_count: file_infos.iter().map(|f| f.message_count).sum(),
            topics_with_message_count: topics,
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: file_infos.iter().map(|f| f.path.clone()).collect(),
            files: file_infos,
            custom_data: old_md.as_ref().map(|m| m.custom_data.clone()).unwrap_or_else(BTreeMap::new),
            ros_distro: old_md.as_ref().map(|m| m.ros_distro.clone()).unwrap_or_default(),
        };
        let tmp = bag_dir.join(".metadata.yaml.recovering");
        std::fs::write(&tmp, md.to_yaml()).map_err(io_err(&tmp))?;
        std::fs::rename(&tmp, &md_path).map_err(io_err(&md_path))?;
        metadata_rewritten = true;
    }
    Ok(RecoveryReport {
        messages_recovered: files.iter().map(|f| if f.outcome == FileOutcome::Intact { 0 } else { f.messages_recovered }).sum(),
        bytes_unreadable: files.iter().map(|f| f.bytes_unreadable).sum(),
        messages_expected: old_md.map(|m| m.message_count),
        files,
        metadata_rewritten,
    })
}
