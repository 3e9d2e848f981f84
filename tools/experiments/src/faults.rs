//! Fault experiments of issue 16 on the SEA loop (plant_simulator + sea_impedance_node, 1 kHz):
//! - `fault_malformed_cdr`: the loop in real time with a rogue participant (`tendon_rogue`,
//!   `launch-configs/fault_malformed_cdr.yaml`) writing truncated payloads, NaN voltages and huge
//!   string/sequence lengths on `/sea/command`, against a clean run of the same loop. Every malformed
//!   sample is refused and counted exactly, sparsely logged, and the loop tracks as in the clean run.
//! - `fault_plant_crash`: the plant (`required: false`, as when it runs on another host) SIGKILLed
//!   mid-run, in real time and in lockstep. The controller says why it stopped commanding within its
//!   silence limit, only its safe output (0 V) goes out, the launch ends cleanly at its duration naming
//!   the dead node, and the recorder's bag is finished (indexed) and shows the gap.

use std::io::Read as _;
use std::path::Path;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, bail, ensure, Context as _};
use tendon_bag::{Bag, FileState};
use tendon_msgs::msg::{SeaCommand, SeaState};

use crate::args;
use crate::targets::{flag, Record};
use crate::{bag_messages, Ctx, Experiment, Results, StackRun};

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "fault_malformed_cdr",
        issue: 16,
        about: "a rogue writer sends truncated, NaN and huge-length SeaCommand samples into the real-time SEA loop: refused, counted, loop unharmed",
        run: malformed_cdr,
        figures: &[
            "undecodable_counted",
            "nan_refused",
            "clean_run_refused",
            "refusal_log_lines",
            "applied_finite",
            "rms_with_rogue",
            "peak_u_with_rogue",
            "no_panic",
        ],
    },
    Experiment {
        name: "fault_plant_crash",
        issue: 16,
        about: "the SEA plant SIGKILLed mid-run (real time, lockstep): the controller says why it stops, the launch ends cleanly, the bag is finished",
        run: plant_crash,
        figures: &["said_after", "silences", "safe_after_kill", "dead_node_named", "launch_clean", "bag_finished", "states_recorded"],
    },
];

/// Real-time run length, s (the rogue sends from 1 s after it matched, for 3 s).
const SIM_S: f64 = 6.0;

fn plant_key(run: &StackRun, key: &str) -> anyhow::Result<f64> {
    run.summary("plant").and_then(|s| s[key].as_f64()).with_context(|| format!("the plant's summary has no {key}"))
}

/// Every node log of a run, concatenated.
fn logs(run: &StackRun) -> anyhow::Result<String> {
    let mut all = String::new();
    for e in std::fs::read_dir(&run.log_dir).with_context(|| format!("{}", run.log_dir.display()))? {
        let p = e?.path();
        if p.extension().is_some_and(|x| x == "log") {
            all.push_str(&std::fs::read_to_string(&p).with_context(|| format!("{}", p.display()))?);
        }
    }
    Ok(all)
}

