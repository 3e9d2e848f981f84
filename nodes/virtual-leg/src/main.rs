//! Virtual-leg stiffness controller node (seed 004): wires `state` (VirtualLegState) →
//! TBA / SFA / position law → `command` (VirtualLegCommand, the x_d* set point).
//!
//! K_virtual comes from `stiffness.source`: `schedule` (piecewise-linear in time, the §4.1
//! 20 → 5 → 20 kN/m test), `phase_profile` (touchdown → ramp → stance, triggered by the foot
//! force, §4.2; `stiffness_schedule::phase`) or `upstream` (chained lockstep: wait for the
//! `scheduled_stiffness` StiffnessCommand stamped t_k, e.g. from `stiffness_scheduler_node` profile
//! `phase`; hold the last after `stiffness.upstream_timeout_s`). A `stiffness_command`
//! (StiffnessCommand) overrides any of them from its stamp on, ramping over its `ramp_time_s`. NaN/inf stiffness commands are
//! refused and out-of-range ones clamped to [min, max], with the reason logged.
//! Lockstep: each state on the tick grid is answered with a command stamped the same t_k.

use std::time::Duration;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};
use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegState as LegState};
use stiffness_schedule::phase::{Phase, PhaseProfile, PhaseProfileParams};
use tendon_msgs::{
    msg::{StiffnessCommand, VirtualLegCommand, VirtualLegState},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Inbox, Stamped, TickGrid, Upstream},
    qos, NodeParams, Runtime,
};
use virtual_leg::{StiffnessLaw, SurfaceFit, TorqueBalance};

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct StiffnessParams {
    /// `schedule`, `phase_profile` (in this node) or `upstream` (`scheduled_stiffness`, chained lockstep).
    #[schemars(extend("enum" = ["schedule", "phase_profile", "upstream"]))]
    source: String,
    /// `upstream`: give up waiting for the t_k stiffness after this long (wall), hold the last, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    upstream_timeout_s: f64,
    /// Schedule knots, s (increasing); K is linear between knots and held outside.
    #[schemars(extend("x-constraints" = "finite, increasing, same non-zero length as schedule_stiffness_n_per_m"))]
    schedule_times_s: Vec<f64>,
    /// Schedule values, N/m (same length as the times).
    #[schemars(extend("x-constraints" = "each in [min_stiffness_n_per_m, max_stiffness_n_per_m]"))]
    schedule_stiffness_n_per_m: Vec<f64>,
    /// Commands below this are clamped, N/m (§4: the robot's range is 5–20 kN/m).
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "<= max_stiffness_n_per_m"))]
    min_stiffness_n_per_m: f64,
    /// Commands above this are clamped, N/m.
    #[schemars(extend("x-constraints" = ">= min_stiffness_n_per_m"))]
    max_stiffness_n_per_m: f64,
    /// The landing profile (source `phase_profile`).
    phase_profile: PhaseProfileParams,
}

