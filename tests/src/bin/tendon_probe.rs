//! Test probe: subscribes to Tendon topics with the lockstep QoS and writes every message as one JSON line
//! (`{"topic", "type", "msg"}`) in arrival order, so a test can compare runs message by message.
//! f64s are written in shortest round-trip form, so equality of lines is equality of values.
//!
//! `tendon_probe --out FILE [--min-count N --timeout-s S --hold-s H] TOPIC:TYPE ...` with TYPE one of
//! SeaState, SeaCommand, ForceCommand, StiffnessCommand, Clock, DiagnosticArray. Ends on SIGINT,
//! after `--timeout-s`, or once every topic has `--min-count` messages. `--hold-s` takes nothing for
//! that long after start-up (DDS still receives and acknowledges): a reader lagging behind.
//!
//! `tendon_probe --pub TOPIC:TYPE YAML [--count N --interval-s S --linger-s L]` publishes a message
//! given as YAML (`.nan`/`.inf` allowed, so tests can send bad numbers) once a subscriber is matched,
//! and exits `L` s after the last.

use std::{
    io::Write,
    time::{Duration, Instant},
};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use tendon_msgs::{
    diagnostic_msgs::msg::DiagnosticArray,
    msg::{ForceCommand, SeaCommand, SeaState, StiffnessCommand},
    rosgraph_msgs::msg::Clock,
    RosMessage,
};
use tendon_runtime::{qos, NodeParams, Runtime, Sub};

#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct NoParams {}
impl NodeParams for NoParams {
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

trait Drain {
    fn drain(&self, out: &mut dyn Write) -> anyhow::Result<usize>;
    fn publishers(&self, rt: &Runtime<NoParams>) -> usize;
}
struct Typed<T: RosMessage>(Sub<T>);
impl<T: RosMessage> Drain for Typed<T> {
    fn publishers(&self, rt: &Runtime<NoParams>) -> usize {
        self.0.publisher_count(rt)
    }
    fn drain(&self, out: &mut dyn Write) -> anyhow::Result<usize> {
        let mut n = 0;
        while let Some(m) = self.0.take() {
            let line = serde_json::json!({ "topic": self.0.topic(), "type": T::TYPE_NAME, "msg": m });
            writeln!(out, "{line}")?;
            n += 1;
        }
        Ok(n)
    }
}

fn main() -> anyhow::Result<()> {
    let mut rt = Runtime::<NoParams>::from_env("probe")?;
    let args: Vec<String> = rt.node_args().to_vec();
    if args.first().map(String::as_str) == Some("--pub") {
        return publish(&mut rt, &args[1..]);
    }
    let (mut out_path, mut min_count, mut timeout_s, mut hold_s, mut specs) = (None, usize::MAX, 60.0, 0.0, Vec::new());
    let mut it = args.into_iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out_path = it.next(),
            "--min-count" => min_count = it.next().context("--min-count N")?.parse()?,
            "--timeout-s" => timeout_s = it.next().context("--timeout-s S")?.parse()?,
            "--hold-s" => hold_s = it.next().context("--hold-s H")?.parse()?,
            s => specs.push(s.to_string()),
        }
    }
    let out_path = out_path.context("--out FILE is required")?;
    let mut subs: Vec<Box<dyn Drain>> = Vec::new();
    for spec in &specs {
        let (topic, ty) = spec.split_once(':').with_context(|| format!("'{spec}' is not TOPIC:TYPE"))?;
        let q = qos::capture();
        subs.push(match ty {
            "SeaState" => Box::new(Typed(rt.subscription::<SeaState>(topic, q)?)),
            "SeaCommand" => Box::new(Typed(rt.subscription::<SeaCommand>(topic, q)?)),
            "ForceCommand" => Box::new(Typed(rt.subscription::<ForceCommand>(topic, qos::capture_volatile())?)),
            "StiffnessCommand" => Box::new(Typed(rt.subscription::<StiffnessCommand>(topic, qos::capture_volatile())?)),
            "Clock" => Box::new(Typed(rt.subscription::<Clock>(topic, qos::clock())?)),
            "DiagnosticArray" => Box::new(Typed(rt.subscription::<DiagnosticArray>(topic, qos::capture_volatile())?)),
            other => bail!("unknown type '{other}'"),
        });
    }
    let mut out = std::io::BufWriter::new(std::fs::File::create(&out_path).with_context(|| out_path.clone())?);
    let mut counts = vec![0usize; subs.len()];
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    // Announce readiness only once every subscription sees its publisher (see Runtime::announce_ready).
    let w = rt.wait_until(Duration::from_secs_f64(timeout_s), |rt| subs.iter().all(|s| s.publishers(rt) >= 1));
    if w != tendon_runtime::Wait::Ready {
        bail!("probe: not every topic got a publisher within {timeout_s} s");
    }
    rt.announce_ready()?;
    eprintln!("[info] probe ready on {} topics", subs.len());
    if hold_s > 0.0 {
        let _ = rt.wait_until(Duration::from_secs_f64(hold_s), |_| false);
        eprintln!("[info] probe held {hold_s} s; publishers now {:?}", subs.iter().map(|s| s.publishers(&rt)).collect::<Vec<_>>());
    }
    while !rt.shutdown_requested() && Instant::now() < deadline && counts.iter().any(|c| *c < min_count) {
        rt.spin_once(Duration::from_millis(20));
        for (s, c) in subs.iter().zip(counts.iter_mut()) {
            *c += s.drain(&mut out)?;
        }
    }
    for (s, c) in subs.iter().zip(counts.iter_mut()) {
        *c += s.drain(&mut out)?;
    }
    out.flush()?;
    eprintln!("[info] probe wrote {:?} messages to {out_path}", counts);
    Ok(())
}