fn malformed_cdr(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("fault_malformed_cdr");
    let rt = |node: &'static str, k: &'static str, v: &str| (node, k, v.to_string());
    let params = [rt("plant", "mode", "realtime"), rt("sea_controller", "lockstep", "false")];
    let clean = ctx.launch("clean", "default.yaml", &[("sim_duration_s", SIM_S.to_string())], &params)?;
    let bad = ctx.launch("rogue", "fault_malformed_cdr.yaml", &[("sim_duration_s", SIM_S.to_string())], &[])?;
    let rogue = bad.summary("rogue").context("the rogue printed no summary")?;
    let sent = |k: &str| rogue["sent"][k].as_f64().unwrap_or(0.0);
    let undecodable_sent = sent("truncated") + sent("huge_length") + sent("huge_sequence");
    ensure!(rogue["all_acknowledged"] == true, "the plant did not acknowledge every rogue sample: {rogue}");
    ensure!(undecodable_sent > 0.0 && sent("nan") > 0.0, "the rogue sent nothing: {rogue}");

    let undecodable = plant_key(&bad, "undecodable_samples")?;
    let rejected = plant_key(&bad, "rejected_commands")?;
    r.record_with("undecodable_counted", undecodable, args![sent = undecodable_sent])?;
    r.record_with("nan_refused", rejected, args![sent = sent("nan")])?;
    r.record("clean_run_refused", plant_key(&clean, "undecodable_samples")? + plant_key(&clean, "rejected_commands")?)?;
    let (log_clean, log_bad) = (logs(&clean)?, logs(&bad)?);
    let logged = log_bad.lines().filter(|l| l.contains("refused")).count() as f64;
    let reasons = ["unexpected end of input", "rejected non-finite motor command NaN"];
    ensure!(reasons.iter().all(|w| log_bad.contains(w)), "the refusals do not give their reasons ({reasons:?})");
    r.record_with("refusal_log_lines", logged, args![refusals = undecodable + rejected])?;

    let applied = |run: &StackRun| -> anyhow::Result<Vec<f64>> {
        Ok(run.messages::<SeaState>("/sea/state")?.iter().map(|s| s.motor_command_v).collect())
    };
    let (u_clean, u_bad) = (applied(&clean)?, applied(&bad)?);
    ensure!(u_bad.len() as f64 >= SIM_S * 1000.0 * 0.5, "{} states recorded with the rogue", u_bad.len());
    r.record_with("applied_finite", flag(u_bad.iter().all(|u| u.is_finite())), args![n = u_bad.len() as f64])?;
    let rms = |run: &StackRun| plant_key(run, "force_tracking_rms_error_n");
    let (rms_clean, rms_bad) = (rms(&clean)?, rms(&bad)?);
    r.record_with("rms_with_rogue", rms_bad, args![clean = rms_clean, limit = 1.5 * rms_clean + 1.0])?;
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (p_clean, p_bad) = (peak(&u_clean), peak(&u_bad));
    r.record_with("peak_u_with_rogue", p_bad, args![clean = p_clean, limit = 1.2 * p_clean + 0.1])?;
    r.record("no_panic", flag(!log_clean.contains("panicked") && !log_bad.contains("panicked")))?;
    r.data("rogue", rogue.clone());
    Ok(r)
}

/// default.yaml's two nodes with the plant not required, recorded into `bag`, ended by `duration_s`.
fn crash_config(realtime: bool, bag: &Path, duration_s: f64) -> String {
    let (mode, lockstep) = if realtime { ("realtime", "false") } else { ("lockstep", "true") };
    format!(
        "# fault_plant_crash: the SEA loop, its plant not required (as on another host); written by the experiment.
launch:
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
        - {{name: clock_rate_hz, value: 100.0}}
        - {{name: sim_duration_s, value: 60.0}}
        - {{name: lockstep.safe_command, value: hold_last}}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {{name: rate_hz, value: 1000.0}}
        - {{name: lockstep, value: {lockstep}}}
        - {{name: realtime.watchdog_s, value: 0.2}}
duration_s: {duration_s}
record:
  enabled: true
  topics: [/sea/state, /sea/command, /diagnostics]
  output: {}
",
        bag.display()
    )
}

