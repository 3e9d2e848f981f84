//! Across hosts and through packet loss (issue 16): the 2-process SEA loop (`sea_bench.yaml`, 1 kHz
//! control, not recorded) with every node on one host (loopback), then plant on host a and controller
//! on host b, two network namespaces joined by a veth pair, with 0, 1, 5 and 20 % of the packets
//! dropped in each direction (nftables `numgen random`).
//!
//! - Lockstep: speed and round trip (plant → controller → plant) per cell; reliable QoS repairs
//!   every loss, so the timeouts column must stay 0.
//! - Real time: force-tracking RMS error against the clean link, stale-command ticks (the plant's
//!   watchdog) and watchdog trips; the state topic is best effort, so lost states are simply gone.
//!
//! `cargo bench -p tendon-tests --bench hosts [-- SIM_SECONDS]` (default 5 s per cell). Prints a
//! Markdown table and one JSON line per cell.

use std::time::Duration;

use anyhow::{Context, Result};
use tendon_tests::hosts::{args, config, pair, plant_summary, run_split, Host};
use tendon_tests::{bin, Netns, Proc, TestDir};

fn one_host(dir: &TestDir, a: &[String]) -> Result<String> {
    let ns = Netns::new("bench-one")?;
    ns.assert_isolated()?;
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(config("sea_bench.yaml")).args(a);
    let mut l = Proc::spawn(dir, "launch-one", cmd)?;
    l.wait_success(Duration::from_secs(300))?;
    l.stdout()
}

fn main() -> Result<()> {
    let sim_s: f64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(5.0);
    let dir = TestDir::new("bench-hosts")?;
    let hosts = pair()?;
    let refs: Vec<&Host> = hosts.iter().collect();
    let base = |realtime: bool| {
        let mut v = args(&[("record", "false".into()), ("sim_duration_s", format!("{sim_s}"))]);
        v.extend(["-p".into(), "plant:lockstep.timeout_s=5.0".into()]);
        if realtime {
            v.extend(["-p".into(), "plant:mode=realtime".into(), "-p".into(), "sea_controller:lockstep=false".into()]);
        }
        v
    };
    let split = |realtime: bool| {
        let mut v = base(realtime);
        v.extend(args(&[("plant_host", "a".into()), ("controller_host", "b".into())]));
        v
    };
    let get = |out: &str, k: &str| plant_summary(out, k).unwrap_or(f64::NAN);
    let mut rows = Vec::new();
    for realtime in [false, true] {
        let mode = if realtime { "realtime" } else { "lockstep" };
        let out = one_host(&dir, &base(realtime)).context("one host")?;
        rows.push((mode, "loopback".to_string(), out));
        for loss in [0u32, 1, 5, 20] {
            for h in &hosts {
                h.ns.drop_outgoing(&h.ifaces[0], loss)?;
            }
            let out = run_split(&dir, &refs, "a", &config("sea_bench.yaml"), &split(realtime)).with_context(|| format!("{mode} {loss} %"));
            for h in &hosts {
                h.ns.clear_drops()?;
            }
            rows.push((mode, format!("veth, {loss} % loss each way"), out?));
        }
    }
    println!("SEA loop, 1 kHz control, {sim_s} s simulated per cell, not recorded\n");
    println!("| mode | link | speed (x real time) | round trip p50 / p99 / max (us) | timeouts | force RMS error (N) | stale ticks | watchdog trips |");
    println!("|---|---|---|---|---|---|---|---|");
    for (mode, link, out) in &rows {
        println!(
            "| {mode} | {link} | {:.2} | {:.0} / {:.0} / {:.0} | {} | {:.3} | {} | {} |",
            get(out, "lockstep_speed_x_realtime"),
            get(out, "round_trip_p50_us"),
            get(out, "round_trip_p99_us"),
            get(out, "round_trip_max_us"),
            get(out, "command_timeouts"),
            get(out, "force_tracking_rms_error_n"),
            get(out, "stale_command_ticks"),
            get(out, "watchdog_trips"),
        );
    }
    for (mode, link, out) in &rows {
        let keys = [
            "lockstep_speed_x_realtime",
            "round_trip_p50_us",
            "round_trip_p99_us",
            "round_trip_max_us",
            "command_timeouts",
            "force_tracking_rms_error_n",
            "stale_command_ticks",
            "watchdog_trips",
        ];
        let mut j = serde_json::json!({"bench": "hosts", "mode": mode, "link": link, "sim_s": sim_s});
        for k in keys {
            j[k] = serde_json::json!(get(out, k));
        }
        println!("{j}");
    }
    Ok(())
}
