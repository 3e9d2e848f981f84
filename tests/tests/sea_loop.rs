//! The first closed loop (seed 003) as separate processes over DDS, each test in its own private
//! network namespace: the lockstep loop equals the pure-library loop, two runs give the same messages,
//! missing answers are reported and replaced by the safe command, bad input is refused, and the launcher
//! leaves nothing behind.

use std::{path::PathBuf, time::Duration};

use anyhow::{ensure, Context, Result};
use sea_control::{default_gains_medium_spring, simulate_closed_loop, ForceLoop, ReferenceProfile};
use serde_json::Value;
use sim_plant::{SeaParams, SeaPlant};
use tendon_tests::{bin, repo_root, wait_until, Netns, Proc, TestDir};

const LAUNCH_TIMEOUT: Duration = Duration::from_secs(120);

/// The multi-process tests share two cores; run them one at a time so wall-clock timeouts and the
/// real-time test measure the stack, not the other tests.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn config(name: &str) -> PathBuf {
    repo_root().join("launch-configs").join(name)
}

/// One run of a launch config with a probe recording the given topics.
struct Run {
    launcher: Proc,
    lines: Vec<Value>,
    _dir: TestDir,
}

impl Run {
    fn on(&self, topic: &str) -> Vec<&Value> {
        self.lines.iter().filter(|l| l["topic"] == topic).map(|l| &l["msg"]).collect()
    }
    fn summary(&self, key: &str) -> Option<f64> {
        let out = self.launcher.stdout().ok()?;
        out.lines().find_map(|l| l.strip_prefix(&format!("plant: {key} = "))?.trim().parse().ok())
    }
}

fn probe(ns: &Netns, dir: &TestDir, name: &str, min_count: usize, topics: &[&str]) -> Result<(Proc, PathBuf)> {
    let out = dir.path().join(format!("{name}.jsonl"));
    let mut cmd = ns.command(bin("tendon_probe"));
    cmd.arg("--out").arg(&out).args(["--timeout-s", "100", "--min-count", &min_count.to_string()]).args(topics);
    cmd.args(["--ros-args", "-r", &format!("__node:={name}")]);
    Ok((Proc::spawn(dir, name, cmd)?, out))
}

fn launch(ns: &Netns, dir: &TestDir, name: &str, cfg: &str, args: &[&str]) -> Result<Proc> {
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(config(cfg)).args(args);
    Proc::spawn(dir, name, cmd)
}

/// `sim_s` of default.yaml with a probe on state and command (the plant and controller wait for it).
fn run_default(tag: &str, sim_s: &str, extra: &[&str]) -> Result<Run> {
    let dir = TestDir::new(tag)?;
    let ns = Netns::new(tag)?;
    ns.assert_isolated()?;
    let n_ticks = (sim_s.parse::<f64>()? * 1000.0).round() as usize + 1;
    let (mut pr, out) = probe(&ns, &dir, "probe", n_ticks, &["/sea/state:SeaState", "/sea/command:SeaCommand"])?;
    let mut args = vec![format!("sim_duration_s:={sim_s}"), "-p".into(), "plant:lockstep.startup_min_ready=2".into()];
    args.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut launcher = launch(&ns, &dir, "launch", "default.yaml", &refs)?;
    launcher.wait_success(LAUNCH_TIMEOUT)?;
    pr.wait_success(Duration::from_secs(30))?;
    let lines =
        std::fs::read_to_string(&out)?.lines().map(serde_json::from_str).collect::<Result<Vec<Value>, _>>().context("probe output")?;
    Ok(Run { launcher, lines, _dir: dir })
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or(f64::NAN)
}
fn stamp_ns(v: &Value) -> i64 {
    v["header"]["stamp"]["sec"].as_i64().unwrap_or(-1) * 1_000_000_000 + v["header"]["stamp"]["nanosec"].as_i64().unwrap_or(-1)
}

