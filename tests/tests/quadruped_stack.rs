//! Issue 7 through the stack: the seed 002 quadruped experiments (`quadruped_sweep`,
//! `quadruped_de_fit`, `cpg_gait_switch`) run as `tendon experiment NAME --out DIR` inside a private
//! network namespace; their figures are asserted with numbers. `cpg_gait_switch`: with the paper's
//! α_φ = 1 each switch against its linear two-stage prediction (issue 14), random starts, the
//! `fast_switch` preset (α_φ = 2.55) against issue 7's 1 s / 5 cycles and, with the venv, the
//! pronk → trot switch sent live from rclpy.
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
    // Paper §VI-C: 0.52 m/s. ±25 %: twice the paper's own mean simulation-to-robot error on trot speed
    // and pronk height (12.7 %, §VI-D), for a different model of the same robot.
    let (v, _) = fig(&r, "max_trot_speed_m_per_s")?;
    ensure!((0.52 * 0.75..=0.52 * 1.25).contains(&v), "max trot speed {v} m/s (paper 0.52)");
    let (e, _) = fig(&r, "max_stiffness_effect_pct")?;
    ensure!(e >= 10.0, "stiffness effect {e} %");
    // COT = P/(m g v) with the paper's m = 0.396 kg (§V-C) and P the average positive mechanical servo
    // power (§V-D), recomputed here from the table over the trots that move (> 0.05 m/s).
    let rows = r["data"]["table"].as_array().context("data.table")?;
    let mut best = f64::INFINITY;
    for row in rows.iter().filter(|x| x["gait"] == "trot") {
        let (p, speed) =
            (row["average_positive_power_w"].as_f64().unwrap_or(f64::NAN), row["average_speed_m_per_s"].as_f64().unwrap_or(f64::NAN));
        if speed > 0.05 {
            best = best.min(p / (0.396 * 9.81 * speed));
        }
    }
    let (cot, _) = fig(&r, "best_trot_cot_mechanical")?;
    ensure!((cot - best).abs() <= 1e-9 * best, "best COT {cot}, P/(m g v) from the table {best}");
    // Upper bound: the paper's robot's lowest COT, 3.2, uses the electrical power (5 V × servo
    // current), which exceeds the mechanical power it delivers (servo efficiency < 1). No lower bound
    // without a dissipation ledger in the quadruped plant; P > 0 and v > 0.05 m/s make COT > 0.
    ensure!(cot > 0.0 && cot <= 3.2, "best mechanical COT {cot}, the robot's electrical 3.2");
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

