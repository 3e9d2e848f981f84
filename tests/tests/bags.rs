//! Recording and replay over DDS, each test in its own private network namespace: a launch records
//! exactly what was published, a 10 × 1 kHz load is recorded without a drop, a SIGKILLed recorder
//! loses at most its last ~100 ms, a frozen recorder resumes and reports exactly what it missed,
//! split bags read as one, real rosbag2 bags are listed right, replay reproduces
//! count/order/payload and timing, replay drives a controller to the same commands, and bad input
//! fails cleanly.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
    time::{Duration, SystemTime, UNIX_EPOCH},
};

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_bag::{Bag, MessageFilter};
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

const TIMEOUT: Duration = Duration::from_secs(120);

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn shared_bags() -> PathBuf {
    std::env::var_os("TENDON_ROSBAG2_BAGS").map(PathBuf::from).unwrap_or_else(|| repo_root().join("../shared/rosbag2-bags"))
}

/// The `TENDON_SUMMARY` JSON a process printed (the last one).
fn summary_of(p: &Proc) -> Result<Value> {
    let out = p.stdout()?;
    let line = out
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("TENDON_SUMMARY "))
        .with_context(|| format!("{} printed no summary:\n{}", p.name(), p.tails()))?;
    Ok(serde_json::from_str(line)?)
}

/// The single bag folder created under `parent`.
fn only_bag_in(parent: &Path) -> Result<PathBuf> {
    let dirs: Vec<PathBuf> = std::fs::read_dir(parent)?.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
    ensure!(dirs.len() == 1, "expected one bag in {}, found {dirs:?}", parent.display());
    Ok(dirs[0].clone())
}

fn topic_counts(bag: &Bag) -> BTreeMap<String, u64> {
    bag.info().topics.iter().map(|t| (t.name.clone(), t.message_count)).collect()
}

/// Raw payloads of one topic in log-time order.
fn payloads(bag: &Bag, topic: &str) -> Result<Vec<Vec<u8>>> {
    let f = MessageFilter { topics: Some(vec![topic.to_string()]), ..Default::default() };
    bag.messages(&f)?.map(|m| Ok(m?.data)).collect()
}

/// std_msgs/String CDR → the sequence number the blaster put first.
fn blast_seq(cdr: &[u8]) -> Option<u64> {
    let len = u32::from_le_bytes(cdr.get(4..8)?.try_into().ok()?) as usize;
    let s = std::str::from_utf8(cdr.get(8..8 + len.saturating_sub(1))?).ok()?;
    s.split(' ').next()?.parse().ok()
}

fn launch_default(ns: &Netns, dir: &TestDir, name: &str, sim_s: &str, extra: &[&str]) -> Result<Proc> {
    let bags = dir.path().join("bags");
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch")
        .arg(repo_root().join("launch-configs/default.yaml"))
        .arg(format!("sim_duration_s:={sim_s}"))
        .arg(format!("bag_dir:={}/", bags.display()))
        .args(extra);
    Proc::spawn(dir, name, cmd)
}

fn recorder(ns: &Netns, dir: &TestDir, name: &str, args: &[&str]) -> Result<Proc> {
    let mut cmd = ns.command(bin("bag_recorder"));
    cmd.args(args).args(["--ros-args", "-r", &format!("__node:={name}")]);
    Proc::spawn(dir, name, cmd)
}

fn blaster(ns: &Netns, dir: &TestDir, name: &str, args: &[&str]) -> Result<Proc> {
    let mut cmd = ns.command(bin("tendon_blaster"));
    cmd.args(args).args(["--ros-args", "-r", &format!("__node:={name}")]);
    Proc::spawn(dir, name, cmd)
}

fn tendon(ns: &Netns, dir: &TestDir, name: &str, args: &[&str]) -> Result<Proc> {
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(args);
    Proc::spawn(dir, name, cmd)
}

fn probe(ns: &Netns, dir: &TestDir, name: &str, min_count: usize, topics: &[&str]) -> Result<(Proc, PathBuf)> {
    let out = dir.path().join(format!("{name}.jsonl"));
    let mut cmd = ns.command(bin("tendon_probe"));
    cmd.arg("--out").arg(&out).args(["--timeout-s", "100", "--min-count", &min_count.to_string()]).args(topics);
    cmd.args(["--ros-args", "-r", &format!("__node:={name}")]);
    Ok((Proc::spawn(dir, name, cmd)?, out))
}

fn probe_lines(out: &Path, topic: &str) -> Result<Vec<Value>> {
    Ok(std::fs::read_to_string(out)?
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|l| l["topic"] == topic)
        .map(|l| l["msg"].clone())
        .collect())
}

