//! Plant simulator node: runs a `sim-plant` model and exchanges state and commands over DDS.
//!
//! Lockstep (default): publish state(t_k) and `/clock`, wait for the controller's command stamped t_k at
//! its ticks (or apply the safe command after `lockstep.timeout_s`), integrate to t_{k+1}.
//! Real time: step on the wall clock; apply the newest command.
//! The physics is `sim_plant`; this file only wires topics, parameters and timing.

use std::time::{Duration, Instant};

use anyhow::{bail, Context as _};
use serde::{Deserialize, Serialize};
use sim_plant::{SeaParams, SeaPlant, SeaPlantState};
use tendon_msgs::{
    diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue},
    msg::{SeaCommand, SeaState},
    rosgraph_msgs::msg::Clock as ClockMsg,
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Inbox},
    ns_to_time, qos, Clock as _, NodeParams, Runtime, Wait, WallClock,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Mode {
    Lockstep,
    Realtime,
}

/// What the plant applies when a command is missing (timeout) or unusable (NaN).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum SafeCommand {
    HoldLast,
    Zero,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LockstepParams {
    /// Give up waiting for a command after this long (wall), s.
    timeout_s: f64,
    safe_command: SafeCommand,
    /// Before t = 0: wait this long (wall) for the controller and the `startup_min_ready` nodes.
    startup_timeout_s: f64,
    /// Nodes that must announce readiness on `/tendon/ready` before t = 0: the controller, plus any
    /// recorder or probe that must not miss the first messages.
    startup_min_ready: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantNodeParams {
    mode: Mode,
    /// Integration rate, Hz (RK4 fixed step 1/plant_rate_hz).
    plant_rate_hz: f64,
    /// State and `/clock` publication rate, Hz; a divisor of plant_rate_hz.
    publish_rate_hz: f64,
    /// Rate of the command input, Hz; a divisor of publish_rate_hz.
    command_rate_hz: f64,
    /// `/clock` rate, Hz; a divisor of publish_rate_hz. Lockstep controllers use the state's stamp, so
    /// `/clock` only serves `use_sim_time` observers; at 1 kHz it halved the lockstep speed (every
    /// ros2-client node's spinner wakes for each `/clock` sample).
    clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s; 0 = run until stopped.
    sim_duration_s: f64,
    joint: String,
    sea: SeaParams,
    lockstep: LockstepParams,
}

impl Default for PlantNodeParams {
    fn default() -> Self {
        PlantNodeParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 5000.0,
            publish_rate_hz: 1000.0,
            command_rate_hz: 1000.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            joint: "knee".into(),
            sea: SeaParams::default(),
            lockstep: LockstepParams {
                timeout_s: 1.0,
                safe_command: SafeCommand::HoldLast,
                startup_timeout_s: 30.0,
                startup_min_ready: 1,
            },
        }
    }
}

impl PlantNodeParams {
    fn clock_period(&self) -> Result<i64, String> {
        let (_, publish, _) = self.periods()?;
        let c = period_ns(self.clock_rate_hz).ok_or(format!("clock_rate_hz must be finite and > 0, got {}", self.clock_rate_hz))?;
        if c % publish != 0 {
            return Err(format!("clock_rate_hz {} must divide publish_rate_hz {}", self.clock_rate_hz, self.publish_rate_hz));
        }
        Ok(c)
    }

    fn periods(&self) -> Result<(i64, i64, i64), String> {
        let p = |r: f64, n: &str| period_ns(r).ok_or(format!("{n} must be finite and > 0, got {r}"));
        let (plant, publish, command) =
            (p(self.plant_rate_hz, "plant_rate_hz")?, p(self.publish_rate_hz, "publish_rate_hz")?, p(self.command_rate_hz, "command_rate_hz")?);
        if publish % plant != 0 {
            return Err(format!("publish_rate_hz {} must divide plant_rate_hz {}", self.publish_rate_hz, self.plant_rate_hz));
        }
        if command % publish != 0 {
            return Err(format!("command_rate_hz {} must divide publish_rate_hz {}", self.command_rate_hz, self.publish_rate_hz));
        }
        Ok((plant, publish, command))
    }
}