/// Time for a ψ step of `step_rad` through ψ's eq. (6) smoothing (rate `a` = α_p) and the phase
/// locking of linearised eq. (1) (rate `b` = 4 α_φ) to come within `tol_rad`: the test's own root
/// of step · (b e^{−at} − a e^{−bt})/(b − a) = tol (a ≠ b), independent of `cpg::convergence`.
fn predicted_switch_s(step_rad: f64, a: f64, b: f64, tol_rad: f64) -> f64 {
    let remainder = |t: f64| (b * (-a * t).exp() - a * (-b * t).exp()) / (b - a);
    let (mut lo, mut hi) = (0.0, 20.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if step_rad * remainder(mid) > tol_rad {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// Issue 14's CPG targets through the stack: with the paper's α_φ = 1 the pronk → trot switch (Δψ = π)
/// settles within 1.5× the two-stage prediction (α_p = 10, 4 α_φ = 4 /s: 1.163 s) and not before it;
/// every gait pair likewise in process; random starts within 4 s and 5 cycles at 1 Hz; the
/// `fast_switch` preset (α_φ = 2.55) within issue 7's 1 s and 5 cycles at 1–4 Hz, and it is the
/// smallest α_φ that is. With the venv (always under scripts/test.sh) the switch also comes live
/// from rclpy.
#[test]
fn cpg_gait_switch_settles_within_its_prediction_and_fast_switch_within_1s() -> Result<()> {
    let (r, ok) = experiment("cpg_gait_switch", &[])?;
    all_hold(&r, &[])?;
    ensure!(ok, "cpg_gait_switch exited non-zero although every figure holds");
    let tol = 0.05;
    let pred = predicted_switch_s(std::f64::consts::PI, 10.0, 4.0, tol);
    let (pred_fig, _) = fig(&r, "gait_switch_predicted_s_alpha1")?;
    ensure!((pred_fig - pred).abs() <= 1e-3, "experiment predicts {pred_fig} s, this test {pred} s");
    // Two 10 ms CPG ticks of slack below: settling is read on the bag's grid.
    let (t1, _) = fig(&r, "gait_switch_phase_settle_s_alpha1")?;
    ensure!(t1 >= pred - 0.02 && t1 <= 1.5 * pred, "α_φ = 1 switch settled in {t1} s, predicted {pred:.3} s");
    let (ratio, _) = fig(&r, "worst_switch_measured_over_predicted_alpha1")?;
    ensure!((1.0..=1.5).contains(&ratio), "worst measured/predicted {ratio}");
    // The other pairs: Δψ = π/2 (trot ↔ walk) and 3π/2 (pronk ↔ walk).
    for (name, step) in [("switch_trot_to_walk_s_alpha1", 0.5), ("switch_pronk_to_walk_s_alpha1", 1.5)] {
        let p = predicted_switch_s(step * std::f64::consts::PI, 10.0, 4.0, tol);
        let (t, _) = fig(&r, name)?;
        ensure!(t >= p - 0.01 && t <= 1.5 * p, "{name}: {t} s, predicted {p:.3} s");
    }
    let (rs, _) = fig(&r, "random_start_worst_s_alpha1")?;
    ensure!(rs <= 4.0, "random start took {rs} s");
    let (c1, _) = fig(&r, "random_start_worst_cycles_1hz_alpha1")?;
    ensure!(c1 <= 5.0, "α_φ = 1 at 1 Hz: {c1} cycles");
    let (tf, _) = fig(&r, "gait_switch_phase_settle_s_fast_switch")?;
    ensure!(tf <= 1.0, "fast_switch switch settled in {tf} s through the stack");
    let (wf, _) = fig(&r, "worst_switch_any_gait_pair_s_fast_switch")?;
    ensure!(wf <= 1.0, "fast_switch worst pair {wf} s");
    let (cf, _) = fig(&r, "random_start_worst_cycles_1_to_4hz_fast_switch")?;
    ensure!(cf <= 5.0, "fast_switch random start {cf} cycles");
    let (a_min, _) = fig(&r, "smallest_alpha_phi_meeting_issue_7_targets")?;
    ensure!((a_min - 2.55).abs() <= 0.025, "smallest α_φ {a_min}, preset 2.55");
    let (d99, _) = fig(&r, "eq6_duty_factor_99pct_settle_s")?;
    ensure!((d99 - 100f64.ln() / 10.0).abs() <= 0.02, "eq. (6) 99 % in {d99} s");
    // The pronk → trot switch sent live from rclpy (examples/rclpy/cpg_switch_gait.py); the bag shows
    // ψ_pronk before it and ψ_trot after it. From locked pronk the phase differences evolve the same
    // whichever tick the command lands on, so it settles as the scheduled switch, to two ticks.
    let have_venv = repo_root().join(".venv/bin/python3").is_file() || std::env::var_os("TENDON_RCLPY_PYTHON").is_some();
    ensure!(
        have_venv || !tendon_tests::venv_required(),
        "TENDON_REQUIRE_VENV is set but there is no {}",
        repo_root().join(".venv").display()
    );
    if have_venv {
        let (before, _) = fig(&r, "rclpy_pronk_phase_error_before_switch_rad")?;
        let (after, _) = fig(&r, "rclpy_trot_phase_error_from_2s_after_switch_rad")?;
        let (ts, _) = fig(&r, "rclpy_switch_phase_settle_s_alpha1")?;
        eprintln!("rclpy switch: pronk error before {before:.2e} rad, trot error after {after:.4} rad, settled in {ts:.2} s");
        ensure!(before <= tol && after <= tol, "rclpy switch: before {before} rad, after {after} rad");
        ensure!((ts - t1).abs() <= 0.02, "rclpy switch settled in {ts} s, scheduled switch in {t1} s");
    } else {
        eprintln!("skipped the rclpy switch: no venv (scripts/setup-venv.sh)");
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