/// Records `topics` × `rate` Hz × `secs` from the blaster; returns (bag, published counts, recorder summary).
fn record_blast(
    ns: &Netns,
    dir: &TestDir,
    tag: &str,
    topics: usize,
    rate: f64,
    secs: f64,
    rec_extra: &[&str],
) -> Result<(PathBuf, BTreeMap<String, u64>, Value)> {
    let bag = dir.path().join(format!("{tag}_bag"));
    let bag_s = bag.display().to_string();
    let mut args = vec!["--regex", "/blast/.*", "-o", &bag_s];
    args.extend_from_slice(rec_extra);
    let mut rec = recorder(ns, dir, &format!("{tag}_rec"), &args)?;
    let (t, r, d) = (topics.to_string(), rate.to_string(), secs.to_string());
    let mut bl = blaster(
        ns,
        dir,
        &format!("{tag}_blaster"),
        &["--topics", &t, "--rate-hz", &r, "--duration-s", &d, "--subscribers", "1", "--settle-s", "1.0"],
    )?;
    bl.wait_success(TIMEOUT)?;
    let published: BTreeMap<String, u64> =
        summary_of(&bl)?["published"].as_object().context("published")?.iter().map(|(k, v)| (k.clone(), v.as_u64().unwrap_or(0))).collect();
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(30))?;
    let s = summary_of(&rec)?;
    Ok((bag, published, s))
}

#[test]
fn default_launch_records_exactly_what_was_published() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_default")?;
    let ns = Netns::new("bagdef")?;
    ns.assert_isolated()?;
    let mut l = launch_default(&ns, &dir, "launch", "2.0", &[])?;
    l.wait_success(TIMEOUT)?;
    let out = l.stdout()?;
    let bag_dir = only_bag_in(&dir.path().join("bags"))?;
    ensure!(out.contains(&format!("bag_recorder: bag = {}", bag_dir.display())), "summary names the bag:\n{out}");
    ensure!(out.contains("bag_recorder: drops = 0"), "no drops:\n{out}");
    let ticks: u64 = out.lines().find_map(|l| l.strip_prefix("plant: control_ticks = ")).context("control_ticks")?.trim().parse()?;
    let sent: u64 =
        out.lines().find_map(|l| l.strip_prefix("sea_controller: commands_sent = ")).context("commands_sent")?.trim().parse()?;

    let bag = Bag::open(&bag_dir)?;
    let md = bag.metadata().context("metadata.yaml")?.clone();
    let counts: BTreeMap<String, u64> =
        md.topics_with_message_count.iter().map(|t| (t.topic_metadata.name.clone(), t.message_count)).collect();
    eprintln!("ticks {ticks}, commands {sent}, bag counts {counts:?}");
    // States at t_0..t_N (N = ticks), one command per state, /clock at 100 Hz of sim time.
    ensure!(counts.get("/sea/state") == Some(&(ticks + 1)), "/sea/state {:?} vs {} ticks", counts.get("/sea/state"), ticks);
    ensure!(counts.get("/sea/command") == Some(&sent), "/sea/command {:?} vs {sent} sent", counts.get("/sea/command"));
    ensure!(counts.get("/clock").is_some_and(|n| *n >= ticks / 10), "/clock {:?}", counts.get("/clock"));
    ensure!(counts.get("/diagnostics").is_some_and(|n| *n >= 1), "/diagnostics {:?}", counts.get("/diagnostics"));
    ensure!(md.message_count == counts.values().sum::<u64>());
    for t in &bag.info().topics {
        let (schema, enc) = bag.schema_for(&t.name).context("schema")?;
        ensure!(enc == "ros2msg" && t.serialization_format == "cdr", "{}: {enc} / {}", t.name, t.serialization_format);
        ensure!(
            t.type_description_hash.starts_with("RIHS01_") && t.type_description_hash.len() == 71,
            "{}: hash {}",
            t.name,
            t.type_description_hash
        );
        ensure!(!t.offered_qos_profiles.is_empty(), "{}: no offered QoS", t.name);
        if t.name.starts_with("/sea/") {
            ensure!(
                schema.contains("MSG: std_msgs/Header") && schema.contains("MSG: builtin_interfaces/Time"),
                "{}: closure missing",
                t.name
            );
            let q = t.offered_qos_profiles[0];
            ensure!(q.reliability == 1 && q.durability == 1, "{}: lockstep QoS is reliable transient-local, got {q:?}", t.name);
        }
    }
    // Payloads decode with the stored schema; stamps run 0, 1 ms, 2 ms, ...
    let (schema, _) = bag.schema_for("/sea/state").context("schema")?;
    let dec = tendon_bag::dynamic::MessageType::from_schema("tendon_msgs/msg/SeaState", schema)?;
    for (k, p) in payloads(&bag, "/sea/state")?.iter().enumerate().take(50) {
        let v = dec.decode(p)?.to_json();
        let ns =
            v["header"]["stamp"]["sec"].as_i64().unwrap_or(-1) * 1_000_000_000 + v["header"]["stamp"]["nanosec"].as_i64().unwrap_or(-1);
        ensure!(ns == k as i64 * 1_000_000, "state {k} stamped {ns}");
    }
    Ok(())
}

