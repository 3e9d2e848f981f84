//! Issue 5 through the stack: every `tendon experiment` of the SEA (seed 003) and the virtual leg
//! (seed 004) runs in a private network namespace and every figure in its results.json must hold;
//! and a mode command on `/sea/impedance_command` switches the running controller (numbers checked),
//! while an unknown mode name is refused with a logged reason.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

/// One experiment at a time: they share two cores with the rest of the suite.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const EXPERIMENT_TIMEOUT: Duration = Duration::from_secs(240);

/// Runs `tendon experiment <name>` and returns its results.json; fails naming every figure that does
/// not hold.
fn experiment(name: &str) -> Result<Value> {
    let _serial = serial();
    let dir = TestDir::new(name)?;
    let ns = Netns::new(name)?;
    ns.assert_isolated()?;
    let out = dir.path().join("out");
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(["experiment", name, "--out"]).arg(&out);
    let mut p = Proc::spawn(&dir, name, cmd)?;
    let status = p.wait_timeout(EXPERIMENT_TIMEOUT)?;
    let results: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("results.json")).with_context(|| format!("{name}: no results.json; {}", p.tails()))?,
    )?;
    let figures = results["figures"].as_array().context("figures")?;
    ensure!(!figures.is_empty(), "{name}: no figures");
    for f in figures {
        eprintln!(
            "{name}: {} = {} {} (target {}) {}",
            f["name"],
            f["value"],
            f["unit"].as_str().unwrap_or(""),
            f["target"],
            if f["holds"] == true { "holds" } else { "FAILS" }
        );
    }
    let failing: Vec<String> =
        figures.iter().filter(|f| f["holds"] != true).map(|f| format!("{} = {} (target {})", f["name"], f["value"], f["target"])).collect();
    ensure!(failing.is_empty(), "{name}: figures that do not hold: {failing:#?}");
    ensure!(status.success(), "{name}: exit {status:?} although every figure holds; {}", p.tails());
    for plot in results["plots"].as_array().context("plots")? {
        let path = out.join(plot.as_str().unwrap_or(""));
        let bytes = std::fs::read(&path).with_context(|| format!("plot {}", path.display()))?;
        ensure!(bytes.starts_with(b"\x89PNG") && bytes.len() > 2000, "{} is not a PNG plot", path.display());
    }
    Ok(results)
}

fn figure(r: &Value, prefix: &str) -> Result<f64> {
    r["figures"]
        .as_array()
        .and_then(|fs| fs.iter().find(|f| f["name"].as_str().is_some_and(|n| n.starts_with(prefix))))
        .and_then(|f| f["value"].as_f64())
        .with_context(|| format!("no figure starting with {prefix:?}"))
}

#[test]
fn sea_identification_matches_table_2_and_3_trends() -> Result<()> {
    let r = experiment("sea_identification")?;
    let we = figure(&r, "ω_e fitted, medium")?;
    ensure!((we - 54.4).abs() < 5.0, "medium ω_e {we}");
    Ok(())
}

#[test]
fn sea_force_bandwidth_holds() -> Result<()> {
    let r = experiment("sea_force_bandwidth")?;
    ensure!(figure(&r, "−3 dB bandwidth, small force")? >= 20.0);
    Ok(())
}

#[test]
fn sea_output_impedance_holds() -> Result<()> {
    let r = experiment("sea_output_impedance")?;
    // Through the stack: plant_simulator moves x3 (imposed_output), sea_impedance_node in zero_force vs u = 0.
    let db = figure(&r, "stack: min impedance reduction zero-force vs uncontrolled over 0.7-4 Hz")?;
    ensure!(db >= 10.0, "impedance reduction {db} dB < 10 dB (seed 003 §5.2.3)");
    let peak = figure(&r, "stack: peak |torque| under 4 Hz imposed motion, zero-force, stick on")?;
    ensure!(peak > 0.0 && peak < 2.5, "stick torque peak {peak} % of 30 N m (paper < 2.5 %)");
    let lib = figure(&r, "stack 4 Hz reduction − library harness")?;
    ensure!(lib.abs() < 1.0, "stack and library harness disagree by {lib} dB at 4 Hz");
    Ok(())
}

#[test]
fn sea_fidelity_holds() -> Result<()> {
    let r = experiment("sea_fidelity")?;
    ensure!(figure(&r, "fidelity (eq. 6) closed loop at 2 Hz")? >= 95.0);
    Ok(())
}

#[test]
fn sea_spring_tradeoff_holds() -> Result<()> {
    experiment("sea_spring_tradeoff").map(|_| ())
}

#[test]
fn virtual_leg_tracking_holds() -> Result<()> {
    let r = experiment("virtual_leg_tracking")?;
    ensure!(figure(&r, "TBA: max |K_meas − K_des|/K_des for K_des ≤ 10 kN/m")? <= 10.0);
    ensure!(figure(&r, "SFA: max |K_meas − K_des|/K_des for K_des ≤ 10 kN/m")? <= 10.0);
    Ok(())
}