#[test]
fn multi_process_loop_equals_the_library_loop_to_1e9() -> Result<()> {
    let _serial = serial();
    let run = run_default("equiv", "3.0", &[])?;
    let states = run.on("/sea/state");
    let cmds = run.on("/sea/command");
    ensure!(states.len() == 3001 && cmds.len() == 3001, "got {} states, {} commands", states.len(), cmds.len());

    let mut plant = SeaPlant::new(SeaParams::default())?;
    let mut law = ForceLoop::default();
    let lib = simulate_closed_loop(&mut plant, &mut law, &default_gains_medium_spring(), &ReferenceProfile::default_run(), 3.0, 1e-3, 5)?;
    ensure!(lib.len() == 3000);
    let mut worst = 0.0f64;
    for (k, (s, c)) in states.iter().zip(cmds.iter()).take(lib.len()).enumerate() {
        ensure!(stamp_ns(s) == k as i64 * 1_000_000 && stamp_ns(c) == stamp_ns(s), "tick {k}: stamps {} / {}", stamp_ns(s), stamp_ns(c));
        for (a, b) in [
            (f(s, "force_n"), lib[k].force_n),
            (f(s, "spring_deflection_m") * 1e4, lib[k].spring_deflection_m * 1e4),
            (f(s, "motor_velocity_m_per_s"), lib[k].motor_velocity_m_per_s),
            (f(c, "motor_command_v"), lib[k].motor_command_v),
            (f(c, "force_reference_n"), lib[k].force_ref_n),
        ] {
            worst = worst.max((a - b).abs() / (1.0 + b.abs()));
        }
    }
    eprintln!("worst relative difference DDS vs library over 3000 ticks: {worst:.3e}");
    ensure!(worst <= 1e-9, "DDS loop differs from the library loop by {worst:e}");
    ensure!(run.summary("command_timeouts") == Some(0.0));
    Ok(())
}

#[test]
fn two_lockstep_runs_give_identical_messages() -> Result<()> {
    let _serial = serial();
    let a = run_default("det-a", "2.0", &[])?;
    let b = run_default("det-b", "2.0", &[])?;
    for topic in ["/sea/state", "/sea/command"] {
        let (x, y) = (a.on(topic), b.on(topic));
        ensure!(x.len() == 2001 && x.len() == y.len(), "{topic}: {} vs {} messages", x.len(), y.len());
        // Arrival order of one topic from one writer is publication order; compare message by message.
        for (i, (m, n)) in x.iter().zip(y.iter()).enumerate() {
            ensure!(m == n, "{topic} message {i} differs:\n{m}\n{n}");
        }
    }
    Ok(())
}

