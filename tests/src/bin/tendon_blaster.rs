//! Load generator: N topics at R Hz for D s, std_msgs/String payloads of B bytes carrying a sequence
//! number, reliable keep-last `--depth`. Waits until every topic has `--subscribers` matched readers
//! (then `--settle-s` more, so the readers see it too), publishes on a fixed grid, and prints
//! `TENDON_SUMMARY {"published": {topic: n}, "total": n, "rate_achieved_hz": f}`.
//!
//! `tendon_blaster [--topics N] [--rate-hz R] [--duration-s D] [--bytes B] [--subscribers M]
//!                 [--settle-s S] [--depth K] [--prefix /blast] [--raw-type pkg/msg/T] [--best-effort]`
//! `--raw-type` publishes the same CDR bytes through a raw writer announcing type T (a type no
//! definition exists for, to test the recorder's refusal).

use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use tendon_msgs::std_msgs::msg::String as StringMsg;
use tendon_msgs::RosMessage as _;
use tendon_runtime::{qos, raw::RawPublisher, NodeParams, Runtime, RuntimeError, Wait};

#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct NoParams {}
impl NodeParams for NoParams {
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

fn main() -> anyhow::Result<()> {
    let mut rt = Runtime::<NoParams>::from_env("blaster")?;
    let args: Vec<String> = rt.node_args().to_vec();
    let (mut topics, mut rate, mut dur, mut bytes, mut subs, mut settle, mut depth) =
        (10usize, 1000.0f64, 2.0f64, 100usize, 1usize, 1.0f64, 100usize);
    let mut prefix = "/blast".to_string();
    let mut raw_type: Option<String> = None;
    let mut best_effort = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut v = || it.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--topics" => topics = v()?.parse()?,
            "--rate-hz" => rate = v()?.parse()?,
            "--duration-s" => dur = v()?.parse()?,
            "--bytes" => bytes = v()?.parse()?,
            "--subscribers" => subs = v()?.parse()?,
            "--settle-s" => settle = v()?.parse()?,
            "--depth" => depth = v()?.parse()?,
            "--prefix" => prefix = v()?.clone(),
            "--raw-type" => raw_type = Some(v()?.clone()),
            "--best-effort" => best_effort = true,
            other => bail!("unknown argument {other}"),
        }
    }
    if !(rate > 0.0 && dur > 0.0) {
        bail!("--rate-hz and --duration-s must be > 0");
    }
    let mut q = qos::command();
    q.history = tendon_runtime::raw::QosHistory::KeepLast { depth };
    if best_effort {
        q.reliability = tendon_runtime::qos::sensor_data().reliability;
    }
    if let Some(t) = raw_type {
        return raw(&mut rt, &prefix, &t, &q, dur, rate);
    }
    // Raw writers (std_msgs/String CDR built here) so the end can wait for every reader's
    // acknowledgment: a writer that exits with unacknowledged samples loses them at the tail, where no
    // reader can see a sequence gap. Then any loss the recorder does not report is the recorder's.
    let mut pubs: Vec<RawPublisher> =
        (0..topics).map(|i| RawPublisher::new(&rt, &format!("{prefix}/t{i}"), StringMsg::TYPE_NAME, &q)).collect::<Result<_, _>>()?;
    match rt.wait_until(Duration::from_secs(60), |_| pubs.iter_mut().all(|p| p.subscription_count() >= subs)) {
        Wait::Ready => {}
        Wait::Shutdown => return Ok(()),
        Wait::Timeout => bail!("fewer than {subs} subscribers after 60 s"),
    }
    std::thread::sleep(Duration::from_secs_f64(settle));
    let n = (rate * dur).round() as u64;
    let period = Duration::from_secs_f64(1.0 / rate);
    let pad = "x".repeat(bytes.saturating_sub(12));
    let start = Instant::now();
    let mut sent = vec![0u64; topics];
    let mut blocked = 0u64;
    for k in 0..n {
        if rt.shutdown_requested() {
            break;
        }
        let due = start + period * (k as u32);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        let cdr = string_cdr(&format!("{k:010} {pad}"));
        for (i, p) in pubs.iter().enumerate() {
            // A reliable writer whose readers have not acknowledged a full history refuses (WouldBlock):
            // that is DDS flow control, so wait and retry (bounded) instead of losing the sample.
            let t_block = Instant::now();
            loop {
                match p.publish(&cdr) {
                    Ok(()) => break,
                    Err(RuntimeError::WouldBlock { .. }) if t_block.elapsed() < Duration::from_secs(5) => {
                        blocked += 1;
                        std::thread::sleep(Duration::from_micros(200));
                    }
                    Err(e) => return Err(e.into()),
                }
            }
            sent[i] += 1;
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    // Let reliable readers catch up before the writers disappear (bounded: 10 s per writer at most).
    let acked = pubs.iter().all(|p| p.wait_for_acknowledgments(Duration::from_secs(10)));
    // An acknowledged sample is in the reader's cache, not yet taken; rustdds discards the untaken
    // samples of a writer that disappears, so linger as the player does (300 ms) before leaving.
    std::thread::sleep(Duration::from_millis(300));
    let published: serde_json::Map<String, serde_json::Value> =
        pubs.iter().zip(&sent).map(|(p, n)| (p.topic().to_string(), serde_json::Value::from(*n))).collect();
    let total: u64 = sent.iter().sum();
    rt.summary(&serde_json::json!({
        "published": published,
        "total": total,
        "elapsed_s": elapsed,
        "rate_achieved_hz": sent.first().copied().unwrap_or(0) as f64 / elapsed.max(1e-9),
        "all_acknowledged": acked,
        "would_block_retries": blocked,
    }));
    Ok(())
}

/// std_msgs/String as a serialized message (little-endian CDR header, u32 length with the NUL, bytes, NUL).
fn string_cdr(s: &str) -> Vec<u8> {
    let mut cdr = vec![0u8, 1, 0, 0];
    cdr.extend_from_slice(&((s.len() + 1) as u32).to_le_bytes());
    cdr.extend_from_slice(s.as_bytes());
    cdr.push(0);
    cdr
}

/// One topic `<prefix>/raw` of type `type_name`, std_msgs/String CDR bytes, until `dur` s pass.
fn raw(
    rt: &mut Runtime<NoParams>,
    prefix: &str,
    type_name: &str,
    q: &tendon_runtime::raw::QosProfile,
    dur: f64,
    rate: f64,
) -> anyhow::Result<()> {
    let mut p = tendon_runtime::raw::RawPublisher::new(rt, &format!("{prefix}/raw"), type_name, q)?;
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed().as_secs_f64() < dur && !rt.shutdown_requested() {
        p.publish(&string_cdr(&format!("{n:010}")))?;
        n += 1;
        std::thread::sleep(Duration::from_secs_f64(1.0 / rate));
    }
    let matched = p.subscription_count();
    rt.summary(&serde_json::json!({ "published": { p.topic(): n }, "total": n, "matched": matched }));
    Ok(())
}