#[test]
fn virtual_leg_landing_holds() -> Result<()> {
    let r = experiment("virtual_leg_landing")?;
    // Through stiffness_scheduler_node (profile phase) -> virtual_leg_node, every tick.
    ensure!(figure(&r, "ticks without a scheduler answer")? == 0.0, "a tick went without the scheduler's K");
    ensure!(figure(&r, "max |K in /leg/command − scheduler's K|")? <= 1e-9);
    ensure!(
        (figure(&r, "K at touchdown")? - 10e3).abs() < 1e-3 && (figure(&r, "stance stiffness reached after the ramp")? - 20e3).abs() < 1e-3
    );
    let peak = figure(&r, "peak GRF, variable stiffness")?;
    let peak_pos = figure(&r, "peak GRF, position-controlled leg")?;
    ensure!(peak < 0.95 * peak_pos, "peak GRF {peak} N vs position-held {peak_pos} N");
    ensure!(figure(&r, "max dGRF/dt: variable stiffness / position control")? < 0.95);
    ensure!(figure(&r, "max |GRF(scheduler chain) − GRF(profile inside virtual_leg_node)|")? <= 1e-6);
    Ok(())
}

#[test]
fn mode_command_by_topic_switches_force_to_zero_force_and_unknown_modes_are_refused() -> Result<()> {
    let _serial = serial();
    let dir = TestDir::new("modes")?;
    let ns = Netns::new("modes")?;
    ns.assert_isolated()?;
    let sim_s = 30.0;
    let n_ticks = (sim_s * 1000.0) as usize + 1;
    let out = dir.path().join("probe.jsonl");
    let mut pc = ns.command(bin("tendon_probe"));
    pc.arg("--out").arg(&out).args([
        "--timeout-s",
        "100",
        "--min-count",
        &n_ticks.to_string(),
        "/sea/state:SeaState",
        "/sea/command:SeaCommand",
    ]);
    pc.args(["--ros-args", "-r", "__node:=probe"]);
    let mut probe = Proc::spawn(&dir, "probe", pc)?;
    // Force mode, friction off, the default reference (100 N step at 0.5 s).
    let mut lc = ns.command(bin("tendon"));
    lc.arg("launch").arg(repo_root().join("launch-configs/sea_bench.yaml")).args([
        "record:=false",
        &format!("sim_duration_s:={sim_s}"),
        "bend_angle_rad:=0.0",
        "excitation:=none",
        "mode:=force",
        "-p",
        "plant:lockstep.startup_min_ready=2",
        // 100 N from 0.5 s to the end (the default profile turns to a sine at 5 s).
        "-p",
        "sea_controller:reference.segments.0.until_s=100.0",
    ]);
    let mut launcher = Proc::spawn(&dir, "launch", lc)?;
    // An unknown mode, then zero_force from t = 20 s (stamped: lockstep applies it on that exact tick if it
    // arrives before; the publisher needs ~1-3 s wall, the 30 s run ~7 s).
    for (tag, yaml) in [
        ("bogus", "{header: {stamp: {sec: 15, nanosec: 0}}, joint: knee, mode: position, stiffness_n_per_m: 1000.0}"),
        ("zero", "{header: {stamp: {sec: 20, nanosec: 0}}, joint: knee, mode: zero_force}"),
    ] {
        let mut c = ns.command(bin("tendon"));
        c.args(["topic", "pub", "/sea/impedance_command", "tendon_msgs/msg/ImpedanceCommand", yaml, "--once", "--max-wait-time-s", "30"]);
        Proc::spawn(&dir, tag, c)?.wait_success(Duration::from_secs(60))?;
    }
    launcher.wait_success(Duration::from_secs(120))?;
    probe.wait_success(Duration::from_secs(30))?;
    let lines: Vec<Value> = std::fs::read_to_string(&out)?.lines().filter_map(|s| serde_json::from_str(s).ok()).collect();
    let t_of =
        |m: &Value| m["header"]["stamp"]["sec"].as_f64().unwrap_or(-1.0) + m["header"]["stamp"]["nanosec"].as_f64().unwrap_or(0.0) * 1e-9;
    let mean = |topic: &str, key: &str, t0: f64, t1: f64| {
        let v: Vec<f64> = lines
            .iter()
            .filter(|l| l["topic"] == topic)
            .map(|l| &l["msg"])
            .filter(|m| (t0..t1).contains(&t_of(m)))
            .filter_map(|m| m[key].as_f64())
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let logs = format!("{}\n{}", launcher.stdout()?, launcher.stderr()?);
    let switch = logs
        .lines()
        .find_map(|l| {
            l.split("mode force -> zero_force at t = ").nth(1).and_then(|r| r.split_whitespace().next()).and_then(|x| x.parse::<f64>().ok())
        })
        .with_context(|| format!("no mode switch logged:\n{}", &logs[logs.len().saturating_sub(4000)..]))?;
    ensure!(logs.contains("refused impedance command (mode \"position\")"), "unknown mode not refused with a reason");
    ensure!((20.0..sim_s - 2.0).contains(&switch), "switch at t = {switch} s");
    let before_ref = mean("/sea/command", "force_reference_n", 10.0, 19.9);
    let before_f = mean("/sea/state", "force_n", 10.0, 19.9);
    let after_ref = mean("/sea/command", "force_reference_n", switch + 1.0, sim_s);
    let after_f = mean("/sea/state", "force_n", switch + 1.0, sim_s);
    eprintln!("force mode: F_ref {before_ref:.3} N, F_a {before_f:.3} N; zero_force from t = {switch} s: F_ref {after_ref:.3} N, F_a {after_f:.3} N");
    ensure!(
        (before_ref - 100.0).abs() < 1e-9 && (before_f - 100.0).abs() < 1.0,
        "force mode tracks 100 N (the refused command changed nothing)"
    );
    ensure!(after_ref == 0.0 && after_f.abs() < 1.0, "zero_force mode: F_ref 0, F_a → 0");
    Ok(())
}