#[test]
fn missing_answers_are_counted_and_replaced_by_the_safe_command() -> Result<()> {
    let _serial = serial();
    // The controller runs at 500 Hz against a plant expecting 1 kHz: every odd tick goes unanswered.
    // (50 ms timeout: long enough that a loaded CI machine never times out an answered tick.)
    let dir = TestDir::new("timeout")?;
    let ns = Netns::new("timeout")?;
    let (mut pr, out) = probe(&ns, &dir, "probe", 201, &["/sea/state:SeaState", "/diagnostics:DiagnosticArray"])?;
    let mut l = launch(
        &ns,
        &dir,
        "launch",
        "default.yaml",
        &[
            "sim_duration_s:=0.2",
            "-p",
            "plant:lockstep.startup_min_ready=2",
            "-p",
            "sea_controller:rate_hz=500.0",
            "-p",
            "plant:lockstep.timeout_s=0.05",
            "-p",
            "plant:lockstep.safe_command=zero",
            // A step at t = 0, so answered ticks carry a non-zero command.
            "-p",
            "sea_controller:reference.segments.0.profile.at_s=0.0",
        ],
    )?;
    l.wait_success(LAUNCH_TIMEOUT)?;
    pr.interrupt()?;
    pr.wait_success(Duration::from_secs(20))?;
    let lines: Vec<Value> = std::fs::read_to_string(&out)?.lines().filter_map(|s| serde_json::from_str(s).ok()).collect();
    let stdout = l.stdout()?;
    ensure!(stdout.contains("plant: command_timeouts = 100"), "summary:\n{stdout}");
    let stderr = l.stderr()?;
    ensure!(
        stderr.contains("no command stamped t = 0.001000 s"),
        "the first missing answer is logged:\n{}",
        &stderr[..stderr.len().min(3000)]
    );
    // State at t_{k+1} carries the command applied over [t_k, t_{k+1}]: zero after every odd tick.
    let states: Vec<&Value> = lines.iter().filter(|l| l["topic"] == "/sea/state").map(|l| &l["msg"]).collect();
    ensure!(states.len() == 201, "{} states", states.len());
    let mut zeros = 0;
    for k in (1..200).step_by(2) {
        ensure!(f(states[k + 1], "motor_command_v") == 0.0, "tick {k}: applied {}", f(states[k + 1], "motor_command_v"));
        zeros += 1;
    }
    ensure!(states.iter().skip(1).step_by(2).any(|s| f(s, "motor_command_v") != 0.0), "answered ticks apply the controller's command");
    // The diagnostics topic reports the counter (warning level once timeouts happen).
    // The plant's (the controller publishes its own `<node>: controller` status on the same topic).
    let diag = lines
        .iter()
        .rev()
        .find(|l| l["topic"] == "/diagnostics" && l["msg"]["status"][0]["name"].as_str().is_some_and(|n| n.ends_with(": lockstep")))
        .context("no plant /diagnostics")?;
    let st = &diag["msg"]["status"][0];
    ensure!(st["level"] == 1, "diagnostic level {}", st["level"]);
    let n = st["values"].as_array().and_then(|v| v.iter().find(|kv| kv["key"] == "command_timeouts")).map(|kv| kv["value"].clone());
    ensure!(n == Some(Value::from("100")), "diagnostics counter {n:?}");
    // The real-time figures are real time only: lockstep `/diagnostics` (hence bags) are as before.
    for l in lines.iter().filter(|l| l["topic"] == "/diagnostics") {
        let keys = l["msg"]["status"][0]["values"].as_array().map(|v| v.iter().filter_map(|kv| kv["key"].as_str()).collect::<Vec<_>>());
        ensure!(keys.is_some_and(|k| !k.iter().any(|k| k.starts_with("tick_jitter") || k.starts_with("command_age"))), "{l}");
    }
    ensure!(zeros == 100);
    Ok(())
}

#[test]
fn hold_last_repeats_the_previous_command() -> Result<()> {
    let _serial = serial();
    let dir = TestDir::new("holdlast")?;
    let ns = Netns::new("holdlast")?;
    let (mut pr, out) = probe(&ns, &dir, "probe", 201, &["/sea/state:SeaState"])?;
    let mut l = launch(
        &ns,
        &dir,
        "launch",
        "default.yaml",
        &[
            "sim_duration_s:=0.2",
            "-p",
            "plant:lockstep.startup_min_ready=2",
            "-p",
            "sea_controller:rate_hz=500.0",
            "-p",
            "plant:lockstep.timeout_s=0.05",
            "-p",
            "sea_controller:reference.segments.0.profile.at_s=0.0",
        ],
    )?;
    l.wait_success(LAUNCH_TIMEOUT)?;
    pr.wait_success(Duration::from_secs(20))?;
    let states: Vec<Value> =
        std::fs::read_to_string(&out)?.lines().filter_map(|s| serde_json::from_str::<Value>(s).ok()).map(|l| l["msg"].clone()).collect();
    ensure!(states.len() == 201);
    for k in (1..200).step_by(2) {
        // u over [t_k, t_k+1] (k odd, unanswered) equals u over [t_{k-1}, t_k].
        ensure!(f(&states[k + 1], "motor_command_v") == f(&states[k], "motor_command_v"), "tick {k}");
    }
    ensure!(l.stdout()?.contains("plant: command_timeouts = 100"));
    Ok(())
}

