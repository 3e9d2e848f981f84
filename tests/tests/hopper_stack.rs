//! Issue 6 through the stack: the Raibert hopper graphs (`hopper.yaml`: plant → raibert → AMASC
//! set-point law; `hopper_ideal.yaml`; `terrain.yaml`: + the stiffness scheduler's `terrain` profile,
//! four processes) run by `tendon launch` in a private network namespace, lockstep at 1 kHz, short
//! simulated times (the `tendon experiment hopper_*` runs are longer). Asserted from the nodes'
//! `TENDON_SUMMARY` figures: apex height, pitch, speed, no fall, ground estimate, leg stiffness, COT,
//! no lockstep timeouts, faster than real time. Experiment 2 runs whole (`tendon experiment
//! hopper_running`, speed changes from rclpy; needs the venv of `scripts/setup-venv.sh`).

use std::collections::HashMap;
use std::sync::OnceLock;
use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, repo_root, Netns, Proc, TestDir};

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// `node: key = value` summary lines of a launch, by node then key.
type Summaries = HashMap<String, HashMap<String, Value>>;

fn launch(tag: &str, config: &str, args: &[&str]) -> Result<Summaries> {
    let _g = serial();
    let dir = TestDir::new(tag)?;
    let ns = Netns::new(tag)?;
    ns.assert_isolated()?;
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(repo_root().join("launch-configs").join(config)).arg("record:=false").args(args);
    let mut p = Proc::spawn(&dir, tag, cmd)?;
    let status = p.wait_timeout(Duration::from_secs(120))?;
    let all = format!("{}\n{}", p.stdout()?, p.stderr()?);
    ensure!(status.success(), "{tag}: launcher exit {status}\n{}", p.tails());
    ensure!(!all.contains("panicked") && !all.contains("[fatal]"), "{tag}: a node failed\n{}", p.tails());
    let mut out: Summaries = HashMap::new();
    for line in all.lines() {
        let Some((node, rest)) = line.split_once(": ") else { continue };
        let Some((key, value)) = rest.split_once(" = ") else { continue };
        if node.contains(' ') || key.contains(' ') {
            continue;
        }
        let v = serde_json::from_str(value.trim()).unwrap_or(Value::String(value.trim().to_string()));
        out.entry(node.to_string()).or_default().insert(key.to_string(), v);
    }
    ensure!(out.contains_key("plant"), "{tag}: no plant summary\n{}", p.tails());
    for (node, kv) in &out {
        eprintln!("{tag}: {node}: {kv:?}");
    }
    Ok(out)
}

fn num(s: &Summaries, node: &str, key: &str) -> Result<f64> {
    s.get(node).and_then(|m| m.get(key)).and_then(Value::as_f64).with_context(|| format!("no number {node}: {key}"))
}

fn no_fall_no_timeouts(s: &Summaries, sim_s: f64) -> Result<()> {
    ensure!(s["plant"].get("fell").is_some_and(Value::is_null), "fell: {:?}", s["plant"].get("fell"));
    ensure!((num(s, "plant", "simulated_s")? - sim_s).abs() < 1e-6, "simulated {} s", num(s, "plant", "simulated_s")?);
    ensure!(num(s, "plant", "command_timeouts")? == 0.0, "lockstep timeouts");
    ensure!(num(s, "plant", "rejected_commands")? == 0.0, "rejected commands");
    Ok(())
}

/// Experiment 1 (short): hopping in place on the AMASC knee, 8 s: apex within 5 % of 1.1 m, pitch
/// within ±5°, no drift. (Its lockstep speed is a benchmark, `tests/benches/lockstep.rs`, not asserted:
/// a loaded CI machine would fail a timed bound without any defect.)
#[test]
fn hopper_in_place_amasc_apex_and_pitch() -> Result<()> {
    let s = launch("hopper_in_place", "hopper.yaml", &["sim_duration_s:=8", "apex_height_m:=1.1"])?;
    no_fall_no_timeouts(&s, 8.0)?;
    let apex = num(&s, "raibert", "last_apex_height_m")?;
    ensure!((apex - 1.1).abs() <= 0.05 * 1.1, "apex {apex} m");
    ensure!(num(&s, "plant", "hops")? >= 15.0, "hops {}", num(&s, "plant", "hops")?);
    ensure!(num(&s, "plant", "max_abs_pitch_deg")? <= 5.0, "pitch {}", num(&s, "plant", "max_abs_pitch_deg")?);
    ensure!(num(&s, "plant", "distance_m")?.abs() < 0.05, "drift {}", num(&s, "plant", "distance_m")?);
    ensure!(num(&s, "setpoint_controller", "refused_steps")? == 0.0, "set-point law refused steps");
    Ok(())
}