#[test]
fn ten_topics_at_1khz_are_recorded_without_a_drop() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_load")?;
    let ns = Netns::new("bagload")?;
    ns.assert_isolated()?;
    let (bag_dir, published, s) = record_blast(&ns, &dir, "load", 10, 1000.0, 2.0, &[])?;
    let bag = Bag::open(&bag_dir)?;
    let counts = topic_counts(&bag);
    eprintln!("published {published:?}\nrecorded {counts:?}\nrecorder {s}");
    ensure!(published.len() == 10 && published.values().all(|n| *n == 2000), "blaster: {published:?}");
    ensure!(counts == published, "recorded {counts:?} != published {published:?}");
    ensure!(s["drops"] == 0, "recorder reports drops: {s}");
    // Each topic in order, no duplicate, no gap.
    for t in published.keys() {
        let seqs: Vec<u64> = payloads(&bag, t)?.iter().filter_map(|p| blast_seq(p)).collect();
        ensure!(seqs == (0..2000).collect::<Vec<u64>>(), "{t}: sequence not 0..2000 in order");
    }
    Ok(())
}

/// Freezes the recorder (SIGSTOP … SIGCONT, 1 s) while 10 writers publish at 1 kHz. Reliable writers:
/// every sample arrives after the resume (retransmission), none is reported lost. Best-effort
/// writers into a 1-deep reader: what the resumed recorder could not take in time is lost, and the
/// count it reports is exactly what is missing. (Before the rustdds EINTR patch, third_party/rustdds,
/// the participant's event loop died at SIGCONT and the recorder silently received nothing more.)
fn freeze_recorder(
    ns: &Netns,
    dir: &TestDir,
    tag: &str,
    blast_extra: &[&str],
    rec_extra: &[&str],
) -> Result<(Bag, BTreeMap<String, u64>, Value)> {
    let bag_dir = dir.path().join(format!("{tag}_bag"));
    let bag_s = bag_dir.display().to_string();
    let mut args = vec!["--regex", "/blast/.*", "-o", &bag_s];
    args.extend_from_slice(rec_extra);
    let mut rec = recorder(ns, dir, &format!("{tag}_rec"), &args)?;
    let mut bl_args = vec!["--topics", "10", "--rate-hz", "1000", "--duration-s", "4", "--subscribers", "1", "--settle-s", "0.5"];
    bl_args.extend_from_slice(blast_extra);
    let mut bl = blaster(ns, dir, &format!("{tag}_blaster"), &bl_args)?;
    rec.wait_for_output("ready: recording 10 topic(s)", Duration::from_secs(30))?;
    std::thread::sleep(Duration::from_millis(1500));
    rec.signal(nix::sys::signal::Signal::SIGSTOP)?;
    std::thread::sleep(Duration::from_millis(1000));
    rec.signal(nix::sys::signal::Signal::SIGCONT)?;
    bl.wait_success(TIMEOUT)?;
    let published: BTreeMap<String, u64> =
        summary_of(&bl)?["published"].as_object().context("published")?.iter().map(|(k, v)| (k.clone(), v.as_u64().unwrap_or(0))).collect();
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(30))?;
    let s = summary_of(&rec)?;
    Ok((Bag::open(&bag_dir)?, published, s))
}

