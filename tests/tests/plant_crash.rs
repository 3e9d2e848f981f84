//! Plant crash through real processes (issue 16): the SEA plant is SIGKILLed mid-run, in real time
//! and in lockstep.
//! - Plant `required` (default.yaml): the launch stops at once, names the dead node and its signal,
//!   and exits non-zero; nothing hangs.
//! - Plant `required: false` (as when it runs on another host, out of this launcher's reach): the
//!   launch goes on; the controller says it stopped commanding and why ("no state on /sea/state for
//!   X s") within its silence limit (real time: `realtime.watchdog_s`, here 0.2 s, and it then
//!   publishes its safe output; lockstep: 2 × `upstream_timeout_s` = 2 s), and the launch ends at its
//!   `duration_s`.

use std::time::{Duration, Instant};

use anyhow::{ensure, Context, Result};
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn pid_of(err: &str, label: &str, fq: &str) -> Result<i32> {
    err.lines()
        .find_map(|x| x.split(&format!("started node '{label}' ({fq}) pid ")).nth(1)?.trim().parse().ok())
        .with_context(|| format!("no pid for {label} in:\n{err}"))
}

fn sigkill(pid: i32) -> Result<()> {
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), nix::sys::signal::Signal::SIGKILL)?;
    Ok(())
}

/// Starts `cmd`, waits until the loop runs (`after_s` after the controller started), SIGKILLs the plant.
fn start_and_kill(dir: &TestDir, name: &str, cmd: std::process::Command, after_s: f64) -> Result<(Proc, Instant)> {
    let mut l = Proc::spawn(dir, name, cmd)?;
    l.wait_for_output("started node 'sea_controller'", Duration::from_secs(30))?;
    // In lockstep the loop starts after the start barrier: wait for the plant to say so.
    std::thread::sleep(Duration::from_secs_f64(after_s));
    let pid = pid_of(&l.stderr()?, "plant", "/sea/plant")?;
    sigkill(pid)?;
    Ok((l, Instant::now()))
}

#[test]
fn a_required_plant_killed_mid_run_stops_the_launch_naming_it_in_real_time_and_lockstep() -> Result<()> {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (tag, extra) in [("crash_rt", &["-p", "plant:mode=realtime", "-p", "sea_controller:lockstep=false"][..]), ("crash_ls", &[][..])] {
        let dir = TestDir::new(tag)?;
        let ns = Netns::new(tag)?;
        ns.assert_isolated()?;
        let mut cmd = ns.command(bin("tendon"));
        cmd.arg("launch").arg(repo_root().join("launch-configs/default.yaml")).args(["record:=false", "sim_duration_s:=30"]).args(extra);
        let (mut l, killed) = start_and_kill(&dir, "launch", cmd, 2.0)?;
        let st = l.wait_timeout(Duration::from_secs(30))?;
        let took = killed.elapsed();
        let (out, err) = (l.stdout()?, l.stderr()?);
        ensure!(!st.success(), "{tag}: the launch succeeded after its required plant died:\n{err}");
        let all = format!("{out}{err}");
        ensure!(all.contains("stopping: required node 'plant' exited"), "{tag}: the stop names the plant:\n{all}");
        ensure!(
            all.contains("required node 'plant' (/sea/plant) exited with signal 9 (SIGKILL) before shutdown was requested"),
            "{tag}: the outcome names the dead node and its signal:\n{all}"
        );
        ensure!(!all.contains("did not exit within"), "{tag}: the controller needed SIGKILL:\n{all}");
        // The controller exits on SIGINT within its grace; the launcher returns in well under 5 s.
        ensure!(took < Duration::from_secs(5), "{tag}: the launch returned {took:?} after the kill");
        eprintln!("{tag}: launch returned {took:?} after SIGKILL of the plant, exit {st}");
    }
    Ok(())
}