#[test]
fn realtime_mode_tracks_and_survives_bad_force_commands() -> Result<()> {
    let _serial = serial();
    let dir = TestDir::new("realtime")?;
    let ns = Netns::new("realtime")?;
    let mut l = launch(
        &ns,
        &dir,
        "launch",
        "default.yaml",
        &["sim_duration_s:=3.0", "-p", "plant:mode=realtime", "-p", "sea_controller:lockstep=false"],
    )?;
    l.wait_for_output("started node 'sea_controller'", Duration::from_secs(20))?;
    // NaN is ignored, 1e9 N is clamped to max_force_n; the loop keeps running in real time.
    let mut nan = ns.command(bin("tendon_probe"));
    nan.args(["--pub", "/sea/force_command:ForceCommand", "{force_n: .nan}", "--count", "3"]).args(["--ros-args", "-r", "__node:=nan_pub"]);
    let mut nan = Proc::spawn(&dir, "nan_pub", nan)?;
    nan.wait_success(Duration::from_secs(30))?;
    let mut big = ns.command(bin("tendon_probe"));
    big.args(["--pub", "/sea/force_command:ForceCommand", "{force_n: 1.0e9}", "--count", "2"]).args([
        "--ros-args",
        "-r",
        "__node:=big_pub",
    ]);
    let mut big = Proc::spawn(&dir, "big_pub", big)?;
    big.wait_success(Duration::from_secs(30))?;
    // A NaN motor command straight to the plant is rejected, counted, and the loop goes on.
    let mut bad = ns.command(bin("tendon_probe"));
    bad.args(["--pub", "/sea/command:SeaCommand", "{motor_command_v: .nan}", "--count", "2"]).args(["--ros-args", "-r", "__node:=bad_cmd"]);
    let mut bad = Proc::spawn(&dir, "bad_cmd", bad)?;
    bad.wait_success(Duration::from_secs(30))?;
    l.wait_success(LAUNCH_TIMEOUT)?;
    let err = l.stderr()?;
    ensure!(err.contains("rejected non-finite motor command NaN"), "NaN motor command is refused with a reason");
    ensure!(err.contains("non-finite force_n"), "NaN force command is refused by the input policy, with a reason");
    ensure!(err.contains("clamped to 638 N"), "out-of-range force is clamped with a reason");
    let out = l.stdout()?;
    let speed: f64 =
        out.lines().find_map(|x| x.strip_prefix("plant: lockstep_speed_x_realtime = ")?.trim().parse().ok()).context("speed")?;
    ensure!((0.9..1.1).contains(&speed), "real-time mode runs at wall speed, got {speed}x");
    ensure!(out.contains("plant: rejected_commands = 2"), "both NaN commands counted:\n{out}");
    let rms: f64 = out.lines().find_map(|x| x.strip_prefix("plant: force_tracking_rms_error_n = ")?.trim().parse().ok()).context("rms")?;
    // The run ends at the 638 N clamp, the motor force limit: tracking error is large but finite.
    ensure!(rms.is_finite(), "tracking error stays finite: {rms}");
    Ok(())
}

