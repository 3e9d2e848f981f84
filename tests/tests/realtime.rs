//! Real-time figures through real processes (issue 16): the SEA plant and `sea_impedance_node` in real
//! time at 1 kHz, both asking for SCHED_FIFO 50 and mlockall; then the hopper graph (hopper plant,
//! Raibert controller, AMASC set-point law), so the figures are every plant's and controller's, not
//! only the SEA's. Each node reports tick jitter, command age, late and missing commands (states, for
//! a controller) and compute time per tick, in its summary (`realtime`, `scheduling`) and on
//! `/diagnostics` (key-values). The assertions are consistency checks that hold on any machine (counts
//! add up, quantiles are ordered, what the OS granted is what the summary says), the tick count (a 3 s
//! run at 1 kHz has 3001 ticks), and bounds generous enough for a loaded 2-core CI machine: jitter p99
//! under 10 periods, the command in effect younger than 2 periods at the median.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, Netns, Proc, TestDir};

const SIM_S: f64 = 3.0;
/// Jitter p99 bound, µs: 10 periods, far above an idle machine's (tens of µs) but not a stall.
const JITTER_P99_MAX_US: f64 = 10_000.0;
/// Command age p50 bound, µs: an answer to t_k is applied at t_k+1, so one period and a bit.
const AGE_P50_MAX_US: f64 = 2_000.0;
const RATE_HZ: f64 = 1000.0;

fn config() -> String {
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
        - {{name: publish_rate_hz, value: {RATE_HZ}}}
        - {{name: command_rate_hz, value: {RATE_HZ}}}
        - {{name: sim_duration_s, value: {SIM_S}}}
        - {{name: realtime.thread_priority, value: 50}}
        - {{name: realtime.lock_memory, value: true}}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {{name: rate_hz, value: {RATE_HZ}}}
        - {{name: lockstep, value: false}}
        - {{name: realtime.thread_priority, value: 50}}
        - {{name: realtime.lock_memory, value: true}}
        - {{name: realtime.deadline_s, value: 0.001}}
duration_s: 60.0
"
    )
}

/// `node: key = {json}` from the launcher's summary block.
fn summary_json(out: &str, node: &str, key: &str) -> Result<Value> {
    let line =
        out.lines().find_map(|l| l.strip_prefix(&format!("{node}: {key} = "))).with_context(|| format!("no {node} {key} in:\n{out}"))?;
    serde_json::from_str(line.trim()).with_context(|| format!("{node} {key}: {line}"))
}

fn n(v: &Value, path: &str) -> Result<f64> {
    path.split('.').try_fold(v, |v, k| v.get(k)).and_then(Value::as_f64).with_context(|| format!("{path} in {v}"))
}

/// A histogram summary `{count, p50_us, p99_us, max_us}`: ordered, non-negative, as many as `count`.
fn ordered(v: &Value, name: &str, count: f64) -> Result<()> {
    let h = &v[name];
    ensure!(n(h, "count")? == count, "{name}: count {} vs {count}", h["count"]);
    let (p50, p99, max) = (n(h, "p50_us")?, n(h, "p99_us")?, n(h, "max_us")?);
    ensure!(0.0 <= p50 && p50 <= p99 && p99 <= max, "{name}: p50 {p50} ≤ p99 {p99} ≤ max {max} µs");
    Ok(())
}

/// The generous numeric bounds (see the module doc), for a plant's or a controller's figures.
fn bounds(v: &Value, node: &str) -> Result<()> {
    let j99 = n(v, "tick_jitter.p99_us")?;
    ensure!((0.0..JITTER_P99_MAX_US).contains(&j99), "{node}: tick jitter p99 {j99} µs: {v}");
    let a50 = n(v, "command_age.p50_us")?;
    ensure!((0.0..AGE_P50_MAX_US).contains(&a50), "{node}: command age p50 {a50} µs: {v}");
    let c99 = n(v, "compute.p99_us")?;
    ensure!(c99 > 0.0 && c99 < 1e6 / RATE_HZ, "{node}: compute p99 {c99} µs within the period: {v}");
    // Most ticks got their command (state, for a controller): lost best-effort samples are few.
    let missing = n(v, "missing_fraction")?;
    ensure!((0.0..0.5).contains(&missing), "{node}: missing fraction {missing}: {v}");
    let late = n(v, "late_fraction")?;
    ensure!((0.0..0.5).contains(&late), "{node}: late fraction {late}: {v}");
    Ok(())
}