#[test]
fn recorder_survives_a_freeze_and_reports_what_it_missed() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_freeze")?;
    let ns = Netns::new("bagfreeze")?;
    ns.assert_isolated()?;

    let (bag, published, s) = freeze_recorder(&ns, &dir, "reliable", &[], &[])?;
    let counts = topic_counts(&bag);
    eprintln!("reliable: published {published:?}\nrecorded {counts:?}\nrecorder {s}");
    ensure!(published.len() == 10 && published.values().all(|n| *n == 4000), "blaster: {published:?}");
    ensure!(counts == published, "reliable: recorded {counts:?} != published {published:?}");
    ensure!(s["drops"] == 0, "reliable: recorder reports drops: {s}");
    for t in published.keys() {
        // Log time is receive time (as rosbag2): samples repaired after the resume may be logged
        // after later ones that were held back, so compare as a set.
        let mut seqs: Vec<u64> = payloads(&bag, t)?.iter().filter_map(|p| blast_seq(p)).collect();
        let reordered = seqs.windows(2).filter(|w| w[0] > w[1]).count();
        seqs.sort_unstable();
        ensure!(seqs == (0..4000).collect::<Vec<u64>>(), "{t}: not every sample 0..4000 exactly once");
        eprintln!("{t}: all 4000, {reordered} log-time inversions");
    }

    let (bag, published, s) = freeze_recorder(&ns, &dir, "besteffort", &["--best-effort"], &["--reader-depth", "1"])?;
    let counts = topic_counts(&bag);
    eprintln!("best effort: published {published:?}\nrecorded {counts:?}\nrecorder {s}");
    let mut lost_total = 0;
    for (t, n) in &published {
        let got = counts.get(t).copied().unwrap_or(0);
        let drops = s["drops_per_topic"][t.as_str()].as_u64().unwrap_or(0);
        ensure!(got + drops == *n, "{t}: recorded {got} + reported drops {drops} != published {n}");
        let seqs: Vec<u64> = payloads(&bag, t)?.iter().filter_map(|p| blast_seq(p)).collect();
        ensure!(seqs.windows(2).all(|w| w[0] < w[1]), "{t}: recorded sequence not increasing (duplicates?)");
        // Received after the resume, up to the end: the recorder did not stall.
        ensure!(seqs.last() == Some(&(n - 1)), "{t}: last recorded seq {:?}, published {n}", seqs.last());
        lost_total += drops;
    }
    ensure!(lost_total > 0, "a 1 s freeze into 1-deep best-effort readers lost nothing: the test proves nothing");
    ensure!(s["drops"].as_u64() == Some(lost_total), "summary drops {} != per-topic sum {lost_total}", s["drops"]);
    Ok(())
}

#[test]
fn sigkill_loses_at_most_the_last_100_ms() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_kill")?;
    let ns = Netns::new("bagkill")?;
    ns.assert_isolated()?;
    let bag_dir = dir.path().join("killed");
    let bag_s = bag_dir.display().to_string();
    let mut rec = recorder(&ns, &dir, "rec", &["--regex", "/blast/.*", "-o", &bag_s])?;
    let mut bl = blaster(
        &ns,
        &dir,
        "blaster",
        &["--topics", "10", "--rate-hz", "1000", "--duration-s", "4", "--subscribers", "1", "--settle-s", "0.5"],
    )?;
    rec.wait_for_output("ready: recording 10 topic(s)", Duration::from_secs(30))?;
    std::thread::sleep(Duration::from_millis(2500));
    let kill_ns = SystemTime::now().duration_since(UNIX_EPOCH)?.as_nanos() as u64;
    rec.kill()?;
    bl.wait_success(TIMEOUT)?;
    ensure!(!bag_dir.join("metadata.yaml").exists(), "a killed recorder cannot have finished the bag");

    let mut r = tendon(&ns, &dir, "recover", &["bag", "recover", &bag_s])?;
    r.wait_success(Duration::from_secs(60))?;
    eprintln!("{}", r.stdout()?);
    let bag = Bag::open(&bag_dir)?;
    ensure!(bag.metadata().is_some(), "recover rewrote metadata.yaml");
    let mut last_log = 0u64;
    let mut total = 0usize;
    for t in (0..10).map(|i| format!("/blast/t{i}")) {
        let f = MessageFilter { topics: Some(vec![t.clone()]), ..Default::default() };
        let msgs: Vec<_> = bag.messages(&f)?.collect::<Result<_, _>>()?;
        let seqs: Vec<u64> = msgs.iter().filter_map(|m| blast_seq(&m.data)).collect();
        ensure!(!seqs.is_empty(), "{t}: nothing recovered");
        let first = seqs[0];
        ensure!(seqs == (first..first + seqs.len() as u64).collect::<Vec<_>>(), "{t}: recovered messages are not contiguous");
        last_log = last_log.max(msgs.last().map_or(0, |m| m.log_time_ns));
        total += seqs.len();
    }
    let lost_ms = kill_ns.saturating_sub(last_log) as f64 * 1e-6;
    eprintln!("recovered {total} messages; the last one was received {lost_ms:.1} ms before SIGKILL");
    // The issue's bound: at most the last 100 ms (50 ms chunk window + the 10 ms loop period + slack).
    ensure!(lost_ms <= 100.0, "lost the last {lost_ms:.1} ms (> 100 ms)");
    ensure!(total >= 10 * 1500, "only {total} messages recovered from ~2.5 s at 10 kHz");
    Ok(())
}

