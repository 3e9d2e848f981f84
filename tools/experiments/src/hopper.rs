//! Issue 6 experiments (seed 001 §2, §4.3): the 30 kg planar hopper on its AMASC knee (or an ideal knee
//! spring) under the Raibert controller, run through the stack (`hopper_plant` → `raibert_node` →
//! `amasc_setpoint_node` → plant, chained lockstep at 1 kHz, recorded) and analysed from the bags.
//!
//! - `hopper_in_place`: 60 s hopping in place; apex height within 5 % of the command, pitch within ±5°.
//! - `hopper_running`: 1.0 → 0.5 → 1.5 m/s commanded live from rclpy
//!   (`examples/rclpy/hopper_speed_height.py`); flight speed within 0.05 m/s of each command from the 5th
//!   hop on; no fall.
//! - `hopper_fig16`: the same controller with the AMASC and with the ideal knee (Fig. 16): hop height and
//!   stride length, with the paper's exact-energy law alone (γ = 0) and with the loss estimate (γ = 0.5).
//! - `hopper_terrain`: rigid (1e6 N/m) → soft (3e4 N/m) ground at x = 4 m, without and with terrain
//!   adaptation: stance duration and hop height on soft ground against their rigid-ground values.
//!
//! Every run reports the mechanical cost of transport `COT = W⁺/(M g d)` (positive actuator work) from the
//! plant's summary. Hops are read from `HopperState`: touchdown/lift-off from the contact flag (a flight
//! shorter than 30 ms is a foot rebound and does not split the stance), apex = highest body point of the
//! flight before a touchdown, flight speed = the whole robot's centre-of-mass v_x in that flight (constant
//! in flight: no horizontal force acts; the body's own v_x is not, the leg swing recoils it by up to
//! 0.04 m/s, so it is only reported).

use anyhow::{bail, Context as _};
use tendon_msgs::{
    msg::{HopperCommand, HopperState},
    time_to_ns,
};

use crate::args;
use crate::targets::{flag, Record};
use crate::{Chart, Ctx, Experiment, Results, Series, StackRun};

pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "hopper_in_place",
        issue: 6,
        about: "seed 001 §4.3: AMASC hopper hopping in place 60 s: apex within 5 % of the command, pitch within ±5°, COT",
        run: in_place,
        figures: &[
            "simulated_time",
            "hops",
            "apex_error",
            "apex_mean",
            "pitch_max",
            "stance_mean",
            "drift",
            "work_per_s",
            "lockstep_speed",
            "cot",
            "cot_net",
        ],
    },
    Experiment {
        name: "hopper_running",
        issue: 6,
        about: "seed 001 §4.3: running 1.0 -> 0.5 -> 1.5 m/s commanded from rclpy: within 0.05 m/s within 5 hops, no fall",
        run: running,
        figures: &["no_fall", "speed_error", "hops_to_settle", "stride_speed", "body_speed_error", "pitch_max", "cot", "cot_net"],
    },
    Experiment {
        name: "hopper_fig16",
        issue: 6,
        about: "seed 001 Fig. 16: same Raibert controller, AMASC vs ideal knee spring at 1 m/s: hop height, stride",
        run: fig16,
        figures: &[
            "stable",
            "apex",
            "stride",
            "speed",
            "apex_amasc_minus_ideal_paper_law",
            "stride_amasc_minus_ideal_paper_law",
            "apex_amasc_minus_ideal_loss_estimate",
            "stride_amasc_minus_ideal_loss_estimate",
            "cot",
            "cot_net",
        ],
    },
    Experiment {
        name: "hopper_terrain",
        issue: 6,
        about: "seed 001 §2: rigid (1e6) -> soft (3e4 N/m) ground without / with terrain adaptation: stance, hop height",
        run: terrain,
        figures: &[
            "no_fall",
            "rigid_stance",
            "rigid_apex",
            "soft_stance_change",
            "soft_apex_change",
            "adapted_stance_change",
            "adapted_apex_change",
            "unadapted_change",
            "cot",
            "cot_net",
            "lockstep_speed",
        ],
    },
];

