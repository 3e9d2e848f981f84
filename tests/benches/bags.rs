//! Bag benchmarks over DDS, inside a private network namespace (whole-process measurements, so a
//! `harness = false` bench rather than criterion's loop):
//!
//! 1. Recorder throughput: 10 topics of 100-byte std_msgs/String from `tendon_blaster` at rising
//!    rates, 2 s each, into `bag_recorder`; the figure is the highest total rate recorded with no
//!    message missing (recorded count = published count, no sequence gap).
//! 2. Replay timing: a recorded 2 × 500 Hz bag (3 s) played by `tendon bag play`: the player's own
//!    |publish − scheduled| (p50/p99), and end to end — a second recorder's receive times against the
//!    bag's log times, first message aligned (p50/p99 of |Δ|).
//!
//! `cargo bench -p tendon-tests --bench bags`

use std::{collections::BTreeMap, path::Path, time::Duration};

use anyhow::{Context, Result};
use serde_json::Value;
use tendon_bag::{Bag, MessageFilter};
use tendon_tests::{bin, Netns, Proc, TestDir};

fn summary_of(p: &Proc) -> Result<Value> {
    let out = p.stdout()?;
    let line = out.lines().rev().find_map(|l| l.strip_prefix("TENDON_SUMMARY ")).context("no summary")?;
    Ok(serde_json::from_str(line)?)
}

fn spawn(ns: &Netns, dir: &TestDir, exe: &str, name: &str, args: &[&str]) -> Result<Proc> {
    let mut cmd = ns.command(bin(exe));
    cmd.args(args);
    if exe != "tendon" {
        cmd.args(["--ros-args", "-r", &format!("__node:={name}")]);
    }
    Proc::spawn(dir, name, cmd)
}

/// (published per topic, recorded per topic, recorder drops, achieved per-topic Hz, suspected tail loss)
type Step = (BTreeMap<String, u64>, BTreeMap<String, u64>, u64, f64, u64);

fn record_once(ns: &Netns, dir: &TestDir, tag: &str, topics: usize, hz: f64, secs: f64) -> Result<Step> {
    let bag = dir.path().join(tag);
    let bag_s = bag.display().to_string();
    let mut rec = spawn(ns, dir, "bag_recorder", &format!("{tag}_rec"), &["--regex", "/blast/.*", "-o", &bag_s])?;
    let (t, r, d) = (topics.to_string(), hz.to_string(), secs.to_string());
    let mut bl = spawn(
        ns,
        dir,
        "tendon_blaster",
        &format!("{tag}_bl"),
        &["--topics", &t, "--rate-hz", &r, "--duration-s", &d, "--settle-s", "1.0", "--depth", "1000"],
    )?;
    bl.wait_success(Duration::from_secs(120))?;
    let s = summary_of(&bl)?;
    let published = s["published"].as_object().context("published")?.iter().map(|(k, v)| (k.clone(), v.as_u64().unwrap_or(0))).collect();
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(60))?;
    let rs = summary_of(&rec)?;
    let recorded = Bag::open(&bag)?.info().topics.iter().map(|t| (t.name.clone(), t.message_count)).collect();
    std::fs::remove_dir_all(&bag).ok();
    Ok((
        published,
        recorded,
        rs["drops"].as_u64().unwrap_or(u64::MAX),
        s["rate_achieved_hz"].as_f64().unwrap_or(0.0),
        rs["suspected_tail_loss"].as_u64().unwrap_or(0),
    ))
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(((v.len().saturating_sub(1)) as f64 * q).round() as usize).copied().unwrap_or(f64::NAN)
}

fn log_times(bag: &Path, topic: &str) -> Result<Vec<u64>> {
    let b = Bag::open(bag)?;
    let f = MessageFilter { topics: Some(vec![topic.into()]), ..Default::default() };
    b.messages(&f)?.map(|m| Ok(m?.log_time_ns)).collect()
}

