//! The player: republishes a bag's messages, unchanged, with their original spacing in log time
//! (scaled by `--rate`), each topic with the QoS its writers offered when it was recorded.
//!
//! QoS: reliability and durability are taken from the recorded offers (best-effort if any offer
//! was, transient-local only if all were, as rosbag2's player does); SEDP does not carry history,
//! so recorded depths are usually 0: the player keeps the last `--depth` samples (default 1000)
//! so a burst is not overwritten before a reliable reader acknowledges it.
//!
//! Service-event topics (`…/_service_event`, `pkg/srv/T_Event`) are republished raw like any
//! other topic. `--clock HZ` publishes `/clock` (rosgraph_msgs/Clock) with the bag time of the
//! playback position.

use std::{
    collections::BTreeMap,
    io::Read,
    path::PathBuf,
    sync::{
        atomic::{AtomicU8, Ordering},
        Arc,
    },
    time::{Duration, Instant},
};

use anyhow::{bail, Context, Result};
use clap::Args;
use tendon_bag::{Bag, MessageFilter, QosProfileDesc};
use tendon_msgs::{builtin_interfaces::msg::Time, rosgraph_msgs::msg::Clock};
use tendon_runtime::{
    qos,
    raw::{dds_type_name, desc_to_profile, is_big_endian, RawPublisher},
    trigger::TriggerServer,
    NodeParams, Pub, Runtime,
};

/// `bag_player` / `tendon bag play` flags (close to `ros2 bag play`).
#[derive(Debug, Clone, Args, PartialEq)]
pub struct PlayArgs {
    /// Bag folder (or one .mcap file).
    pub bag: PathBuf,
    /// Playback speed factor (2 = twice as fast).
    #[arg(long, short = 'r', default_value_t = 1.0)]
    pub rate: f64,
    /// Start again from the beginning when the end is reached.
    #[arg(long, short = 'l', name = "loop")]
    pub loop_: bool,
    /// Only these topics.
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    pub topics: Vec<String>,
    /// Only topics matching this regex (whole name); combined with --topics as a union.
    #[arg(long, short = 'e', value_name = "RE")]
    pub regex: Option<String>,
    /// Skip topics matching this regex.
    #[arg(long, short = 'x', value_name = "RE")]
    pub exclude: Option<String>,
    /// Publish topic FROM under the name TO.
    #[arg(long = "remap", short = 'm', value_name = "FROM:=TO")]
    pub remaps: Vec<String>,
    /// Start this many seconds into the bag.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    pub start_offset: f64,
    /// Publish /clock at HZ (default 40 when given without a value) from the bag time.
    #[arg(long, num_args = 0..=1, default_missing_value = "40", value_name = "HZ")]
    pub clock: Option<f64>,
    /// Start paused (resume with the `~/resume` / `~/toggle_paused` services or the space key).
    #[arg(long)]
    pub start_paused: bool,
    /// Before playing, wait until every publisher has this many matched subscriptions.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub wait_for_subscribers: usize,
    /// Give up waiting for subscribers after this long (then play anyway, with a warning).
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS")]
    pub wait_timeout_s: f64,
    /// Sleep this long after creating the publishers (discovery), before the first message.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    pub delay_s: f64,
    /// Writer history depth when the recorded depth is unknown (0).
    #[arg(long, default_value_t = 1000)]
    pub depth: usize,
    /// After the last message, wait up to this long for reliable readers to acknowledge.
    #[arg(long, default_value_t = 5.0, value_name = "SECONDS")]
    pub linger_s: f64,
    /// Keyboard control when stdin is a TTY: space pauses/resumes, s steps one message.
    #[arg(long)]
    pub disable_keyboard_controls: bool,
    /// Do not serve `~/pause`, `~/resume`, `~/toggle_paused`, `~/play_next` (std_srvs/srv/Trigger).
    #[arg(long)]
    pub disable_services: bool,
}

impl PlayArgs {
    pub fn new(bag: PathBuf) -> Self {
        Self {
            bag,
            rate: 1.0,
            loop_: false,
            topics: Vec::new(),
            regex: None,
            exclude: None,
            remaps: Vec::new(),
            start_offset: 0.0,
            clock: None,
            start_paused: false,
            wait_for_subscribers: 0,
            wait_timeout_s: 30.0,
            delay_s: 0.0,
            depth: 1000,
            linger_s: 5.0,
            disable_keyboard_controls: false,
            disable_services: false,
        }
    }
}