const AMASC: &str = "hopper.yaml";
const IDEAL: &str = "hopper_ideal.yaml";
const RUNNING: &str = "running.yaml";
const TERRAIN: &str = "terrain.yaml";
const APEX_M: f64 = 1.1;
/// Flights shorter than this are foot rebounds, s.
const REBOUND_S: f64 = 0.03;

fn s(v: f64) -> String {
    format!("{v}")
}

fn t_s(m: &HopperState) -> f64 {
    time_to_ns(&m.header.stamp) as f64 * 1e-9
}

/// One stance and the flight before it.
#[derive(Debug, Clone, Copy, serde::Serialize)]
struct Hop {
    touchdown_s: f64,
    /// Foot x at touchdown, m.
    touchdown_x_m: f64,
    stance_s: f64,
    /// Highest body point of the flight before this touchdown, m.
    apex_m: f64,
    /// Centre-of-mass v_x of that flight (taken at the apex), m/s.
    flight_speed_m_per_s: f64,
    /// Body v_x at that apex, m/s (reported: includes the leg-swing recoil).
    apex_body_speed_m_per_s: f64,
    /// Ground stiffness under the foot at touchdown (logged truth), N/m.
    ground_n_per_m: f64,
    /// Knee stiffness during the stance, N/m.
    knee_n_per_m: f64,
}

fn hops(st: &[HopperState]) -> Vec<Hop> {
    let mut out: Vec<Hop> = Vec::new();
    let mut apex = (f64::NEG_INFINITY, 0.0, 0.0);
    let mut td: Option<(f64, f64, f64, f64)> = None;
    let mut lo_t: Option<f64> = None;
    let mut prev_contact = false;
    for m in st {
        let t = t_s(m);
        if !m.in_contact && m.body_z_m > apex.0 {
            apex = (m.body_z_m, m.com_vx_m_per_s, m.body_vx_m_per_s);
        }
        if m.in_contact && !prev_contact {
            match (lo_t, out.last_mut()) {
                // A short flight: the foot rebounded; the stance goes on.
                (Some(l), Some(_)) if t - l < REBOUND_S && td.is_none() => {
                    let h = out.pop();
                    td = h.map(|h| (h.touchdown_s, h.touchdown_x_m, h.ground_n_per_m, h.knee_n_per_m));
                    // The rebound "apex" is not a flight apex; keep the flight before it.
                    if let Some(h) = h {
                        apex = (h.apex_m, h.flight_speed_m_per_s, h.apex_body_speed_m_per_s);
                        out.push(Hop { stance_s: f64::NAN, ..h });
                    }
                }
                _ => {
                    td = Some((t, m.foot_x_m, m.ground_stiffness_n_per_m, m.knee_stiffness_n_per_m));
                    out.push(Hop {
                        touchdown_s: t,
                        touchdown_x_m: m.foot_x_m,
                        stance_s: f64::NAN,
                        apex_m: apex.0,
                        flight_speed_m_per_s: apex.1,
                        apex_body_speed_m_per_s: apex.2,
                        ground_n_per_m: m.ground_stiffness_n_per_m,
                        knee_n_per_m: m.knee_stiffness_n_per_m,
                    });
                }
            }
        }
        if !m.in_contact && prev_contact {
            if let (Some((t0, ..)), Some(h)) = (td.take(), out.last_mut()) {
                h.stance_s = t - t0;
            }
            lo_t = Some(t);
            apex = (f64::NEG_INFINITY, 0.0, 0.0);
        }
        prev_contact = m.in_contact;
    }
    // Drop the first touchdown (a drop, no flight apex) and an unfinished last stance.
    out.into_iter().filter(|h| h.apex_m.is_finite() && h.stance_s.is_finite()).collect()
}

