//! Seed 002 experiments (issue 7): the 400 g quadruped with tunable laminate legs, run through the
//! stack (`cpg_node` + `quadruped_plant` in lockstep, recorded) and analysed from the bags.
//!
//! - `quadruped_sweep` (§V-B, §V-C, Figs. 9–11): pronk and trot at 1–4 Hz for S1, S2, S3 with Table I,
//!   runs of the paper's durations (20, 10, 6.67, 5 s); average speed, peak body height, COT = P/(m g v)
//!   with P the average positive mechanical servo power (§V-D's simulation metric); linear fit of trot
//!   speed vs frequency; the stiffness effect; comparison with the paper's 0.52 m/s and COT 3.2.
//! - `quadruped_de_fit` (§V-D): differential evolution recovers a hidden leg damping from "measured"
//!   runs. The CPG is open loop (no sensory feedback, §III), so the recorded joint commands drive every
//!   candidate simulation in-process; the stack run is the measurement.
//! - `cpg_gait_switch` (§III): a pronk → trot switch while running; phase settling, eq. (6) settling,
//!   and the gait diagram (commanded stance and actual foot contact) from the bag.

use std::f64::consts::{PI, TAU};

use anyhow::{bail, Context as _};
use sim_plant::optimize::{minimize, DeParams};
use sim_plant::quadruped::{
    linear_fit, run_metrics, LegVariant, QuadrupedInput, QuadrupedParams, QuadrupedPlant, RunMetrics, RunSample,
};
use tendon_msgs::{
    msg::{CpgState, QuadrupedState},
    sensor_msgs::msg::JointState,
    time_to_ns,
};

use super::{Chart, Ctx, Experiment, Results, Series, StackRun, Target};

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "quadruped_sweep",
        issue: 7,
        about: "seed 002 Figs. 9-11: pronk/trot 1-4 Hz x S1/S2/S3 (Table I): speed, peak height, COT, speed-vs-f fit",
        run: sweep,
    },
    Experiment {
        name: "quadruped_de_fit",
        issue: 7,
        about: "seed 002 §V-D: differential evolution recovers a hidden leg damping from measured runs (within 10 %)",
        run: de_fit,
    },
    Experiment {
        name: "cpg_gait_switch",
        issue: 7,
        about: "seed 002 §III: CPG pronk -> trot switch while running; settling times, gait diagram from the bag",
        run: gait_switch,
    },
];

const MASS_KG: f64 = 0.396;
const G: f64 = 9.81;
const FREQS: [f64; 4] = [1.0, 2.0, 3.0, 4.0];

fn t_s(h: &tendon_msgs::std_msgs::msg::Header) -> f64 {
    time_to_ns(&h.stamp) as f64 * 1e-9
}

fn samples(states: &[QuadrupedState]) -> Vec<RunSample> {
    states
        .iter()
        .map(|s| RunSample {
            time_s: t_s(&s.header),
            body_x_m: s.body_x_m,
            body_z_m: s.body_z_m,
            positive_servo_work_j: s.positive_servo_work_j,
        })
        .collect()
}

fn metrics_of(run: &StackRun, f_hz: f64) -> anyhow::Result<(RunMetrics, f64)> {
    let states: Vec<QuadrupedState> = run.messages("/quadruped/state")?;
    let standing = states.first().map(|s| s.body_z_m).context("no /quadruped/state in the bag")?;
    let m = run_metrics(&samples(&states), f_hz, MASS_KG, G).context("run too short for metrics")?;
    Ok((m, standing))
}

fn variant_name(v: LegVariant) -> &'static str {
    v.label()
}

/// Paper's run duration for f: 20, 10, 6.67, 5 s (the same number of cycles).
fn paper_duration_s(f_hz: f64) -> f64 {
    ((20.0 / f_hz) * 100.0).round() / 100.0
}

#[derive(Debug, Clone, serde::Serialize)]
struct Row {
    variant: &'static str,
    gait: &'static str,
    frequency_hz: f64,
    duration_s: f64,
    average_speed_m_per_s: f64,
    mean_peak_height_m: f64,
    standing_height_m: f64,
    average_positive_power_w: f64,
    cost_of_transport: Option<f64>,
}