fn is_root() -> bool {
    // /proc/self belongs to the effective user.
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0)
}

/// The scheduling the node asked for, and what it got: SCHED_FIFO 50 and locked memory as root;
/// otherwise the reason, and a warning naming it.
fn check_scheduling(out: &str, err: &str, node: &str) -> Result<()> {
    let s = summary_json(out, node, "scheduling")?;
    ensure!(s["requested"]["thread_priority"] == 50 && s["requested"]["lock_memory"] == true, "{node}: {s}");
    if is_root() {
        ensure!(s["obtained"]["policy"] == "SCHED_FIFO" && s["obtained"]["thread_priority"] == 50, "{node} as root: {s}");
        ensure!(s["obtained"]["lock_memory"] == true && s["errors"]["thread_priority"].is_null(), "{node} as root: {s}");
    } else {
        let why = s["errors"]["thread_priority"].as_str().with_context(|| format!("{node}: a refusal without a reason: {s}"))?;
        ensure!(err.contains(&format!("SCHED_FIFO refused ({why})")), "{node}: no warning for {why}");
    }
    Ok(())
}

/// `key` of the last `/diagnostics` status whose name ends with `suffix`.
fn diag_value(lines: &[Value], suffix: &str, key: &str) -> Result<String> {
    let st = lines
        .iter()
        .rev()
        .filter(|l| l["topic"] == "/diagnostics")
        .map(|l| &l["msg"]["status"][0])
        .find(|s| s["name"].as_str().is_some_and(|x| x.ends_with(suffix)))
        .with_context(|| format!("no /diagnostics status '{suffix}'"))?;
    st["values"]
        .as_array()
        .and_then(|v| v.iter().find(|kv| kv["key"] == key))
        .and_then(|kv| kv["value"].as_str())
        .map(str::to_string)
        .with_context(|| format!("'{suffix}' has no key {key}: {st}"))
}