#[test]
fn bad_parameters_are_refused_naming_the_node_and_the_parameter() -> Result<()> {
    let _serial = serial();
    let dir = TestDir::new("badparams")?;
    let ns = Netns::new("badparams")?;
    for (i, (param, needle)) in [
        ("plant:sea.mass_kg=heavy", "parameter 'sea.mass_kg' must be double, got string"),
        ("plant:sea.no_such_thing=1.0", "unknown parameter 'sea.no_such_thing'"),
        ("plant:sea.mass_kg=-3.0", "mass"),
        ("plant:plant_rate_hz=.nan", "plant_rate_hz': NaN is not a finite number"),
        ("sea_controller:rate_hz=0.0", "rate_hz = 0 Hz is outside its range (0, 2000000000] Hz"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut l = launch(&ns, &dir, &format!("launch{i}"), "default.yaml", &["-p", param])?;
        let st = l.wait_timeout(Duration::from_secs(60))?;
        ensure!(!st.success(), "{param}: launcher succeeded");
        let all = format!("{}{}", l.stdout()?, l.stderr()?);
        let node = param.split(':').next().unwrap_or_default();
        ensure!(all.contains(needle), "{param}: message lacks '{needle}':\n{all}");
        ensure!(all.contains(&format!("required node '{node}'")), "{param}: launcher names the node:\n{all}");
    }
    Ok(())
}

#[test]
fn ros_domain_id_separates_graphs() -> Result<()> {
    let _serial = serial();
    let dir = TestDir::new("domain")?;
    let ns = Netns::new("domain")?;
    // Plant on domain 7, controller on 8: the plant never sees a controller and says so.
    let mut plant = ns.command(bin("plant_simulator"));
    plant.env("ROS_DOMAIN_ID", "7").args(["--ros-args", "-r", "__ns:=/sea", "-p", "lockstep.startup_timeout_s:=3.0"]);
    let mut plant = Proc::spawn(&dir, "plant", plant)?;
    let mut ctrl = ns.command(bin("sea_impedance_node"));
    ctrl.env("ROS_DOMAIN_ID", "8").args(["--ros-args", "-r", "__ns:=/sea", "-p", "startup_timeout_s:=5.0"]);
    let mut ctrl = Proc::spawn(&dir, "ctrl", ctrl)?;
    let st = plant.wait_timeout(Duration::from_secs(30))?;
    ensure!(!st.success() && plant.stderr()?.contains("no controller on /sea/command"), "{}", plant.tails());
    let _ = ctrl.kill();
    // Same domain (7): they find each other and run to the end.
    let mut plant = ns.command(bin("plant_simulator"));
    plant.env("ROS_DOMAIN_ID", "7").args(["--ros-args", "-r", "__ns:=/sea", "-p", "sim_duration_s:=0.5"]);
    let mut plant = Proc::spawn(&dir, "plant2", plant)?;
    let mut ctrl = ns.command(bin("sea_impedance_node"));
    ctrl.env("ROS_DOMAIN_ID", "7").args(["--ros-args", "-r", "__ns:=/sea"]);
    let mut ctrl = Proc::spawn(&dir, "ctrl2", ctrl)?;
    plant.wait_success(Duration::from_secs(60))?;
    ctrl.interrupt()?;
    ctrl.wait_success(Duration::from_secs(10))?;
    ensure!(plant.stdout()?.contains("\"command_timeouts\":0"));
    let bad = ns.command(bin("plant_simulator")).env("ROS_DOMAIN_ID", "banana").output()?;
    ensure!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("ROS_DOMAIN_ID 'banana'"));
    Ok(())
}

#[test]
fn sigint_stops_cleanly_and_sigkill_of_the_launcher_leaves_no_orphans() -> Result<()> {
    let _serial = serial();
    let dir = TestDir::new("orphans")?;
    let ns = Netns::new("orphans")?;
    // SIGINT: every node exits 0, the plant prints its summary for the part it simulated.
    let mut l = launch(&ns, &dir, "sigint", "default.yaml", &["sim_duration_s:=1000"])?;
    l.wait_for_output("started node 'sea_controller'", Duration::from_secs(20))?;
    std::thread::sleep(Duration::from_millis(1500));
    l.interrupt()?;
    l.wait_success(Duration::from_secs(20))?;
    ensure!(l.stdout()?.contains("plant: simulated_s = "), "summary after SIGINT:\n{}", l.tails());
    // SIGKILL: the nodes get SIGTERM from the kernel (PDEATHSIG) and are gone within 3 s.
    let mut l = launch(&ns, &dir, "sigkill", "default.yaml", &["sim_duration_s:=1000"])?;
    l.wait_for_output("started node 'sea_controller'", Duration::from_secs(20))?;
    std::thread::sleep(Duration::from_millis(500));
    let before = ns.pids()?;
    ensure!(before.len() >= 3, "launcher and two nodes run in the namespace: {before:?}");
    l.kill()?;
    wait_until(Duration::from_secs(3), Duration::from_millis(50), || ns.pids().map(|p| p.is_empty()).unwrap_or(false))
        .with_context(|| format!("orphans left: {:?}", ns.pids()))?;
    Ok(())
}