/// What a playback did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlaySummary {
    pub bag: PathBuf,
    /// Messages published per topic (original names).
    pub published: BTreeMap<String, u64>,
    pub total: u64,
    pub loops: u64,
    /// Wall time from the first to the last publish, s.
    pub wall_duration_s: f64,
    /// |actual − scheduled| publish time, µs: p50, p99, max.
    pub timing_error_us: [f64; 3],
    pub skipped_topics: BTreeMap<String, String>,
}

/// Paused/step state shared with the control inputs: 0 playing, 1 paused, 2 paused with one step asked.
#[derive(Debug, Clone, Default)]
pub struct PlayControl(Arc<AtomicU8>);

impl PlayControl {
    pub fn paused(&self) -> bool {
        self.0.load(Ordering::SeqCst) != 0
    }
    pub fn pause(&self) {
        self.0.store(1, Ordering::SeqCst);
    }
    pub fn resume(&self) {
        self.0.store(0, Ordering::SeqCst);
    }
    pub fn toggle(&self) {
        let _ = self.0.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |v| Some(if v == 0 { 1 } else { 0 }));
    }
    /// Asks for one message while paused; false if not paused.
    pub fn step(&self) -> bool {
        self.0.compare_exchange(1, 2, Ordering::SeqCst, Ordering::SeqCst).is_ok()
    }
    fn take_step(&self) -> bool {
        self.0.compare_exchange(2, 1, Ordering::SeqCst, Ordering::SeqCst).is_ok()
    }
}

fn parse_remaps(v: &[String]) -> Result<Vec<(String, String)>> {
    v.iter()
        .map(|s| match s.split_once(":=") {
            Some((a, b)) if !a.is_empty() && !b.is_empty() => Ok((abs(a), abs(b))),
            _ => bail!("remap '{s}' is not of the form FROM:=TO"),
        })
        .collect()
}

fn abs(t: &str) -> String {
    if t.starts_with('/') {
        t.to_string()
    } else {
        format!("/{t}")
    }
}