#[test]
fn realtime_plant_and_controller_report_consistent_figures_and_get_sched_fifo() -> Result<()> {
    let dir = TestDir::new("realtime_figures")?;
    let ns = Netns::new("rtfigures")?;
    ns.assert_isolated()?;
    let diag = dir.path().join("diag.jsonl");
    let mut probe = ns.command(bin("tendon_probe"));
    probe.arg("--out").arg(&diag).args(["--timeout-s", "60", "/diagnostics:DiagnosticArray", "--ros-args", "-r", "__node:=diag_probe"]);
    let mut probe = Proc::spawn(&dir, "probe", probe)?;
    let cfg = dir.path().join("rt.yaml");
    std::fs::write(&cfg, config())?;
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(&cfg);
    let mut l = Proc::spawn(&dir, "launch", cmd)?;
    l.wait_success(Duration::from_secs(60))?;
    probe.interrupt()?;
    probe.wait_success(Duration::from_secs(20))?;
    let (out, err) = (l.stdout()?, l.stderr()?);

    // The plant: one tick per ms, t_0 to t_N inclusive.
    let p = summary_json(&out, "plant", "realtime")?;
    let ticks = n(&p, "tick_jitter.count")?;
    let expected = SIM_S * RATE_HZ + 1.0;
    ensure!((ticks - expected).abs() <= 2.0, "{ticks} ticks in {SIM_S} s at {RATE_HZ} Hz");
    ordered(&p, "tick_jitter", ticks)?;
    // The last tick only publishes (the run ends there): no compute sample.
    ordered(&p, "compute", ticks - 1.0)?;
    ensure!(n(&p, "compute.p50_us")? > 0.0, "a tick (5 RK4 steps, publish) takes time: {p}");
    let (commands, late, unmatched) = (n(&p, "commands")?, n(&p, "late_commands")?, n(&p, "unmatched_commands")?);
    let (command_ticks, missing) = (n(&p, "command_ticks")?, n(&p, "missing_commands")?);
    // At most one answer per state; the controller answered (nearly) the whole run.
    ensure!(commands <= ticks && commands >= 0.5 * ticks, "{commands} commands for {ticks} ticks");
    ensure!(late <= commands && unmatched == 0.0, "late {late} of {commands}, unmatched {unmatched}");
    // Command ticks start at the first command (armed): fresh + missing = command ticks, and a tick is
    // fresh only with at least one new command.
    ensure!(command_ticks < ticks && missing <= command_ticks, "missing {missing} of {command_ticks} command ticks");
    // (Start-up backlog: answers queued before the link matched, arriving in one burst, apart from late.)
    let backlog = n(&p, "backlog_commands")?;
    ensure!(
        command_ticks - missing <= commands + backlog,
        "fresh ticks {} > commands {commands} + backlog {backlog}",
        command_ticks - missing
    );
    ensure!((n(&p, "missing_fraction")? - missing / command_ticks).abs() < 1e-12, "{p}");
    // Every matched command has a round trip (its state was among the last 4096 published); every
    // command tick holds a matched command and ages it.
    ordered(&p, "command_round_trip", commands)?;
    ordered(&p, "command_age", command_ticks)?;
    // A command stamped t_k is applied at the next tick or later, after it came back: its age when
    // applied is at least its own round trip.
    ensure!(n(&p, "command_age.p50_us")? >= n(&p, "command_round_trip.p50_us")?, "age vs round trip: {p}");
    bounds(&p, "plant")?;
    ensure!(n(&p, "command_age.p50_us")? >= 1e6 / RATE_HZ, "a command is applied one tick after its state at the earliest: {p}");

    // The controller: every state it answered started a tick; states it never saw are missing.
    let c = summary_json(&out, "sea_controller", "realtime")?;
    let states = n(&c, "states")?;
    ensure!(states >= commands && states <= ticks, "{states} answered states, plant got {commands} commands of {ticks} ticks");
    for h in ["tick_jitter", "command_age", "compute"] {
        ordered(&c, h, states)?;
    }
    let (c_late, c_missing, misses) = (n(&c, "late_states")?, n(&c, "missing_states")?, n(&c, "deadline_misses")?);
    ensure!(c_late <= states && misses <= states, "{c}");
    ensure!(states + c_missing <= ticks, "answered {states} + missing {c_missing} > {ticks} published states");
    // Age = jitter + compute per answer, so its max is at least either's.
    ensure!(n(&c, "command_age.max_us")? >= n(&c, "tick_jitter.max_us")?.max(n(&c, "compute.max_us")?), "{c}");
    bounds(&c, "sea_controller")?;

    check_scheduling(&out, &err, "plant")?;
    check_scheduling(&out, &err, "sea_controller")?;

    // /diagnostics: the same figures as key-values (the last message of each node is its final one).
    let lines: Vec<Value> = std::fs::read_to_string(&diag)?.lines().filter_map(|s| serde_json::from_str(s).ok()).collect();
    let pd = |k: &str| -> Result<f64> { diag_value(&lines, ": lockstep", k)?.parse::<f64>().with_context(|| k.to_string()) };
    ensure!(
        pd("command_ticks")? == command_ticks && pd("late_commands")? == late && pd("missing_commands")? == missing,
        "plant diagnostics"
    );
    ensure!(pd("tick_jitter.p50_us")? <= pd("tick_jitter.p99_us")? && pd("tick_jitter.p99_us")? <= pd("tick_jitter.max_us")?);
    for k in ["command_age.p99_us", "command_round_trip.p50_us", "compute.max_us", "unmatched_commands"] {
        ensure!(pd(k)?.is_finite(), "plant {k}");
    }
    let cd = |k: &str| -> Result<f64> { diag_value(&lines, ": controller", k)?.parse::<f64>().with_context(|| k.to_string()) };
    // The controller's last status may be its final one (sent as it stops) or the one a second before.
    ensure!(
        cd("late_states")? <= c_late && cd("missing_states")? <= c_missing && cd("deadline_misses")? <= misses,
        "controller diagnostics"
    );
    for k in ["tick_jitter.p99_us", "command_age.p50_us", "compute.p99_us", "watchdog_fires"] {
        ensure!(cd(k)?.is_finite(), "controller {k}");
    }
    eprintln!(
        "plant: jitter p50/p99/max {}/{}/{} µs, age p50/p99 {}/{} µs, round trip p50 {} µs, late {late}/{commands}, missing {missing}/{command_ticks}, compute p99 {} µs; controller: jitter p99 {} µs, late {c_late}, missing {c_missing}, deadline misses {misses} of {states}",
        p["tick_jitter"]["p50_us"],
        p["tick_jitter"]["p99_us"],
        p["tick_jitter"]["max_us"],
        p["command_age"]["p50_us"],
        p["command_age"]["p99_us"],
        p["command_round_trip"]["p50_us"],
        p["compute"]["p99_us"],
        c["tick_jitter"]["p99_us"],
    );
    Ok(())
}