#[test]
fn plant_waits_for_a_slower_controller_only_at_its_ticks() -> Result<()> {
    let _serial = serial();
    // Controller at 250 Hz, plant publishing at 1 kHz and told the command input runs at 250 Hz:
    // the plant waits only every 4th tick, never times out, and holds the command in between.
    let dir = TestDir::new("multirate")?;
    let ns = Netns::new("multirate")?;
    let (mut pr, out) = probe(&ns, &dir, "probe", 1001, &["/sea/state:SeaState"])?;
    let mut l = launch(
        &ns,
        &dir,
        "launch",
        "default.yaml",
        &[
            "sim_duration_s:=1.0",
            "-p",
            "plant:lockstep.startup_min_ready=2",
            "-p",
            "plant:command_rate_hz=250.0",
            "-p",
            "sea_controller:rate_hz=250.0",
            "-p",
            "plant:lockstep.timeout_s=5.0",
            "-p",
            "sea_controller:reference.segments.0.profile.at_s=0.0",
        ],
    )?;
    l.wait_success(LAUNCH_TIMEOUT)?;
    pr.wait_success(Duration::from_secs(20))?;
    let out_s = l.stdout()?;
    ensure!(out_s.contains("plant: command_timeouts = 0") && out_s.contains("plant: control_ticks = 250"), "{out_s}");
    ensure!(out_s.contains("sea_controller: commands_sent = 251"), "{out_s}");
    let states: Vec<Value> =
        std::fs::read_to_string(&out)?.lines().filter_map(|s| serde_json::from_str::<Value>(s).ok()).map(|l| l["msg"].clone()).collect();
    ensure!(states.len() == 1001);
    for k in 0..1000 {
        // u over [t_k, t_k+1] changes only after a controller tick (k multiple of 4).
        if k % 4 != 0 {
            ensure!(f(&states[k + 1], "motor_command_v") == f(&states[k], "motor_command_v"), "tick {k}: command changed off-grid");
        }
    }
    Ok(())
}

#[test]
fn a_chained_lockstep_graph_equals_the_direct_one_message_for_message() -> Result<()> {
    let _serial = serial();
    // reference -> controller -> plant (sea_chain.yaml) against the controller's own profile (default.yaml).
    let direct = run_default("chain-direct", "1.0", &["record:=false"])?;
    let dir = TestDir::new("chain")?;
    let ns = Netns::new("chain")?;
    let (mut pr, out) =
        probe(&ns, &dir, "probe", 1001, &["/sea/state:SeaState", "/sea/command:SeaCommand", "/sea/force_command:ForceCommand"])?;
    let mut l = launch(&ns, &dir, "launch", "sea_chain.yaml", &["sim_duration_s:=1.0", "-p", "plant:lockstep.startup_min_ready=3"])?;
    l.wait_success(LAUNCH_TIMEOUT)?;
    pr.wait_success(Duration::from_secs(30))?;
    let lines: Vec<Value> = std::fs::read_to_string(&out)?.lines().filter_map(|s| serde_json::from_str(s).ok()).collect();
    let on = |t: &str| lines.iter().filter(|l| l["topic"] == t).map(|l| l["msg"].clone()).collect::<Vec<_>>();
    let refs = on("/sea/force_command");
    ensure!(refs.len() == 1001 && refs.iter().enumerate().all(|(k, r)| stamp_ns(r) == k as i64 * 1_000_000), "upstream stamps every t_k");
    ensure!(l.stdout()?.contains("plant: command_timeouts = 0"));
    for topic in ["/sea/state", "/sea/command"] {
        let (a, b) = (direct.on(topic), on(topic));
        ensure!(a.len() == 1001 && b.len() == 1001, "{topic}: {} vs {}", a.len(), b.len());
        for (i, (x, y)) in a.iter().zip(b.iter()).enumerate() {
            ensure!(*x == y, "{topic} message {i} differs:\n{x}\n{y}");
        }
    }
    Ok(())
}
