//! `tendon_rogue`: a rogue participant for fault experiments (issue 16, bad network input). A raw
//! writer that announces the real type of a command topic (`tendon_msgs/msg/SeaCommand`, so DDS
//! matches it with the plant's reader) and sends malformed CDR, cycling through `kinds`:
//! - `truncated`: a valid `SeaCommand` cut to about half its length (a wrong-length payload);
//! - `nan`: a well-formed `SeaCommand` whose `motor_command_v` is NaN;
//! - `huge_length`: a valid one whose first length field (the header's `frame_id` string) says
//!   0xFFFF_FFF0 bytes;
//! - `huge_sequence`: the same on the `joint` string (a sequence of chars).
//!
//! Parameters (`--ros-args -p NAME:=VALUE`, or `param:` in a launch file): `topic` (/sea/command),
//! `rate_hz` (200), `start_s` (1), `duration_s` (2), `kinds` (comma-separated, all four). Waits for a
//! matched reader, sleeps `start_s`, sends for `duration_s` on a fixed grid, waits for every sample to
//! be acknowledged (reliable QoS: the reader has each one, so its refusals can be counted exactly),
//! then prints `TENDON_SUMMARY {"sent": {kind: n}, "total": n, "matched": m, "all_acknowledged": b}`.

use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use tendon_msgs::{msg::SeaCommand, RosMessage as _};
use tendon_runtime::{qos, raw::RawPublisher, Clock as _, NodeParams, Runtime, Wait};

/// What to send, where, how fast.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct RogueParams {
    /// The command topic to write malformed samples on (resolved against the node's namespace).
    topic: String,
    /// Samples per second, all kinds together, Hz.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    rate_hz: f64,
    /// Wait this long after a reader matched before the first sample, s.
    #[schemars(range(min = 0.0))]
    start_s: f64,
    /// Send for this long, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    duration_s: f64,
    /// Comma-separated kinds, sent in turn: truncated, nan, huge_length, huge_sequence.
    kinds: String,
}

impl Default for RogueParams {
    fn default() -> Self {
        RogueParams { topic: "/sea/command".into(), rate_hz: 200.0, start_s: 1.0, duration_s: 2.0, kinds: KINDS.join(",") }
    }
}

impl RogueParams {
    fn kinds(&self) -> Vec<&str> {
        self.kinds.split(',').map(str::trim).filter(|k| !k.is_empty()).collect()
    }
}

impl NodeParams for RogueParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.rate_hz > 0.0 && self.duration_s > 0.0 && self.start_s >= 0.0) {
            return Err(format!(
                "rate_hz ({}) and duration_s ({}) must be > 0, start_s ({}) >= 0",
                self.rate_hz, self.duration_s, self.start_s
            ));
        }
        let kinds = self.kinds();
        if kinds.is_empty() {
            return Err("kinds is empty".into());
        }
        match kinds.iter().find(|k| !KINDS.contains(k)) {
            Some(k) => Err(format!("unknown kind {k} (known: {})", KINDS.join(", "))),
            None => Ok(()),
        }
    }
}

const KINDS: [&str; 4] = ["truncated", "nan", "huge_length", "huge_sequence"];

/// A SeaCommand as a serialized message (little-endian header + CDR).
fn encode(c: &SeaCommand) -> anyhow::Result<Vec<u8>> {
    let mut cdr = vec![0u8, 1, 0, 0];
    cdr.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(c).context("encode SeaCommand")?);
    Ok(cdr)
}

/// The payload of `kind` (CDR header included).
fn payload(kind: &str, n: u64) -> anyhow::Result<Vec<u8>> {
    let now = tendon_runtime::WallClock.now_ns();
    let good = SeaCommand {
        header: tendon_msgs::std_msgs::msg::Header { stamp: tendon_runtime::ns_to_time(now), frame_id: String::new() },
        joint: "sea".into(),
        motor_command_v: 0.0,
        force_reference_n: 0.0,
        spring_length_reference_m: 0.0,
    };
    // Offsets after the 4-byte CDR header: stamp (8), frame_id length u32 at 8; frame_id "" is 1 byte
    // (the NUL), padded to 12: the joint length u32 at 16.
    let huge = 0xFFFF_FFF0u32.to_le_bytes();
    Ok(match kind {
        "truncated" => {
            let mut b = encode(&good)?;
            b.truncate(4 + (b.len() - 4) / 2 + (n as usize % 3));
            b
        }
        "nan" => encode(&SeaCommand { motor_command_v: f64::NAN, ..good })?,
        "huge_length" => {
            let mut b = encode(&good)?;
            b[4 + 8..4 + 12].copy_from_slice(&huge);
            b
        }
        "huge_sequence" => {
            let mut b = encode(&good)?;
            b[4 + 16..4 + 20].copy_from_slice(&huge);
            b
        }
        other => bail!("unknown kind {other} (known: {})", KINDS.join(", ")),
    })
}

fn main() -> anyhow::Result<()> {
    let mut rt = Runtime::<RogueParams>::from_env("rogue")?;
    let p = rt.params().get();
    let kinds = p.kinds();
    let mut w = RawPublisher::new(&rt, &p.topic, SeaCommand::TYPE_NAME, &qos::command())?;
    match rt.wait_until(Duration::from_secs(60), |_| w.subscription_count() >= 1) {
        Wait::Ready => {}
        Wait::Shutdown => return Ok(()),
        Wait::Timeout => bail!("no reader on {} after 60 s", p.topic),
    }
    rt.info(&format!(
        "matched a reader on {}; sending {} at {} Hz for {} s after {} s",
        p.topic,
        kinds.join(", "),
        p.rate_hz,
        p.duration_s,
        p.start_s
    ));
    if rt.wait_until(Duration::from_secs_f64(p.start_s), |_| false) == Wait::Shutdown {
        return Ok(());
    }
    let mut sent = vec![0u64; kinds.len()];
    let period = Duration::from_secs_f64(1.0 / p.rate_hz);
    let t0 = Instant::now();
    let mut k = 0u32;
    while t0.elapsed().as_secs_f64() < p.duration_s && !rt.shutdown_requested() {
        if let Some(wait) = (t0 + period * k).checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let i = k as usize % kinds.len();
        // A full writer history (WouldBlock) is flow control: skip, count only what went out.
        if w.publish(&payload(kinds[i], u64::from(k))?).is_ok() {
            sent[i] += 1;
        }
        k += 1;
    }
    // Every sample in the reader's cache before this writer leaves (then linger, as tendon_blaster:
    // a reader may not have taken them yet).
    let acked = w.wait_for_acknowledgments(Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(300));
    let matched = w.subscription_count();
    let by_kind: serde_json::Map<String, serde_json::Value> = kinds.iter().zip(&sent).map(|(k, n)| (k.to_string(), (*n).into())).collect();
    rt.summary(&serde_json::json!({ "sent": by_kind, "total": sent.iter().sum::<u64>(), "matched": matched, "all_acknowledged": acked }));
    Ok(())
}
