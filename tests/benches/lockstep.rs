//! Lockstep benchmark of the 2-process SEA loop (plant_simulator + sea_impedance_node over DDS, inside a
//! private network namespace): DDS round trip plant → controller → plant (p50/p99 over every tick) and
//! lockstep speed (simulated s per wall s) at 1 kHz control. A whole-process measurement, so it is a
//! custom bench (`harness = false`) rather than criterion's many-iteration loop.
//!
//! `cargo bench -p tendon-tests --bench lockstep [-- SIM_SECONDS [CONFIG.yaml]]` (default 20 s = 20,000
//! round trips of `default.yaml`). Any lockstep launch config under `launch-configs/` works, e.g.
//! `terrain.yaml`: the issue 6 hopper graph, plant + scheduler + raibert + set-point law as 4 processes.

use std::time::Duration;

use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

fn main() -> anyhow::Result<()> {
    // cargo bench passes `--bench`; the first numeric argument is the simulated duration.
    let sim_s: f64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20.0);
    let config = std::env::args().skip(1).find(|a| a.ends_with(".yaml")).unwrap_or_else(|| "default.yaml".into());
    let dir = TestDir::new("bench-lockstep")?;
    let ns = Netns::new("bench")?;
    ns.assert_isolated()?;
    let mut cmd = ns.command(bin("tendon"));
    // The 2-process loop the issue names: no recorder (recording it costs about half the speed, see README).
    cmd.arg("launch").arg(repo_root().join("launch-configs").join(&config)).arg(format!("sim_duration_s:={sim_s}")).arg("record:=false");
    cmd.args(["-p", "plant:lockstep.timeout_s=5.0"]);
    let mut l = Proc::spawn(&dir, "launch", cmd)?;
    l.wait_success(Duration::from_secs_f64(60.0 + sim_s * 2.0))?;
    let out = l.stdout()?;
    let get =
        |k: &str| -> f64 { out.lines().find_map(|x| x.strip_prefix(&format!("plant: {k} = "))?.trim().parse().ok()).unwrap_or(f64::NAN) };
    let (p50, p99, speed, ticks, timeouts) = (
        get("round_trip_p50_us"),
        get("round_trip_p99_us"),
        get("lockstep_speed_x_realtime"),
        get("control_ticks"),
        get("command_timeouts"),
    );
    println!("lockstep {config}, 1 kHz control, {sim_s} s simulated, not recorded:");
    println!("  DDS round trip plant -> controllers -> plant over {ticks} ticks (NaN: the plant does not count them): p50 {p50:.1} us, p99 {p99:.1} us");
    println!("  lockstep speed: {speed:.2} simulated s per wall s ({timeouts} timeouts)");
    println!(
        "{}",
        serde_json::json!({"bench": "lockstep", "config": config, "sim_s": sim_s, "ticks": ticks, "round_trip_p50_us": p50,
            "round_trip_p99_us": p99, "lockstep_speed_x_realtime": speed, "command_timeouts": timeouts})
    );
    anyhow::ensure!(timeouts == 0.0 && get("simulated_s") >= sim_s - 1e-6, "bench run incomplete:\n{out}");
    Ok(())
}
