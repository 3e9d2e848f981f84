//! Issue 8 end to end through the stack: the SEA bench runs open loop (multisine on u) with a hidden
//! effect switched on in the plant node (`plant_simulator` `model_file`, launch-configs/sea_gap_measured.yaml),
//! recorded to a bag; `tendon gap` on that bag names the effect and fits it; the plant re-run with the
//! `model.augmented.yaml` it wrote reproduces the first bag with the gap shrunk as reported. A clean plant
//! gives `found: []`; a bag that lacks a mapped topic or field, and a bad model file for the plant node,
//! are refused with a clear error. Multi-process tests run one at a time, each in its own network namespace.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_gap::{metrics, ModelFile, Record};
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

const LAUNCH_TIMEOUT: Duration = Duration::from_secs(120);
const GAP_TIMEOUT: Duration = Duration::from_secs(120);

/// The hidden effect of sim-plant/models/sea_bench_hidden_stiction.yaml.
const STATIC_N: f64 = 24.0;
const COULOMB_N: f64 = 12.0;

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn nominal_model() -> PathBuf {
    repo_root().join("sim-plant/models/sea_bench.yaml")
}

/// One run of sea_gap_measured.yaml with the plant built from `model_file`; returns the bag folder.
fn run_stack(ns: &Netns, dir: &TestDir, label: &str, model_file: &str, sim_s: f64) -> Result<PathBuf> {
    let bag = dir.path().join(format!("bag_{label}"));
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch")
        .arg(repo_root().join("launch-configs/sea_gap_measured.yaml"))
        .arg(format!("bag_dir:={}", bag.display()))
        .arg(format!("model_file:={model_file}"))
        .arg(format!("sim_duration_s:={sim_s}"));
    let t0 = Instant::now();
    let mut p = Proc::spawn(dir, &format!("launch_{label}"), cmd)?;
    p.wait_success(LAUNCH_TIMEOUT)?;
    let out = format!("{}{}", p.stdout()?, p.stderr()?);
    ensure!(out.contains("SEA plant from the gap model"), "{label}: the plant did not load {model_file}\n{}", p.tails());
    ensure!(out.contains("command_timeouts = 0"), "{label}: lockstep timeouts\n{}", p.tails());
    ensure!(bag.join("metadata.yaml").is_file(), "{label}: no bag at {}\n{}", bag.display(), p.tails());
    eprintln!("stack run {label}: {sim_s} s simulated in {:.1} s wall", t0.elapsed().as_secs_f64());
    Ok(bag)
}

/// `tendon gap --model M --measured BAG --out OUT`: (exit code, stderr, report.json if written).
fn gap(dir: &TestDir, label: &str, model: &Path, bag: &Path) -> Result<(Option<i32>, String, Option<Value>)> {
    let out = dir.path().join(format!("gap_{label}"));
    let mut cmd = Command::new(bin("tendon"));
    cmd.arg("gap").arg("--model").arg(model).arg("--measured").arg(bag).arg("--out").arg(&out);
    let t0 = Instant::now();
    let mut p = Proc::spawn(dir, &format!("gap_{label}"), cmd)?;
    let status = p.wait_timeout(GAP_TIMEOUT)?;
    eprintln!("tendon gap {label}: {:.1} s wall, {status}\n{}", t0.elapsed().as_secs_f64(), p.stdout()?);
    let report = match std::fs::read_to_string(out.join("report.json")) {
        Ok(text) => Some(serde_json::from_str(&text).context("report.json")?),
        Err(_) => None,
    };
    Ok((status.code(), p.stderr()?, report))
}

fn num(v: &Value, what: &str) -> Result<f64> {
    v.as_f64().with_context(|| format!("{what} is not a number: {v}"))
}

fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

#[test]
fn hidden_stiction_in_the_plant_is_named_and_the_augmented_plant_reproduces_the_bag() -> Result<()> {
    let _g = serial();
    let t0 = Instant::now();
    let dir = TestDir::new("gap_stack")?;
    let ns = Netns::new("gap_stack")?;
    ns.assert_isolated()?;

    // 1. The "measured robot": hidden Stribeck friction in the plant node.
    let measured = run_stack(&ns, &dir, "measured", "sim-plant/models/sea_bench_hidden_stiction.yaml", 15.0)?;

    // 2. The gap workflow on the bag, from the nominal model.
    let (code, stderr, report) = gap(&dir, "measured", &nominal_model(), &measured)?;
    ensure!(code == Some(0), "tendon gap exit {code:?}: {stderr}");
    let r = report.context("no report.json")?;
    let found = r["found"].as_array().context("found")?;
    let names: Vec<&str> = found.iter().filter_map(|f| f["effect"].as_str()).collect();
    ensure!(names == ["stiction"], "expected exactly stiction to be named, found {names:?}");
    let params = &found[0]["params"];
    let fs = num(&params["static_n"], "static_n")?;
    let fc = num(&params["coulomb_n"], "coulomb_n")?;
    eprintln!(
        "named stiction: F_S {fs:.4} N ({:.3} % off {STATIC_N}), F_C {fc:.4} N ({:.3} % off {COULOMB_N})",
        100.0 * rel_err(fs, STATIC_N),
        100.0 * rel_err(fc, COULOMB_N)
    );
    ensure!(rel_err(fs, STATIC_N) <= 0.15, "static_n {fs} not within 15 % of {STATIC_N}");
    ensure!(rel_err(fc, COULOMB_N) <= 0.15, "coulomb_n {fc} not within 15 % of {COULOMB_N}");
    let augmented = dir.path().join("gap_measured/model.augmented.yaml");
    ensure!(augmented.is_file(), "no model.augmented.yaml");

    // 3. The plant re-run with the augmented model, same excitation.
    let rerun = run_stack(&ns, &dir, "augmented", &augmented.display().to_string(), 15.0)?;

    // 4. Bag 1 vs bag 2, read through the model's bag mapping (the gap's own reader).
    let model = ModelFile::load(&nominal_model())?;
    let r1 = Record::load(&model, &measured)?;
    let r2 = Record::load(&model, &rerun)?;
    ensure!(r1.time == r2.time, "time grids differ: {} vs {} samples", r1.len(), r2.len());
    ensure!(r1.inputs == r2.inputs, "the excitation differs between the runs");
    for (i, o) in model.outputs.iter().enumerate() {
        let stack = metrics::nrmse(&r1.outputs[i], &r2.outputs[i], None);
        let before = num(&r["gap_before"]["nrmse"][&o.name], "gap_before")?;
        let after = num(&r["gap_after"]["nrmse"][&o.name], "gap_after")?;
        eprintln!("{}: NRMSE nominal {before:.5} -> augmented (report) {after:.5}; stack bag 1 vs bag 2 {stack:.6}", o.name);
        ensure!(stack <= after + 1e-3, "{}: stack NRMSE {stack} above the reported gap_after {after} (+1e-3)", o.name);
        ensure!(stack <= 0.5 * before, "{}: stack NRMSE {stack} not at most half of gap_before {before}", o.name);
    }
    eprintln!("whole test: {:.1} s wall", t0.elapsed().as_secs_f64());
    Ok(())
}