/// default.yaml's two nodes with the plant not required and the launch bounded by `duration_s`.
fn unrequired_config(realtime: bool, bag: &std::path::Path) -> String {
    let (mode, lockstep) = if realtime { ("realtime", "false") } else { ("lockstep", "true") };
    format!(
        "launch:
  - node:
      exec: plant_simulator
      name: plant
      namespace: /sea
      required: false
      param:
        - {{name: mode, value: {mode}}}
        - {{name: plant_rate_hz, value: 5000.0}}
        - {{name: publish_rate_hz, value: 1000.0}}
        - {{name: command_rate_hz, value: 1000.0}}
        - {{name: sim_duration_s, value: 60.0}}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {{name: rate_hz, value: 1000.0}}
        - {{name: lockstep, value: {lockstep}}}
        - {{name: realtime.watchdog_s, value: 0.2}}
duration_s: 9.0
record:
  enabled: true
  topics: [/sea/state, /sea/command]
  output: {}
",
        bag.display()
    )
}

#[test]
fn a_controller_whose_plant_died_says_why_it_stopped_commanding_within_its_silence_limit() -> Result<()> {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // (tag, real time, silence limit s)
    for (tag, realtime, limit_s) in [("silent_rt", true, 0.2), ("silent_ls", false, 2.0)] {
        let dir = TestDir::new(tag)?;
        let ns = Netns::new(tag)?;
        ns.assert_isolated()?;
        let cfg = dir.path().join("plant_crash.yaml");
        let bag = dir.path().join("bag");
        std::fs::write(&cfg, unrequired_config(realtime, &bag))?;
        let mut cmd = ns.command(bin("tendon"));
        cmd.arg("launch").arg(&cfg);
        let (mut l, killed) = start_and_kill(&dir, "launch", cmd, 2.5)?;
        l.wait_for_output("stopped commanding: no state on /sea/state for", Duration::from_secs(10))?;
        let said_after = killed.elapsed();
        let st = l.wait_timeout(Duration::from_secs(30))?;
        let (out, err) = (l.stdout()?, l.stderr()?);
        let all = format!("{out}{err}");
        // The launch goes on to its duration (9 s) and ends cleanly: the plant was not required.
        ensure!(st.success(), "{tag}: {st}:\n{all}");
        ensure!(all.contains("node 'plant' (not required) exited with signal 9 (SIGKILL)"), "{tag}: the dead node is named:\n{all}");
        ensure!(all.contains("stopping: duration of 9 s reached"), "{tag}: the launch ends at its duration:\n{all}");
        // The silence is measured from the last state; the driver checks every 50 ms.
        ensure!(
            said_after.as_secs_f64() >= limit_s * 0.9 && said_after.as_secs_f64() <= limit_s + 1.0,
            "{tag}: said {said_after:?} after the kill, limit {limit_s} s"
        );
        let silences: f64 = out
            .lines()
            .find_map(|x| x.strip_prefix("sea_controller: state_silences = ")?.trim().parse().ok())
            .with_context(|| format!("{tag}: no state_silences in:\n{out}"))?;
        ensure!(silences == 1.0, "{tag}: {silences} silences");
        if realtime {
            ensure!(err.contains("watchdog: no state for"), "{tag}: the safe output is published and said:\n{err}");
        }
        // The recorder stopped on SIGINT and finished its bag: every file opens through its summary
        // and indexes, and the states before the kill (about 2.5 s at 1 kHz) are in it.
        let b = tendon_bag::Bag::open(&bag).map_err(|e| anyhow::anyhow!("{tag}: bag {}: {e}", bag.display()))?;
        let files = &b.info().files;
        ensure!(!files.is_empty() && files.iter().all(|f| f.state == tendon_bag::FileState::Indexed), "{tag}: bag not finished: {files:?}");
        let filter = tendon_bag::MessageFilter { topics: Some(vec!["/sea/state".into()]), ..Default::default() };
        let states = b.messages(&filter).map_err(|e| anyhow::anyhow!("{e}"))?.count();
        ensure!(states >= 1000, "{tag}: {states} states in the bag");
        eprintln!("{tag}: controller said why {said_after:?} after the plant's SIGKILL (limit {limit_s} s)");
    }
    Ok(())
}