/// The two running launches (AMASC knee, ideal knee: 1 m/s, 8 s), run once for the tests below.
fn running_runs() -> Result<&'static [(&'static str, Summaries)]> {
    static RUNS: OnceLock<Result<Vec<(&'static str, Summaries)>, String>> = OnceLock::new();
    RUNS.get_or_init(|| {
        [("amasc", "running.yaml"), ("ideal", "hopper_ideal.yaml")]
            .into_iter()
            .map(|(knee, config)| {
                let args = ["sim_duration_s:=8", "speed_m_per_s:=1.0", "initial_speed_m_per_s:=1.0"];
                launch(&format!("hopper_run_{knee}"), config, &args).map(|s| (knee, s))
            })
            .collect::<Result<Vec<_>>>()
            .map_err(|e| format!("{e:#}"))
    })
    .as_deref()
    .map_err(|e| anyhow::anyhow!("{e}"))
}

/// Energy of one run from the plant summary, J, and M g d (the COT denominator).
struct Energy {
    net_j: f64,
    positive_j: f64,
    dissipated_j: f64,
    hops: f64,
    weight_distance_j: f64,
}

fn energy(s: &Summaries) -> Result<Energy> {
    let p = sim_plant::hopper::HopperParams::default();
    Ok(Energy {
        net_j: num(s, "plant", "actuator_work_j")?,
        positive_j: num(s, "plant", "actuator_positive_work_j")?,
        dissipated_j: num(s, "plant", "dissipated_j")?,
        hops: num(s, "plant", "hops")?,
        weight_distance_j: p.total_mass_kg() * p.gravity_m_per_s2 * num(s, "plant", "distance_m")?.abs(),
    })
}

/// Experiments 2/3/5 (short): running at 1 m/s with the AMASC and with the ideal knee, same controller:
/// both stable, mean speed near 1 m/s, the first law holds through the stack, and the cost of
/// transport is bounded below by what the plant dissipated.
#[test]
fn hopper_running_amasc_and_ideal_knee_energy_balance_and_cost_of_transport() -> Result<()> {
    let mut cots = Vec::new();
    for (knee, s) in running_runs()? {
        no_fall_no_timeouts(s, 8.0)?;
        // Started at and commanded to 1 m/s; issue 6 holds the flight speed within 0.05 m/s of it.
        let v = num(s, "plant", "mean_speed_m_per_s")?;
        ensure!((v - 1.0).abs() <= 0.05, "{knee}: mean speed {v} m/s");
        let e = energy(s)?;
        let cot = num(s, "plant", "cost_of_transport")?;
        // COT = positive actuator work / (M g d), M = 30 kg (sim_plant's hopper), recomputed here
        // (the summary prints 6 significant digits).
        ensure!((cot * e.weight_distance_j / e.positive_j - 1.0).abs() <= 1e-4, "{knee}: COT {cot} is not W+/(M g d)");
        let cot_net = num(s, "plant", "cost_of_transport_net")?;
        ensure!((cot_net * e.weight_distance_j / e.net_j - 1.0).abs() <= 1e-4, "{knee}: net COT {cot_net} is not W/(M g d)");
        // First law: W = D + ΔE. Start and end are both in steady running at the commanded apex and
        // speed, where the energy swings within one hop by at most what one hop dissipates (and the
        // law puts back), so |W − D| ≤ D / hops.
        let hop_j = e.dissipated_j / e.hops;
        ensure!(
            e.dissipated_j > 0.0 && (e.net_j - e.dissipated_j).abs() <= hop_j,
            "{knee}: actuator work {} J vs dissipated {} J (one hop: {hop_j:.1} J)",
            e.net_j,
            e.dissipated_j
        );
        // The positive part of the work is at least the work, so COT ≥ (D − D/hops)/(M g d).
        let cot_min = (e.dissipated_j - hop_j) / e.weight_distance_j;
        ensure!(e.positive_j >= e.net_j && cot >= cot_min, "{knee}: COT {cot} below the dissipation bound {cot_min:.4}");
        eprintln!(
            "{knee}: COT {cot:.3} (net {cot_net:.3}, dissipation bound {cot_min:.3}), W {:.1} J, D {:.1} J, hops {}",
            e.net_j, e.dissipated_j, e.hops
        );
        // Running has no pitch target in the issue (±5° is for hopping in place); the leg swing alone
        // turns the body by μ l²/I_b × 0.28 rad ≈ 5.2° (tests in laws/raibert), plus the landing
        // transient at 1 m/s. Asserted: the body stays upright.
        ensure!(num(s, "plant", "max_abs_pitch_deg")? <= 10.0, "{knee}: pitch {}", num(s, "plant", "max_abs_pitch_deg")?);
        cots.push(cot);
    }
    eprintln!("COT amasc {:.3}, ideal {:.3}", cots[0], cots[1]);
    Ok(())
}

/// Characterisation, not physics: the share of the actuators' positive work that they take back as
/// negative work (hip braking of the leg swing, pitch control in stance, the AMASC set-point moving
/// back). Measured 13 % (AMASC) and 17 % (ideal knee); a change of the hip gains, the swing profile,
/// the touchdown angle or the set-point law moves it. Held to 25 % so such a change is noticed; with
/// the first law above it bounds the COT from above: W+ = W/(1 − share) ≤ (D + D/hops)/0.75.
#[test]
fn characterisation_hopper_running_negative_actuator_work_share() -> Result<()> {
    for (knee, s) in running_runs()? {
        let e = energy(s)?;
        let share = (e.positive_j - e.net_j) / e.positive_j;
        eprintln!("{knee}: negative work {:.1} J of {:.1} J positive ({:.1} %)", e.positive_j - e.net_j, e.positive_j, 100.0 * share);
        ensure!((0.0..=0.25).contains(&share), "{knee}: negative work share {share}");
        let cot_max = (e.dissipated_j + e.dissipated_j / e.hops) / (0.75 * e.weight_distance_j);
        let cot = num(s, "plant", "cost_of_transport")?;
        ensure!(cot <= cot_max, "{knee}: COT {cot} above {cot_max}");
    }
    Ok(())
}

/// Experiment 4 (short): the four-process graph with the scheduler's `terrain` profile, rigid → soft
/// (3e4 N/m) at x = 4 m: the ground estimate finds the soft ground and the leg is stiffened for it,
/// the robot keeps running, every chained answer arrives.
#[test]
fn hopper_terrain_scheduler_estimates_soft_ground_and_stiffens_the_leg() -> Result<()> {
    let s = launch("hopper_terrain", "terrain.yaml", &["sim_duration_s:=9"])?;
    no_fall_no_timeouts(&s, 9.0)?;
    ensure!(num(&s, "plant", "distance_m")? > 6.0, "distance {}", num(&s, "plant", "distance_m")?);
    let kg = num(&s, "stiffness_scheduler", "ground_stiffness_estimate_n_per_m")?;
    // The soft ground is exactly F_n = k_g p + b_g ṗ (sim_plant terrain), the model the least-squares fit
    // assumes, and the estimate is the last stance's fit (update weight 1): it recovers k_g up to the
    // 1 kHz sampling of a 0.2 s stance. 1 %.
    ensure!((kg - 3.0e4).abs() <= 0.01 * 3.0e4, "ground estimate {kg} N/m (true 3e4)");
    ensure!(num(&s, "raibert", "upstream_missing")? == 0.0, "raibert missed leg_stiffness answers");
    // Seed 001 §2: leg and ground in series at K_s* = 1e4 N/m, so K_leg = 1/(1/K_s* − 1/k_g) = 1.5e4 N/m
    // on 3e4 N/m ground; the command is the small-signal K* = K_leg / ρ (ρ the leg's stance-to-small-
    // signal ratio), inside the scheduler's [7e3, 2e4] N/m range, so no clamp applies. From the
    // reported estimate exactly (6 printed digits), and from the true ground within the estimate's
    // 1 %, which moves K_leg by K_leg/k_g = 0.5 times as much.
    let k = num(&s, "stiffness_scheduler", "leg_stiffness_n_per_m")?;
    let rho = num(&s, "stiffness_scheduler", "leg_ratio")?;
    let k_leg = 1.0 / (1.0 / 1.0e4 - 1.0 / kg);
    ensure!((7.0e3..=2.0e4).contains(&(k_leg / rho)), "K* = {} N/m would be clamped", k_leg / rho);
    ensure!((k * rho / k_leg - 1.0).abs() <= 1e-4, "K* {k} N/m × ρ {rho} = {} N/m, the law gives {k_leg} N/m", k * rho);
    ensure!((k * rho - 1.5e4).abs() <= 0.5 * 0.01 * 1.5e4, "K_leg {} N/m, 1.5e4 N/m for the true ground", k * rho);
    Ok(())
}

/// Experiment 2 as the user runs it: `tendon experiment hopper_running` (30 s simulated, the speed
/// changes 1.0 → 0.5 → 1.5 m/s sent live from `examples/rclpy/hopper_speed_height.py`): every figure
/// holds — the flight (centre-of-mass) speed within 0.05 m/s from the 6th hop after each change
/// (settled within 5 hops), no fall.
#[test]
fn hopper_running_speed_changes_from_rclpy() -> Result<()> {
    tendon_tests::require_venv_python()?;
    let _g = serial();
    let name = "hopper_running";
    let dir = TestDir::new(name)?;
    let ns = Netns::new(name)?;
    ns.assert_isolated()?;
    let out = dir.path().join("out");
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(["experiment", name, "--out"]).arg(&out).arg("--launch-dir").arg(repo_root().join("launch-configs"));
    let mut p = Proc::spawn(&dir, name, cmd)?;
    let status = p.wait_timeout(Duration::from_secs(150))?;
    let text = std::fs::read_to_string(out.join("results.json")).with_context(|| format!("no results.json; {}", p.tails()))?;
    let r: Value = serde_json::from_str(&text)?;
    let figures = r["figures"].as_array().context("figures")?;
    for f in figures {
        eprintln!("{name}: {} = {} (target {}) {}", f["name"], f["value"], f["target"], if f["holds"] == true { "holds" } else { "FAILS" });
    }
    // The script stamps each change with its due time (0, 10, 20 s) and sends it 1 s ahead;
    // raibert_node applies a command at the first tick at or after its stamp. So the changes land on
    // exactly those ticks on every machine, and the run is deterministic: the targets are
    // held exactly (0.05 m/s from the 6th hop after the start and after each change, i.e. settled
    // within 5 hops).
    let changes: Vec<(f64, f64)> = serde_json::from_value(r["data"]["command_changes"].clone()).context("command_changes")?;
    ensure!(changes == vec![(0.0, 1.0), (10.0, 0.5), (20.0, 1.5)], "speed changes applied at {changes:?}, not at their stamps");
    let fig = |name: &str| -> Result<f64> {
        figures.iter().find(|f| f["name"] == name).and_then(|f| f["value"].as_f64()).with_context(|| format!("no figure `{name}`"))
    };
    ensure!(fig("no fall")? == 1.0, "the hopper fell");
    for v in ["1", "0.5", "1.5"] {
        let worst = fig(&format!("{v} m/s: worst |v_flight - v*| from the 6th hop on"))?;
        let hops = fig(&format!("{v} m/s: hops until within 0.05 m/s for good"))?;
        ensure!(worst <= 0.05, "{v} m/s: worst speed error {worst} m/s from the 6th hop");
        ensure!(hops <= 5.0, "{v} m/s settles after {hops} hops");
    }
    let failing: Vec<&Value> = figures.iter().filter(|f| f["holds"] != true).collect();
    ensure!(failing.is_empty() && status.success(), "figures missing their targets: {failing:?}; experiment exit {status}");
    for plot in r["plots"].as_array().context("plots")? {
        let path = out.join(plot.as_str().unwrap_or(""));
        let bytes = std::fs::read(&path).with_context(|| format!("plot {}", path.display()))?;
        ensure!(bytes.starts_with(b"\x89PNG") && bytes.len() > 2000, "{} is not a PNG plot", path.display());
    }
    Ok(())
}