#[test]
fn clean_plant_gives_found_empty_and_a_bag_missing_a_mapped_topic_or_field_exits_2() -> Result<()> {
    let _g = serial();
    let dir = TestDir::new("gap_stack_clean")?;
    let ns = Netns::new("gap_stack_clean")?;
    ns.assert_isolated()?;
    let clean = run_stack(&ns, &dir, "clean", "sim-plant/models/sea_bench.yaml", 15.0)?;
    let (code, stderr, report) = gap(&dir, "clean", &nominal_model(), &clean)?;
    ensure!(code == Some(0), "tendon gap exit {code:?}: {stderr}");
    let r = report.context("no report.json")?;
    ensure!(r["found"].as_array().is_some_and(|f| f.is_empty()), "clean data: found {}", r["found"]);

    // The same bag with a model that maps a topic the bag does not have, then a misnamed field.
    let text = std::fs::read_to_string(nominal_model())?;
    for (label, from, to, want) in [
        (
            "missing_topic",
            "topic: /sea/state, field: force_n",
            "topic: /sea/load_cell, field: force_n",
            "topic `/sea/load_cell` is not in the bag",
        ),
        ("missing_field", "field: motor_position_m", "field: motor_pos_m", "has no numeric field `motor_pos_m`"),
    ] {
        ensure!(text.contains(from), "sea_bench.yaml no longer contains {from:?}");
        let bad = dir.path().join(format!("{label}.yaml"));
        std::fs::write(&bad, text.replace(from, to))?;
        let (code, stderr, _) = gap(&dir, label, &bad, &clean)?;
        eprintln!("{label}: exit {code:?}: {}", stderr.trim());
        ensure!(code == Some(2), "{label}: exit {code:?} (want 2): {stderr}");
        ensure!(stderr.contains(want), "{label}: stderr does not say {want:?}: {stderr}");
        ensure!(!stderr.contains("panicked"), "{label}: panicked: {stderr}");
    }
    Ok(())
}

#[test]
fn plant_node_refuses_a_bad_model_file_or_effect_list_with_a_clear_error() -> Result<()> {
    let _g = serial();
    let dir = TestDir::new("gap_stack_bad_model")?;
    let ns = Netns::new("gap_stack_bad_model")?;
    ns.assert_isolated()?;
    let garbage = dir.path().join("garbage.yaml");
    std::fs::write(&garbage, "plant: [this is: not a model\n")?;
    let cases: Vec<(&str, Vec<String>, &str)> = vec![
        ("missing", vec!["model_file:=/nonexistent/model.yaml".into()], "/nonexistent/model.yaml"),
        ("garbage", vec![format!("model_file:={}", garbage.display())], "does not parse"),
        (
            "unknown_effect",
            // Quoted: `-p` values are YAML, and the parameter is the list's text.
            vec![r#"effects:="[{effect: magic_friction, acts_on: x1, params: {force_n: 3.0}}]""#.into()],
            "unknown effect `magic_friction`",
        ),
    ];
    for (label, params, want) in cases {
        let mut cmd = ns.command(bin("plant_simulator"));
        cmd.arg("--ros-args");
        for p in &params {
            cmd.args(["-p", p]);
        }
        let mut p = Proc::spawn(&dir, label, cmd)?;
        let status = p.wait_timeout(Duration::from_secs(60))?;
        let err = p.stderr()?;
        eprintln!("{label}: {status}: {}", err.lines().last().unwrap_or(""));
        ensure!(!status.success(), "{label}: plant_simulator exited 0\n{}", p.tails());
        ensure!(err.contains(want), "{label}: stderr does not say {want:?}\n{}", p.tails());
        ensure!(!err.contains("panicked"), "{label}: panicked\n{}", p.tails());
    }
    Ok(())
}
