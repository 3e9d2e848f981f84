//! Across hosts (issue 16): one launch config, `tendon launch CONFIG --host NAME` once per host, each
//! host a network namespace. Discovery uses ROS 2's own variables (`runtime/dds/src/network.rs`):
//!
//! - three hosts in a line, a — b — c, b routing between its two links and a, c sharing none: no
//!   multicast passes between a and c, so they find each other only through `ROS_STATIC_PEERS`
//!   (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` keeps multicast on each host's loopback);
//! - two hosts on one veth pair with `SUBNET`: multicast discovery on the link.
//!
//! In lockstep a distributed run must record the same messages as the one-host run of the same file.

use std::{path::Path, time::Duration};

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::hosts::{args, bag_in, config, line_of_three, pair, plant_summary, run_one_host, run_split, same_messages};
use tendon_tests::{bin, repo_root, venv_python_or_skip, Proc, TestDir};

/// The SEA bench (seed 003) with the plant on a, the controller on b and the recorder on c, in
/// lockstep: every state and every command in c's bag equals the one-host run's, and no tick timed out.
#[test]
fn sea_loop_on_three_hosts_records_the_one_host_bag() -> Result<()> {
    let dir = TestDir::new("hosts_sea")?;
    let cfg = config("sea_bench.yaml");
    let common = |bag: &Path| vec![("sim_duration_s", "2.0".to_string()), ("bag_dir", format!("{}/", bag.display()))];
    let one_dir = dir.path().join("one");
    let out_one = run_one_host(&dir, &cfg, &args(&common(&one_dir)))?;

    let hosts = line_of_three()?;
    let split_dir = dir.path().join("split");
    let mut a = common(&split_dir);
    a.extend([("plant_host", "a".into()), ("controller_host", "b".into()), ("record_host", "c".into())]);
    let out = run_split(&dir, &hosts.iter().collect::<Vec<_>>(), "a", &cfg, &args(&a))?;

    let counts = same_messages(&bag_in(&one_dir)?, &bag_in(&split_dir)?, &["/sea/state", "/sea/command"])?;
    ensure!(counts == [2001, 2001], "2 s at 1 kHz: {counts:?}");
    ensure!(plant_summary(&out, "command_timeouts") == Some(0.0), "no tick timed out:\n{out}");
    eprintln!(
        "SEA, lockstep, 2 s: one host {:.2}x real time (round trip p50 {} us), a-b-c {:.2}x (p50 {} us)",
        plant_summary(&out_one, "lockstep_speed_x_realtime").unwrap_or(f64::NAN),
        plant_summary(&out_one, "round_trip_p50_us").unwrap_or(f64::NAN),
        plant_summary(&out, "lockstep_speed_x_realtime").unwrap_or(f64::NAN),
        plant_summary(&out, "round_trip_p50_us").unwrap_or(f64::NAN),
    );
    Ok(())
}

/// The hopper (seed 001): plant and recorder on a, the Raibert and AMASC set-point controllers on b,
/// multicast discovery on their one link. Same messages as on one host, on all four loop topics.
#[test]
fn hopper_split_two_and_two_records_the_one_host_bag() -> Result<()> {
    let dir = TestDir::new("hosts_hopper")?;
    let cfg = config("hopper.yaml");
    let common = |bag: &Path| vec![("sim_duration_s", "1.5".to_string()), ("bag_dir", format!("{}/", bag.display()))];
    let one_dir = dir.path().join("one");
    run_one_host(&dir, &cfg, &args(&common(&one_dir)))?;

    let hosts = pair()?;
    let split_dir = dir.path().join("split");
    let mut a = common(&split_dir);
    a.extend([("plant_host", "a".into()), ("controller_host", "b".into()), ("record_host", "a".into())]);
    let out = run_split(&dir, &hosts.iter().collect::<Vec<_>>(), "a", &cfg, &args(&a))?;

    let topics = ["/hopper/state", "/hopper/command", "/hopper/knee/impedance", "/hopper/knee/command"];
    let counts = same_messages(&bag_in(&one_dir)?, &bag_in(&split_dir)?, &topics)?;
    ensure!(counts.iter().all(|&n| n == 1501), "1.5 s at 1 kHz on every topic: {counts:?}");
    ensure!(plant_summary(&out, "command_timeouts") == Some(0.0), "no tick timed out:\n{out}");
    Ok(())
}

