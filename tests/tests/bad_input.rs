//! Bad network input through real processes (issue 16): a rogue participant (`tendon_rogue`, a raw
//! writer announcing `tendon_msgs/msg/SeaCommand`, so DDS matches it with the plant's reader) sends
//! truncated payloads, NaN voltages and huge string/sequence lengths on `/sea/command` while the SEA
//! loop runs in real time. The plant refuses each with a logged reason, counts them in its summary,
//! keeps its last good command, and tracks as well as in a clean run.

use std::{path::Path, time::Duration};

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_bag::{Bag, MessageFilter};
use tendon_msgs::msg::SeaState;
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

const SIM_S: f64 = 6.0;

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn plant_summary(out: &str, key: &str) -> Result<f64> {
    out.lines()
        .find_map(|l| l.strip_prefix(&format!("plant: {key} = "))?.trim().parse().ok())
        .with_context(|| format!("no plant summary key {key} in:\n{out}"))
}

/// The applied motor commands (`SeaState.motor_command_v`) of the bag recorded under `dir`.
fn applied_commands(dir: &Path) -> Result<Vec<f64>> {
    let bag = std::fs::read_dir(dir)?
        .filter_map(|e| Some(e.ok()?.path()))
        .find(|p| p.join("metadata.yaml").exists())
        .with_context(|| format!("no bag under {}", dir.display()))?;
    let b = Bag::open(&bag)?;
    let f = MessageFilter { topics: Some(vec!["/sea/state".into()]), ..Default::default() };
    let mut v = Vec::new();
    for m in b.messages(&f)? {
        let m = m?;
        let s: SeaState = cdr_encoding::from_bytes::<SeaState, byteorder::LittleEndian>(&m.data[4..])?.0;
        v.push(s.motor_command_v);
    }
    Ok(v)
}

struct RealtimeRun {
    out: String,
    err: String,
    applied_v: Vec<f64>,
    rogue: Option<Value>,
}

/// default.yaml in real time for [`SIM_S`], recorded; with `rogue` its kinds sent from 1 s for 3 s.
fn run(tag: &str, rogue: Option<&str>) -> Result<RealtimeRun> {
    let dir = TestDir::new(tag)?;
    let ns = Netns::new(tag)?;
    ns.assert_isolated()?;
    let bags = dir.path().join("bags");
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(repo_root().join("launch-configs/default.yaml")).args([
        &format!("sim_duration_s:={SIM_S}"),
        &format!("bag_dir:={}/", bags.display()),
        "-p",
        "plant:mode=realtime",
        "-p",
        "sea_controller:lockstep=false",
    ]);
    let mut l = Proc::spawn(&dir, "launch", cmd)?;
    let mut r = None;
    if let Some(kinds) = rogue {
        l.wait_for_output("started node 'sea_controller'", Duration::from_secs(30))?;
        let mut c = ns.command(bin("tendon_rogue"));
        c.args([
            "--ros-args",
            "-r",
            "__node:=rogue",
            "-r",
            "__ns:=/sea",
            "-p",
            &format!("kinds:={kinds}"),
            "-p",
            "rate_hz:=400.0",
            "-p",
            "start_s:=1.0",
            "-p",
            "duration_s:=3.0",
        ]);
        r = Some(Proc::spawn(&dir, "rogue", c)?);
    }
    l.wait_success(Duration::from_secs(90))?;
    let rogue = match r {
        Some(mut r) => {
            r.wait_success(Duration::from_secs(30))?;
            let out = r.stdout()?;
            let line = out.lines().find_map(|x| x.strip_prefix("TENDON_SUMMARY ")).context("rogue summary")?;
            Some(serde_json::from_str(line)?)
        }
        None => None,
    };
    Ok(RealtimeRun { out: l.stdout()?, err: l.stderr()?, applied_v: applied_commands(&bags)?, rogue })
}

/// Clean run, then the same with the rogue sending all four kinds, 100 Hz each, for 3 s.
#[test]
fn malformed_commands_are_refused_with_a_reason_and_the_loop_tracks_as_in_a_clean_run() -> Result<()> {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let clean = run("cdr_clean", None)?;
    let bad = run("cdr_rogue", Some("truncated,nan,huge_length,huge_sequence"))?;
    let rogue = bad.rogue.as_ref().context("rogue ran")?;
    let sent = |k: &str| rogue["sent"][k].as_f64().unwrap_or(f64::NAN);
    let undecodable_sent = sent("truncated") + sent("huge_length") + sent("huge_sequence");
    ensure!(sent("nan") >= 250.0 && undecodable_sent >= 750.0, "rogue sent {rogue}");

    // No process panicked or died: the launch succeeded (every node exited 0 when asked).
    for (what, r) in [("clean", &clean), ("rogue", &bad)] {
        ensure!(!r.err.contains("panicked"), "{what}: a panic:\n{}", r.err);
    }
    // Refused with their reasons (logged at 1, 2, 4, ...), counted exactly (reliable QoS).
    ensure!(bad.err.contains("refused an undecodable sample on /sea/command"), "no undecodable refusal:\n{}", bad.err);
    ensure!(bad.err.contains("unexpected end of input"), "the decoder's reason is in the log");
    ensure!(bad.err.contains("rejected non-finite motor command NaN"), "the NaN refusal says why");
    let undecodable = plant_summary(&bad.out, "undecodable_samples")?;
    let rejected = plant_summary(&bad.out, "rejected_commands")?;
    ensure!(undecodable == undecodable_sent, "plant counted {undecodable} undecodable samples, the rogue sent {undecodable_sent}");
    ensure!(rejected == sent("nan"), "plant refused {rejected} commands, the rogue sent {} NaN", sent("nan"));
    ensure!(plant_summary(&clean.out, "undecodable_samples")? == 0.0 && plant_summary(&clean.out, "rejected_commands")? == 0.0);
    let logged = bad.err.lines().filter(|l| l.contains("refused")).count();
    ensure!(logged <= 2 * 12, "{logged} refusal lines for {} refusals: not rate-limited", undecodable + rejected);

    // The last good command holds: tracking as in the clean run, every applied command finite.
    let (rms_clean, rms_bad) =
        (plant_summary(&clean.out, "force_tracking_rms_error_n")?, plant_summary(&bad.out, "force_tracking_rms_error_n")?);
    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    ensure!(bad.applied_v.iter().all(|u| u.is_finite()), "a non-finite applied command");
    ensure!(bad.applied_v.len() as f64 >= SIM_S * 1000.0 * 0.5, "{} states recorded", bad.applied_v.len());
    let (u_clean, u_bad) = (peak(&clean.applied_v), peak(&bad.applied_v));
    // Real time on a shared 2-core machine: the clean run itself varies by tens of %; a refused
    // sample changes nothing, so the rogue run must stay within 1.5x (+ 1 N) of it.
    ensure!(rms_bad <= 1.5 * rms_clean + 1.0, "force tracking RMS {rms_bad:.2} N with the rogue vs {rms_clean:.2} N clean");
    ensure!(u_bad <= 1.2 * u_clean + 0.1, "peak applied command {u_bad:.3} V with the rogue vs {u_clean:.3} V clean");
    eprintln!(
        "bad input: rogue sent {rogue}; plant undecodable {undecodable}, rejected {rejected}, {logged} log lines; \
         RMS {rms_clean:.3} N clean vs {rms_bad:.3} N rogue; peak |u| {u_clean:.3} V vs {u_bad:.3} V"
    );
    Ok(())
}