impl Default for StiffnessParams {
    fn default() -> Self {
        StiffnessParams {
            source: "schedule".into(),
            upstream_timeout_s: 1.0,
            schedule_times_s: vec![0.0],
            schedule_stiffness_n_per_m: vec![20e3],
            min_stiffness_n_per_m: 1e3,
            max_stiffness_n_per_m: 60e3,
            phase_profile: PhaseProfileParams::default(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
struct PositionParams {
    /// Position law: hold the actuator at this x_d, m (a rigid, position-controlled actuator:
    /// the leg's only compliance is then the VSEU in series).
    actuator_setpoint_m: f64,
}

impl Default for PositionParams {
    fn default() -> Self {
        PositionParams { actuator_setpoint_m: 0.024 }
    }
}

/// The node reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
#[schemars(extend("readOnly" = true))]
struct LegNodeParams {
    /// Control rate, Hz.
    #[schemars(range(max = tendon_runtime::lockstep::MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0))]
    rate_hz: f64,
    /// Leg name, stamped into every command (frame_id).
    leg: String,
    /// Lockstep QoS (must match the plant).
    lockstep: bool,
    /// Wait this long (wall) for the plant, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    startup_timeout_s: f64,
    /// `tba` (eqs. 4–6), `sfa` (eq. 8) or `position` (no stiffness control; baseline of Fig. 14).
    #[schemars(extend("enum" = ["tba", "sfa", "position"]))]
    law: String,
    /// Where K_virtual comes from, and its limits.
    stiffness: StiffnessParams,
    /// The position law (law position).
    position: PositionParams,
    /// Geometry and VSEU the laws are fitted to (must describe the plant).
    model: VirtualLegParams,
}

impl Default for LegNodeParams {
    fn default() -> Self {
        LegNodeParams {
            rate_hz: 1000.0,
            leg: "left".into(),
            lockstep: true,
            startup_timeout_s: 30.0,
            law: "tba".into(),
            stiffness: StiffnessParams::default(),
            position: PositionParams::default(),
            model: VirtualLegParams::default(),
        }
    }
}

impl NodeParams for LegNodeParams {
    fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        if !["tba", "sfa", "position"].contains(&self.law.as_str()) {
            return Err(format!("unknown law {:?}; expected tba, sfa or position", self.law));
        }
        let s = &self.stiffness;
        if !["schedule", "phase_profile", "upstream"].contains(&s.source.as_str()) {
            return Err(format!("unknown stiffness.source {:?}; expected schedule, phase_profile or upstream", s.source));
        }
        if !(s.upstream_timeout_s.is_finite() && s.upstream_timeout_s > 0.0) {
            return Err(format!("stiffness.upstream_timeout_s must be finite and > 0, got {}", s.upstream_timeout_s));
        }
        if !(s.min_stiffness_n_per_m.is_finite()
            && s.min_stiffness_n_per_m > 0.0
            && s.max_stiffness_n_per_m.is_finite()
            && s.max_stiffness_n_per_m >= s.min_stiffness_n_per_m)
        {
            return Err(format!(
                "need 0 < min_stiffness_n_per_m <= max_stiffness_n_per_m, got {} / {}",
                s.min_stiffness_n_per_m, s.max_stiffness_n_per_m
            ));
        }
        if s.schedule_times_s.is_empty() || s.schedule_times_s.len() != s.schedule_stiffness_n_per_m.len() {
            return Err("stiffness.schedule_times_s and schedule_stiffness_n_per_m need the same, non-zero length".into());
        }
        if s.schedule_times_s.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan()) || s.schedule_times_s.iter().any(|t| !t.is_finite()) {
            return Err("stiffness.schedule_times_s must be finite and increasing".into());
        }
        if let Some(k) = s
            .schedule_stiffness_n_per_m
            .iter()
            .find(|k| !(k.is_finite() && **k >= s.min_stiffness_n_per_m && **k <= s.max_stiffness_n_per_m))
        {
            return Err(format!("schedule stiffness {k} N/m outside [{}, {}]", s.min_stiffness_n_per_m, s.max_stiffness_n_per_m));
        }
        s.phase_profile.validate().map_err(|e| e.to_string())?;
        if !self.position.actuator_setpoint_m.is_finite() {
            return Err("position.actuator_setpoint_m must be finite".into());
        }
        self.model.validate().map_err(|e| e.to_string())
    }
}

/// Piecewise-linear K(t), N/m.
fn schedule_k(times: &[f64], ks: &[f64], t: f64) -> f64 {
    match times.iter().position(|&x| x > t) {
        None => ks.last().copied().unwrap_or(f64::NAN),
        Some(0) => ks[0],
        Some(i) => {
            let s = (t - times[i - 1]) / (times[i] - times[i - 1]);
            ks[i - 1] + s * (ks[i] - ks[i - 1])
        }
    }
}

/// A topic override: from `from_k` at `start_s` linearly to `to_k` over `ramp_s`.
#[derive(Debug, Clone, Copy)]
struct Override {
    start_s: f64,
    from_k: f64,
    to_k: f64,
    ramp_s: f64,
}

impl Override {
    fn at(&self, t: f64) -> f64 {
        if self.ramp_s <= 0.0 {
            return self.to_k;
        }
        let s = ((t - self.start_s) / self.ramp_s).clamp(0.0, 1.0);
        self.from_k + s * (self.to_k - self.from_k)
    }
}

fn leg_state(m: &VirtualLegState) -> LegState {
    LegState {
        hip_height_m: m.hip_height_m,
        hip_velocity_m_per_s: m.hip_velocity_m_per_s,
        actuator_m: m.actuator_m,
        knee_angle_rad: m.knee_angle_rad,
        vseu_length_m: m.vseu_length_m,
        vseu_force_n: m.vseu_force_n,
        foot_force_n: m.foot_force_n,
        k_virtual_n_per_m: m.k_virtual_n_per_m,
        vseu_in_range: true,
        in_contact: m.in_contact,
        ground_force_n: m.ground_force_n,
    }
}

fn main() {
    tendon_runtime::run_main("virtual_leg_node", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<LegNodeParams>::from_env("leg_controller")?;
    let p = rt.params().get();
    let q = if p.lockstep { qos::lockstep() } else { qos::sensor_data() };
    let cmd_q = if p.lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<VirtualLegState>("state", q)?;
    let k_sub = rt.subscription::<StiffnessCommand>("stiffness_command", qos::command())?;
    let cmd_pub = rt.publisher::<VirtualLegCommand>("command", cmd_q.clone())?;
    let upstream = p.stiffness.source == "upstream";
    let up_sub = if upstream { Some(rt.subscription::<StiffnessCommand>("scheduled_stiffness", cmd_q)?) } else { None };
    // The offline fits of §3.2/§3.3, done once at start-up (tens of ms).
    let tba = TorqueBalance::fit(&p.model.geometry, &p.model.vseu).context("TBA fit (eqs. 4-5)")?;
    let sfa = SurfaceFit::fit(&p.model.geometry, &p.model.vseu).context("SFA fit (eq. 8)")?;
    rt.info(&format!("virtual leg controller at {} Hz, law {}, stiffness from {}", p.rate_hz, p.law, p.stiffness.source));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| {
            state_sub.publisher_count(rt) >= 1
                && cmd_pub.subscription_count(rt) >= 1
                && up_sub.as_ref().is_none_or(|u| u.publisher_count(rt) >= 1)
        },
        || format!("no plant on {} / {} (or no scheduler on scheduled_stiffness)", state_sub.topic(), cmd_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    // dt is not used: the laws are static maps of the state.
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), p.lockstep);
    let mut profile = PhaseProfile::default();
    let mut inbox = Inbox::<StiffnessCommand>::default();
    let (mut upstream_timeouts, mut upstream_refused) = (0u64, 0u64);
    let mut upstream_k = f64::NAN;
    let mut pending: Vec<(i64, f64, f64)> = Vec::new(); // (stamp, K, ramp)
    let mut over: Option<Override> = None;
    let mut last_k = f64::NAN;
    let (mut answered, mut refused, mut failed) = (0u64, 0u64, 0u64);
    let (mut touchdown_s, mut ramp_done_s) = (f64::NAN, f64::NAN);
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(c) = k_sub.take() {
            let s = &p.stiffness;
            if !(c.stiffness_n_per_m.is_finite() && c.ramp_time_s.is_finite() && c.ramp_time_s >= 0.0) {
                refused += 1;
                rt.warn(&format!(
                    "refused stiffness command {} N/m (ramp {} s): not finite / negative ramp",
                    c.stiffness_n_per_m, c.ramp_time_s
                ));
                continue;
            }
            let k = c.stiffness_n_per_m.clamp(s.min_stiffness_n_per_m, s.max_stiffness_n_per_m);
            if k != c.stiffness_n_per_m {
                rt.warn(&format!(
                    "stiffness command {} N/m outside [{}, {}]: clamped to {k}",
                    c.stiffness_n_per_m, s.min_stiffness_n_per_m, s.max_stiffness_n_per_m
                ));
            }
            let st = i64::from(c.header.stamp.sec) * 1_000_000_000 + i64::from(c.header.stamp.nanosec);
            pending.push((st, k, c.ramp_time_s));
        }
        while let Some(m) = state_sub.take() {
            let t_ns = m.stamp_ns();
            if grid.accept(t_ns).is_none() {
                continue;
            }
            let t = grid.elapsed_s(t_ns);
            let s = &p.stiffness;
            let base = if let Some(up) = &up_sub {
                // Chained lockstep: answer t_k only with the scheduler's K for t_k.
                match rt.wait_for_stamped(up, &mut inbox, t_ns, Duration::from_secs_f64(s.upstream_timeout_s)) {
                    Upstream::Shutdown => break,
                    Upstream::Got(c) if c.stiffness_n_per_m.is_finite() => {
                        let k = c.stiffness_n_per_m.clamp(s.min_stiffness_n_per_m, s.max_stiffness_n_per_m);
                        if k != c.stiffness_n_per_m && upstream_refused == 0 {
                            rt.warn(&format!(
                                "scheduled stiffness {} N/m outside [{}, {}]: clamped",
                                c.stiffness_n_per_m, s.min_stiffness_n_per_m, s.max_stiffness_n_per_m
                            ));
                        }
                        upstream_k = k;
                        k
                    }
                    Upstream::Got(c) => {
                        upstream_refused += 1;
                        rt.warn(&format!(
                            "refused scheduled stiffness {} N/m for t = {t:.4} s; holding {upstream_k} N/m",
                            c.stiffness_n_per_m
                        ));
                        upstream_k
                    }
                    Upstream::Missing => {
                        upstream_timeouts += 1;
                        if upstream_timeouts == 1 || upstream_timeouts.is_power_of_two() {
                            rt.warn(&format!(
                                "no scheduled stiffness stamped t = {t:.6} s; holding {upstream_k} N/m ({upstream_timeouts} so far)"
                            ));
                        }
                        upstream_k
                    }
                }
            } else if s.source == "phase_profile" {
                let o = profile.step(&s.phase_profile, t, m.ground_force_n);
                if let Some(ev) = o.event {
                    rt.info(&format!(
                        "phase event {ev:?} at t = {t:.4} s (GRF {:.1} N), K {:.0} N/m",
                        m.ground_force_n, o.stiffness_n_per_m
                    ));
                    match ev {
                        stiffness_schedule::phase::PhaseEvent::Touchdown => touchdown_s = t,
                        stiffness_schedule::phase::PhaseEvent::StanceReached => ramp_done_s = t,
                        stiffness_schedule::phase::PhaseEvent::Liftoff => {}
                    }
                }
                o.stiffness_n_per_m
            } else {
                schedule_k(&s.schedule_times_s, &s.schedule_stiffness_n_per_m, t)
            };
            let mut i = 0;
            while i < pending.len() {
                if pending[i].0 <= t_ns {
                    let (_, k, ramp) = pending.remove(i);
                    let from = over.map_or(base, |o| o.at(t));
                    over = Some(Override { start_s: t, from_k: from, to_k: k, ramp_s: ramp });
                    rt.info(&format!("stiffness command: {from:.0} -> {k:.0} N/m over {ramp} s from t = {t:.4} s"));
                } else {
                    i += 1;
                }
            }
            let k = over.map_or(base, |o| o.at(t));
            let ls = leg_state(&m);
            let x = match p.law.as_str() {
                "position" => Ok(p.position.actuator_setpoint_m),
                "sfa" => StiffnessLaw::SurfaceFit(&sfa).x_d_star_m(k, &ls),
                _ => StiffnessLaw::TorqueBalance(&tba).x_d_star_m(k, &ls),
            };
            let x_d = match x {
                Ok(x) => x,
                Err(e) => {
                    // In flight the knee angle is the free one; a refused law holds the measured x_d.
                    failed += 1;
                    if failed == 1 || failed.is_power_of_two() {
                        rt.warn(&format!(
                            "{} law refused at t = {t:.4} s ({e}); holding x_d = {:.4} m ({failed} so far)",
                            p.law, m.actuator_m
                        ));
                    }
                    m.actuator_m
                }
            };
            let phase = match (s.source.as_str(), profile.phase) {
                ("phase_profile", Phase::Flight) => "flight",
                ("phase_profile", Phase::Landing { .. }) => "landing",
                ("phase_profile", Phase::Stance { .. }) => "stance",
                ("upstream", _) => "upstream",
                _ => "none",
            };
            last_k = k;
            if let Err(e) = cmd_pub.publish(VirtualLegCommand {
                header: Header { stamp: m.header.stamp.clone(), frame_id: m.header.frame_id.clone() },
                leg: p.leg.clone(),
                actuator_setpoint_m: x_d,
                stiffness_n_per_m: if p.law == "position" { f64::NAN } else { k },
                law: p.law.clone(),
                phase: phase.into(),
            }) {
                rt.warn(&format!("command for t = {t:.6} s not published: {e}"));
            }
            answered += 1;
        }
    }
    rt.summary(&serde_json::json!({
        "commands_sent": answered,
        "law": p.law,
        "last_stiffness_n_per_m": last_k,
        "refused_stiffness_commands": refused,
        "law_failures": failed,
        "touchdown_s": touchdown_s,
        "ramp_done_s": ramp_done_s,
        "upstream_timeouts": upstream_timeouts,
        "upstream_refused": upstream_refused,
    }));
    Ok(())
}
