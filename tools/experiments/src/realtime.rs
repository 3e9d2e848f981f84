//! Real time (issue 16): the SEA loop (`launch-configs/default.yaml`: plant_simulator +
//! sea_impedance_node) on the wall clock at 1 kHz, once with normal scheduling and once with both
//! loop threads at SCHED_FIFO 50 with locked memory (`realtime.thread_priority`, `realtime.lock_memory`).
//! The figures are the nodes' own (`realtime` in their summaries, definitions in
//! `tendon_contract::realtime`): the plant's tick jitter (actual − scheduled start), the age of the
//! command in effect at each command tick, the state → command round trip, late commands (arrived
//! after the next command tick was due) and missing ones (a command tick with nothing fresh), its
//! compute time per tick; the controller's tick jitter (state arrival against its best-case phase).

use anyhow::Context as _;
use serde_json::Value;

use crate::args;
use crate::targets::{flag, Record};
use crate::{Chart, Ctx, Experiment, Results, Series};

pub const EXPERIMENTS: &[Experiment] = &[Experiment {
    name: "realtime_jitter",
    issue: 16,
    about: "SEA loop in real time at 1 kHz: tick jitter, command age, late/missing commands, normal vs SCHED_FIFO",
    run: jitter,
    figures: &[
        "plant_jitter_p50",
        "plant_jitter_p99",
        "plant_jitter_max",
        "command_age_p50",
        "command_age_p99",
        "command_age_max",
        "round_trip_p50",
        "round_trip_p99",
        "late_commands",
        "late_commands_fifo",
        "missing_commands",
        "compute_p99",
        "controller_jitter_p99",
        "controller_late",
        "fifo_obtained",
    ],
}];

/// Simulated (= wall) seconds per run: two runs and their start-up stay under 30 s.
const SIM_S: f64 = 6.0;

fn num(v: &Value, path: &str) -> anyhow::Result<f64> {
    path.split('.').fold(Some(v), |v, k| v?.get(k)).and_then(Value::as_f64).with_context(|| format!("no {path} in {v}"))
}

fn jitter(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let mut r = Results::new("realtime_jitter");
    let mut jitter_chart = Chart::new("Plant tick jitter (actual − scheduled start), 1 kHz", "quantile [%] (100 = max)", "jitter [µs]").log_y();
    let mut age_chart =
        Chart::new("Age of the command in effect at each command tick, 1 kHz", "quantile [%] (100 = max)", "command age [µs]").log_y();
    let mut fifo_ok = true;
    let mut table = Vec::new();
    for (label, prio) in [("normal", 0), ("SCHED_FIFO 50", 50)] {
        let fifo = prio > 0;
        let mut params = vec![("plant", "mode", "realtime".to_string()), ("sea_controller", "lockstep", "false".to_string())];
        if fifo {
            for node in ["plant", "sea_controller"] {
                params.push((node, "realtime.thread_priority", prio.to_string()));
                params.push((node, "realtime.lock_memory", "true".to_string()));
            }
        }
        let tag = if fifo { "fifo" } else { "normal" };
        let run = ctx.launch(tag, "default.yaml", &[("sim_duration_s", format!("{SIM_S}"))], &params)?;
        let plant = run.summary("plant").context("no plant summary")?;
        let ctrl = run.summary("sea_controller").context("no controller summary")?;
        let p = &plant["realtime"];
        let c = &ctrl["realtime"];
        let s = args![sched = label];
        let q = |v: &Value, h: &str| -> anyhow::Result<[f64; 3]> {
            Ok([num(v, &format!("{h}.p50_us"))?, num(v, &format!("{h}.p99_us"))?, num(v, &format!("{h}.max_us"))?])
        };
        let j = q(p, "tick_jitter")?;
        let a = q(p, "command_age")?;
        r.record_with("plant_jitter_p50", j[0], s)?;
        r.record_with("plant_jitter_p99", j[1], s)?;
        r.record_with("plant_jitter_max", j[2], s)?;
        r.record_with("command_age_p50", a[0], s)?;
        r.record_with("command_age_p99", a[1], s)?;
        r.record_with("command_age_max", a[2], s)?;
        r.record_with("round_trip_p50", num(p, "command_round_trip.p50_us")?, s)?;
        r.record_with("round_trip_p99", num(p, "command_round_trip.p99_us")?, s)?;
        let late = 100.0 * num(p, "late_fraction")?;
        if fifo {
            r.record("late_commands_fifo", late)?;
        } else {
            r.record("late_commands", late)?;
        }
        let missing = 100.0 * num(p, "missing_fraction")?;
        r.record_with("missing_commands", missing, s)?;
        r.record_with("compute_p99", num(p, "compute.p99_us")?, s)?;
        r.record_with("controller_jitter_p99", num(c, "tick_jitter.p99_us")?, s)?;
        r.record_with("controller_late", 100.0 * num(c, "late_fraction")?, s)?;
        if fifo {
            for (node, sum) in [("plant", plant), ("sea_controller", ctrl)] {
                let o = &sum["scheduling"]["obtained"];
                let ok = o["policy"] == "SCHED_FIFO" && o["thread_priority"] == prio && o["lock_memory"] == true;
                if !ok {
                    r.note(format!("{node}: SCHED_FIFO {prio} not obtained: {}", sum["scheduling"]));
                }
                fifo_ok &= ok;
            }
        }
        let xs = [50.0, 99.0, 100.0];
        jitter_chart = jitter_chart.with(Series::line(label, xs.iter().copied().zip(j.iter().map(|v| v.max(0.1))).collect()));
        age_chart = age_chart.with(Series::line(label, xs.iter().copied().zip(a.iter().map(|v| v.max(0.1))).collect()));
        table.push(serde_json::json!({
            "scheduling": label,
            "plant": p,
            "controller": c,
            "plant_scheduling": plant.get("scheduling"),
            "controller_scheduling": ctrl.get("scheduling"),
        }));
    }
    r.record("fifo_obtained", flag(fifo_ok))?;
    r.data("runs", table);
    r.note(format!(
        "{SIM_S} s of the 1 kHz SEA loop (plant 5 kHz RK4, state and commands at 1 kHz, recorder on) per run, one host, \
         whatever else runs on the machine meanwhile. Definitions: docs/architecture.md, \"Real time and faults\"."
    ));
    ctx.plot(&mut r, "realtime_jitter.png", &[jitter_chart, age_chart])?;
    Ok(r)
}
