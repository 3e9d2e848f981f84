//! Issue 7 through the stack: the seed 002 quadruped experiments (`quadruped_sweep`,
//! `quadruped_de_fit`, `cpg_gait_switch`) run as `tendon experiment NAME --out DIR` inside a private
//! network namespace; their figures are asserted with numbers. `cpg_gait_switch` states three figures
//! that do not hold with the paper's α_φ = 1 (a switch within 1 s: 1.35 s, worst gait pair 1.69 s;
//! random-start convergence within 5 cycles at 4 Hz: 12.6), asserted as measured, plus the smallest
//! α_φ meeting both (2.55) and, with the venv, the pronk → trot switch sent live from rclpy.
//! `quadruped_stiffness_schedule`: the scheduler's `frequency` profile against the fixed variants.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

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
        eprintln!(
            "{name}: {} = {} {} (target {}) {}",
            f["name"],
            f["value"],
            f["unit"].as_str().unwrap_or(""),
            f["target"],
            if f["holds"] == true { "holds" } else { "FAILS" }
        );
    }
    for plot in results["plots"].as_array().context("plots")? {
        let path = out.join(plot.as_str().unwrap_or(""));
        let bytes = std::fs::read(&path).with_context(|| format!("plot {}", path.display()))?;
        ensure!(bytes.starts_with(b"\x89PNG") && bytes.len() > 2000, "{} is not a PNG plot", path.display());
    }
    Ok((results, status.success()))
}

fn fig(r: &Value, name: &str) -> Result<(f64, bool)> {
    let f = r["figures"].as_array().and_then(|fs| fs.iter().find(|f| f["name"] == name)).with_context(|| format!("no figure {name:?}"))?;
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
    // The stated figures that do not hold with the paper's α_φ = 1 (see the module doc): asserted as measured.
    let stated = ["gait_switch_phase_settle_s_alpha1", "worst_switch_any_gait_pair_s_alpha1", "random_start_worst_cycles_4hz_alpha1"];
    let (t1, holds) = fig(&r, "gait_switch_phase_settle_s_alpha1")?;
    ensure!(!holds && (1.03..=1.75).contains(&t1), "α_φ = 1 switch settled in {t1} s");
    let (w1, _) = fig(&r, "worst_switch_any_gait_pair_s_alpha1")?;
    ensure!((1.03..=1.75).contains(&w1), "α_φ = 1 worst switch {w1} s");
    let (c4, _) = fig(&r, "random_start_worst_cycles_4hz_alpha1")?;
    ensure!(c4 > 5.0, "α_φ = 1 at 4 Hz converged within {c4} cycles: the 5-cycle claim would hold");
    all_hold(&r, &stated)?;
    let (c1, _) = fig(&r, "random_start_worst_cycles_1hz_alpha1")?;
    ensure!(c1 <= 5.0, "α_φ = 1 at 1 Hz: {c1} cycles");
    // The smallest α_φ meeting both targets (measured 2.55) meets them through the stack too.
    let (a_min, _) = fig(&r, "smallest_alpha_phi_meeting_both_targets")?;
    ensure!((2.0..=3.2).contains(&a_min), "smallest α_φ {a_min}");
    let (tm, _) = fig(&r, "gait_switch_phase_settle_s_alpha_min")?;
    ensure!(tm <= 1.0, "α_φ = {a_min} switch settled in {tm} s");
    let (d99, _) = fig(&r, "eq6_duty_factor_99pct_settle_s")?;
    ensure!((d99 - 100f64.ln() / 10.0).abs() <= 0.02, "eq. (6) 99 % in {d99} s");
    // With the project's venv the pronk -> trot switch also comes live from rclpy
    // (examples/rclpy/cpg_switch_gait.py); the bag shows ψ_pronk before it and ψ_trot after it.
    if repo_root().join(".venv/bin/python3").is_file() || std::env::var_os("TENDON_RCLPY_PYTHON").is_some() {
        let (before, _) = fig(&r, "rclpy_pronk_phase_error_before_switch_rad")?;
        let (after, _) = fig(&r, "rclpy_trot_phase_error_from_2s_after_switch_rad")?;
        let (ts, _) = fig(&r, "rclpy_switch_phase_settle_s_alpha1")?;
        eprintln!("rclpy switch: pronk error before {before:.2e} rad, trot error after {after:.4} rad, settled in {ts:.2} s");
        ensure!(before <= 0.05 && after <= 0.05, "rclpy switch: before {before} rad, after {after} rad");
        ensure!((ts - t1).abs() <= 0.1, "rclpy switch settled in {ts} s, scheduled switch in {t1} s");
    }
    Ok(())
}

/// Issue 7, stiffness scheduling: trot 4 → 3 Hz with the scheduler's `frequency` profile picking
/// the leg variant from the sweep table (S3 → S1); after the change the speed matches the fastest
/// fixed variant at 3 Hz (measured 0.436 vs S1 0.439 m/s; keeping S3 gives 0.259).
#[test]
fn quadruped_stiffness_schedule_matches_best_fixed_variant() -> Result<()> {
    let (r, ok) = experiment("quadruped_stiffness_schedule", &[])?;
    all_hold(&r, &[])?;
    ensure!(ok, "quadruped_stiffness_schedule exited non-zero although every figure holds");
    let (e, _) = fig(&r, "scheduled_speed_after_vs_best_fixed_rel_error")?;
    ensure!(e <= 0.10, "scheduled speed differs from the best fixed variant's by {:.1} %", 100.0 * e);
    let (gain, _) = fig(&r, "scheduled_gain_over_keeping_s3_pct")?;
    ensure!(gain >= 10.0, "scheduling gained only {gain:.1} % over keeping S3");
    let (d, _) = fig(&r, "leg_change_after_frequency_change_s")?;
    ensure!(d <= 1.0, "legs changed {d} s after the frequency change");
    let changes = r["data"]["plant_leg_changes"].as_array().context("plant_leg_changes")?;
    ensure!(changes.len() == 4 && changes.iter().all(|c| c["variant"] == "S1"), "leg changes {changes:?}");
    Ok(())
}