impl NodeParams for PlantNodeParams {
    fn validate(&self) -> Result<(), String> {
        self.clock_period()?;
        self.sea.validate().map_err(|e| e.to_string())?;
        if !(self.sim_duration_s.is_finite() && self.sim_duration_s >= 0.0) {
            return Err(format!("sim_duration_s must be finite and >= 0, got {}", self.sim_duration_s));
        }
        let l = &self.lockstep;
        if !(l.timeout_s > 0.0 && l.timeout_s.is_finite() && l.startup_timeout_s > 0.0 && l.startup_timeout_s.is_finite()) {
            return Err(format!("lockstep timeouts must be finite and > 0, got {} and {}", l.timeout_s, l.startup_timeout_s));
        }
        Ok(())
    }
}

fn state_msg(joint: &str, t_ns: i64, s: &SeaPlantState, u_v: f64) -> SeaState {
    SeaState {
        header: Header { stamp: ns_to_time(t_ns), frame_id: joint.to_string() },
        joint: joint.to_string(),
        motor_position_m: s.x1_m,
        motor_velocity_m_per_s: s.v1_m_per_s,
        output_position_m: s.x3_m,
        output_velocity_m_per_s: s.v3_m_per_s,
        spring_deflection_m: s.spring_deflection_m,
        force_n: s.force_n,
        motor_force_n: s.motor_force_n,
        motor_command_v: u_v,
    }
}

#[derive(Debug, Default)]
struct Stats {
    ticks: u64,
    timeouts: u64,
    rejected: u64,
    publish_failures: u64,
    err_sq_sum: f64,
    err_max: f64,
    err_n: u64,
    /// Wall time from publishing state(t_k) to holding the command for t_k, ns, per waited tick.
    round_trip_ns: Vec<u64>,
}

/// The q-quantile of `v` (sorted in place), µs.
fn quantile_us(v: &mut [u64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable();
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i.min(v.len() - 1)] as f64 / 1e3
}

fn diagnostics(t_ns: i64, node: &str, st: &Stats, speed: f64) -> DiagnosticArray {
    let kv = |k: &str, v: String| KeyValue { key: k.into(), value: v };
    let level = if st.timeouts > 0 || st.rejected > 0 || st.publish_failures > 0 { 1 } else { 0 };
    DiagnosticArray {
        header: Header { stamp: ns_to_time(t_ns), frame_id: String::new() },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{node}: lockstep"),
            message: if level == 0 { "ok".into() } else { "controller answers missing or rejected".into() },
            hardware_id: node.to_string(),
            values: vec![
                kv("ticks", st.ticks.to_string()),
                kv("command_timeouts", st.timeouts.to_string()),
                kv("rejected_commands", st.rejected.to_string()),
                kv("publish_failures", st.publish_failures.to_string()),
                kv("sim_seconds_per_wall_second", format!("{speed:.3}")),
            ],
        }],
    }
}