/// The SEA loop in lockstep, plant and recorder on a, controller on b, with 5 % of the packets dropped
/// in each direction of their link (nftables). Reliable QoS repairs every loss, so the bag equals the
/// one-host bag and no tick times out; the slowdown against the clean link is printed. Each repair is
/// bounded by the HEARTBEAT a writer sends 2 ms after a write that is not yet acknowledged
/// (third_party/rustdds/TENDON_PATCH.md), not by the 100 ms-1 s periodic one.
#[test]
fn sea_lockstep_through_five_percent_loss_records_the_one_host_bag() -> Result<()> {
    let dir = TestDir::new("hosts_loss")?;
    let cfg = config("sea_bench.yaml");
    let common = |bag: &Path| vec![("sim_duration_s", "1.0".to_string()), ("bag_dir", format!("{}/", bag.display()))];
    let one_dir = dir.path().join("one");
    run_one_host(&dir, &cfg, &args(&common(&one_dir)))?;

    let hosts = pair()?;
    let split = |tag: &str| {
        let bags = dir.path().join(tag);
        let mut a = common(&bags);
        a.extend([("plant_host", "a".into()), ("controller_host", "b".into()), ("record_host", "a".into())]);
        run_split(&dir, &hosts.iter().collect::<Vec<_>>(), "a", &cfg, &args(&a)).map(|out| (out, bags))
    };
    let (clean, _) = split("clean")?;
    for h in &hosts {
        h.ns.drop_outgoing(&h.ifaces[0], 5)?;
    }
    let (lossy, lossy_dir) = split("lossy")?;
    for h in &hosts {
        h.ns.clear_drops()?;
    }

    ensure!(plant_summary(&lossy, "command_timeouts") == Some(0.0), "no tick timed out:\n{lossy}");
    let counts = same_messages(&bag_in(&one_dir)?, &bag_in(&lossy_dir)?, &["/sea/state", "/sea/command"])
        .with_context(|| format!("the lossy run:\n{lossy}"))?;
    ensure!(counts == [1001, 1001], "1 s at 1 kHz: {counts:?}");
    let get = |out: &str, k: &str| plant_summary(out, k).unwrap_or(f64::NAN);
    eprintln!(
        "SEA lockstep a-b: clean {:.2}x (round trip p50 {} us, p99 {} us, max {} us); 5 % loss each way {:.2}x (p50 {} us, p99 {} us, max {} us)",
        get(&clean, "lockstep_speed_x_realtime"),
        get(&clean, "round_trip_p50_us"),
        get(&clean, "round_trip_p99_us"),
        get(&clean, "round_trip_max_us"),
        get(&lossy, "lockstep_speed_x_realtime"),
        get(&lossy, "round_trip_p50_us"),
        get(&lossy, "round_trip_p99_us"),
        get(&lossy, "round_trip_max_us"),
    );
    Ok(())
}

/// rclpy (Fast DDS) on c sees the whole graph of a and b — node names, topic types — and sets a
/// parameter on the controller on a, two hosts away (c reaches a only through b). The loop runs in
/// real time, as on a robot.
#[test]
fn rclpy_on_a_third_host_sees_the_graph_and_sets_a_parameter_two_hosts_away() -> Result<()> {
    let Some(py) = venv_python_or_skip("rclpy_on_a_third_host")? else { return Ok(()) };
    let dir = TestDir::new("hosts_rclpy")?;
    let hosts = line_of_three()?;
    let cfg = config("sea_bench.yaml");
    let a = args(&[
        ("record", "false".into()),
        ("sim_duration_s", "60.0".into()),
        ("controller_host", "a".into()),
        ("plant_host", "b".into()),
        ("stiffness_n_per_m", "10000.0".into()),
    ]);
    let rt = ["-p", "plant:mode=realtime", "-p", "sea_controller:lockstep=false"];
    let mut launches = Vec::new();
    for h in &hosts[..2] {
        let mut cmd = h.command(bin("tendon"));
        cmd.arg("launch").arg(&cfg).arg("--host").arg(h.name).args(&a).args(rt);
        launches.push(Proc::spawn(&dir, &format!("launch-{}", h.name), cmd)?);
    }
    let script = repo_root().join("tests/python/rclpy_scripts/graph_check.py");
    let mut cmd = hosts[2].command(py);
    // Fast DDS reads the same variables; its multicast stays on c's link to b.
    cmd.env("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET");
    cmd.arg("-u").arg(&script).args(["--nodes", "/sea/plant", "/sea/sea_controller", "--topics", "/sea/state", "/sea/command"]);
    cmd.args(["--timeout-s", "30", "--hold-s", "0", "--set", "/sea/sea_controller", "impedance.stiffness_n_per_m", "5000.0"]);
    let mut check = Proc::spawn(&dir, "rclpy-c", cmd)?;
    check.wait_success(Duration::from_secs(60)).with_context(|| launches.iter().map(Proc::tails).collect::<Vec<_>>().join("\n"))?;
    let out = check.stdout()?;
    let seen: Value = out.lines().find_map(|l| serde_json::from_str(l).ok()).with_context(|| format!("no JSON line:\n{out}"))?;
    for n in ["/sea/plant", "/sea/sea_controller"] {
        ensure!(seen["nodes"].as_array().is_some_and(|v| v.iter().any(|x| x == n)), "rclpy on c does not see {n}: {seen}");
    }
    ensure!(seen["topics"]["/sea/state"] == serde_json::json!(["tendon_msgs/msg/SeaState"]), "{seen}");
    ensure!(seen["topics"]["/sea/command"] == serde_json::json!(["tendon_msgs/msg/SeaCommand"]), "{seen}");
    let set = &seen["set"];
    ensure!(set["successful"] == true && set["got"] == 5000.0, "parameter set two hosts away: {set}");
    eprintln!("rclpy on c saw the graph of a and b after {:.2} s", seen["elapsed_s"].as_f64().unwrap_or(f64::NAN));
    for l in &launches {
        l.interrupt()?;
    }
    for l in &mut launches {
        l.wait_success(Duration::from_secs(30))?;
    }
    Ok(())
}