fn publish_typed<T: RosMessage>(
    rt: &mut Runtime<NoParams>,
    topic: &str,
    yaml: &str,
    count: usize,
    interval_s: f64,
    linger_s: f64,
) -> anyhow::Result<()> {
    // Missing fields take the message's defaults: merge the given YAML over the default, in YAML (keeps .nan).
    let given: serde_yaml_ng::Value = serde_yaml_ng::from_str(yaml).with_context(|| format!("'{yaml}' is not YAML"))?;
    let mut merged = serde_yaml_ng::to_value(T::default())?;
    merge(&mut merged, given);
    let msg: T = serde_yaml_ng::from_value(merged).with_context(|| format!("'{yaml}' is not a {}", T::TYPE_NAME))?;
    let p = rt.publisher::<T>(topic, qos::command())?;
    if rt.wait_until(Duration::from_secs(30), |rt| p.subscription_count(rt) >= 1) != tendon_runtime::Wait::Ready {
        bail!("no subscriber on {topic} within 30 s");
    }
    for _ in 0..count {
        p.publish(msg.clone())?;
        let _ = rt.wait_until(Duration::from_secs_f64(interval_s), |_| false);
    }
    let _ = rt.wait_until(Duration::from_secs_f64(linger_s), |_| false);
    eprintln!("[info] probe published {count} x {} on {topic}", T::TYPE_NAME);
    Ok(())
}

fn publish(rt: &mut Runtime<NoParams>, args: &[String]) -> anyhow::Result<()> {
    let spec = args.first().context("--pub TOPIC:TYPE YAML")?;
    let yaml = args.get(1).context("--pub TOPIC:TYPE YAML")?;
    let (mut count, mut interval_s, mut linger_s) = (1usize, 0.1, 0.0);
    let mut it = args[2..].iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--count" => count = it.next().context("--count N")?.parse()?,
            "--interval-s" => interval_s = it.next().context("--interval-s S")?.parse()?,
            "--linger-s" => linger_s = it.next().context("--linger-s L")?.parse()?,
            other => bail!("unknown argument '{other}'"),
        }
    }
    let (topic, ty) = spec.split_once(':').with_context(|| format!("'{spec}' is not TOPIC:TYPE"))?;
    match ty {
        "ForceCommand" => publish_typed::<ForceCommand>(rt, topic, yaml, count, interval_s, linger_s),
        "StiffnessCommand" => publish_typed::<StiffnessCommand>(rt, topic, yaml, count, interval_s, linger_s),
        "SeaCommand" => publish_typed::<SeaCommand>(rt, topic, yaml, count, interval_s, linger_s),
        other => bail!("cannot publish type '{other}'"),
    }
}

fn merge(base: &mut serde_yaml_ng::Value, over: serde_yaml_ng::Value) {
    match (base, over) {
        (serde_yaml_ng::Value::Mapping(b), serde_yaml_ng::Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}