fn main() {
    if let Err(e) = run() {
        eprintln!("[fatal] plant_simulator: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<PlantNodeParams>::from_env("plant")?;
    let p = rt.params().get();
    let (plant_ns, publish_ns, command_ns) = p.periods().map_err(anyhow::Error::msg)?;
    let clock_ns = p.clock_period().map_err(anyhow::Error::msg)?;
    let substeps = publish_ns / plant_ns;
    let dt_s = plant_ns as f64 * 1e-9;
    let mut plant = SeaPlant::new(p.sea.clone()).context("plant parameters")?;

    let (state_qos, cmd_qos) = match p.mode {
        Mode::Lockstep => (qos::lockstep(), qos::lockstep()),
        Mode::Realtime => (qos::sensor_data(), qos::command()),
    };
    let state_pub = rt.publisher::<SeaState>("state", state_qos)?;
    let clock_pub = rt.publisher::<ClockMsg>("/clock", qos::clock())?;
    let diag_pub = rt.publisher::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    let cmd_sub = rt.subscription::<SeaCommand>("command", cmd_qos)?;
    rt.info(&format!(
        "SEA plant: mode {:?}, {} Hz integration, {} Hz publish, c_tot {:.0} N/m, f_e {:.2} Hz",
        p.mode, p.plant_rate_hz, p.publish_rate_hz, p.sea.c_tot(), p.sea.eigenfrequency_rad_per_s() / std::f64::consts::TAU
    ));

    let node = rt.fully_qualified_name();
    if p.mode == Mode::Lockstep {
        // Start only once the controller's writer is matched (our side) and every expected node says its
        // side is matched too, so no one misses t_0.
        let timeout = Duration::from_secs_f64(p.lockstep.startup_timeout_s);
        let n = p.lockstep.startup_min_ready;
        let w = rt.wait_until(timeout, |rt| cmd_sub.publisher_count(rt) >= 1);
        let w = if w == Wait::Ready { rt.wait_for_ready(n, timeout)? } else { w };
        match w {
            Wait::Ready => rt.info(&format!("lockstep start: ready {:?}", rt.ready_nodes())),
            Wait::Shutdown => return Ok(()),
            Wait::Timeout => bail!(
                "no controller on {} (publishers {}) or fewer than {n} ready nodes (have {:?}) after {} s",
                cmd_sub.topic(),
                cmd_sub.publisher_count(&rt),
                rt.ready_nodes(),
                p.lockstep.startup_timeout_s
            ),
        }
    }

    let end_ns = (p.sim_duration_s * 1e9).round() as i64;
    let mut inbox = Inbox::<SeaCommand>::default();
    let mut u_v = 0.0;
    let mut stats = Stats::default();
    let wall0 = Instant::now();
    let wall_epoch_ns = WallClock.now_ns();
    let mut next_diag_ns = 0i64;
    let mut k: i64 = 0;
    loop {
        let t_ns = k * publish_ns;
        let stamp_ns = match p.mode {
            Mode::Lockstep => t_ns,
            Mode::Realtime => {
                let target = wall0 + Duration::from_nanos(u64::try_from(t_ns).unwrap_or(0));
                while Instant::now() < target && !rt.shutdown_requested() {
                    rt.spin_once(target.saturating_duration_since(Instant::now()));
                }
                wall_epoch_ns + t_ns
            }
        };
        if rt.shutdown_requested() {
            break;
        }
        let s = plant.state();
        let published_at = Instant::now();
        // A reader that cannot keep up makes a reliable publish fail (WouldBlock): count it, go on. In
        // lockstep the controller then misses t_k and the timeout/safe-command path takes over.
        if let Err(e) = state_pub.publish(state_msg(&p.joint, stamp_ns, &s, u_v)) {
            stats.publish_failures += 1;
            rt.warn(&format!("state for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9));
        }
        if t_ns % clock_ns == 0 {
            if clock_pub.publish(ClockMsg { clock: ns_to_time(stamp_ns) }).is_err() {
                stats.publish_failures += 1;
            }
        }
        if t_ns >= next_diag_ns {
            let speed = t_ns as f64 * 1e-9 / wall0.elapsed().as_secs_f64().max(1e-9);
            if diag_pub.publish(diagnostics(stamp_ns, &node, &stats, speed)).is_err() {
                stats.publish_failures += 1;
            }
            next_diag_ns += 1_000_000_000;
        }
        if end_ns > 0 && t_ns >= end_ns {
            break;
        }

        let fresh = match p.mode {
            Mode::Lockstep if t_ns % command_ns == 0 => {
                let w = rt.wait_until(Duration::from_secs_f64(p.lockstep.timeout_s), |_| {
                    while let Some(c) = cmd_sub.take() {
                        inbox.push(c);
                    }
                    inbox.queue_has(stamp_ns)
                });
                match w {
                    Wait::Ready => {
                        stats.round_trip_ns.push(u64::try_from(published_at.elapsed().as_nanos()).unwrap_or(u64::MAX));
                        inbox.take_for(stamp_ns)
                    }
                    Wait::Shutdown => break,
                    Wait::Timeout => {
                        stats.timeouts += 1;
                        rt.warn(&format!(
                            "no command stamped t = {:.6} s on {} within {} s; applying {:?} (timeouts so far: {})",
                            t_ns as f64 * 1e-9, cmd_sub.topic(), p.lockstep.timeout_s, p.lockstep.safe_command, stats.timeouts
                        ));
                        None
                    }
                }
            }
            Mode::Lockstep => None,
            Mode::Realtime => {
                // Newest usable command; every unusable one is still counted and logged.
                let mut newest = None;
                while let Some(c) = cmd_sub.take() {
                    if c.motor_command_v.is_finite() {
                        newest = Some(c);
                    } else {
                        stats.rejected += 1;
                        rt.warn(&format!("rejected non-finite motor command {} at t = {:.6} s", c.motor_command_v, t_ns as f64 * 1e-9));
                    }
                }
                newest
            }
        };
        let waited = p.mode == Mode::Lockstep && t_ns % command_ns == 0;
        match fresh {
            Some(c) if c.motor_command_v.is_finite() => {
                u_v = c.motor_command_v;
                if c.force_reference_n.is_finite() {
                    let e = c.force_reference_n - s.force_n;
                    stats.err_sq_sum += e * e;
                    stats.err_max = stats.err_max.max(e.abs());
                    stats.err_n += 1;
                }
            }
            Some(c) => {
                stats.rejected += 1;
                rt.warn(&format!("rejected non-finite motor command {} at t = {:.6} s; applying {:?}", c.motor_command_v, t_ns as f64 * 1e-9, p.lockstep.safe_command));
                if p.lockstep.safe_command == SafeCommand::Zero {
                    u_v = 0.0;
                }
            }
            None if waited && p.lockstep.safe_command == SafeCommand::Zero => u_v = 0.0,
            None => {}
        }
        for _ in 0..substeps {
            if let Err(e) = plant.step(u_v, None, dt_s) {
                bail!("plant step at t = {:.6} s failed: {e}", plant.time_s());
            }
        }
        stats.ticks += 1;
        k += 1;
    }

    let wall_s = wall0.elapsed().as_secs_f64();
    let sim_s = (k * publish_ns) as f64 * 1e-9;
    let speed = sim_s / wall_s.max(1e-9);
    let t_end_ns = match p.mode {
        Mode::Lockstep => k * publish_ns,
        Mode::Realtime => wall_epoch_ns + k * publish_ns,
    };
    if diag_pub.publish(diagnostics(t_end_ns, &node, &stats, speed)).is_err() {
        stats.publish_failures += 1;
    }
    let rms = if stats.err_n > 0 { (stats.err_sq_sum / stats.err_n as f64).sqrt() } else { f64::NAN };
    rt.summary(&serde_json::json!({
        "simulated_s": sim_s,
        "wall_s": wall_s,
        "lockstep_speed_x_realtime": speed,
        "force_tracking_rms_error_n": rms,
        "force_tracking_max_error_n": stats.err_max,
        "control_ticks": stats.err_n,
        "round_trip_p50_us": quantile_us(&mut stats.round_trip_ns, 0.5),
        "round_trip_p99_us": quantile_us(&mut stats.round_trip_ns, 0.99),
        "command_timeouts": stats.timeouts,
        "rejected_commands": stats.rejected,
        "publish_failures": stats.publish_failures,
    }));
    rt.info(&format!("done: {sim_s:.3} s simulated in {wall_s:.3} s ({speed:.2}x real time), force RMS error {rms:.3} N, {} timeouts", stats.timeouts));
    // Give reliable writers a moment to deliver the last samples before the participant goes away.
    let _ = rt.wait_until(Duration::from_millis(200), |_| false);
    Ok(())
}