#[test]
fn max_bag_duration_splits_into_files_read_as_one() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_split")?;
    let ns = Netns::new("bagsplit")?;
    ns.assert_isolated()?;
    let (bag_dir, published, s) = record_blast(&ns, &dir, "split", 4, 500.0, 2.0, &["--max-bag-duration", "0.5"])?;
    let bag = Bag::open(&bag_dir)?;
    let files = bag.info().files.len();
    eprintln!("{files} files, recorder {s}");
    ensure!(files >= 4, "2 s at --max-bag-duration 0.5 gave {files} files");
    ensure!(s["files"].as_u64() == Some(files as u64));
    ensure!(topic_counts(&bag) == published, "{:?} vs {published:?}", topic_counts(&bag));
    let mut n = 0u64;
    let mut last = 0u64;
    for m in bag.messages(&MessageFilter::default())? {
        let m = m?;
        ensure!(m.log_time_ns >= last, "log time goes back across files");
        last = m.log_time_ns;
        n += 1;
    }
    ensure!(n == published.values().sum::<u64>());
    Ok(())
}

#[test]
fn bag_info_lists_real_rosbag2_bags() -> Result<()> {
    let root = shared_bags();
    if !root.is_dir() {
        eprintln!("skipping: {} not found", root.display());
        return Ok(());
    }
    let dir = TestDir::new("bag_info")?;
    let mut checked = 0;
    for entry in std::fs::read_dir(&root)? {
        let path = entry?.path();
        if !path.join("metadata.yaml").exists() {
            continue;
        }
        let md: serde_yaml_ng::Value = serde_yaml_ng::from_str(&std::fs::read_to_string(path.join("metadata.yaml"))?)?;
        let info = &md["rosbag2_bagfile_information"];
        let mut cmd = std::process::Command::new(bin("tendon"));
        cmd.args(["bag", "info"]).arg(&path);
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let mut p = Proc::spawn(&dir, &name, cmd)?;
        p.wait_success(Duration::from_secs(30))?;
        let out = p.stdout()?;
        let total = info["message_count"].as_u64().context("message_count")?;
        ensure!(out.contains(&format!("Messages:          {total}\n")), "{name}: message count {total}:\n{out}");
        let mut sum = 0;
        for t in info["topics_with_message_count"].as_sequence().context("topics")? {
            let tn = t["topic_metadata"]["name"].as_str().unwrap_or_default();
            let ty = t["topic_metadata"]["type"].as_str().unwrap_or_default();
            let n = t["message_count"].as_u64().unwrap_or(0);
            sum += n;
            let line = match tn.strip_suffix("/_service_event") {
                Some(svc) => format!("Service: {svc} | Type: {} | Event Count: {n} |", ty.trim_end_matches("_Event")),
                None => format!("Topic: {tn} | Type: {ty} | Count: {n} |"),
            };
            ensure!(out.contains(&line), "{name}: missing '{line}':\n{out}");
        }
        ensure!(sum == total, "{name}: metadata counts add up");
        let dur = info["duration"]["nanoseconds"].as_u64().context("duration")?;
        let want = format!("Duration:          {}.{:09}s", dur / 1_000_000_000, dur % 1_000_000_000);
        // rosbag2's metadata duration can be stale; info recomputes it from the files' summaries.
        let bag = Bag::open(&path)?;
        let want_files =
            format!("Duration:          {}.{:09}s", bag.info().duration_ns / 1_000_000_000, bag.info().duration_ns % 1_000_000_000);
        ensure!(out.contains(&want) || out.contains(&want_files), "{name}: {want}:\n{out}");
        checked += 1;
    }
    ensure!(checked == 5, "checked {checked} shared bags");
    Ok(())
}