/// QoS for republishing a topic recorded with `offers`.
pub fn replay_profile(offers: &[QosProfileDesc], depth: usize) -> QosProfileDesc {
    let mut d = offers.first().copied().unwrap_or_default();
    if offers.iter().any(|o| o.reliability == 2) {
        d.reliability = 2;
    }
    d.durability = if !offers.is_empty() && offers.iter().all(|o| o.durability == 1) { 1 } else { 2 };
    if d.history != 2 {
        d.history = 1;
        d.depth = d.depth.max(depth as u64);
    }
    d
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The control services, each a std_srvs/srv/Trigger.
struct Services {
    pause: TriggerServer,
    resume: TriggerServer,
    toggle: TriggerServer,
    next: TriggerServer,
}

impl Services {
    fn new<P: NodeParams>(rt: &mut Runtime<P>) -> Result<Self> {
        Ok(Self {
            pause: TriggerServer::new(rt, "~/pause")?,
            resume: TriggerServer::new(rt, "~/resume")?,
            toggle: TriggerServer::new(rt, "~/toggle_paused")?,
            next: TriggerServer::new(rt, "~/play_next")?,
        })
    }

    /// Answers pending requests (non-blocking).
    fn serve(&self, ctl: &PlayControl) {
        while let Some(c) = self.pause.take() {
            ctl.pause();
            let _ = self.pause.reply(c, true, "paused");
        }
        while let Some(c) = self.resume.take() {
            ctl.resume();
            let _ = self.resume.reply(c, true, "playing");
        }
        while let Some(c) = self.toggle.take() {
            ctl.toggle();
            let _ = self.toggle.reply(c, true, if ctl.paused() { "paused" } else { "playing" });
        }
        while let Some(c) = self.next.take() {
            let ok = ctl.step();
            let _ = self.next.reply(c, ok, if ok { "stepped one message" } else { "not paused" });
        }
    }
}

struct TopicOut {
    name: String,
    type_name: String,
    qos: QosProfileDesc,
    le: Option<RawPublisher>,
    be: Option<RawPublisher>,
    count: u64,
}

/// Keyboard control: space toggles pause, `s` steps. Runs only when stdin is a TTY.
fn spawn_keyboard(ctl: PlayControl) {
    // SAFETY-free check via libc::isatty is an FFI call; the workspace denies unsafe, so use the
    // terminal's presence as seen by std instead.
    use std::io::IsTerminal;
    if !std::io::stdin().is_terminal() {
        return;
    }
    eprintln!("[info] keyboard: space = pause/resume, s = step (while paused), Enter after each key");
    let _ = std::thread::Builder::new().name("keyboard".into()).spawn(move || {
        let mut b = [0u8; 1];
        let mut stdin = std::io::stdin();
        while let Ok(1) = stdin.read(&mut b) {
            match b[0] {
                b' ' | b'p' => ctl.toggle(),
                b's' => {
                    ctl.step();
                }
                _ => {}
            }
        }
    });
}

/// Plays `args.bag` on `rt`. `ctl` lets a caller (services, tests) pause, resume and step.
pub fn run<P: NodeParams>(rt: &mut Runtime<P>, args: &PlayArgs, ctl: &PlayControl) -> Result<PlaySummary> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        bail!("--rate must be a positive number, got {}", args.rate);
    }
    if !(args.start_offset.is_finite() && args.start_offset >= 0.0) {
        bail!("--start-offset must be ≥ 0 s, got {}", args.start_offset);
    }
    if let Some(hz) = args.clock {
        if !(hz.is_finite() && hz > 0.0) {
            bail!("--clock rate must be a positive number of Hz, got {hz}");
        }
    }
    let remaps = parse_remaps(&args.remaps)?;
    let exclude = args
        .exclude
        .as_deref()
        .map(|re| regex::Regex::new(&format!("^(?:{re})$")).with_context(|| format!("bad --exclude regex '{re}'")))
        .transpose()?;
    let bag = Bag::open(&args.bag).with_context(|| format!("cannot open bag {}", args.bag.display()))?;
    for w in &bag.info().warnings {
        rt.warn(&format!("{}: {w}", args.bag.display()));
    }
    let info = bag.info().clone();
    let mut filter = MessageFilter {
        topics: (!args.topics.is_empty()).then(|| args.topics.iter().map(|t| abs(t)).collect()),
        topic_regex: args.regex.clone(),
        start_offset_ns: (args.start_offset * 1e9).round() as u64,
        end_time_ns: None,
    };
    if filter.topics.is_none() && filter.topic_regex.is_none() {
        filter.topics = None;
    }
    let wanted_explicit: Vec<String> = filter.topics.clone().unwrap_or_default();
    for t in &wanted_explicit {
        if !info.topics.iter().any(|x| &x.name == t) {
            bail!("topic {t} is not in the bag (it has: {})", info.topics.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", "));
        }
    }

    let re = filter.topic_regex.as_deref().map(|p| regex::Regex::new(&format!("^(?:{p})$"))).transpose().context("bad --regex")?;
    let mut outs: BTreeMap<String, TopicOut> = BTreeMap::new();
    let mut skipped = BTreeMap::new();
    for t in &info.topics {
        let selected = match (&filter.topics, &re) {
            (None, None) => true,
            (l, r) => l.as_ref().is_some_and(|l| l.contains(&t.name)) || r.as_ref().is_some_and(|r| r.is_match(&t.name)),
        };
        if !selected || exclude.as_ref().is_some_and(|x| x.is_match(&t.name)) {
            continue;
        }
        if t.serialization_format != "cdr" {
            skipped.insert(t.name.clone(), format!("serialization '{}' is not cdr", t.serialization_format));
            continue;
        }
        if dds_type_name(&t.type_name).is_err() {
            skipped.insert(t.name.clone(), format!("type '{}' is not of the form pkg/msg/Type", t.type_name));
            continue;
        }
        let name = remaps.iter().find(|(f, _)| *f == t.name).map_or(t.name.clone(), |(_, to)| to.clone());
        let q = replay_profile(&t.offered_qos_profiles, args.depth);
        let le = RawPublisher::new(rt, &name, &t.type_name, &desc_to_profile(&q, args.depth))
            .with_context(|| format!("publisher for {name}"))?;
        outs.insert(t.name.clone(), TopicOut { name, type_name: t.type_name.clone(), qos: q, le: Some(le), be: None, count: 0 });
    }
    for (t, why) in &skipped {
        rt.warn(&format!("not playing {t}: {why}"));
    }
    if outs.is_empty() {
        bail!("nothing to play in {}: no selected topic with a playable type", args.bag.display());
    }
    let clock_pub: Option<Pub<Clock>> = match args.clock {
        Some(_) => Some(rt.publisher::<Clock>("/clock", qos::clock())?),
        None => None,
    };
    rt.info(&format!(
        "playing {} ({} topics, {} messages, {:.3} s) at rate {}",
        args.bag.display(),
        outs.len(),
        info.message_count,
        info.duration_ns as f64 * 1e-9,
        args.rate
    ));

    if args.wait_for_subscribers > 0 {
        let deadline = Instant::now() + Duration::from_secs_f64(args.wait_timeout_s.max(0.0));
        loop {
            let missing: Vec<String> = outs
                .values_mut()
                .filter_map(|o| o.le.as_mut())
                .filter_map(|p| (p.subscription_count() < args.wait_for_subscribers).then(|| p.topic().to_string()))
                .collect();
            if missing.is_empty() {
                break;
            }
            if rt.shutdown_requested() {
                return Ok(empty_summary(args, skipped));
            }
            if Instant::now() >= deadline {
                rt.warn(&format!("playing without {} subscriber(s) on {missing:?}", args.wait_for_subscribers));
                break;
            }
            rt.spin_once(Duration::from_millis(10));
        }
    }
    if args.delay_s > 0.0 {
        std::thread::sleep(Duration::from_secs_f64(args.delay_s));
    }
    let services = if args.disable_services { None } else { Some(Services::new(rt)?) };
    if args.start_paused {
        ctl.pause();
        rt.info("paused: resume with ~/resume or ~/toggle_paused (std_srvs/srv/Trigger), step with ~/play_next");
    }
    if !args.disable_keyboard_controls {
        spawn_keyboard(ctl.clone());
    }

    let bag_start = info.start_ns.unwrap_or(0) + filter.start_offset_ns;
    let clock_period = args.clock.map(|hz| Duration::from_secs_f64(1.0 / hz));
    let mut errors_us: Vec<f64> = Vec::new();
    let mut total = 0u64;
    let mut loops = 0u64;
    let mut first_pub: Option<Instant> = None;
    let mut last_pub = Instant::now();
    'outer: loop {
        let mut msgs = bag.messages(&filter).with_context(|| format!("reading {}", args.bag.display()))?;
        // Wall instant that bag time `bag_start` maps to; shifted by pauses.
        let mut origin = Instant::now();
        let mut next_clock = Instant::now();
        let mut paused_at: Option<Instant> = None;
        let mut bag_now = bag_start;
        loop {
            let m = match msgs.next() {
                None => break,
                Some(Err(e)) => {
                    rt.error(&format!("stopping at a damaged part of the bag: {e}"));
                    break 'outer;
                }
                Some(Ok(m)) => m,
            };
            let Some(out) = outs.get_mut(&*m.topic) else { continue };
            let offset = Duration::from_secs_f64(m.log_time_ns.saturating_sub(bag_start) as f64 * 1e-9 / args.rate);
            // Wait for the message's time, serving pause/step and /clock meanwhile.
            loop {
                if rt.shutdown_requested() {
                    break 'outer;
                }
                if let Some(s) = &services {
                    s.serve(ctl);
                }
                if ctl.paused() {
                    let since = *paused_at.get_or_insert_with(Instant::now);
                    if ctl.take_step() {
                        // Step: publish this message now and stay paused, re-anchored at it.
                        origin = Instant::now() - offset;
                        paused_at = Some(Instant::now());
                        let _ = since;
                        break;
                    }
                    publish_clock(&clock_pub, bag_now);
                    std::thread::sleep(Duration::from_millis(5));
                    continue;
                }
                if let Some(p) = paused_at.take() {
                    origin += p.elapsed();
                }
                let now = Instant::now();
                let due = origin + offset;
                if let Some(cp) = clock_period {
                    if now >= next_clock {
                        let elapsed = now.saturating_duration_since(origin).as_secs_f64() * args.rate;
                        bag_now = bag_start + (elapsed * 1e9) as u64;
                        publish_clock(&clock_pub, bag_now.min(m.log_time_ns));
                        next_clock += cp;
                        if next_clock < now {
                            next_clock = now + cp;
                        }
                    }
                }
                if now >= due {
                    break;
                }
                let mut wait = due - now;
                if clock_period.is_some() {
                    wait = wait.min(next_clock.saturating_duration_since(now));
                }
                // Sleep coarse, then yield-spin the last millisecond: sleep overshoots by up to
                // ~1 ms on a loaded machine, the spin does not.
                if wait > Duration::from_micros(1100) {
                    std::thread::sleep(wait - Duration::from_millis(1));
                } else {
                    std::thread::yield_now();
                }
            }
            bag_now = m.log_time_ns;
            let big = is_big_endian(&m.data);
            let publisher = if big {
                if out.be.is_none() {
                    out.be =
                        Some(RawPublisher::with_byte_order(rt, &out.name, &out.type_name, &desc_to_profile(&out.qos, args.depth), true)?);
                }
                out.be.as_ref()
            } else {
                out.le.as_ref()
            };
            let sent = Instant::now();
            if let Some(p) = publisher {
                if let Err(e) = p.publish(&m.data) {
                    rt.warn(&format!("{}: {e}", out.name));
                    continue;
                }
            }
            if !ctl.paused() {
                errors_us.push(sent.saturating_duration_since(origin + offset).as_secs_f64() * 1e6);
            }
            out.count += 1;
            total += 1;
            first_pub.get_or_insert(sent);
            last_pub = sent;
        }
        loops += 1;
        if !args.loop_ || rt.shutdown_requested() {
            break;
        }
    }
    publish_clock(&clock_pub, bag_start.max(info.end_ns.unwrap_or(0)));
    // Reliable readers may still be catching up: wait for their acknowledgements.
    let linger = Duration::from_secs_f64(args.linger_s.max(0.0));
    for o in outs.values() {
        for p in [&o.le, &o.be].into_iter().flatten() {
            let t = Instant::now();
            let acked = p.wait_for_acknowledgments(linger);
            if std::env::var_os("TENDON_RAW_DEBUG").is_some() {
                eprintln!("[debug] {}: acked {acked} after {:?}", p.topic(), t.elapsed());
            }
        }
    }
    // Acknowledged is not yet taken: a rustdds reader cannot take the samples of a writer that is
    // gone, so keep the writers alive a moment for readers that poll.
    std::thread::sleep(Duration::from_millis(300));
    errors_us.sort_by(f64::total_cmp);
    let summary = PlaySummary {
        bag: args.bag.clone(),
        published: outs.iter().map(|(k, o)| (k.clone(), o.count)).collect(),
        total,
        loops,
        wall_duration_s: first_pub.map_or(0.0, |f| last_pub.saturating_duration_since(f).as_secs_f64()),
        timing_error_us: [percentile(&errors_us, 0.5), percentile(&errors_us, 0.99), errors_us.last().copied().unwrap_or(0.0)],
        skipped_topics: skipped,
    };
    rt.info(&format!(
        "played {} messages in {:.3} s; timing error p50 {:.0} µs, p99 {:.0} µs",
        summary.total, summary.wall_duration_s, summary.timing_error_us[0], summary.timing_error_us[1]
    ));
    Ok(summary)
}

