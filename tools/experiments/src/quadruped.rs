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
//! - `cpg_gait_switch` (§III): a pronk → trot switch while running (scheduled, and sent live from
//!   rclpy when the venv exists); phase settling with the paper's α_φ = 1 against its linear
//!   prediction (`cpg::convergence`), the `fast_switch` preset against issue 7's 1 s / 5 cycles,
//!   eq. (6) settling, and the gait diagram from the bag.
//! - `quadruped_stiffness_schedule` (§VI-C): trot 4 → 3 Hz with `stiffness_scheduler_node`'s
//!   `frequency` profile choosing the leg variant from the sweep table, against S1, S2, S3 fixed.

use std::f64::consts::{PI, TAU};

use anyhow::{bail, Context as _};
use sim_plant::optimize::{minimize, DeParams};
use sim_plant::quadruped::{linear_fit, run_metrics, LegVariant, QuadrupedInput, QuadrupedParams, QuadrupedPlant, RunMetrics, RunSample};
use tendon_msgs::{
    msg::{CpgState, QuadrupedState},
    sensor_msgs::msg::JointState,
    time_to_ns,
};

use crate::args;
use crate::targets::{flag, Record};
use crate::{Chart, Ctx, Experiment, Results, Series, StackRun};

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "quadruped_sweep",
        issue: 7,
        about: "seed 002 Figs. 9-11: pronk/trot 1-4 Hz x S1/S2/S3 (Table I): speed, peak height, COT, speed-vs-f fit",
        run: sweep,
        figures: &[
            "trot_speed_fit_r2",
            "trot_speed_fit_slope",
            "max_trot_speed",
            "best_trot_cot",
            "stiffness_effect_4hz",
            "max_stiffness_effect",
            "pronk_s1_3hz_height_gain",
            "pronk_s1_4hz_height_gain",
            "fastest_variant_changes",
        ],
    },
    Experiment {
        name: "quadruped_de_fit",
        issue: 7,
        about: "seed 002 §V-D: differential evolution recovers a hidden leg damping from measured runs (within 10 %)",
        run: de_fit,
        figures: &["replay_vs_stack", "fitted_damping", "fitted_damping_error", "fit_cost"],
    },
    Experiment {
        name: "cpg_gait_switch",
        issue: 7,
        about: "seed 002 §III: CPG pronk -> trot switch while running (scheduled and from rclpy); α_φ settling, gait diagram",
        run: gait_switch,
        figures: &[
            "eq6_settle",
            "switch_predicted_alpha1",
            "switch_settle_alpha1",
            "switch_pair_alpha1",
            "worst_switch_ratio_alpha1",
            "random_start_worst_s_alpha1",
            "random_start_1hz_alpha1",
            "worst_switch_fast_switch",
            "random_start_cycles_fast_switch",
            "worst_switch_ratio_fast_switch",
            "smallest_alpha",
            "switch_settle_fast_switch",
            "switch_settle_fast_switch_vs_prediction",
            "phases_in_range",
            "max_phase_increment",
            "rclpy_received_at",
            "rclpy_pronk_error_before",
            "rclpy_trot_error_after",
            "rclpy_switch_settle_alpha1",
        ],
    },
    Experiment {
        name: "quadruped_stiffness_schedule",
        issue: 7,
        about: "seed 002 §VI-C: leg variant scheduled by gait frequency (sweep table) vs the three fixed variants, 4 -> 3 Hz trot",
        run: stiffness_schedule,
        figures: &["speed_after_vs_best_fixed", "final_variant_is_best", "speed_before_vs_best_fixed", "gain_over_s3", "leg_change_delay"],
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
        if duration_scale < 1.0 {
            format!("; durations scaled by {duration_scale} (TENDON_QUADRUPED_DURATION_SCALE)")
        } else {
            "; the paper's durations".into()
        }
    ));
    speeds_x.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (speeds_x.first(), speeds_x.last()) {
        let median = speeds_x[speeds_x.len() / 2];
        r.note(format!(
            "lockstep speed of cpg_node + quadruped_plant (2 processes, recorded): median {median:.1}x real time, range {lo:.1}-{hi:.1}x"
        ));
        r.data("lockstep_speed_x_realtime", serde_json::json!({"median": median, "min": lo, "max": hi}));
    }
    let get = |v: &str, gait: &str, f: f64| rows.iter().find(|x| x.variant == v && x.gait == gait && x.frequency_hz == f);

    // Trot speed vs frequency: nearly linear (paper, §VI-C).
    let mut max_speed: (f64, String) = (f64::NEG_INFINITY, String::new());
    let mut best_cot: (f64, String) = (f64::INFINITY, String::new());
    for v in LegVariant::ALL {
        let pts: Vec<(f64, f64)> = FREQS.iter().filter_map(|&f| get(v.label(), "trot", f).map(|x| (f, x.average_speed_m_per_s))).collect();
        if let Some(fit) = linear_fit(&pts) {
            r.record_with("trot_speed_fit_r2", fit.r_squared, args![variant = v.label()])?;
            r.record_with("trot_speed_fit_slope", fit.slope, args![variant = v.label()])?;
            r.data(
                &format!("trot_speed_fit_{}", v.label()),
                serde_json::json!({"slope_m_per_s_per_hz": fit.slope, "intercept_m_per_s": fit.intercept, "r_squared": fit.r_squared}),
            );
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
    r.record("max_trot_speed", max_speed.0)?;
    r.note(format!("fastest trot {} ({:.3} m/s); the paper's robot: 0.52 m/s (4.4 body lengths/s)", max_speed.1, max_speed.0));
    // Mechanical positive power (simulation metric) is below the electrical power the robot's 3.2 uses.
    r.record("best_trot_cot", best_cot.0)?;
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
            r.record("stiffness_effect_4hz", s)?;
            r.note(format!(
                "at 4 Hz the paper's robot: best leg 37.1 % faster and 62.0 % lower COT than the worst; here speed {s:.1} %, COT {c:.1} %"
            ));
        }
    }
    r.data("stiffness_effect_by_frequency", serde_json::Value::Object(effects));
    r.record("max_stiffness_effect", best_effect.0)?;

    // Pronking: S1 resonates at 3 Hz (paper, Fig. 9); at 4 Hz the knee servo cannot keep up.
    if let (Some(p3), Some(p4)) = (get("S1", "pronk", 3.0), get("S1", "pronk", 4.0)) {
        r.record("pronk_s1_3hz_height_gain", p3.mean_peak_height_m - p3.standing_height_m)?;
        r.record_with(
            "pronk_s1_4hz_height_gain",
            p4.mean_peak_height_m - p4.standing_height_m,
            args![gain_3hz = p3.mean_peak_height_m - p3.standing_height_m],
        )?;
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
    let distinct: std::collections::BTreeSet<String> =
        best_by_f.iter().filter_map(|b| b["fastest_variant"].as_str().map(String::from)).collect();
    r.record("fastest_variant_changes", distinct.len() as f64)?;
    r.data("fastest_trot_variant_by_frequency", serde_json::Value::Array(best_by_f));
    r.data("table", serde_json::to_value(&rows)?);
    std::fs::write(ctx.out.join("sweep_table.json"), serde_json::to_string_pretty(&rows)?).context("sweep_table.json")?;

    // Plots: trot speed, trot COT, pronk peak height vs frequency, per variant.
    let series = |gait: &str, f: &dyn Fn(&Row) -> Option<f64>| -> Vec<Series> {
        LegVariant::ALL
            .iter()
            .map(|v| {
                Series::line(
                    v.label(),
                    FREQS.iter().filter_map(|&fr| get(v.label(), gait, fr).and_then(|x| f(x).map(|y| (fr, y)))).collect(),
                )
            })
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
    let runs = [
        ("pronk", 3.0, [0.1, 0.1, -0.1, -0.1, -0.5, -0.5, -0.5, -0.5]),
        ("trot", 3.0, [0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0]),
        ("trot", 4.0, [0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0]),
    ];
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
    r.record("replay_vs_stack", replay_err)?;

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
    r.record_with("fitted_damping", fitted, args![hidden = hidden])?;
    r.record("fitted_damping_error", rel)?;
    r.record("fit_cost", res.best_cost)?;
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

const PRONK_THETA: [f64; 4] = [0.0; 4];

/// Max phase error to `theta` over the CPG states with stamp in [from, to).
fn max_error_between(states: &[CpgState], theta: &[f64; 4], from: f64, to: f64) -> (f64, usize) {
    let mut n = 0;
    let mut e: f64 = 0.0;
    for s in states {
        let t = t_s(&s.header);
        if t >= from && t < to {
            n += 1;
            e = e.max(phase_error(&s.phases_rad, theta));
        }
    }
    (e, n)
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
    r.record("eq6_settle", d99)?;
    r.note("seed 002 §III says α_p = 10 keeps eq. (6)'s settling within a second: that holds (analytic ln(100)/10 = 0.46 s)");
    // Issue 14's targets for the paper's α_φ = 1: a switch settles within 1.5x the step response of
    // ψ's smoothing (α_p) followed by the phase locking (4 α_φ) for its Δψ (cpg::convergence).
    use cpg::{convergence as conv, Gait};
    let paper_params = cpg::CpgParams::table_i_pronk(2.0);
    // [pred, 1.5 pred] with 2 samples of slack: the bag's 10 ms CPG states, and the switch tick itself.
    let band = |p: &cpg::CpgParams, from: Gait, to: Gait| {
        let pred = conv::predicted_switch_settle_s(p, from, to, tol).unwrap_or(f64::NAN);
        let (lo, hi) = conv::switch_target_band_s(pred, 2.0 * cpg::PAPER_DT_S);
        (pred, lo, hi)
    };
    let (pred_p2t, lo_p2t, hi_p2t) = band(&paper_params, Gait::Pronk, Gait::Trot);
    r.record("switch_predicted_alpha1", pred_p2t)?;
    r.record_with("switch_settle_alpha1", settle, args![lo = lo_p2t, hi = hi_p2t])?;
    r.note(format!(
        "phase settling (max pair error ≤ {tol} rad) after a pronk -> trot switch through the stack: {settle:.2} s with the paper's α_φ = 1, \
         predicted {pred_p2t:.3} s: ψ moves by Δψ = π through eq. (6) at α_p = 10, the phase differences follow at 4 α_φ (eq. (1) \
         linearised: the Laplacian of K4 has eigenvalues 4), error(t) = Δψ (b e^-at − a e^-bt)/(b − a). sin x ≤ x makes the real \
         coupling weaker, so measured switches are 1.0–1.4x slower than predicted. Issue 7's 1 s is met by the fast_switch preset \
         (α_φ = {}), not by the paper's gain (the paper's 'within a second' is about eq. (6), α_p).",
        cpg::CpgParams::FAST_SWITCH_PHASE_COUPLING_GAIN_PER_S
    ));

    // In-process (pure CPG, 100 Hz): every gait pair against its prediction, random starts, and the
    // fast_switch preset against issue 7's older targets (1 s, 5 cycles at 1–4 Hz).
    let base = cpg::CpgParams::default();
    let (starts, seed) = (100, 2);
    let paper = conv::evaluate(&base, 1.0, &FREQS, starts, seed, tol, 10.0);
    for sw in &paper.switches {
        let (_, lo, hi) = band(&base, sw.from, sw.to);
        r.record_with("switch_pair_alpha1", sw.measured_s, args![from = sw.from.name(), to = sw.to.name(), lo = lo, hi = hi])?;
    }
    r.record("worst_switch_ratio_alpha1", paper.worst_switch_ratio)?;
    let worst_s = paper.worst_random_start_s.iter().map(|x| x.1).fold(0.0, f64::max);
    r.record("random_start_worst_s_alpha1", worst_s)?;
    r.record("random_start_1hz_alpha1", paper.random_start_cycles_at(1.0))?;
    let fast_params = base.with_coupling(cpg::CouplingPreset::FastSwitch);
    let a_fast = fast_params.phase_coupling_gain_per_s;
    let fast = conv::evaluate(&base, a_fast, &FREQS, starts, seed, tol, 10.0);
    r.record("worst_switch_fast_switch", fast.worst_switch_s)?;
    let fast_cycles = fast.worst_random_start_cycles.iter().map(|x| x.1).fold(0.0, f64::max);
    r.record("random_start_cycles_fast_switch", fast_cycles)?;
    r.record("worst_switch_ratio_fast_switch", fast.worst_switch_ratio)?;
    // The preset is the smallest α_φ (0.05 steps) that meets issue 7's targets: recomputed here.
    let min = conv::smallest_alpha(&base, &FREQS, starts, seed, tol, conv::FAST_SWITCH_LIMIT_S, conv::FAST_SWITCH_CYCLES_LIMIT, 1.0, 0.05)
        .context("no α_φ ≤ 10 meets a 1 s switch and 5-cycle convergence")?;
    let a_min = (min.phase_coupling_gain_per_s * 100.0).round() / 100.0;
    r.record_with("smallest_alpha", a_min, args![preset = a_fast])?;
    r.data("convergence_alpha1", serde_json::to_value(&paper)?);
    r.data("convergence_fast_switch", serde_json::to_value(&fast)?);
    let per_pair: Vec<String> = paper.switches.iter().map(|s| format!("{} {:.3}/{:.2}", s.label(), s.predicted_s, s.measured_s)).collect();
    r.note(format!(
        "α_φ = 1, switches predicted/measured (s): {}; worst {:.2} s ({}), worst measured/predicted {:.2}. From {starts} random starts \
         per gait (SplitMix64 seed {seed}) the worst settling is {worst_s:.2} s ({:.2} cycles at 1 Hz; f does not enter the phase \
         differences, so the time is the same at every f: {:.2} cycles at 4 Hz). fast_switch (α_φ = {a_fast}): worst switch {:.2} s \
         ({}), worst random start {fast_cycles:.2} cycles at 1–4 Hz; the smallest α_φ meeting both of issue 7's targets, recomputed: \
         {a_min}. Set with the cpg_node parameter cpg.phase_coupling_gain_per_s.",
        per_pair.join(", "),
        paper.worst_switch_s,
        paper.worst_switch_pair,
        paper.worst_switch_ratio,
        paper.random_start_cycles_at(1.0),
        paper.random_start_cycles_at(4.0),
        fast.worst_switch_s,
        fast.worst_switch_pair,
    ));
    // The same switch through the stack with the shipped preset (`coupling:=fast_switch`, cpg_node's
    // `coupling` parameter), not a hand-set α_φ.
    let (mut am, _) = args("1.0");
    am.push(("coupling", "fast_switch".to_string()));
    let run_m = ctx.launch("switch_fast_switch", "quadruped_pronk.yaml", &am, &[])?;
    let cpg_m: Vec<CpgState> = run_m.messages("/quadruped/cpg_state")?;
    let settle_fast = settle_after(&cpg_m, t_switch, tol);
    r.record("switch_settle_fast_switch", settle_fast)?;
    let (_, lo_f, hi_f) = band(&fast_params, Gait::Pronk, Gait::Trot);
    r.record_with("switch_settle_fast_switch_vs_prediction", settle_fast, args![lo = lo_f, hi = hi_f])?;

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
    r.record("phases_in_range", flag(in_range))?;
    r.record_with("max_phase_increment", worst_jump, args![bound = (TAU * 2.0 + 3.0) * 0.01 + 1e-9])?;

    // The switch sent live from rclpy (examples/rclpy/cpg_switch_gait.py), when a Python with rclpy exists.
    let mut rclpy_err: Vec<(f64, f64)> = Vec::new();
    match ctx.rclpy_script("cpg_switch_gait.py", "import std_msgs.msg, tendon_msgs.msg") {
        Some((py, script)) => {
            let (send_at, dur, after) = (2.0, 10.0, 2.0);
            let mut child = std::process::Command::new(&py)
                .arg(&script)
                .args([
                    "--announce-ready",
                    "--at-s",
                    &format!("{send_at}"),
                    "--frequency-hz",
                    "2.0",
                    "--hold-s",
                    "0.5",
                    "--timeout-s",
                    "90",
                ])
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::null())
                .spawn()
                .with_context(|| format!("starting {} {}", py.display(), script.display()))?;
            let args = vec![("legs", "S1".to_string()), ("frequency_hz", "2.0".to_string()), ("sim_duration_s", format!("{dur}"))];
            let params = vec![("plant", "lockstep.startup_min_ready", "2".to_string())];
            let run = ctx.launch("switch_rclpy", "quadruped_pronk.yaml", &args, &params);
            if run.is_err() {
                let _ = child.kill();
            }
            let out = child.wait_with_output().context("rclpy script")?;
            let run = run?;
            let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
            r.data("rclpy_script_output", serde_json::from_str::<serde_json::Value>(&line).unwrap_or(serde_json::Value::String(line)));
            let st: Vec<CpgState> = run.messages("/quadruped/cpg_state")?;
            let t0 = st.first().map(|s| t_s(&s.header)).context("no CPG state in the rclpy run")?;
            let t_end = st.last().map(|s| t_s(&s.header)).unwrap_or(t0);
            let Some(t_sw) = st.iter().find(|s| s.gait == "trot").map(|s| t_s(&s.header)) else {
                bail!("the rclpy GaitCommand never reached cpg_node (no trot CpgState in {:.2} s)", t_end - t0);
            };
            if t_sw + after + 0.5 > t_end {
                bail!("the rclpy switch arrived at {:.2} s, too late to see {after} s of trot before {:.2} s", t_sw - t0, t_end - t0);
            }
            let (before, nb) = max_error_between(&st, &PRONK_THETA, t0, t_sw);
            let (later, na) = max_error_between(&st, &TROT_THETA, t_sw + after, t_end + 1.0);
            r.record_with("rclpy_received_at", t_sw - t0, args![send_at = send_at])?;
            r.record_with("rclpy_pronk_error_before", before, args![tol = tol])?;
            r.record_with("rclpy_trot_error_after", later, args![tol = tol])?;
            r.record_with("rclpy_switch_settle_alpha1", settle_after(&st, t_sw, tol), args![lo = lo_p2t, hi = hi_p2t])?;
            r.note(format!(
                "rclpy: GaitCommand sent at simulated {send_at} s, seen by cpg_node at {:.2} s; before it the phases held ψ_pronk within \
                 {before:.2e} rad ({nb} samples), from {after} s after it ψ_trot within {later:.4} rad ({na} samples)",
                t_sw - t0
            ));
            rclpy_err = st.iter().map(|s| (t_s(&s.header) - t_sw + t_switch, phase_error(&s.phases_rad, &TROT_THETA))).collect();
        }
        None => {
            r.note("rclpy variant not run: no Python with rclpy and tendon_msgs (set TENDON_RCLPY_PYTHON or run scripts/setup-venv.sh).")
        }
    }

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
    let errm: Vec<(f64, f64)> = cpg_m.iter().map(|s| (t_s(&s.header), phase_error(&s.phases_rad, &TROT_THETA))).collect();
    let mut errc = Chart::new("Phase error to ψ_trot (max over pairs)", "time (s)", "rad")
        .with(Series::line("α_φ = 1 (paper)", err))
        .with(Series::line(&format!("α_φ = {a_fast} (fast_switch)"), errm));
    if !rclpy_err.is_empty() {
        errc = errc.with(Series::line(
            "α_φ = 1, rclpy switch (shifted to 3 s)",
            rclpy_err.into_iter().filter(|p| (0.0..=6.0).contains(&p.0)).collect(),
        ));
    }
    errc = errc.with(Series::reference("0.05 rad", vec![(0.0, tol), (6.0, tol)]));
    ctx.plot(&mut r, "cpg_gait_diagram.png", &[commanded, actual, errc])?;
    Ok(r)
}

/// Average forward speed over the plant states with stamp in [from, to), m/s.
fn window_speed(states: &[QuadrupedState], from: f64, to: f64) -> Option<f64> {
    let inside: Vec<&QuadrupedState> = states.iter().filter(|s| (from..to).contains(&t_s(&s.header))).collect();
    let (a, b) = (inside.first()?, inside.last()?);
    let dt = t_s(&b.header) - t_s(&a.header);
    (dt > 0.0).then(|| (b.body_x_m - a.body_x_m) / dt)
}

fn stiffness_schedule(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("quadruped_stiffness_schedule");
    // 4 Hz (S3 fastest in the sweep) → 3 Hz at 2 s (S1 fastest: 0.43 vs S3 0.20 m/s).
    let (f0, f1, t_sw, dur) = (4.0, 3.0, 2.0, 8.0);
    let (before, after) = ((0.5, t_sw), (4.0, dur + 1.0));
    let common = |legs: &str| {
        vec![
            ("legs", legs.to_string()),
            ("frequency_hz", format!("{f0:.1}")),
            ("sim_duration_s", format!("{dur}")),
            ("switch_at_s", format!("{t_sw}")),
            ("switch_frequency_hz", format!("{f1:.1}")),
        ]
    };
    let mut fixed: Vec<(&'static str, f64, f64, Vec<QuadrupedState>)> = Vec::new();
    for v in LegVariant::ALL {
        let mut a = common(v.label());
        a.push(("switch_gait", "trot".into()));
        let run = ctx.launch(&format!("fixed_{}", v.label()), "quadruped_trot.yaml", &a, &[])?;
        let st: Vec<QuadrupedState> = run.messages("/quadruped/state")?;
        let vb = window_speed(&st, before.0, before.1).context("fixed run too short")?;
        let va = window_speed(&st, after.0, after.1).context("fixed run too short")?;
        fixed.push((v.label(), vb, va, st));
    }
    let run = ctx.launch("scheduled", "quadruped_schedule.yaml", &common("S3"), &[])?;
    let st: Vec<QuadrupedState> = run.messages("/quadruped/state")?;
    let legs: Vec<tendon_msgs::msg::LegVariantCommand> = run.messages("/quadruped/leg_variant_command")?;
    let sb = window_speed(&st, before.0, before.1).context("scheduled run too short")?;
    let sa = window_speed(&st, after.0, after.1).context("scheduled run too short")?;
    let best_after = fixed.iter().max_by(|a, b| a.2.total_cmp(&b.2)).context("no fixed runs")?;
    let best_before = fixed.iter().max_by(|a, b| a.1.total_cmp(&b.1)).context("no fixed runs")?;
    let s3 = fixed.iter().find(|x| x.0 == "S3").context("no S3 run")?;
    let chosen_at = legs.iter().find(|c| c.leg_variant != "S3").map(|c| (t_s(&c.header), c.leg_variant.clone()));
    let final_variant = st.last().map(|s| s.leg_variant.clone()).unwrap_or_default();
    for (v, vb, va, _) in &fixed {
        r.data(&format!("fixed_{v}"), serde_json::json!({"speed_before_m_per_s": vb, "speed_after_m_per_s": va}));
    }
    r.data(
        "scheduled",
        serde_json::json!({"speed_before_m_per_s": sb, "speed_after_m_per_s": sa, "chosen": chosen_at, "final_variant": final_variant}),
    );
    if let Some(c) = run.summary("plant").and_then(|s| s.get("leg_changes")) {
        r.data("plant_leg_changes", c.clone());
    }
    r.record("speed_after_vs_best_fixed", (sa - best_after.2).abs() / best_after.2)?;
    r.record_with("final_variant_is_best", flag(final_variant == best_after.0), args![best = best_after.0, f1 = f1])?;
    r.record("speed_before_vs_best_fixed", (sb - best_before.1).abs() / best_before.1)?;
    r.record("gain_over_s3", 100.0 * (sa / s3.2 - 1.0))?;
    let delay = chosen_at.as_ref().map_or(f64::INFINITY, |c| c.0 - t_sw);
    r.record("leg_change_delay", delay)?;
    r.note(format!(
        "trot {f0} Hz on S3, {f1} Hz from {t_sw} s; speed over [{}, {}) s and [{}, {dur}] s. Fixed: {}. Scheduled: {sb:.3} -> {sa:.3} m/s, \
         changed to {} at {:.2} s (f steady for 0.3 s after eq. (6)'s ramp); best fixed after: {} {:.3} m/s.",
        before.0,
        before.1,
        after.0,
        fixed.iter().map(|(v, b, a, _)| format!("{v} {b:.3} -> {a:.3} m/s")).collect::<Vec<_>>().join(", "),
        chosen_at.as_ref().map_or("nothing", |c| c.1.as_str()),
        chosen_at.as_ref().map_or(f64::NAN, |c| c.0),
        best_after.0,
        best_after.2
    ));
    let mut chart = Chart::new("Trot 4 -> 3 Hz at 2 s: body x, fixed legs vs frequency-scheduled", "time (s)", "x (m)");
    for (v, _, _, s) in &fixed {
        chart = chart.with(Series::line(&format!("fixed {v}"), s.iter().map(|x| (t_s(&x.header), x.body_x_m)).collect()));
    }
    chart = chart.with(Series::line("scheduled (S3 -> best)", st.iter().map(|x| (t_s(&x.header), x.body_x_m)).collect()));
    ctx.plot(&mut r, "quadruped_stiffness_schedule.png", &[chart])?;
    Ok(r)
}