#[test]
fn play_reproduces_count_order_payload_and_timing() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_play")?;
    let ns = Netns::new("bagplay")?;
    ns.assert_isolated()?;
    // 1. A recorded default run, with a probe capturing what the controller saw.
    let (mut p0, out0) = probe(&ns, &dir, "probe0", 1001, &["/sea/state:SeaState"])?;
    let mut l = launch_default(&ns, &dir, "launch", "1.0", &["-p", "plant:lockstep.startup_min_ready=2"])?;
    l.wait_success(TIMEOUT)?;
    p0.wait_success(Duration::from_secs(30))?;
    let bag_dir = only_bag_in(&dir.path().join("bags"))?;
    let bag_s = bag_dir.display().to_string();

    // 2. Replay /sea/state into a fresh probe: same count, order and payloads.
    let (mut p1, out1) = probe(&ns, &dir, "probe1", 1001, &["/sea/state:SeaState"])?;
    // Rate 0.25: the lockstep run went ~4x real time; the probe's keep-last-10 reader keeps up at 1 kHz.
    let mut play = tendon(
        &ns,
        &dir,
        "play",
        &["bag", "play", &bag_s, "--topics", "/sea/state", "--wait-for-subscribers", "1", "--delay-s", "0.3", "--rate", "0.25"],
    )?;
    play.wait_success(TIMEOUT)?;
    p1.wait_success(Duration::from_secs(30))?;
    let (a, b) = (probe_lines(&out0, "/sea/state")?, probe_lines(&out1, "/sea/state")?);
    ensure!(a.len() == 1001 && b.len() == a.len(), "recorded run {} states, replay {}", a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        ensure!(x == y, "state {i} differs:\n{x}\n{y}");
    }

    // 3. Timing: a blaster bag (2 s of wall time) played at rate 1 and 2.
    let (blast_bag, _, _) = record_blast(&ns, &dir, "timing", 2, 200.0, 2.0, &[])?;
    let blast_s = blast_bag.display().to_string();
    let mut walls = Vec::new();
    for rate in ["1", "2"] {
        let mut p = tendon(&ns, &dir, &format!("play_rate{rate}"), &["bag", "play", &blast_s, "--rate", rate])?;
        p.wait_success(TIMEOUT)?;
        let s = summary_of(&p)?;
        eprintln!("rate {rate}: {s}");
        ensure!(s["total"] == 800, "rate {rate}: published {}", s["total"]);
        walls.push(s["wall_duration_s"].as_f64().context("wall")?);
        // Loose bound: the test machine's two cores are shared with builds; the bench reports the real figure.
        ensure!(s["timing_error_us"][1].as_f64().unwrap_or(1e9) < 5000.0, "rate {rate}: p99 timing error {} µs", s["timing_error_us"][1]);
    }
    let bag_s_dur = Bag::open(&blast_bag)?.info().duration_ns as f64 * 1e-9;
    ensure!((walls[0] - bag_s_dur).abs() < 0.02 * bag_s_dur + 0.005, "rate 1 took {} s for a {bag_s_dur} s bag", walls[0]);
    ensure!((walls[1] / walls[0] - 0.5).abs() < 0.02, "rate 2 took {} s vs {} s", walls[1], walls[0]);

    // 4. --clock publishes rosgraph_msgs/Clock within the bag's time range, never going back.
    let info = Bag::open(&blast_bag)?.info().clone();
    let (mut pc, outc) = probe(&ns, &dir, "probe_clock", 1_000_000, &["/clock:Clock"])?;
    let mut p = tendon(&ns, &dir, "play_clock", &["bag", "play", &blast_s, "--clock", "100", "--wait-for-subscribers", "1"])?;
    p.wait_success(TIMEOUT)?;
    pc.interrupt()?;
    pc.wait_success(Duration::from_secs(20))?;
    let clocks: Vec<u64> = probe_lines(&outc, "/clock")?
        .iter()
        .map(|c| c["clock"]["sec"].as_u64().unwrap_or(0) * 1_000_000_000 + c["clock"]["nanosec"].as_u64().unwrap_or(0))
        .collect();
    ensure!(clocks.len() >= 150, "{} /clock messages over a 2 s bag at 100 Hz", clocks.len());
    ensure!(clocks.windows(2).all(|w| w[1] >= w[0]), "/clock goes back");
    let (s0, e0) = (info.start_ns.unwrap_or(0), info.end_ns.unwrap_or(0));
    ensure!(clocks.iter().all(|c| *c >= s0 && *c <= e0), "/clock outside the bag's [{s0}, {e0}]");
    Ok(())
}

