//! Faults through real processes (issue 16): a controller SIGKILLed mid-run in real time. The launcher
//! respawns it (`respawn: true`, `respawn_delay`), the plant's watchdog applies the safe command (0 V)
//! from the moment the newest command is older than its maximum age until the respawned controller's
//! first command, and says so on stderr, in `/diagnostics` and in its summary.

use std::time::{Duration, Instant};

use anyhow::{ensure, Context, Result};
use tendon_tests::{bin, Netns, Proc, TestDir};

/// The SEA loop in real time at 1 kHz for `sim_s`, the controller respawned `delay_s` after it dies.
fn realtime_config(sim_s: f64, delay_s: f64) -> String {
    format!(
        "launch:
  - node:
      exec: plant_simulator
      name: plant
      namespace: /sea
      on_exit: shutdown
      param:
        - {{name: mode, value: realtime}}
        - {{name: plant_rate_hz, value: 5000.0}}
        - {{name: publish_rate_hz, value: 1000.0}}
        - {{name: command_rate_hz, value: 1000.0}}
        - {{name: sim_duration_s, value: {sim_s}}}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      respawn: true
      respawn_delay: {delay_s}
      param:
        - {{name: rate_hz, value: 1000.0}}
        - {{name: lockstep, value: false}}
duration_s: 60.0
"
    )
}

fn summary(out: &str, key: &str) -> Result<f64> {
    out.lines()
        .find_map(|l| l.strip_prefix(&format!("plant: {key} = "))?.trim().parse().ok())
        .with_context(|| format!("no plant summary key {key} in:\n{out}"))
}

/// The controller dies (SIGKILL) 2 s into a 6 s real-time run; it is respawned 1 s later. The plant's
/// watchdog (3 command periods = 3 ms) zeroes the motor within a few ms of the last command, holds
/// it for at least the respawn delay, and clears on the new controller's first command; the loop
/// then tracks again (the run ends normally, every motor command finite).
#[test]
fn sigkilled_realtime_controller_is_respawned_and_the_plant_holds_zero_meanwhile() -> Result<()> {
    let dir = TestDir::new("fault_controller_crash")?;
    let ns = Netns::new("faultcrash")?;
    ns.assert_isolated()?;
    let (sim_s, delay_s) = (6.0, 1.0);
    let cfg = dir.path().join("crash.yaml");
    std::fs::write(&cfg, realtime_config(sim_s, delay_s))?;
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(&cfg);
    let mut l = Proc::spawn(&dir, "launch", cmd)?;
    l.wait_for_output("started node 'sea_controller'", Duration::from_secs(20))?;
    let err = l.stderr()?;
    let pid: i32 = err
        .lines()
        .find_map(|x| x.split("started node 'sea_controller' (/sea/sea_controller) pid ").nth(1)?.trim().parse().ok())
        .context("controller pid")?;
    // Discovery on loopback takes well under a second: by 2 s the controller is commanding.
    std::thread::sleep(Duration::from_millis(2000));
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), nix::sys::signal::Signal::SIGKILL)?;
    let killed = Instant::now();
    l.wait_for_output("respawned node 'sea_controller'", Duration::from_secs(10))?;
    let respawned_after = killed.elapsed();
    l.wait_success(Duration::from_secs(60))?;
    let (out, err) = (l.stdout()?, l.stderr()?);
    ensure!(respawned_after >= Duration::from_secs_f64(delay_s), "respawned {respawned_after:?} after the kill, delay {delay_s} s");
    ensure!(err.contains("watchdog: trip 1") && err.contains("newest command on command"), "the plant logs the stale command:\n{err}");
    // The episode that the kill caused: stale from ~3 ms after the last command until the respawned
    // controller's first command, so at least the respawn delay.
    let stale_s: Vec<f64> =
        err.lines().filter_map(|x| x.split(" after ").nth(1)?.strip_suffix(" s stale: watchdog cleared")?.parse().ok()).collect();
    let longest = stale_s.iter().copied().fold(0.0, f64::max);
    ensure!(longest >= delay_s - 0.01, "stale episodes {stale_s:?}: none as long as the respawn delay");
    ensure!(longest < delay_s + 5.0, "recovery took {longest} s after a {delay_s} s respawn delay");
    let trips = summary(&out, "watchdog_trips")?;
    let stale_ticks = summary(&out, "stale_command_ticks")?;
    ensure!(trips >= 1.0, "watchdog trips {trips}");
    // One tick per ms while stale: the ticks agree with the logged episode (within the other, short ones).
    ensure!(stale_ticks >= (longest - 0.01) * 1000.0, "stale ticks {stale_ticks} for a {longest} s episode");
    ensure!(summary(&out, "simulated_s")? >= sim_s - 1e-6, "the run completes");
    let rms = summary(&out, "force_tracking_rms_error_n")?;
    ensure!(rms.is_finite(), "force tracking error {rms}");
    eprintln!(
        "controller crash: respawned {respawned_after:?} after SIGKILL, stale {longest:.3} s, {trips} trips, {stale_ticks} stale ticks"
    );
    Ok(())
}