fn sweep(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("quadruped_sweep");
    let duration_scale: f64 = std::env::var("TENDON_QUADRUPED_DURATION_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    if !(duration_scale > 0.0 && duration_scale <= 1.0) {
        bail!("TENDON_QUADRUPED_DURATION_SCALE must be in (0, 1], got {duration_scale}");
    }
    let mut rows: Vec<Row> = Vec::new();
    let mut speeds_x: Vec<f64> = Vec::new();
    let wall0 = std::time::Instant::now();
    for v in LegVariant::ALL {
        for gait in ["pronk", "trot"] {
            for f in FREQS {
                let dur = paper_duration_s(f) * duration_scale;
                let label = format!("{gait}_{}_{}hz", variant_name(v), f as u32);
                let run = ctx.launch(
                    &label,
                    &format!("quadruped_{gait}.yaml"),
                    &[("legs", variant_name(v).into()), ("frequency_hz", format!("{f:.1}")), ("sim_duration_s", format!("{dur}"))],
                    &[],
                )?;
                let (m, standing) = metrics_of(&run, f)?;
                if let Some(x) = run.summary("plant").and_then(|s| s["lockstep_speed_x_realtime"].as_f64()) {
                    speeds_x.push(x);
                }
                rows.push(Row {
                    variant: variant_name(v),
                    gait,
                    frequency_hz: f,
                    duration_s: m.duration_s,
                    average_speed_m_per_s: m.average_speed_m_per_s,
                    mean_peak_height_m: m.mean_peak_height_m,
                    standing_height_m: standing,
                    average_positive_power_w: m.average_positive_power_w,
                    cost_of_transport: m.cost_of_transport.is_finite().then_some(m.cost_of_transport),
                });
            }
        }
    }
    let wall = wall0.elapsed().as_secs_f64();
    let sim: f64 = rows.iter().map(|x| x.duration_s).sum();
    r.note(format!(
        "{} stack runs (cpg_node + quadruped_plant, lockstep, recorded), {sim:.1} s simulated in {wall:.1} s wall{}",
        rows.len(),
        if duration_scale < 1.0 { format!("; durations scaled by {duration_scale} (TENDON_QUADRUPED_DURATION_SCALE)") } else { "; the paper's durations".into() }
    ));
    speeds_x.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (speeds_x.first(), speeds_x.last()) {
        let median = speeds_x[speeds_x.len() / 2];
        r.note(format!("lockstep speed of cpg_node + quadruped_plant (2 processes, recorded): median {median:.1}x real time, range {lo:.1}-{hi:.1}x"));
        r.data("lockstep_speed_x_realtime", serde_json::json!({"median": median, "min": lo, "max": hi}));
    }
    let get = |v: &str, gait: &str, f: f64| rows.iter().find(|x| x.variant == v && x.gait == gait && x.frequency_hz == f);

    // Trot speed vs frequency: nearly linear (paper, §VI-C).
    let mut max_speed: (f64, String) = (f64::NEG_INFINITY, String::new());
    let mut best_cot: (f64, String) = (f64::INFINITY, String::new());
    for v in LegVariant::ALL {
        let pts: Vec<(f64, f64)> = FREQS.iter().filter_map(|&f| get(v.label(), "trot", f).map(|x| (f, x.average_speed_m_per_s))).collect();
        if let Some(fit) = linear_fit(&pts) {
            r.check(&format!("trot_speed_fit_r2_{}", v.label()), fit.r_squared, "", Target::AtLeast(0.8));
            r.check(&format!("trot_speed_fit_slope_{}", v.label()), fit.slope, "m/s per Hz", Target::AtLeast(0.0));
            r.data(&format!("trot_speed_fit_{}", v.label()), serde_json::json!({"slope_m_per_s_per_hz": fit.slope, "intercept_m_per_s": fit.intercept, "r_squared": fit.r_squared}));
        }
        for &(f, s) in &pts {
            if s > max_speed.0 {
                max_speed = (s, format!("{} {f} Hz", v.label()));
            }
        }
        for f in FREQS {
            if let Some(c) = get(v.label(), "trot", f).and_then(|x| x.cost_of_transport) {
                if c < best_cot.0 && get(v.label(), "trot", f).is_some_and(|x| x.average_speed_m_per_s > 0.05) {
                    best_cot = (c, format!("{} {f} Hz", v.label()));
                }
            }
        }
    }
    r.check("max_trot_speed_m_per_s", max_speed.0, "m/s", Target::WithinRel { center: 0.52, rel: 0.25 });
    r.note(format!("fastest trot {} ({:.3} m/s); the paper's robot: 0.52 m/s (4.4 body lengths/s)", max_speed.1, max_speed.0));
    // Mechanical positive power (simulation metric) is below the electrical power the robot's 3.2 uses.
    r.check("best_trot_cot_mechanical", best_cot.0, "", Target::AtMost(3.2));
    r.note(format!(
        "lowest trot COT {} = {:.2} (mechanical, positive servo power); the paper's 3.2 is the robot's electrical COT (5 V x current), \
         which includes motor and driver losses, so the simulated COT must lie below it (the paper's Fig. 11 uses different scales too)",
        best_cot.1, best_cot.0
    ));

    // Stiffness effect: at some frequency, speed or COT changes by >= 10 % between variants.
    let spread = |vals: Vec<f64>| {
        let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        if lo > 0.0 {
            100.0 * (hi - lo) / lo
        } else {
            f64::NAN
        }
    };
    let mut best_effect: (f64, f64) = (f64::NEG_INFINITY, 0.0);
    let mut effects = serde_json::Map::new();
    for f in FREQS {
        let speeds: Vec<f64> = LegVariant::ALL.iter().filter_map(|v| get(v.label(), "trot", f).map(|x| x.average_speed_m_per_s)).collect();
        let cots: Vec<f64> = LegVariant::ALL.iter().filter_map(|v| get(v.label(), "trot", f).and_then(|x| x.cost_of_transport)).collect();
        let (s, c) = (spread(speeds), spread(cots));
        effects.insert(format!("{f}hz"), serde_json::json!({"speed_pct": s, "cot_pct": c}));
        let e = s.max(c);
        if e > best_effect.0 {
            best_effect = (e, f);
        }
        if f == 4.0 {
            r.check("stiffness_effect_trot_4hz_speed_pct", s, "%", Target::AtLeast(10.0));
            r.note(format!("at 4 Hz the paper's robot: best leg 37.1 % faster and 62.0 % lower COT than the worst; here speed {s:.1} %, COT {c:.1} %"));
        }
    }
    r.data("stiffness_effect_by_frequency", serde_json::Value::Object(effects));
    r.check("max_stiffness_effect_pct", best_effect.0, "%", Target::AtLeast(10.0));

    // Pronking: S1 resonates at 3 Hz (paper, Fig. 9); at 4 Hz the knee servo cannot keep up.
    if let (Some(p3), Some(p4)) = (get("S1", "pronk", 3.0), get("S1", "pronk", 4.0)) {
        r.check("pronk_s1_3hz_height_gain_m", p3.mean_peak_height_m - p3.standing_height_m, "m", Target::AtLeast(0.002));
        r.check("pronk_s1_4hz_height_gain_m", p4.mean_peak_height_m - p4.standing_height_m, "m", Target::AtMost(p3.mean_peak_height_m - p3.standing_height_m));
    }
    // Best variant per trot frequency (the paper: it changes with frequency) — the stiffness schedule's input.
    let mut best_by_f = Vec::new();
    for f in FREQS {
        let best = LegVariant::ALL
            .iter()
            .filter_map(|v| get(v.label(), "trot", f).map(|x| (v.label(), x.average_speed_m_per_s)))
            .fold(("", f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        best_by_f.push(serde_json::json!({"frequency_hz": f, "fastest_variant": best.0, "speed_m_per_s": best.1}));
    }
    let distinct: std::collections::BTreeSet<String> = best_by_f.iter().filter_map(|b| b["fastest_variant"].as_str().map(String::from)).collect();
    r.figure("fastest_variant_changes_with_frequency", distinct.len() as f64, "variants", "> 1 (paper §VI-C)", distinct.len() > 1);
    r.data("fastest_trot_variant_by_frequency", serde_json::Value::Array(best_by_f));
    r.data("table", serde_json::to_value(&rows)?);
    std::fs::write(ctx.out.join("sweep_table.json"), serde_json::to_string_pretty(&rows)?).context("sweep_table.json")?;

    // Plots: trot speed, trot COT, pronk peak height vs frequency, per variant.
    let series = |gait: &str, f: &dyn Fn(&Row) -> Option<f64>| -> Vec<Series> {
        LegVariant::ALL
            .iter()
            .map(|v| Series::line(v.label(), FREQS.iter().filter_map(|&fr| get(v.label(), gait, fr).and_then(|x| f(x).map(|y| (fr, y)))).collect()))
            .collect()
    };
    let mut speed = Chart::new("Trot: average speed (seed 002 Fig. 10, simulation)", "gait frequency (Hz)", "speed (m/s)");
    for s in series("trot", &|x| Some(x.average_speed_m_per_s)) {
        speed = speed.with(s);
    }
    speed = speed.with(Series::reference("paper max 0.52 m/s", vec![(1.0, 0.52), (4.0, 0.52)]));
    let mut cot = Chart::new("Trot: COT = P+/(m g v), mechanical (Fig. 11)", "gait frequency (Hz)", "COT");
    for s in series("trot", &|x| x.cost_of_transport) {
        cot = cot.with(s);
    }
    let mut height = Chart::new("Pronk: mean peak hip height (Fig. 9)", "gait frequency (Hz)", "height (m)");
    for s in series("pronk", &|x| Some(x.mean_peak_height_m)) {
        height = height.with(s);
    }
    ctx.plot(&mut r, "quadruped_sweep.png", &[speed, cot, height])?;
    Ok(r)
}

/// Everything needed to replay a recorded run in-process.
struct Measured {
    f_hz: f64,
    commands: Vec<[f64; 8]>,
    metrics: RunMetrics,
    end_x_m: f64,
}

fn commands_of(js: &[JointState]) -> anyhow::Result<Vec<[f64; 8]>> {
    const NAMES: [&str; 8] = ["fl_hip", "fr_hip", "rl_hip", "rr_hip", "fl_knee", "fr_knee", "rl_knee", "rr_knee"];
    js.iter()
        .map(|c| {
            let mut out = [0.0; 8];
            if c.position.len() != 8 {
                bail!("joint_command with {} positions", c.position.len());
            }
            for (k, x) in c.position.iter().enumerate() {
                let j = match c.name.get(k) {
                    Some(n) => NAMES.iter().position(|m| m == n).with_context(|| format!("unknown joint {n}"))?,
                    None => k,
                };
                out[j] = *x;
            }
            Ok(out)
        })
        .collect()
}

/// Replays `commands` (one per 10 ms tick) on a plant started as the node starts it; metrics as from a bag.
fn replay(params: QuadrupedParams, initial: &[f64; 8], commands: &[[f64; 8]], f_hz: f64) -> Option<(RunMetrics, f64)> {
    let mut plant = QuadrupedPlant::settled(params, initial, 0.5).ok()?;
    let mut input = QuadrupedInput { joint_commands_rad: *initial, external_force_n: [0.0; 2] };
    let mut out = Vec::with_capacity(commands.len() + 1);
    let steps = (0.01 / params.time_step_s).round() as usize;
    let sample = |p: &QuadrupedPlant, k: usize| {
        let s = p.state();
        RunSample { time_s: k as f64 * 0.01, body_x_m: s.body_x_m, body_z_m: s.body_z_m, positive_servo_work_j: s.positive_servo_work_j }
    };
    for (k, c) in commands.iter().enumerate() {
        out.push(sample(&plant, k));
        input.joint_commands_rad = *c;
        for _ in 0..steps {
            plant.step(&input).ok()?;
        }
    }
    out.push(sample(&plant, commands.len()));
    let end_x = plant.state().body_x_m;
    Some((run_metrics(&out, f_hz, MASS_KG, G)?, end_x))
}

fn de_fit(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("quadruped_de_fit");
    let hidden = 0.004; // N m s/rad on both knee springs of S1; unknown to the fit
    let base = QuadrupedParams::with_variant(LegVariant::S1);
    let mut spring_params: Vec<(&str, &str, String)> = vec![("plant", "leg_variant", "custom".into())];
    let s = base.springs;
    let fields = [
        ("quadruped.springs.series_stiffness_nm_per_rad", s.series_stiffness_nm_per_rad),
        ("quadruped.springs.series_damping_nm_s_per_rad", hidden),
        ("quadruped.springs.parallel_initial_stiffness_nm_per_rad", s.parallel_initial_stiffness_nm_per_rad),
        ("quadruped.springs.parallel_final_stiffness_nm_per_rad", s.parallel_final_stiffness_nm_per_rad),
        ("quadruped.springs.parallel_transition_rad", s.parallel_transition_rad),
        ("quadruped.springs.parallel_damping_nm_s_per_rad", hidden),
    ];
    for (k, v) in fields {
        spring_params.push(("plant", k, format!("{v:?}")));
    }
    // The "measured" runs: pronk 3 Hz (peak height) and trot 3 and 4 Hz (speed), 3 s each.
    let runs = [("pronk", 3.0, [0.1, 0.1, -0.1, -0.1, -0.5, -0.5, -0.5, -0.5]), ("trot", 3.0, [0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0]), ("trot", 4.0, [0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0])];
    let mut measured = Vec::new();
    for (gait, f, init) in runs {
        let run = ctx.launch(
            &format!("measured_{gait}_{}hz", f as u32),
            &format!("quadruped_{gait}.yaml"),
            &[("legs", "S1".into()), ("frequency_hz", format!("{f:.1}")), ("sim_duration_s", "3.0".into())],
            &spring_params,
        )?;
        let states: Vec<QuadrupedState> = run.messages("/quadruped/state")?;
        let metrics = run_metrics(&samples(&states), f, MASS_KG, G).context("measured run too short")?;
        let js: Vec<JointState> = run.messages("/quadruped/joint_command")?;
        let n_ticks = states.len().saturating_sub(1);
        let mut commands = commands_of(&js)?;
        commands.truncate(n_ticks);
        if commands.len() != n_ticks {
            bail!("{gait} {f} Hz: {} commands for {n_ticks} ticks", commands.len());
        }
        let end_x_m = states.last().map(|s| s.body_x_m).unwrap_or(0.0);
        measured.push((Measured { f_hz: f, commands, metrics, end_x_m }, gait, init));
    }
    // Sanity: the in-process replay at the hidden value reproduces the stack run.
    let with_damping = |c: f64| {
        let mut p = base;
        p.springs.series_damping_nm_s_per_rad = c;
        p.springs.parallel_damping_nm_s_per_rad = c;
        p
    };
    let mut replay_err: f64 = 0.0;
    for (m, _, init) in &measured {
        let (_, end_x) = replay(with_damping(hidden), init, &m.commands, m.f_hz).context("replay failed")?;
        replay_err = replay_err.max((end_x - m.end_x_m).abs());
    }
    r.check("replay_vs_stack_end_position_error_m", replay_err, "m", Target::AtMost(1e-9));

    // Cost: the paper's percentage errors of average velocity (trot) and peak height (pronk).
    let cost = |x: &[f64]| -> f64 {
        let p = with_damping(x[0]);
        let mut total = 0.0;
        for (m, gait, init) in &measured {
            let Some((sim, _)) = replay(p, init, &m.commands, m.f_hz) else { return f64::INFINITY };
            total += if *gait == "pronk" {
                100.0 * ((sim.mean_peak_height_m - m.metrics.mean_peak_height_m) / m.metrics.mean_peak_height_m).abs()
            } else {
                100.0 * ((sim.average_speed_m_per_s - m.metrics.average_speed_m_per_s) / m.metrics.average_speed_m_per_s).abs()
            };
        }
        total
    };
    let bounds = [(0.0005, 0.02)];
    let de = DeParams { population: 10, max_generations: 15, tolerance: 1e-6, seed: 7, ..DeParams::default() };
    let t0 = std::time::Instant::now();
    let res = minimize(cost, &bounds, &de).map_err(|e| anyhow::anyhow!("{e}"))?;
    let fit_wall = t0.elapsed().as_secs_f64();
    let fitted = res.best[0];
    let rel = 100.0 * (fitted - hidden).abs() / hidden;
    r.check("fitted_damping_nm_s_per_rad", fitted, "N m s/rad", Target::WithinRel { center: hidden, rel: 0.10 });
    r.check("fitted_damping_error_pct", rel, "%", Target::AtMost(10.0));
    r.check("fit_cost_pct", res.best_cost, "%", Target::AtMost(1.0));
    r.note(format!(
        "hidden damping {hidden} N m s/rad on S1's series and parallel springs; DE/rand/1/bin, population {}, {} generations, {} evaluations \
         (each: 3 runs x 3 s in-process) in {fit_wall:.1} s; bounds [{}, {}]",
        de.population, res.generations, res.evaluations, bounds[0].0, bounds[0].1
    ));
    // The cost landscape the fit saw.
    let curve: Vec<(f64, f64)> = (0..=24).map(|k| 0.0005 * (40f64).powf(k as f64 / 24.0)).map(|c| (c, cost(&[c]))).collect();
    r.data("cost_curve_pct", serde_json::to_value(&curve)?);
    r.data("de_history", serde_json::to_value(&res.history)?);
    let chart = Chart::new("DE fit of leg damping: cost (sum of % errors) vs damping", "damping (N m s/rad)", "cost (%)")
        .log_x()
        .with(Series::line("cost", curve))
        .with(Series::points("DE best", vec![(fitted, res.best_cost)]))
        .with(Series::reference("hidden value", vec![(hidden, 0.0), (hidden, 20.0)]));
    ctx.plot(&mut r, "quadruped_de_fit.png", &[chart])?;
    Ok(r)
}

/// max over pairs |wrap(φ_j − φ_i − ψ_ij)| for a gait given by its per-leg offsets θ.
fn phase_error(phases: &[f64; 4], theta: &[f64; 4]) -> f64 {
    let wrap = |x: f64| (x + PI).rem_euclid(TAU) - PI;
    let mut e: f64 = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            e = e.max(wrap(phases[j] - phases[i] - (theta[j] - theta[i])).abs());
        }
    }
    e
}