/// The hopper graph (`launch-configs/hopper.yaml`) in real time: the hopper plant and both its
/// controllers (Raibert: hip torque and knee impedance; the AMASC set-point law chained after it) each
/// report the same figures, with SCHED_FIFO 50 asked by every node.
#[test]
fn the_hopper_plant_and_its_two_controllers_report_realtime_figures_too() -> Result<()> {
    let dir = TestDir::new("realtime_hopper")?;
    let ns = Netns::new("rthopper")?;
    ns.assert_isolated()?;
    let cfg = tendon_tests::repo_root().join("launch-configs/hopper.yaml");
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(&cfg).args(["record:=false", &format!("sim_duration_s:={SIM_S}")]);
    cmd.args(["-p", "plant:mode=realtime", "-p", "raibert:lockstep=false", "-p", "setpoint_controller:lockstep=false"]);
    for node in ["plant", "raibert", "setpoint_controller"] {
        cmd.args(["-p", &format!("{node}:realtime.thread_priority=50"), "-p", &format!("{node}:realtime.lock_memory=true")]);
    }
    let mut l = Proc::spawn(&dir, "launch", cmd)?;
    l.wait_success(Duration::from_secs(60))?;
    let (out, err) = (l.stdout()?, l.stderr()?);
    let p = summary_json(&out, "plant", "realtime")?;
    let ticks = n(&p, "tick_jitter.count")?;
    ensure!((ticks - (SIM_S * RATE_HZ + 1.0)).abs() <= 2.0, "hopper: {ticks} ticks in {SIM_S} s at {RATE_HZ} Hz");
    ordered(&p, "tick_jitter", ticks)?;
    // The last tick only publishes (the run ends there): no compute sample.
    ordered(&p, "compute", ticks - 1.0)?;
    let commands = n(&p, "commands")?;
    // Two command inputs (hip torque from Raibert, knee motor from the set-point law), each at most
    // one answer per state.
    ensure!(commands <= 2.0 * ticks && commands >= 0.5 * ticks, "hopper: {commands} commands for {ticks} ticks");
    ordered(&p, "command_age", n(&p, "command_ticks")?)?;
    bounds(&p, "hopper plant")?;
    check_scheduling(&out, &err, "plant")?;
    for node in ["raibert", "setpoint_controller"] {
        let c = summary_json(&out, node, "realtime")?;
        let states = n(&c, "states")?;
        ensure!(states >= 0.5 * ticks && states <= ticks, "{node}: {states} states of {ticks} ticks");
        for h in ["tick_jitter", "command_age", "compute"] {
            ordered(&c, h, states)?;
        }
        bounds(&c, node)?;
        check_scheduling(&out, &err, node)?;
    }
    eprintln!("hopper plant: {p}");
    Ok(())
}
