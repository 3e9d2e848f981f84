//! Linear, damage-tolerant scan of one `.mcap` file: the fallback when the seeking (summary)
//! read fails. Walks top-level records by their length prefixes, decompresses chunks, and on a
//! bad record resynchronises at the next chunk that decodes with a valid CRC. Never panics on
//! garbage: record bodies are bounds-checked before `mcap::parse_record` sees them.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::{MessageHeader, Record};

use crate::error::ReadError;

pub(crate) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_METADATA: u8 = 0x0C;
const OP_DATA_END: u8 = 0x0F;
const OP_FOOTER: u8 = 0x02;
const OP_HEADER: u8 = 0x01;

#[derive(Debug, Clone)]
pub(crate) struct SchemaRec {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

#[derive(Debug, Clone)]
pub(crate) struct ChannelRec {
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

#[derive(Debug, Clone)]
pub(crate) struct RawMessage {
    pub header: MessageHeader,
    pub data: Vec<u8>,
}

/// What a linear scan found.
#[derive(Debug, Clone, Default)]
pub(crate) struct ScanResult {
    pub profile: String,
    pub library: String,
    pub schemas: BTreeMap<u16, SchemaRec>,
    pub channels: BTreeMap<u16, ChannelRec>,
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    pub messages: Vec<RawMessage>,
    pub counts: BTreeMap<u16, u64>,
    pub start: Option<u64>,
    pub end: u64,
    pub message_count: u64,
    /// Bytes skipped or cut off (from the first bad byte to the next good record or EOF).
    pub bytes_unreadable: u64,
    /// Chunks that started but could not be decoded (cut or corrupt).
    pub chunks_lost: u64,
    pub data_end_seen: bool,
    pub first_problem: Option<(u64, String)>,
    pub file_len: u64,
}

impl ScanResult {
    fn problem(&mut self, offset: u64, reason: impl Into<String>) {
        if self.first_problem.is_none() {
            self.first_problem = Some((offset, reason.into()));
        }
    }

    fn take_message(&mut self, header: MessageHeader, data: &[u8], keep: bool) {
        self.message_count += 1;
        *self.counts.entry(header.channel_id).or_insert(0) += 1;
        self.start = Some(self.start.map_or(header.log_time, |s| s.min(header.log_time)));
        self.end = self.end.max(header.log_time);
        if keep {
            self.messages.push(RawMessage { header, data: data.to_vec() });
        }
    }

