//! Issue 7 through the stack: the seed 002 quadruped experiments (`quadruped_sweep`,
//! `quadruped_de_fit`, `cpg_gait_switch`) run as `tendon experiment NAME --out DIR` inside a private
//! network namespace; their figures are asserted with numbers. `cpg_gait_switch` states one figure
//! that does not hold by design (the 1 s phase settling with the paper's α_φ = 1: measured
//! ≈ 1.4 s, explained in the experiment's notes), so that test checks figures, not the exit code.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, Netns, Proc, TestDir};

/// One experiment at a time: they share two cores with the rest of the suite.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const EXPERIMENT_TIMEOUT: Duration = Duration::from_secs(170);

/// Runs `tendon experiment <name>` (with `env`), returns (results.json, exit success); checks plots.
fn experiment(name: &str, env: &[(&str, &str)]) -> Result<(Value, bool)> {
    let _serial = serial();
    let dir = TestDir::new(name)?;
    let ns = Netns::new(name)?;
    ns.assert_isolated()?;
    let out = dir.path().join("out");
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(["experiment", name, "--out"]).arg(&out);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut p = Proc::spawn(&dir, name, cmd)?;
    let status = p.wait_timeout(EXPERIMENT_TIMEOUT)?;
    let text = std::fs::read_to_string(out.join("results.json")).with_context(|| format!("{name}: no results.json; {}", p.tails()))?;
    let results: Value = serde_json::from_str(&text)?;
    let figures = results["figures"].as_array().context("figures")?;
    ensure!(!figures.is_empty(), "{name}: no figures");
    for f in figures {
        eprintln!("{name}: {} = {} {} (target {}) {}", f["name"], f["value"], f["unit"].as_str().unwrap_or(""), f["target"], if f["holds"] == true { "holds" } else { "FAILS" });
    }
    for plot in results["plots"].as_array().context("plots")? {
        let path = out.join(plot.as_str().unwrap_or(""));
        let bytes = std::fs::read(&path).with_context(|| format!("plot {}", path.display()))?;
        ensure!(bytes.starts_with(b"\x89PNG") && bytes.len() > 2000, "{} is not a PNG plot", path.display());
    }
    Ok((results, status.success()))
}

fn fig(r: &Value, name: &str) -> Result<(f64, bool)> {
    let f = r["figures"]
        .as_array()
        .and_then(|fs| fs.iter().find(|f| f["name"] == name))
        .with_context(|| format!("no figure {name:?}"))?;
    Ok((f["value"].as_f64().unwrap_or(f64::NAN), f["holds"] == true))
}

fn all_hold(r: &Value, except: &[&str]) -> Result<()> {
    let failing: Vec<String> = r["figures"]
        .as_array()
        .context("figures")?
        .iter()
        .filter(|f| f["holds"] != true && !except.iter().any(|e| f["name"] == *e))
        .map(|f| format!("{} = {} (target {})", f["name"], f["value"], f["target"]))
        .collect();
    ensure!(failing.is_empty(), "figures that do not hold: {failing:#?}");
    Ok(())
}

#[test]
fn quadruped_sweep_trot_speed_linear_and_stiffness_matters() -> Result<()> {
    // The paper's durations (24 runs, 250 s simulated): ≈ 26 s wall on an idle 2-core machine.
    let (r, ok) = experiment("quadruped_sweep", &[])?;
    all_hold(&r, &[])?;
    ensure!(ok, "quadruped_sweep exited non-zero although every figure holds");
    let (v, _) = fig(&r, "max_trot_speed_m_per_s")?;
    ensure!((0.39..=0.65).contains(&v), "max trot speed {v} m/s (paper 0.52)");
    let (e, _) = fig(&r, "max_stiffness_effect_pct")?;
    ensure!(e >= 10.0, "stiffness effect {e} %");
    let (cot, _) = fig(&r, "best_trot_cot_mechanical")?;
    ensure!(cot > 0.3 && cot <= 3.2, "best COT {cot}");
    Ok(())
}

#[test]
fn quadruped_de_fit_recovers_hidden_damping() -> Result<()> {
    let (r, ok) = experiment("quadruped_de_fit", &[])?;
    all_hold(&r, &[])?;
    ensure!(ok, "quadruped_de_fit exited non-zero although every figure holds");
    let (err, _) = fig(&r, "fitted_damping_error_pct")?;
    ensure!(err <= 10.0, "damping error {err} %");
    let (replay, _) = fig(&r, "replay_vs_stack_end_position_error_m")?;
    ensure!(replay <= 1e-9, "in-process replay differs from the stack by {replay} m");
    Ok(())
}

#[test]
fn cpg_gait_switch_settles_as_measured() -> Result<()> {
    let (r, _) = experiment("cpg_gait_switch", &[])?;
    // The one stated figure that does not hold (see the module doc): asserted as measured.
    let (t1, holds) = fig(&r, "gait_switch_phase_settle_s_alpha1")?;
    ensure!(!holds && (1.03..=1.75).contains(&t1), "α_φ = 1 switch settled in {t1} s");
    all_hold(&r, &["gait_switch_phase_settle_s_alpha1"])?;
    let (t3, _) = fig(&r, "gait_switch_phase_settle_s_alpha3")?;
    ensure!(t3 <= 1.0, "α_φ = 3 switch settled in {t3} s");
    let (d99, _) = fig(&r, "eq6_duty_factor_99pct_settle_s")?;
    ensure!((d99 - 100f64.ln() / 10.0).abs() <= 0.02, "eq. (6) 99 % in {d99} s");
    Ok(())
}