const TROT_THETA: [f64; 4] = [0.0, -PI, -PI, 0.0];

fn settle_after(states: &[CpgState], t_switch: f64, tol: f64) -> f64 {
    // The last time the error was above tol (after the switch); settled from then on.
    let mut last_above = t_switch;
    for s in states {
        let t = t_s(&s.header);
        if t >= t_switch && phase_error(&s.phases_rad, &TROT_THETA) > tol {
            last_above = t;
        }
    }
    last_above - t_switch
}

fn gait_switch(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("cpg_gait_switch");
    let t_switch = 3.0;
    let tol = 0.05;
    let args = |alpha: &str| {
        (
            vec![
                ("legs", "S1".to_string()),
                ("frequency_hz", "2.0".to_string()),
                ("sim_duration_s", "6.0".to_string()),
                ("switch_at_s", format!("{t_switch}")),
                ("switch_gait", "trot".to_string()),
                ("switch_frequency_hz", "2.0".to_string()),
            ],
            vec![("cpg", "cpg.phase_coupling_gain_per_s", alpha.to_string())],
        )
    };
    let (a1, p1) = args("1.0");
    let run = ctx.launch("switch_alpha1", "quadruped_pronk.yaml", &a1, &p1)?;
    let cpg: Vec<CpgState> = run.messages("/quadruped/cpg_state")?;
    let plant: Vec<QuadrupedState> = run.messages("/quadruped/state")?;
    if cpg.is_empty() || plant.is_empty() {
        bail!("the bag has no CPG or plant states");
    }
    let settle = settle_after(&cpg, t_switch, tol);
    // Paper §III: α_p = 10 keeps eq. (6)'s settling within a second: 99 % of a step in ln(100)/10 s.
    let mut d99 = f64::NAN;
    let (d_from, d_to) = (0.3, 0.6);
    for s in &cpg {
        let t = t_s(&s.header);
        if t >= t_switch && ((s.duty_factor - d_to) / (d_from - d_to)).abs() <= 0.01 {
            d99 = t - t_switch;
            break;
        }
    }
    r.check("eq6_duty_factor_99pct_settle_s", d99, "s", Target::AtMost(1.0));
    r.note("seed 002 §III says α_p = 10 keeps eq. (6)'s settling within a second: that holds (analytic ln(100)/10 = 0.46 s)");
    // Issue 7 asks a gait switch (the phases) to settle within 1 s; with the paper's α_φ = 1 the phase
    // differences relax at 4 α_φ = 4 /s (all-to-all coupling of 4 oscillators), so ≥ ln(π/0.05)/4 = 1.03 s.
    r.check("gait_switch_phase_settle_s_alpha1", settle, "s", Target::AtMost(1.0));
    r.check("gait_switch_phase_settle_s_alpha1_vs_theory", settle, "s", Target::Between(1.03, 1.75));
    r.note(format!(
        "phase settling (max pair error ≤ {tol} rad) after a pronk -> trot switch: {settle:.2} s with the paper's α_φ = 1. \
         Eq. (1) read literally (sum over j ≠ i of α_φ sin(...), c_ij = 1) has phase-difference eigenvalues −4 α_φ; a mean instead \
         of a sum would be 3x slower, so no reading of eq. (1) with α_φ = 1 reaches 1 s. The paper's 'within a second' is about \
         eq. (6) (α_p), not the phase locking. α_φ = 3 (run below) does settle within 1 s."
    ));
    let (a3, p3) = args("3.0");
    let run3 = ctx.launch("switch_alpha3", "quadruped_pronk.yaml", &a3, &p3)?;
    let cpg3: Vec<CpgState> = run3.messages("/quadruped/cpg_state")?;
    r.check("gait_switch_phase_settle_s_alpha3", settle_after(&cpg3, t_switch, tol), "s", Target::AtMost(1.0));

    // Phases stay in [0, 2π) and never jump (|Δφ| per 10 ms tick ≤ (2π f + 3 α_φ) dt).
    let mut worst_jump: f64 = 0.0;
    let mut in_range = true;
    for w in cpg.windows(2) {
        for i in 0..4 {
            let (a, b) = (w[0].phases_rad[i], w[1].phases_rad[i]);
            in_range &= (0.0..TAU).contains(&a) && (0.0..TAU).contains(&b);
            worst_jump = worst_jump.max(((b - a + PI).rem_euclid(TAU) - PI).abs());
        }
    }
    r.figure("phases_in_0_2pi", if in_range { 1.0 } else { 0.0 }, "", "all samples in [0, 2π)", in_range);
    r.check("max_phase_increment_rad", worst_jump, "rad", Target::AtMost((TAU * 2.0 + 3.0) * 0.01 + 1e-9));

    // Gait diagram: commanded stance (CPG) and actual foot contact (plant), legs FL FR RL RR.
    let legs = ["FL", "FR", "RL", "RR"];
    let mut commanded = Chart::new("Gait diagram, commanded stance (CPG eq. 3): pronk -> trot at 3 s", "time (s)", "leg (FL=3 … RR=0)");
    let mut actual = Chart::new("Foot contact (plant)", "time (s)", "leg (FL=3 … RR=0)");
    for (i, name) in legs.iter().enumerate() {
        let base = (3 - i) as f64;
        let pts: Vec<(f64, f64)> = cpg.iter().map(|s| (t_s(&s.header), base + if s.stance[i] { 0.7 } else { 0.0 })).collect();
        commanded = commanded.with(Series::line(name, pts));
        let pts: Vec<(f64, f64)> = plant.iter().map(|s| (t_s(&s.header), base + if s.foot_contact[i] { 0.7 } else { 0.0 })).collect();
        actual = actual.with(Series::line(name, pts));
    }
    let err: Vec<(f64, f64)> = cpg.iter().map(|s| (t_s(&s.header), phase_error(&s.phases_rad, &TROT_THETA))).collect();
    let err3: Vec<(f64, f64)> = cpg3.iter().map(|s| (t_s(&s.header), phase_error(&s.phases_rad, &TROT_THETA))).collect();
    let errc = Chart::new("Phase error to ψ_trot (max over pairs)", "time (s)", "rad")
        .with(Series::line("α_φ = 1 (paper)", err))
        .with(Series::line("α_φ = 3", err3))
        .with(Series::reference("0.05 rad", vec![(0.0, tol), (6.0, tol)]));
    ctx.plot(&mut r, "cpg_gait_diagram.png", &[commanded, actual, errc])?;
    Ok(r)
}