fn main() -> Result<()> {
    let dir = TestDir::new("bench-bags")?;
    let ns = Netns::new("benchbag")?;
    ns.assert_isolated()?;

    println!("recorder throughput, 10 topics x 100 B std_msgs/String, 2 s per step:");
    let mut best = 0.0f64;
    // TENDON_BENCH_RATES="8000,10000" picks the per-topic rates (default: a rising ladder).
    let rates: Vec<f64> = match std::env::var("TENDON_BENCH_RATES") {
        Ok(s) => s.split(',').filter_map(|x| x.trim().parse().ok()).collect(),
        Err(_) => vec![1000.0, 2000.0, 4000.0, 6000.0, 8000.0, 10000.0],
    };
    for hz in rates {
        let (published, recorded, drops, achieved, suspected) = record_once(&ns, &dir, &format!("thr{hz}"), 10, hz, 2.0)?;
        let total_pub: u64 = published.values().sum();
        let total_rec: u64 = recorded.values().sum();
        let lossless = total_rec == total_pub && drops == 0;
        // Loss the recorder did not report is the figure that must stay 0.
        let unreported = total_pub.saturating_sub(total_rec).saturating_sub(drops);
        println!(
            "  {hz:>6} Hz per topic (achieved {achieved:.0}): published {total_pub}, recorded {total_rec}, drops reported {drops}, loss beyond them {unreported} (recorder's tail-loss estimate {suspected}) -> {}",
            if lossless { "lossless" } else { "LOSS" }
        );
        if !lossless {
            break;
        }
        best = best.max(10.0 * achieved.min(hz));
    }
    println!("  highest lossless total rate: {best:.0} msg/s");

    println!("replay timing, 2 topics x 500 Hz, 3 s:");
    let bag1 = dir.path().join("timing1");
    let b1 = bag1.display().to_string();
    let mut rec = spawn(&ns, &dir, "bag_recorder", "t_rec1", &["--regex", "/blast/.*", "-o", &b1])?;
    let mut bl =
        spawn(&ns, &dir, "tendon_blaster", "t_bl", &["--topics", "2", "--rate-hz", "500", "--duration-s", "3", "--settle-s", "1.0"])?;
    bl.wait_success(Duration::from_secs(60))?;
    rec.interrupt()?;
    rec.wait_success(Duration::from_secs(30))?;
    let bag2 = dir.path().join("timing2");
    let b2 = bag2.display().to_string();
    let mut rec2 = spawn(&ns, &dir, "bag_recorder", "t_rec2", &["--topics", "/blast/t0", "/blast/t1", "-o", &b2])?;
    std::thread::sleep(Duration::from_millis(300));
    let mut play = spawn(&ns, &dir, "tendon", "t_play", &["bag", "play", &b1, "--wait-for-subscribers", "1", "--delay-s", "1.0"])?;
    play.wait_success(Duration::from_secs(60))?;
    let ps = summary_of(&play)?;
    rec2.interrupt()?;
    rec2.wait_success(Duration::from_secs(30))?;
    let mut e2e = Vec::new();
    for t in ["/blast/t0", "/blast/t1"] {
        let (a, b) = (log_times(&bag1, t)?, log_times(&bag2, t)?);
        if a.len() != b.len() || a.is_empty() {
            println!("  {t}: {} recorded vs {} replayed", a.len(), b.len());
            continue;
        }
        let (a0, b0) = (a[0] as i128, b[0] as i128);
        e2e.extend(a.iter().zip(&b).map(|(x, y)| (((*y as i128 - b0) - (*x as i128 - a0)).abs() as f64) * 1e-3));
    }
    let (p50, p99) = (pct(&mut e2e.clone(), 0.5), pct(&mut e2e, 0.99));
    println!(
        "  player |publish - schedule|: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        ps["timing_error_us"][0].as_f64().unwrap_or(f64::NAN),
        ps["timing_error_us"][1].as_f64().unwrap_or(f64::NAN),
        ps["timing_error_us"][2].as_f64().unwrap_or(f64::NAN)
    );
    println!("  end to end (re-recorded receive time vs bag log time, first aligned): p50 {p50:.1} us, p99 {p99:.1} us");
    println!(
        "{}",
        serde_json::json!({"bench": "bags", "recorder_lossless_msg_per_s": best, "replay_player_p99_us": ps["timing_error_us"][1],
            "replay_end_to_end_p50_us": p50, "replay_end_to_end_p99_us": p99})
    );
    Ok(())
}