#[test]
fn replayed_states_drive_the_controller_to_the_recorded_commands() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_replay_ctl")?;
    let ns = Netns::new("bagctl")?;
    ns.assert_isolated()?;
    let mut l = launch_default(&ns, &dir, "launch", "2.0", &[])?;
    l.wait_success(TIMEOUT)?;
    let bag1 = only_bag_in(&dir.path().join("bags"))?;

    // Controller alone (sim time from the player's /clock), a recorder on its commands, the player.
    let bag2 = dir.path().join("replayed");
    let bag2_s = bag2.display().to_string();
    let mut rec = recorder(&ns, &dir, "rec2", &["--topics", "/sea/command", "-o", &bag2_s])?;
    let mut ctl_cmd = ns.command(bin("sea_impedance_node"));
    ctl_cmd.args(["--ros-args", "-r", "__node:=sea_controller", "-r", "__ns:=/sea", "-p", "use_sim_time:=true", "-p", "rate_hz:=1000.0"]);
    let mut ctl = Proc::spawn(&dir, "controller", ctl_cmd)?;
    rec.wait_for_output("ready: recording 1 topic(s)", Duration::from_secs(30))?;
    let b1 = bag1.display().to_string();
    let mut play = tendon(
        &ns,
        &dir,
        "play",
        &["bag", "play", &b1, "--clock", "--topics", "/sea/state", "--wait-for-subscribers", "1", "--delay-s", "0.5"],
    )?;
    play.wait_success(TIMEOUT)?;
    std::thread::sleep(Duration::from_millis(500));
    ctl.interrupt()?;
    ctl.wait_success(Duration::from_secs(20))?;
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(20))?;

    let (a, b) = (payloads(&Bag::open(&bag1)?, "/sea/command")?, payloads(&Bag::open(&bag2)?, "/sea/command")?);
    eprintln!("recorded {} commands, replay produced {}", a.len(), b.len());
    ensure!(a.len() == 2001 && b.len() == a.len(), "{} recorded vs {} replayed commands", a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        ensure!(x == y, "command {i} differs ({} vs {} bytes)", x.len(), y.len());
    }
    Ok(())
}

#[test]
fn bad_input_fails_cleanly() -> Result<()> {
    let _s = serial();
    let dir = TestDir::new("bag_bad")?;
    let ns = Netns::new("bagbad")?;
    let no_panic = |p: &Proc| -> Result<()> {
        let err = p.stderr()?;
        ensure!(!err.contains("panicked"), "{} panicked:\n{err}", p.name());
        Ok(())
    };
    let fails = |name: &str, args: &[&str], needle: &str| -> Result<()> {
        let mut p = tendon(&ns, &dir, name, args)?;
        let st = p.wait_timeout(Duration::from_secs(60))?;
        ensure!(!st.success(), "{name}: {args:?} succeeded");
        no_panic(&p)?;
        let err = p.stderr()?;
        ensure!(err.contains(needle), "{name}: stderr lacks {needle:?}:\n{err}");
        Ok(())
    };
    let missing = dir.path().join("no_such_bag").display().to_string();
    fails("info_missing", &["bag", "info", &missing], "does not exist")?;
    fails("play_missing", &["bag", "play", &missing], "cannot open bag")?;
    // Garbage named .mcap.
    let junk = dir.path().join("junk");
    std::fs::create_dir_all(&junk)?;
    std::fs::write(junk.join("junk_0.mcap"), vec![0x5au8; 4096])?;
    let junk_s = junk.display().to_string();
    let mut p = tendon(&ns, &dir, "info_junk", &["bag", "info", &junk_s])?;
    p.wait_timeout(Duration::from_secs(30))?;
    no_panic(&p)?;
    fails("play_junk", &["bag", "play", &junk_s], "error")?;

    // A real bag, truncated mid-file and with metadata.yaml removed: info and play work on what is left.
    let src = shared_bags().join("talker");
    if src.is_dir() {
        let cut = dir.path().join("cut");
        std::fs::create_dir_all(&cut)?;
        let data = std::fs::read(src.join("talker.mcap"))?;
        std::fs::write(cut.join("talker.mcap"), &data[..data.len() * 2 / 3])?;
        let cut_s = cut.display().to_string();
        let mut p = tendon(&ns, &dir, "info_cut", &["bag", "info", &cut_s])?;
        let st = p.wait_timeout(Duration::from_secs(30))?;
        no_panic(&p)?;
        ensure!(st.success(), "info on a truncated bag without metadata.yaml:\n{}", p.tails());
        let mut p = tendon(&ns, &dir, "play_cut", &["bag", "play", &cut_s, "--rate", "20"])?;
        p.wait_timeout(Duration::from_secs(60))?;
        no_panic(&p)?;
        let mut r = tendon(&ns, &dir, "recover_cut", &["bag", "recover", &cut_s])?;
        r.wait_success(Duration::from_secs(30))?;
        fails("play_unknown_topic", &["bag", "play", &src.display().to_string(), "--topics", "/not/there"], "not in the bag")?;
    }
    fails("play_bad_rate", &["bag", "play", &junk_s, "--rate", "0"], "error")?;
    fails("record_nothing", &["bag", "record"], "nothing to record")?;
    fails("record_bad_regex", &["bag", "record", "--regex", "("], "bad regex")?;
    // Unwritable output (a path under a regular file).
    let file = dir.path().join("a_file");
    std::fs::write(&file, b"x")?;
    fails("record_unwritable", &["bag", "record", "--all", "-o", &file.join("bag").display().to_string()], "cannot create bag")?;

    // A topic whose type has no definition is listed as skipped, the rest is recorded.
    let bag = dir.path().join("unknown_type");
    let bag_s = bag.display().to_string();
    let mut rec = recorder(&ns, &dir, "rec", &["--regex", "/blast/.*", "-o", &bag_s, "--discovery-settle-s", "0.5"])?;
    let mut bl = blaster(&ns, &dir, "raw", &["--raw-type", "nope_msgs/msg/Nope", "--rate-hz", "50", "--duration-s", "2"])?;
    let mut ok =
        blaster(&ns, &dir, "ok", &["--topics", "1", "--rate-hz", "50", "--duration-s", "1", "--subscribers", "1", "--settle-s", "0.5"])?;
    ok.wait_success(TIMEOUT)?;
    bl.wait_success(TIMEOUT)?;
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(20))?;
    let s = summary_of(&rec)?;
    ensure!(s["skipped"]["/blast/raw"].as_str().is_some_and(|r| r.contains("nope_msgs/msg/Nope")), "skip reason: {s}");
    ensure!(s["messages"]["/blast/t0"] == 50, "the known topic is recorded: {s}");
    Ok(())
}

