//! Real time (issue 16): the 2-process SEA loop (`launch-configs/default.yaml`: plant_simulator +
//! sea_impedance_node) on the wall clock at 1 kHz, in four cells: idle machine or a CPU hog beside it
//! (one busy-looping process per CPU, normal priority), each with normal scheduling and with both
//! nodes at SCHED_FIFO 50 with locked memory (`realtime.thread_priority`, `realtime.lock_memory`).
//! The figures are the nodes' own (`realtime` in their summaries, definitions in
//! `tendon_contract::realtime`): the plant's tick jitter (actual − scheduled start), the age of the
//! command in effect at each command tick, the state → command round trip, late commands (arrived
//! after the next command tick was due) and missing ones (a command tick with nothing fresh), its
//! compute time per tick; the controller's tick jitter (state arrival against its best-case phase).
//! Seconds per cell: `--duration-s`, else `TENDON_RT_CELL_S`, else 10 (the issue's benchmark is 60).

use anyhow::Context as _;
use serde_json::Value;

use crate::args;
use crate::targets::{flag, Record};
use crate::{Chart, Ctx, Experiment, Results, Series};

pub const EXPERIMENTS: &[Experiment] = &[Experiment {
    name: "realtime_jitter",
    issue: 16,
    about: "SEA loop in real time at 1 kHz, idle vs CPU hog, normal vs SCHED_FIFO: jitter, command age, late/missing commands",
    run: jitter,
    figures: &[
        "late_commands_idle",
        "late_commands_hog",
        "plant_jitter_p50",
        "plant_jitter_p99",
        "plant_jitter_max",
        "command_age_p50",
        "command_age_p99",
        "command_age_max",
        "round_trip_p50",
        "round_trip_p99",
        "missing_commands",
        "compute_p99",
        "controller_jitter_p99",
        "controller_late",
        "fifo_obtained",
    ],
}];

/// Default simulated (= wall) seconds per cell: four cells and their start-up stay near a minute.
const CELL_S: f64 = 10.0;

fn num(v: &Value, path: &str) -> anyhow::Result<f64> {
    path.split('.').try_fold(v, |v, k| v.get(k)).and_then(Value::as_f64).with_context(|| format!("no {path} in {v}"))
}

/// One busy-looping `sh` per CPU at normal priority, killed (and reaped) when dropped.
struct Hog(Vec<std::process::Child>);

impl Hog {
    fn start() -> anyhow::Result<Hog> {
        let n = std::thread::available_parallelism().map_or(2, |n| n.get());
        let mut v = Vec::new();
        for _ in 0..n {
            let c = std::process::Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .stdin(std::process::Stdio::null())
                .spawn()
                .context("cannot start the CPU hog (sh)")?;
            v.push(c);
        }
        Ok(Hog(v))
    }
}

impl Drop for Hog {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn cell_seconds(ctx: &mut Ctx) -> anyhow::Result<f64> {
    let env =
        std::env::var("TENDON_RT_CELL_S").ok().map(|s| s.parse::<f64>().with_context(|| format!("TENDON_RT_CELL_S={s}"))).transpose()?;
    let s = ctx.duration_s().or(env).unwrap_or(CELL_S);
    anyhow::ensure!(s.is_finite() && (1.0..=3600.0).contains(&s), "seconds per cell must be in [1, 3600], got {s}");
    Ok(s)
}

fn jitter(ctx: &mut Ctx) -> anyhow::Result<Results> {
    let cell_s = cell_seconds(ctx)?;
    let mut r = Results::new("realtime_jitter");
    let mut jitter_chart =
        Chart::new("Plant tick jitter (actual − scheduled start), 1 kHz", "quantile [%] (100 = max)", "jitter [µs]").log_y();
    let mut age_chart =
        Chart::new("Age of the command in effect at each command tick, 1 kHz", "quantile [%] (100 = max)", "command age [µs]").log_y();
    let mut fifo_ok = true;
    let mut table = Vec::new();
    for load in ["idle", "CPU hog"] {
        for (sched, prio) in [("normal", 0), ("SCHED_FIFO 50", 50)] {
            let fifo = prio > 0;
            let mut params = vec![("plant", "mode", "realtime".to_string()), ("sea_controller", "lockstep", "false".to_string())];
            if fifo {
                for node in ["plant", "sea_controller"] {
                    params.push((node, "realtime.thread_priority", prio.to_string()));
                    params.push((node, "realtime.lock_memory", "true".to_string()));
                }
            }
            let tag = format!("{}_{}", if load == "idle" { "idle" } else { "hog" }, if fifo { "fifo" } else { "normal" });
            let hog = if load == "idle" { None } else { Some(Hog::start()?) };
            let run = ctx.launch(&tag, "default.yaml", &[("sim_duration_s", format!("{cell_s}"))], &params);
            drop(hog);
            let run = run?;
            let plant = run.summary("plant").context("no plant summary")?;
            let ctrl = run.summary("sea_controller").context("no controller summary")?;
            let p = &plant["realtime"];
            let c = &ctrl["realtime"];
            let s = args![load = load, sched = sched];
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
            if load == "idle" {
                r.record_with("late_commands_idle", late, args![sched = sched])?;
            } else {
                r.record_with("late_commands_hog", late, args![sched = sched])?;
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
                        r.note(format!("{load}: {node}: SCHED_FIFO {prio} not obtained: {}", sum["scheduling"]));
                    }
                    fifo_ok &= ok;
                }
            }
            let label = format!("{load}, {sched}");
            let xs = [50.0, 99.0, 100.0];
            jitter_chart = jitter_chart.with(Series::line(&label, xs.iter().copied().zip(j.iter().map(|v| v.max(0.1))).collect()));
            age_chart = age_chart.with(Series::line(&label, xs.iter().copied().zip(a.iter().map(|v| v.max(0.1))).collect()));
            table.push(serde_json::json!({
                "load": load,
                "scheduling": sched,
                "seconds": cell_s,
                "late_commands_percent": late,
                "missing_commands_percent": missing,
                "plant_tick_jitter_us": {"p50": j[0], "p99": j[1], "max": j[2]},
                "command_age_us": {"p50": a[0], "p99": a[1], "max": a[2]},
                "plant": p,
                "controller": c,
                "plant_scheduling": plant.get("scheduling"),
                "controller_scheduling": ctrl.get("scheduling"),
            }));
        }
    }
    r.record("fifo_obtained", flag(fifo_ok))?;
    r.data("cells", table);
    r.data("seconds_per_cell", cell_s);
    r.note(format!(
        "{cell_s} s of the 1 kHz SEA loop (plant 5 kHz RK4, state and commands at 1 kHz, recorder on) per cell, one host; \
         'CPU hog' = one busy-looping process per CPU at normal priority beside the loop; 'idle' = nothing added (whatever \
         else runs on the machine meanwhile still does). Definitions: docs/architecture.md, \"Real time and faults\"."
    ));
    ctx.plot(&mut r, "realtime_jitter.png", &[jitter_chart, age_chart])?;
    Ok(r)
}