    /// Handles one record from the data section or a chunk. Returns false on a record that
    /// does not parse.
    fn take_record(&mut self, rec: Record<'_>, keep: bool) {
        match rec {
            Record::Header(h) => {
                self.profile = h.profile;
                self.library = h.library;
            }
            Record::Schema { header, data } => {
                self.schemas.insert(header.id, SchemaRec { name: header.name, encoding: header.encoding, data: data.into_owned() });
            }
            Record::Channel(c) => {
                self.channels.insert(
                    c.id,
                    ChannelRec { schema_id: c.schema_id, topic: c.topic, message_encoding: c.message_encoding, metadata: c.metadata },
                );
            }
            Record::Message { header, data } => self.take_message(header, &data, keep),
            Record::Metadata(m) => self.metadata.push((m.name, m.metadata)),
            _ => {}
        }
    }
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    let s = b.get(at..at.checked_add(8)?)?;
    let mut a = [0u8; 8];
    a.copy_from_slice(s);
    Some(u64::from_le_bytes(a))
}

/// Largest chunk (compressed or not) the scan will decode; bigger lengths are taken as garbage.
const MAX_CHUNK: u64 = 1 << 30;

/// Decodes a chunk body fully; `Err` if any part is bad (the chunk then counts as lost, but
/// the messages decoded before the bad spot are kept). Runs mcap's sans-io reader with a record
/// length limit, so a garbage length inside a (corrupt) chunk cannot ask for a huge buffer.
fn decode_chunk(body: &[u8], out: &mut ScanResult, keep: bool) -> Result<(), String> {
    let rec = mcap::parse_record(OP_CHUNK, body).map_err(|e| e.to_string())?;
    let Record::Chunk { header, .. } = rec else {
        return Err("not a chunk".into());
    };
    if header.uncompressed_size > MAX_CHUNK || header.uncompressed_size > 64 * header.compressed_size.min(MAX_CHUNK) + (1 << 20) {
        return Err(format!("implausible chunk size {}", header.uncompressed_size));
    }
    let limit = usize::try_from(header.uncompressed_size.max(body.len() as u64)).map_err(|e| e.to_string())?;
    let mut reader = mcap::sans_io::linear_reader::LinearReader::new_with_options(
        mcap::sans_io::linear_reader::LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut framed = Vec::with_capacity(body.len() + 9);
    framed.push(OP_CHUNK);
    framed.extend_from_slice(&(body.len() as u64).to_le_bytes());
    framed.extend_from_slice(body);
    let mut src: &[u8] = &framed;
    while let Some(ev) = reader.next_event() {
        match ev.map_err(|e| e.to_string())? {
            mcap::sans_io::linear_reader::LinearReadEvent::ReadRequest(need) => {
                let n = need.min(src.len());
                reader.insert(n).copy_from_slice(&src[..n]);
                reader.notify_read(n);
                src = &src[n..];
            }
            mcap::sans_io::linear_reader::LinearReadEvent::Record { data, opcode } => {
                let rec = mcap::parse_record(opcode, data).map_err(|e| e.to_string())?;
                out.take_record(rec, keep);
            }
        }
    }
    Ok(())
}

/// Is there a chunk at `p` that decodes cleanly? (Used to resynchronise after garbage.)
fn chunk_decodes_at(bytes: &[u8], p: usize) -> bool {
    if bytes.get(p) != Some(&OP_CHUNK) {
        return false;
    }
    let Some(len) = u64_at(bytes, p + 1) else {
        return false;
    };
    let Some(end) = usize::try_from(len).ok().and_then(|l| (p + 9).checked_add(l)) else {
        return false;
    };
    if end > bytes.len() || len < 40 {
        return false;
    }
    let mut probe = ScanResult::default();
    decode_chunk(&bytes[p + 9..end], &mut probe, false).is_ok()
}

/// Scans `bytes` (the whole file). `keep` stores message payloads.
pub(crate) fn scan_bytes(bytes: &[u8], keep: bool) -> ScanResult {
    let mut out = ScanResult { file_len: bytes.len() as u64, ..Default::default() };
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        out.problem(0, "no MCAP magic");
        // Garbage at the start: try to find any decodable chunk.
        return resync_and_continue(bytes, 0, out, keep);
    }
    walk(bytes, 8, out, keep)
}

fn walk(bytes: &[u8], mut pos: usize, mut out: ScanResult, keep: bool) -> ScanResult {
    let n = bytes.len();
    loop {
        if pos >= n {
            out.problem(n as u64, "file ends without footer");
            return out;
        }
        if pos + 9 > n {
            out.problem(pos as u64, "cut inside a record header");
            out.bytes_unreadable += (n - pos) as u64;
            return out;
        }
        let op = bytes[pos];
        let len = u64_at(bytes, pos + 1).unwrap_or(u64::MAX);
        let end = usize::try_from(len).ok().and_then(|l| (pos + 9).checked_add(l));
        let Some(end) = end.filter(|e| *e <= n) else {
            if op == OP_CHUNK {
                out.chunks_lost += 1;
            }
            out.problem(pos as u64, format!("record 0x{op:02x} of {len} bytes cut at end of file"));
            // A cut record may hide a later good chunk only if the length itself is garbage.
            return resync_and_continue(bytes, pos, out, keep);
        };
        let body = &bytes[pos + 9..end];
        match op {
            OP_CHUNK => {
                if let Err(e) = decode_chunk(body, &mut out, keep) {
                    out.chunks_lost += 1;
                    out.problem(pos as u64, format!("chunk: {e}"));
                    out.bytes_unreadable += (end - pos) as u64;
                }
            }
            OP_HEADER | OP_SCHEMA | OP_CHANNEL | OP_MESSAGE | OP_METADATA => match mcap::parse_record(op, body) {
                Ok(rec) => out.take_record(rec, keep),
                Err(e) => {
                    out.problem(pos as u64, format!("record 0x{op:02x}: {e}"));
                    return resync_and_continue(bytes, pos, out, keep);
                }
            },
            OP_DATA_END => {
                out.data_end_seen = true;
                return out;
            }
            OP_FOOTER => return out,
            0x00 => {
                out.problem(pos as u64, "invalid opcode 0x00");
                return resync_and_continue(bytes, pos, out, keep);
            }
            _ => {} // indexes, statistics, attachments: not needed to recover messages
        }
        pos = end;
    }
}

fn resync_and_continue(bytes: &[u8], from: usize, mut out: ScanResult, keep: bool) -> ScanResult {
    let n = bytes.len();
    let mut p = from + 1;
    while p < n {
        if chunk_decodes_at(bytes, p) {
            out.bytes_unreadable += (p - from) as u64;
            return walk(bytes, p, out, keep);
        }
        p += 1;
    }
    out.bytes_unreadable += (n - from) as u64;
    out
}

pub(crate) fn scan_file(path: &Path, keep: bool) -> Result<ScanResult, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io { path: path.to_path_buf(), source })?;
    Ok(scan_bytes(&bytes, keep))
}