#[test]
fn player_pauses_steps_and_resumes_over_trigger_services_from_rclpy() -> Result<()> {
    let _s = serial();
    if tendon_tests::venv_python().is_none() {
        eprintln!("skipping: no test venv (scripts/setup-venv.sh)");
        return Ok(());
    }
    let dir = TestDir::new("bag_pause")?;
    let ns = Netns::new("bagpause")?;
    ns.assert_isolated()?;
    let (bag1, published, _) = record_blast(&ns, &dir, "src", 1, 50.0, 1.0, &[])?;
    ensure!(published.get("/blast/t0") == Some(&50));
    let bag2 = dir.path().join("seen");
    let b2 = bag2.display().to_string();
    let mut rec = recorder(&ns, &dir, "rec", &["--topics", "/blast/t0", "-o", &b2])?;
    let b1 = bag1.display().to_string();
    let mut play =
        tendon(&ns, &dir, "play", &["bag", "play", &b1, "--start-paused", "--wait-for-subscribers", "1", "--disable-keyboard-controls"])?;
    play.wait_for_output("paused: resume with", Duration::from_secs(30))?;
    // The recorder must see the player's writer from its own side before the first step.
    rec.wait_for_output("ready: recording 1 topic(s)", Duration::from_secs(30))?;
    let script = repo_root().join("tests/python/rclpy_scripts/call_trigger.py");
    let mut calls = tendon_tests::run_python_in(
        &ns,
        &dir,
        "rclpy",
        &script,
        &["/bag_player/play_next@0.2", "/bag_player/play_next@1.5", "/bag_player/resume"],
    )?;
    calls.wait_success(Duration::from_secs(60))?;
    play.wait_success(TIMEOUT)?;
    std::thread::sleep(Duration::from_millis(300));
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(20))?;
    let replies: Vec<Value> = calls.stdout()?.lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
    ensure!(replies.len() == 3 && replies.iter().all(|r| r["success"] == true), "replies: {replies:?}");
    let f = MessageFilter { topics: Some(vec!["/blast/t0".into()]), ..Default::default() };
    let msgs: Vec<_> = Bag::open(&bag2)?.messages(&f)?.collect::<Result<_, _>>()?;
    let times: Vec<u64> = msgs.iter().map(|m| m.log_time_ns).collect();
    let seqs: Vec<u64> = msgs.iter().filter_map(|m| blast_seq(&m.data)).collect();
    ensure!(times.len() == 50, "{} messages after step, step, resume: {seqs:?}", times.len());
    let gap_ms = |i: usize| (times[i + 1] - times[i]) as f64 * 1e-6;
    eprintln!("gaps: after step 1 {:.0} ms, after step 2 {:.0} ms, then {:.0} ms", gap_ms(0), gap_ms(1), gap_ms(2));
    // Two single steps while paused (the second ~1.5 s before the resume), then the bag's 20 ms spacing.
    ensure!(gap_ms(0) >= 150.0, "first step to second step {:.0} ms", gap_ms(0));
    ensure!(gap_ms(1) >= 1200.0, "second step to resume {:.0} ms", gap_ms(1));
    ensure!((10.0..60.0).contains(&gap_ms(10)), "after resume the bag's 20 ms spacing, got {:.0} ms", gap_ms(10));
    Ok(())
}