fn mean(v: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

fn states(run: &StackRun) -> anyhow::Result<Vec<HopperState>> {
    let st: Vec<HopperState> = run.messages("/hopper/state")?;
    if st.is_empty() {
        bail!("no /hopper/state in {}", run.bag.display());
    }
    Ok(st)
}

fn plant_summary(run: &StackRun) -> serde_json::Value {
    run.summary("plant").cloned().unwrap_or(serde_json::Value::Null)
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v.get(key).and_then(serde_json::Value::as_f64).unwrap_or(f64::NAN)
}

fn fell(v: &serde_json::Value) -> Option<String> {
    v.get("fell").and_then(|f| f.as_str()).map(str::to_string)
}

/// COT and the run's energy figures into `r`.
fn report_energy(r: &mut Results, label: &str, run: &StackRun) -> anyhow::Result<()> {
    let sum = plant_summary(run);
    let cot = num(&sum, "cost_of_transport");
    if cot.is_finite() {
        r.record_with("cot", cot, args![label = label])?;
        r.record_with("cot_net", num(&sum, "cost_of_transport_net"), args![label = label])?;
    } else {
        r.note(format!(
            "{label}: cost of transport undefined (distance {} m); positive actuator work {} J",
            num(&sum, "distance_m"),
            num(&sum, "actuator_positive_work_j")
        ));
    }
    r.data(&format!("{label}_plant_summary"), sum);
    r.data(&format!("{label}_raibert_summary"), run.summary("raibert").cloned().unwrap_or(serde_json::Value::Null));
    Ok(())
}

fn every<T: Clone>(v: &[T], n: usize) -> Vec<T> {
    v.iter().step_by(n.max(1)).cloned().collect()
}

/// Body and foot paths in the x–z plane (the motion a person can look at), one panel.
fn motion_chart(title: &str, st: &[HopperState], t0: f64, t1: f64) -> Chart {
    let w: Vec<&HopperState> = st.iter().filter(|m| (t0..=t1).contains(&t_s(m))).collect();
    let body: Vec<(f64, f64)> = w.iter().step_by(5).map(|m| (m.body_x_m, m.body_z_m)).collect();
    let foot: Vec<(f64, f64)> = w.iter().step_by(5).map(|m| (m.foot_x_m, m.foot_z_m)).collect();
    // The leg every 100 ms: hip-to-foot segments drawn as dotted lines.
    let mut legs = Vec::new();
    for m in w.iter().step_by(100) {
        for k in 0..=8 {
            let f = k as f64 / 8.0;
            legs.push((m.body_x_m + f * (m.foot_x_m - m.body_x_m), m.body_z_m + f * (m.foot_z_m - m.body_z_m)));
        }
    }
    Chart::new(title, "x (m)", "z (m)")
        .with(Series::line("body (hip)", body))
        .with(Series::line("foot", foot))
        .with(Series::points("leg every 100 ms", legs))
}

// ---------------------------------------------------------------------------------------------------
// Experiment 1: hopping in place.

fn in_place(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("hopper_in_place");
    let dur = 60.0;
    let run = ctx.launch("amasc", AMASC, &[("sim_duration_s", s(dur)), ("apex_height_m", s(APEX_M))], &[])?;
    let st = states(&run)?;
    let sum = plant_summary(&run);
    let all = hops(&st);
    let settled: Vec<Hop> = all.iter().copied().filter(|h| h.touchdown_s > 5.0).collect();
    let worst = settled.iter().map(|h| ((h.apex_m - APEX_M) / APEX_M).abs()).fold(0.0, f64::max);
    let pitch = st.iter().map(|m| m.body_pitch_rad.abs()).fold(0.0, f64::max).to_degrees();
    let t_end = st.last().map_or(0.0, t_s);
    r.record_with("simulated_time", t_end, args![end_s = dur - 1e-3])?;
    r.record("hops", all.len() as f64)?;
    r.record("apex_error", worst)?;
    r.record_with("apex_mean", mean(settled.iter().map(|h| h.apex_m)), args![apex_m = APEX_M])?;
    r.record("pitch_max", pitch)?;
    r.record("stance_mean", mean(settled.iter().map(|h| h.stance_s)))?;
    r.record("drift", num(&sum, "distance_m"))?;
    let work_per_s = num(&sum, "actuator_positive_work_j") / dur;
    r.record("work_per_s", work_per_s)?;
    r.record("lockstep_speed", num(&sum, "lockstep_speed_x_realtime"))?;
    report_energy(&mut r, "amasc", &run)?;
    r.data("hops", &settled);
    r.note("AMASC knee (running springs), Raibert law defaults (γ = 0.5 loss estimate), rigid ground, 1 kHz control, 10 kHz plant.");

    let height: Vec<(f64, f64)> = every(&st, 10).iter().map(|m| (t_s(m), m.body_z_m)).collect();
    let apexes: Vec<(f64, f64)> = all.iter().map(|h| (h.touchdown_s, h.apex_m)).collect();
    let band = |f: f64| Series::reference(&format!("command {:+.0}%", (f - 1.0) * 100.0), vec![(0.0, APEX_M * f), (t_end, APEX_M * f)]);
    let h_chart = Chart::new("hopping in place (AMASC knee): body height", "time (s)", "m")
        .with(Series::line("body height", height))
        .with(Series::points("apex", apexes))
        .with(band(1.05))
        .with(band(0.95));
    let p_chart = Chart::new("body pitch", "time (s)", "deg")
        .with(Series::line("pitch", every(&st, 10).iter().map(|m| (t_s(m), m.body_pitch_rad.to_degrees())).collect()))
        .with(Series::reference("+5°", vec![(0.0, 5.0), (t_end, 5.0)]))
        .with(Series::reference("-5°", vec![(0.0, -5.0), (t_end, -5.0)]));
    ctx.plot(&mut r, "in_place.png", &[h_chart, p_chart])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 2: running, speed changed live from rclpy.

fn running(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("hopper_running");
    let speeds = [1.0, 0.5, 1.5];
    let hold_s = 10.0;
    let dur = speeds.len() as f64 * hold_s;
    let Some((py, script)) = ctx.rclpy_script("hopper_speed_height.py", "import rosgraph_msgs.msg; from tendon_msgs.msg import HopCommand")
    else {
        bail!("no Python with rclpy and tendon_msgs.msg.HopCommand (set TENDON_RCLPY_PYTHON or run scripts/setup-venv.sh)");
    };
    let speeds_arg: Vec<String> = speeds.iter().map(|v| s(*v)).collect();
    let mut child = std::process::Command::new(&py)
        .arg(&script)
        .args(["--speeds", &speeds_arg.join(","), "--apex-heights", &s(APEX_M), "--hold-s", &s(hold_s), "--timeout-s", "300"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .with_context(|| format!("starting {} {}", py.display(), script.display()))?;
    // Commanded 0 until the script's first message (at t = 0) arrives; the robot starts at 1 m/s.
    let run = ctx.launch(
        "amasc",
        RUNNING,
        &[("sim_duration_s", s(dur)), ("speed_m_per_s", s(speeds[0])), ("initial_speed_m_per_s", s(speeds[0]))],
        &[("plant", "lockstep.startup_min_ready", "3".into())],
    );
    if run.is_err() {
        let _ = child.kill();
    }
    let out = child.wait_with_output().context("rclpy script")?;
    let run = run?;
    r.data("rclpy_script_output", String::from_utf8_lossy(&out.stdout).trim().to_string());
    let st = states(&run)?;
    let cmds: Vec<HopperCommand> = run.messages("/hopper/command")?;
    // When the controller started using each commanded speed.
    let mut changes: Vec<(f64, f64)> = Vec::new();
    for c in &cmds {
        if changes.last().is_none_or(|x| x.1 != c.commanded_speed_m_per_s) {
            changes.push((time_to_ns(&c.header.stamp) as f64 * 1e-9, c.commanded_speed_m_per_s));
        }
    }
    r.data("command_changes", &changes);
    let all = hops(&st);
    let sum = plant_summary(&run);
    let t_end = st.last().map_or(0.0, t_s);
    r.record("no_fall", flag(fell(&sum).is_none() && t_end >= dur - 1e-3))?;
    let mut rows = Vec::new();
    for v in speeds {
        let Some(pos) = changes.iter().position(|c| c.1 == v) else {
            bail!("commanded speed {v} m/s never reached the controller (changes {changes:?})");
        };
        let t0 = changes[pos].0;
        let t1 = changes.get(pos + 1).map_or(t_end, |c| c.0);
        // Hops whose flight (apex) began after the command: the apex before touchdown i.
        let seg: Vec<Hop> = all.iter().copied().filter(|h| h.touchdown_s > t0 + 0.05 && h.touchdown_s <= t1).collect();
        let errs: Vec<f64> = seg.iter().map(|h| (h.flight_speed_m_per_s - v).abs()).collect();
        let first_in = errs.iter().position(|e| *e <= 0.05);
        let settle = (0..errs.len()).find(|&i| errs[i..].iter().all(|e| *e <= 0.05));
        let worst_after5 = errs.iter().skip(5).copied().fold(0.0, f64::max);
        let stride_speed =
            mean(seg.windows(2).skip(5).map(|w| (w[1].touchdown_x_m - w[0].touchdown_x_m) / (w[1].touchdown_s - w[0].touchdown_s)));
        // The start (pos 0) is judged like the changes: dropped at 1 m/s from standing height, the
        // first hops are its landing transient.
        r.record_with("speed_error", if errs.len() > 5 { worst_after5 } else { f64::NAN }, args![v = v])?;
        r.record_with("hops_to_settle", settle.map_or(f64::NAN, |i| i as f64), args![v = v])?;
        r.record_with("stride_speed", stride_speed, args![v = v])?;
        let body_worst = seg.iter().skip(5).map(|h| (h.apex_body_speed_m_per_s - v).abs()).fold(0.0, f64::max);
        r.record_with("body_speed_error", body_worst, args![v = v])?;
        rows.push(serde_json::json!({"command_m_per_s": v, "from_s": t0, "to_s": t1, "hops": seg.len(), "first_within": first_in, "settled_at_hop": settle,
            "flight_speeds": seg.iter().map(|h| h.flight_speed_m_per_s).collect::<Vec<_>>(), "apex_m": seg.iter().map(|h| h.apex_m).collect::<Vec<_>>()}));
    }
    r.data("segments", rows);
    // Running pitches the body: each flight's leg swing turns it by −(m_f l²/I_b) Δφ.
    let pitch_deg = st.iter().filter(|m| t_s(m) > 5.0).map(|m| m.body_pitch_rad.abs().to_degrees()).fold(0.0, f64::max);
    r.record("pitch_max", pitch_deg)?;
    report_energy(&mut r, "amasc", &run)?;
    r.note("Speed commands sent live by examples/rclpy/hopper_speed_height.py on /hopper/hop_command, stamped t = 0, 10, 20 s and sent 1 s (simulated, from /clock) \
            ahead; raibert_node applies each at the first tick at or after its stamp, so the run is deterministic. \
            Flight speed = centre-of-mass v_x of the flight before each touchdown. AMASC knee, Raibert defaults, rigid ground.");

    let speed: Vec<(f64, f64)> = all.iter().map(|h| (h.touchdown_s, h.flight_speed_m_per_s)).collect();
    let cmd_line: Vec<(f64, f64)> =
        every(&cmds, 20).iter().map(|c| (time_to_ns(&c.header.stamp) as f64 * 1e-9, c.commanded_speed_m_per_s)).collect();
    // The body line first, so the per-hop points stay visible on top of it.
    let v_chart = Chart::new("running: flight (centre-of-mass) speed per hop (AMASC knee)", "time (s)", "m/s")
        .with(Series::line("body v_x", every(&st, 10).iter().map(|m| (t_s(m), m.body_vx_m_per_s)).collect()))
        .with(Series::reference("command", cmd_line))
        .with(Series::points("flight speed", speed));
    let h_chart = Chart::new("apex height per hop", "time (s)", "m")
        .with(Series::points("apex", all.iter().map(|h| (h.touchdown_s, h.apex_m)).collect()));
    let p_chart = Chart::new("body pitch", "time (s)", "deg")
        .with(Series::line("pitch", every(&st, 10).iter().map(|m| (t_s(m), m.body_pitch_rad.to_degrees())).collect()));
    ctx.plot(&mut r, "running.png", &[v_chart, h_chart, p_chart])?;
    ctx.plot(&mut r, "running_motion.png", &[motion_chart("hopper motion, 8-12 s (0.5 m/s command from 10 s)", &st, 8.0, 12.0)])?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 3: Fig. 16, AMASC vs ideal knee.

fn fig16(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("hopper_fig16");
    let (dur, settle) = (16.0, 6.0);
    let mut charts = Vec::new();
    for (gamma, tag) in [(0.0, "gamma0"), (0.5, "gamma05")] {
        let mut res = Vec::new();
        for (knee, config) in [("ideal", IDEAL), ("amasc", AMASC)] {
            let label = format!("{knee}_{tag}");
            let run = ctx.launch(
                &label,
                config,
                &[("sim_duration_s", s(dur)), ("speed_m_per_s", "1.0".into()), ("initial_speed_m_per_s", "1.0".into())],
                &[("raibert", "controller.loss_adaptation_gain", s(gamma))],
            )?;
            let st = states(&run)?;
            let sum = plant_summary(&run);
            let hs: Vec<Hop> = hops(&st).into_iter().filter(|h| h.touchdown_s > settle).collect();
            let apex = mean(hs.iter().map(|h| h.apex_m));
            let stride = mean(hs.windows(2).map(|w| w[1].touchdown_x_m - w[0].touchdown_x_m));
            let speed = mean(hs.iter().map(|h| h.flight_speed_m_per_s));
            let stable = fell(&sum).is_none() && st.last().map_or(0.0, t_s) >= dur - 1e-3;
            r.record_with("stable", flag(stable), args![gamma = gamma, knee = knee, dur = dur])?;
            r.record_with("apex", apex, args![gamma = gamma, knee = knee])?;
            r.record_with("stride", stride, args![gamma = gamma, knee = knee])?;
            r.record_with("speed", speed, args![gamma = gamma, knee = knee])?;
            report_energy(&mut r, &label, &run)?;
            if gamma == 0.0 {
                charts.push(motion_chart(&format!("{knee} knee, γ = 0: motion 10-13 s"), &st, 10.0, 13.0));
            }
            res.push((apex, stride));
        }
        let (da, ds) = (res[1].0 - res[0].0, res[1].1 - res[0].1);
        if gamma == 0.0 {
            // The paper's controller: the AMASC set-point lags, less energy goes in (Fig. 16).
            r.record_with("apex_amasc_minus_ideal_paper_law", da, args![gamma = gamma])?;
            r.record_with("stride_amasc_minus_ideal_paper_law", ds, args![gamma = gamma])?;
        } else {
            // Ours: the apex-energy loss estimate learns the shortfall and closes the gap by design.
            r.record_with("apex_amasc_minus_ideal_loss_estimate", da, args![gamma = gamma])?;
            r.record_with("stride_amasc_minus_ideal_loss_estimate", ds, args![gamma = gamma])?;
        }
    }
    r.note(
        "Running at 1 m/s (start and command), rigid ground, the same Raibert controller and gains for both knees; hops after 6 s. \
            γ = 0: the paper's exact-energy law alone (§4.3); γ = 0.5: plus our apex-energy loss estimate, which hides the knee's \
            energy shortfall by design.",
    );
    ctx.plot(&mut r, "fig16.png", &charts)?;
    Ok(r)
}

// ---------------------------------------------------------------------------------------------------
// Experiment 4: rigid -> soft ground.

fn terrain(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("hopper_terrain");
    let (dur, x_change) = (14.0, 4.0);
    let rel = |a: f64, b: f64| (a - b) / b;
    let mut charts_t = Chart::new("stance duration per hop (rigid -> soft at x = 4 m)", "touchdown x (m)", "s");
    let mut charts_a = Chart::new("apex height per hop", "touchdown x (m)", "m");
    let mut charts_k = Chart::new("knee stiffness at touchdown", "touchdown x (m)", "N/m");
    for adapt in [false, true] {
        let label = if adapt { "with_adaptation" } else { "without_adaptation" };
        let run = ctx.launch(label, TERRAIN, &[("sim_duration_s", s(dur)), ("adaptation", adapt.to_string())], &[])?;
        let st = states(&run)?;
        let sum = plant_summary(&run);
        let all = hops(&st);
        let rigid: Vec<Hop> = all.iter().copied().filter(|h| h.touchdown_x_m < x_change && h.touchdown_s > 3.0).collect();
        let soft: Vec<Hop> = all.iter().copied().filter(|h| h.touchdown_x_m >= x_change).collect();
        if rigid.is_empty() || soft.len() < 5 {
            bail!(
                "{label}: {} rigid and {} soft hops; the run did not reach the soft ground (fell: {:?})",
                rigid.len(),
                soft.len(),
                fell(&sum)
            );
        }
        let (t_r, a_r) = (mean(rigid.iter().map(|h| h.stance_s)), mean(rigid.iter().map(|h| h.apex_m)));
        let late = &soft[soft.len().saturating_sub(5)..];
        let (t_s_late, a_s_late) = (mean(late.iter().map(|h| h.stance_s)), mean(late.iter().map(|h| h.apex_m)));
        let worst_t = soft.iter().skip(3).map(|h| rel(h.stance_s, t_r).abs()).fold(0.0, f64::max);
        let worst_a = soft.iter().skip(3).map(|h| rel(h.apex_m, a_r).abs()).fold(0.0, f64::max);
        let stable = fell(&sum).is_none();
        r.record_with("no_fall", flag(stable), args![label = label])?;
        r.record_with("rigid_stance", t_r, args![label = label])?;
        r.record_with("rigid_apex", a_r, args![label = label])?;
        r.record_with("soft_stance_change", rel(t_s_late, t_r), args![label = label])?;
        r.record_with("soft_apex_change", rel(a_s_late, a_r), args![label = label])?;
        if adapt {
            r.record_with("adapted_stance_change", worst_t, args![label = label])?;
            r.record_with("adapted_apex_change", worst_a, args![label = label])?;
        } else {
            let marked = rel(t_s_late, t_r).abs().max(rel(a_s_late, a_r).abs());
            r.record_with("unadapted_change", marked, args![label = label])?;
        }
        report_energy(&mut r, label, &run)?;
        r.record_with("lockstep_speed", num(&sum, "lockstep_speed_x_realtime"), args![label = label])?;
        if let Some(k) = run.summary("stiffness_scheduler") {
            r.data(&format!("{label}_scheduler_summary"), k.clone());
        }
        r.data(&format!("{label}_soft_hops"), &soft);
        charts_t = charts_t.with(Series::points(label, all.iter().map(|h| (h.touchdown_x_m, h.stance_s)).collect()));
        charts_a = charts_a.with(Series::points(label, all.iter().map(|h| (h.touchdown_x_m, h.apex_m)).collect()));
        charts_k = charts_k.with(Series::points(label, all.iter().map(|h| (h.touchdown_x_m, h.knee_n_per_m)).collect()));
    }
    r.note(
        "AMASC knee running at 1 m/s; ground 1e6 N/m / 2000 N s/m up to x = 4 m, then 3e4 N/m / 350 N s/m. Adaptation: each stance's \
            least-squares ground estimate sets K_leg = 1/(1/K_s* - 1/k_g) (K_s* = 1e4 N/m), applied in flight only. \
            Rigid reference: hops after 3 s before x = 4 m; soft hops counted from the first touchdown past x = 4 m.",
    );
    ctx.plot(&mut r, "terrain.png", &[charts_t, charts_a, charts_k])?;
    Ok(r)
}