/// The SEA loop in real time, plant on a and controller on b, and their link cut for 2 s (every packet
/// dropped both ways), then restored. The plant's watchdog applies the safe command (0 V) within its
/// maximum age (3 ms) and logs why; when the link returns the loop resumes by itself, no process
/// restarted, and the time from restore to the first fresh command is printed (bounded here by 1 s).
#[test]
fn sea_realtime_through_a_two_second_partition_resumes_by_itself() -> Result<()> {
    let dir = TestDir::new("hosts_partition")?;
    let hosts = pair()?;
    let cfg = config("sea_bench.yaml");
    let sim_s = 7.0;
    let mut a = args(&[
        ("record", "false".into()),
        ("sim_duration_s", format!("{sim_s}")),
        ("plant_host", "a".into()),
        ("controller_host", "b".into()),
    ]);
    a.extend(["-p", "plant:mode=realtime", "-p", "sea_controller:lockstep=false"].map(String::from));
    let mut launches = Vec::new();
    for h in &hosts {
        let mut cmd = h.command(bin("tendon"));
        cmd.arg("launch").arg(&cfg).arg("--host").arg(h.name).args(&a);
        launches.push(Proc::spawn(&dir, &format!("launch-{}", h.name), cmd)?);
    }
    launches[0].wait_for_output("started node 'plant'", Duration::from_secs(20))?;
    // Discovery over the link takes well under a second; by 2.5 s the controller is commanding.
    std::thread::sleep(Duration::from_millis(2500));
    for h in &hosts {
        h.ns.drop_outgoing(&h.ifaces[0], 100)?;
    }
    let cut = std::time::Instant::now();
    std::thread::sleep(Duration::from_secs(2));
    for h in &hosts {
        h.ns.clear_drops()?;
    }
    let partition_s = cut.elapsed().as_secs_f64();
    let (plant, controller) = launches.split_at_mut(1);
    plant[0].wait_success(Duration::from_secs(60)).with_context(|| controller[0].tails())?;
    controller[0].interrupt()?;
    controller[0].wait_success(Duration::from_secs(30))?;
    let (out, err) = (plant[0].stdout()?, plant[0].stderr()?);

    ensure!(err.contains("watchdog: trip") && err.contains("newest command on"), "the plant says why it zeroes:\n{err}");
    // The partition's episode: stale from 3 ms after the last command before the cut until the first
    // one after the restore.
    let stale_s: Vec<f64> =
        err.lines().filter_map(|x| x.split(" after ").nth(1)?.strip_suffix(" s stale: watchdog cleared")?.parse().ok()).collect();
    let longest = stale_s.iter().copied().fold(0.0, f64::max);
    let recovery_s = longest + 0.003 - partition_s;
    ensure!(longest >= partition_s - 0.05, "stale episodes {stale_s:?} s: none covers the {partition_s:.3} s partition");
    ensure!(recovery_s < 1.0, "the loop resumed {recovery_s:.3} s after the link returned");
    let stale_ticks = plant_summary(&out, "stale_command_ticks").context("stale_command_ticks")?;
    ensure!(stale_ticks >= (partition_s - 0.05) * 1000.0, "{stale_ticks} stale ticks for a {partition_s:.3} s partition");
    ensure!(plant_summary(&out, "simulated_s").is_some_and(|s| s >= sim_s - 1e-6), "the run completes:\n{out}");
    let rms = plant_summary(&out, "force_tracking_rms_error_n").unwrap_or(f64::NAN);
    ensure!(rms.is_finite(), "force tracking error {rms}");
    eprintln!(
        "partition {partition_s:.3} s: watchdog stale {longest:.3} s, loop resumed {:.1} ms after the restore, {stale_ticks} stale ticks, force RMS {rms:.2} N",
        recovery_s * 1e3
    );
    Ok(())
}
