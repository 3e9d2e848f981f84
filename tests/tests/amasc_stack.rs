//! Issue 4 through the running stack: every AMASC experiment (`tendon experiment NAME --out DIR`, which runs
//! amasc_plant → stiffness_scheduler_node → amasc_setpoint_node in lockstep and analyses the bag) must
//! report every figure as holding; bad stiffness commands are refused or clamped with a logged reason and
//! nothing panics. Each test runs in its own private network namespace, one at a time.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

const EXPERIMENT_TIMEOUT: Duration = Duration::from_secs(240);

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs one experiment and returns its results.json; fails listing every figure that does not hold.
fn experiment(name: &str) -> Result<Value> {
    let _g = serial();
    let dir = TestDir::new(name)?;
    let ns = Netns::new(name)?;
    ns.assert_isolated()?;
    let out = dir.path().join("out");
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(["experiment", name, "--out"]).arg(&out).arg("--launch-dir").arg(repo_root().join("launch-configs"));
    let mut p = Proc::spawn(&dir, name, cmd)?;
    let status = p.wait_timeout(EXPERIMENT_TIMEOUT)?;
    let text = std::fs::read_to_string(out.join("results.json"))
        .with_context(|| format!("{name} wrote no results.json ({status})\n{}", p.tails()))?;
    let v: Value = serde_json::from_str(&text)?;
    let figures = v["figures"].as_array().context("figures")?;
    ensure!(!figures.is_empty(), "{name}: no figures");
    let mut failing = Vec::new();
    for f in figures {
        println!(
            "{name}: {} = {} {} (target {}) holds {}",
            f["name"],
            f["value"],
            f["unit"].as_str().unwrap_or(""),
            f["target"],
            f["holds"]
        );
        if f["holds"] != Value::Bool(true) {
            failing.push(format!("{} = {} (target {})", f["name"], f["value"], f["target"]));
        }
    }
    ensure!(failing.is_empty(), "{name}: figures not holding: {failing:?}\n{}", p.tails());
    ensure!(status.success(), "{name} exited {status} although every figure holds\n{}", p.tails());
    for plot in v["plots"].as_array().context("plots")? {
        let f = out.join(plot.as_str().context("plot name")?);
        ensure!(std::fs::metadata(&f).map(|m| m.len() > 1000).unwrap_or(false), "{name}: plot {} missing or empty", f.display());
    }
    Ok(v)
}

#[test]
fn amasc_impedance_ratio_matches_fig14() -> Result<()> {
    experiment("amasc_impedance_ratio").map(|_| ())
}

#[test]
fn amasc_bode_resonance_at_sqrt_keff_over_m2() -> Result<()> {
    experiment("amasc_bode").map(|_| ())
}

#[test]
fn amasc_step_motor_tracks_setpoint_when_tuned() -> Result<()> {
    experiment("amasc_step").map(|_| ())
}

#[test]
fn amasc_stiffness_tracking_and_emulation() -> Result<()> {
    let v = experiment("amasc_stiffness_tracking")?;
    // With the project's venv (scripts/setup-venv.sh) the K* steps also come live from rclpy.
    if repo_root().join(".venv/bin/python3").is_file() || std::env::var_os("TENDON_RCLPY_PYTHON").is_some() {
        let names: Vec<&str> = v["figures"].as_array().into_iter().flatten().filter_map(|f| f["name"].as_str()).collect();
        ensure!(names.iter().any(|n| n.starts_with("rclpy steps")), "no rclpy figure although a venv exists: {names:?}");
    }
    Ok(())
}

#[test]
fn amasc_motor_work_tuned_is_small() -> Result<()> {
    experiment("amasc_motor_work").map(|_| ())
}

/// NaN stiffness and negative damping are refused with their reason, an out-of-range K* is clamped with a
/// warning (and emulated); the stack keeps running and nothing panics.
#[test]
fn bad_stiffness_commands_are_refused_or_clamped_and_logged() -> Result<()> {
    let _g = serial();
    let dir = TestDir::new("amasc_bad_input")?;
    let ns = Netns::new("amasc_bad_input")?;
    ns.assert_isolated()?;
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(repo_root().join("launch-configs/amasc_bench.yaml")).args(["sim_duration_s:=0", "record:=false"]);
    let mut launcher = Proc::spawn(&dir, "launch", cmd)?;
    launcher.wait_for_output("lockstep start", Duration::from_secs(60))?;
    let send = |tag: &str, yaml: &str| -> Result<()> {
        let mut c = ns.command(bin("tendon_probe"));
        c.args(["--pub", "/amasc/stiffness_command:StiffnessCommand", yaml, "--ros-args", "-r", &format!("__node:={tag}")]);
        Proc::spawn(&dir, tag, c)?.wait_success(Duration::from_secs(60))
    };
    send("nan", "{joint: knee, stiffness_n_per_m: .nan, damping_n_s_per_m: 38.0, setpoint_m: 0.0, ramp_time_s: 0.0}")?;
    launcher.wait_for_output("stiffness_n_per_m is not finite", Duration::from_secs(30))?;
    send("neg", "{joint: knee, stiffness_n_per_m: 1000.0, damping_n_s_per_m: -5.0, setpoint_m: 0.0, ramp_time_s: 0.0}")?;
    launcher.wait_for_output("damping must be >= 0", Duration::from_secs(30))?;
    send("high", "{joint: knee, stiffness_n_per_m: 5000.0, damping_n_s_per_m: 38.0, setpoint_m: 0.0, ramp_time_s: 0.0}")?;
    launcher.wait_for_output("outside the mechanism's range", Duration::from_secs(30))?;
    launcher.wait_for_output("emulating", Duration::from_secs(30))?;
    launcher.interrupt()?;
    let status = launcher.wait_timeout(Duration::from_secs(30))?;
    let all = format!("{}{}", launcher.stdout()?, launcher.stderr()?);
    ensure!(!all.contains("panicked"), "a node panicked\n{}", launcher.tails());
    ensure!(!all.contains("[fatal]"), "a node failed\n{}", launcher.tails());
    ensure!(status.success() || status.code() == Some(130), "launcher exit {status}\n{}", launcher.tails());
    Ok(())
}

#[test]
fn amasc_static_fit_fig12d_ordering_and_a1() -> Result<()> {
    experiment("amasc_static_fit").map(|_| ())
}