/// Reads `path` until `needle` appears (or `timeout`); returns the text and when it appeared.
fn wait_for(path: &Path, needle: &str, timeout: Duration) -> anyhow::Result<(String, Instant)> {
    let t0 = Instant::now();
    loop {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(path) {
            f.read_to_string(&mut s)?;
        }
        if s.contains(needle) {
            return Ok((s, Instant::now()));
        }
        if t0.elapsed() > timeout {
            bail!("no {needle:?} in {} after {timeout:?}", path.display());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn wall_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

fn plant_crash(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("fault_plant_crash");
    let exe = std::env::current_exe().context("own executable")?;
    for (mode, realtime) in [("real time", true), ("lockstep", false)] {
        let label = if realtime { "crash_realtime" } else { "crash_lockstep" };
        // Real time: the controller's watchdog (realtime.watchdog_s = 0.2 s); lockstep: twice the
        // upstream timeout (1 s), as a lockstep plant may wait one timeout for a late peer.
        let limit_s = if realtime { 0.2 } else { 2.0 };
        let bag = ctx.out.join("bags").join(label);
        if bag.exists() {
            std::fs::remove_dir_all(&bag)?;
        }
        std::fs::create_dir_all(ctx.out.join("bags"))?;
        let cfg = ctx.out.join(format!("{label}.yaml"));
        std::fs::write(&cfg, crash_config(realtime, &bag, 7.0))?;
        let log_dir = ctx.out.join("logs").join(label);
        std::fs::create_dir_all(&log_dir)?;
        let err_path = log_dir.join("launch.stderr");
        let mut child = std::process::Command::new(&exe)
            .arg("launch")
            .arg(&cfg)
            .arg("--log-dir")
            .arg(&log_dir)
            .stdout(std::fs::File::create(log_dir.join("launch.stdout"))?)
            .stderr(std::fs::File::create(&err_path)?)
            .spawn()
            .context("tendon launch")?;
        let result = crash_run(&mut r, &mut child, &err_path, &bag, mode, limit_s);
        if result.is_err() {
            let _ = child.kill();
            let _ = child.wait();
        }
        result.with_context(|| format!("{mode}: logs in {}", log_dir.display()))?;
    }
    Ok(r)
}

fn crash_run(
    r: &mut Results,
    child: &mut std::process::Child,
    err_path: &Path,
    bag: &Path,
    mode: &str,
    limit_s: f64,
) -> anyhow::Result<()> {
    let (err, _) = wait_for(err_path, "started node 'sea_controller'", Duration::from_secs(30))?;
    let pid: i32 = err
        .lines()
        .find_map(|x| x.split("started node 'plant' (/sea/plant) pid ").nth(1)?.trim().parse().ok())
        .with_context(|| format!("no pid of the plant in:\n{err}"))?;
    // Let the loop run (lockstep: past its start barrier) before the kill.
    std::thread::sleep(Duration::from_secs(2));
    let st = std::process::Command::new("kill").args(["-9", &pid.to_string()]).status().context("kill")?;
    ensure!(st.success(), "kill -9 {pid}: {st}");
    let (killed, killed_wall_ns) = (Instant::now(), wall_ns());
    let (_, said) = wait_for(err_path, "stopped commanding: no state on /sea/state for", Duration::from_secs(10))?;
    let said_after_s = said.duration_since(killed).as_secs_f64();
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(30) {
            bail!("the launch did not end 30 s after the plant's kill");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let err = std::fs::read_to_string(err_path)?;
    let out = std::fs::read_to_string(err_path.with_file_name("launch.stdout"))?;
    let all = format!("{out}{err}");
    r.record_with("said_after", said_after_s, args![mode = mode, limit = limit_s, lo = 0.9 * limit_s, hi = limit_s + 1.0])?;
    let silences: f64 = out
        .lines()
        .find_map(|x| x.strip_prefix("sea_controller: state_silences = ")?.trim().parse().ok())
        .with_context(|| format!("{mode}: the controller printed no state_silences (did it exit cleanly?):\n{all}"))?;
    r.record_with("silences", silences, args![mode = mode])?;
    r.record_with("dead_node_named", flag(all.contains("node 'plant' (not required) exited with signal 9 (SIGKILL)")), args![mode = mode])?;
    r.record_with(
        "launch_clean",
        flag(status.success() && all.contains("stopping: duration of 7 s reached") && !all.contains("did not exit within")),
        args![mode = mode],
    )?;

    // The bag: finished (every file read through its summary and indexes), and the gap is in it.
    let b = Bag::open(bag).map_err(|e| anyhow!("{}: {e}", bag.display()))?;
    let finished = !b.info().files.is_empty() && b.info().files.iter().all(|f| f.state == FileState::Indexed);
    let states = bag_messages::<SeaState>(bag, "/sea/state")?;
    let commands = bag_messages::<SeaCommand>(bag, "/sea/command")?;
    r.record_with("bag_finished", flag(finished), args![mode = mode, files = b.info().files.len() as f64])?;
    r.record_with("states_recorded", states.len() as f64, args![mode = mode])?;
    // Commands sent after the kill (their stamps are wall time in real time, t_k in lockstep: use the
    // recorder's receive time). 50 ms for those in flight at the kill.
    let filter = tendon_bag::MessageFilter { topics: Some(vec!["/sea/command".into()]), ..Default::default() };
    let mut after = Vec::new();
    for (m, c) in b.messages(&filter).map_err(|e| anyhow!("{e}"))?.zip(&commands) {
        let m = m.map_err(|e| anyhow!("{e}"))?;
        if m.log_time_ns > killed_wall_ns + 50_000_000 {
            after.push(c.motor_command_v);
        }
    }
    let largest = after.iter().fold(0.0f64, |a, u| a.max(u.abs()));
    r.record_with("safe_after_kill", largest, args![mode = mode, n = after.len() as f64])?;
    Ok(())
}