fn empty_summary(args: &PlayArgs, skipped: BTreeMap<String, String>) -> PlaySummary {
    PlaySummary {
        bag: args.bag.clone(),
        published: BTreeMap::new(),
        total: 0,
        loops: 0,
        wall_duration_s: 0.0,
        timing_error_us: [0.0; 3],
        skipped_topics: skipped,
    }
}

fn publish_clock(p: &Option<Pub<Clock>>, ns: u64) {
    if let Some(p) = p {
        let t = Time { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 };
        if let Err(e) = p.publish(Clock { clock: t }) {
            eprintln!("[warn] /clock: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replay_qos_follows_rosbag2_adaptation() {
        let rel = QosProfileDesc { history: 3, depth: 0, durability: 1, ..Default::default() };
        let be = QosProfileDesc { reliability: 2, durability: 2, ..Default::default() };
        let q = replay_profile(&[rel], 1000);
        assert_eq!((q.reliability, q.durability, q.history, q.depth), (1, 1, 1, 1000));
        let q = replay_profile(&[rel, be], 1000);
        assert_eq!((q.reliability, q.durability), (2, 2));
    }

    #[test]
    fn play_control_steps_only_when_paused() {
        let c = PlayControl::default();
        assert!(!c.step());
        c.pause();
        assert!(c.step() && c.paused());
        assert!(c.take_step() && !c.take_step());
        c.toggle();
        assert!(!c.paused());
    }

    #[test]
    fn remaps_parse() {
        assert_eq!(parse_remaps(&["a:=/b".into()]).ok(), Some(vec![("/a".into(), "/b".into())]));
        assert!(parse_remaps(&["a=b".into()]).is_err());
    }
}
