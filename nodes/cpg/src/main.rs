//! CPG gait node (seed 002 §III): wires `state` → [`cpg::Cpg`] → `joint_command` + `cpg_state`.
//!
//! Answers each plant state on its tick grid (`rate_hz`, 100 Hz = the paper's rate) with the 8 servo
//! angle commands as `sensor_msgs/msg/JointState` stamped with the state's t_k (lockstep contract;
//! names fl_hip … rr_knee, hips then knees) and its phases as `tendon_msgs/msg/CpgState`; then steps
//! the CPG by 1/rate_hz. The gait and the CPG targets p_d come from the parameters (`gait`,
//! `table_i`, `leg_variant`, `cpg.*`; Table I trot 4 Hz by default), from `gait_command`
//! (`tendon_msgs/msg/GaitCommand`, any time) and from the optional scheduled switch (`switch.*`,
//! deterministic in lockstep). Eq. (6) smooths every change, so no command jumps a phase. A command
//! that fails validation is refused with its reason and the targets stay.

use std::time::Duration;

use cpg::{Cpg, CpgOutput, CpgParams, Gait, GaitCommand as CpgGaitCommand, LegVariant, PerLeg};
use serde::{Deserialize, Serialize};
use tendon_msgs::{
    msg::{CpgState, GaitCommand, QuadrupedState},
    sensor_msgs::msg::JointState,
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Stamped},
    qos, NodeParams, Runtime,
};

const JOINT_NAMES: [&str; 8] = ["fl_hip", "fr_hip", "rl_hip", "rr_hip", "fl_knee", "fr_knee", "rl_knee", "rr_knee"];

/// A gait switch at a simulated time (lockstep: exact and repeatable).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct SwitchParams {
    /// Time of the switch counted from the first state, s; < 0 = no switch.
    at_s: f64,
    /// Gait after the switch.
    #[schemars(extend("enum" = ["pronk", "trot", "bound", "pace", "walk"]))]
    gait: String,
    /// f after the switch, Hz (with `table_i`, Table I's preset at this f).
    #[schemars(extend("x-constraints" = "at_s >= 0: a valid CPG frequency (with table_i, one of Table I’s)"))]
    frequency_hz: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct CpgNodeParams {
    /// CPG rate, Hz (seed 002: 100 Hz on the microcontroller).
    #[schemars(range(min = 1.0 / cpg::MAX_DT_S, max = tendon_runtime::lockstep::MAX_RATE_HZ))]
    rate_hz: f64,
    /// Lockstep (reliable state QoS, answer every t_k) or real time (best-effort state).
    #[schemars(extend("readOnly" = true))]
    lockstep: bool,
    /// Wait this long (wall) for the plant before giving up, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    startup_timeout_s: f64,
    /// pronk | trot | bound | pace | walk.
    #[schemars(extend("enum" = ["pronk", "trot", "bound", "pace", "walk"]))]
    gait: String,
    /// S1 | S2 | S3 ("" = S1): which leg's Table I trot o_r to use.
    #[schemars(extend("enum" = ["S1", "S2", "S3", ""]))]
    leg_variant: String,
    /// true: the targets are Table I's preset for (gait, cpg.frequency_hz, leg_variant) — pronk for
    /// pronk, the trot row for every other gait — with `cpg`'s two gains; false: `cpg.*` as given.
    table_i: bool,
    /// eq. (1)–(6) parameters (Table I trot 4 Hz, α_φ = 1, α_p = 10).
    cpg: CpgParams,
    /// An optional gait switch at a simulated time.
    switch: SwitchParams,
}

impl Default for CpgNodeParams {
    fn default() -> Self {
        CpgNodeParams {
            rate_hz: cpg::PAPER_RATE_HZ,
            lockstep: true,
            startup_timeout_s: 30.0,
            gait: "trot".into(),
            leg_variant: "S1".into(),
            table_i: true,
            cpg: CpgParams::default(),
            switch: SwitchParams { at_s: -1.0, gait: "trot".into(), frequency_hz: 4.0 },
        }
    }
}

fn parse_gait(s: &str) -> Result<Gait, String> {
    match s {
        "pronk" => Ok(Gait::Pronk),
        "trot" => Ok(Gait::Trot),
        "bound" => Ok(Gait::Bound),
        "pace" => Ok(Gait::Pace),
        "walk" => Ok(Gait::Walk),
        _ => Err(format!("unknown gait '{s}' (pronk | trot | bound | pace | walk)")),
    }
}

fn gait_name(g: Gait) -> &'static str {
    match g {
        Gait::Pronk => "pronk",
        Gait::Trot => "trot",
        Gait::Bound => "bound",
        Gait::Pace => "pace",
        Gait::Walk => "walk",
    }
}

fn parse_variant(s: &str) -> Result<LegVariant, String> {
    match s {
        "S1" | "" => Ok(LegVariant::S1),
        "S2" => Ok(LegVariant::S2),
        "S3" => Ok(LegVariant::S3),
        _ => Err(format!("unknown leg variant '{s}' (S1 | S2 | S3)")),
    }
}

/// Table I's preset for a gait at f, keeping the gains of `gains`.
fn table_i(gait: Gait, f_hz: f64, legs: LegVariant, gains: &CpgParams) -> Result<CpgParams, String> {
    let mut p = match gait {
        Gait::Pronk => CpgParams::table_i_pronk(f_hz),
        _ => CpgParams::table_i_trot(f_hz, legs).map_err(|e| e.to_string())?,
    };
    p.phase_coupling_gain_per_s = gains.phase_coupling_gain_per_s;
    p.smoothing_rate_per_s = gains.smoothing_rate_per_s;
    Ok(p)
}

impl CpgNodeParams {
    /// The gait and targets these parameters ask for.
    fn targets(&self) -> Result<(Gait, CpgParams), String> {
        let gait = parse_gait(&self.gait)?;
        let legs = parse_variant(&self.leg_variant)?;
        let p = if self.table_i { table_i(gait, self.cpg.frequency_hz, legs, &self.cpg)? } else { self.cpg };
        p.validate().map_err(|e| e.to_string())?;
        Ok((gait, p))
    }

    fn switch_targets(&self) -> Result<Option<(f64, Gait, CpgParams)>, String> {
        if self.switch.at_s < 0.0 {
            return Ok(None);
        }
        let gait = parse_gait(&self.switch.gait)?;
        let legs = parse_variant(&self.leg_variant)?;
        let p = if self.table_i {
            table_i(gait, self.switch.frequency_hz, legs, &self.cpg)?
        } else {
            CpgParams { frequency_hz: self.switch.frequency_hz, ..self.cpg }
        };
        p.validate().map_err(|e| e.to_string())?;
        Ok(Some((self.switch.at_s, gait, p)))
    }
}

impl NodeParams for CpgNodeParams {
    fn validate(&self) -> Result<(), String> {
        let period = period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        if period as f64 * 1e-9 > cpg::MAX_DT_S {
            return Err(format!("rate_hz {} is below {} Hz (the CPG's longest step)", self.rate_hz, 1.0 / cpg::MAX_DT_S));
        }
        if !(self.startup_timeout_s.is_finite() && self.startup_timeout_s > 0.0) {
            return Err(format!("startup_timeout_s must be finite and > 0, got {}", self.startup_timeout_s));
        }
        if !self.switch.at_s.is_finite() {
            return Err(format!("switch.at_s must be finite, got {}", self.switch.at_s));
        }
        self.targets()?;
        self.switch_targets()?;
        Ok(())
    }
}

/// Applies a `GaitCommand` to the current targets; the result is validated as a whole.
fn apply_gait_command(c: &GaitCommand, gait: Gait, current: &CpgParams) -> Result<(Gait, CpgParams), String> {
    let gait = if c.gait.is_empty() { gait } else { parse_gait(&c.gait)? };
    let legs = parse_variant(&c.leg_variant)?;
    let keep = |x: f64| x.is_nan() || x < 0.0;
    let mut p = *current;
    if c.use_table_i {
        let f = if keep(c.frequency_hz) { current.frequency_hz } else { c.frequency_hz };
        p = table_i(gait, f, legs, current)?;
    }
    if !keep(c.frequency_hz) {
        p.frequency_hz = c.frequency_hz;
    }
    if !keep(c.duty_factor) {
        p.duty_factor = c.duty_factor;
    }
    if !keep(c.knee_retraction_timing_fraction) {
        p.knee_retraction_timing_fraction = c.knee_retraction_timing_fraction;
    }
    if c.set_joint_shape {
        p.hip_amplitude_rad = PerLeg::from_array(c.hip_amplitude_rad);
        p.hip_offset_rad = PerLeg::from_array(c.hip_offset_rad);
        p.knee_amplitude_rad = PerLeg::from_array(c.knee_amplitude_rad);
        p.knee_offset_rad = PerLeg::from_array(c.knee_offset_rad);
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok((gait, p))
}

fn main() {
    tendon_runtime::run_main("cpg_node", run);
}

fn cpg_state_msg(stamp: &Header, gait: Gait, cpg: &Cpg, out: &CpgOutput) -> CpgState {
    let s = cpg.smoothed();
    CpgState {
        header: stamp.clone(),
        gait: gait_name(gait).into(),
        phases_rad: out.phases_rad,
        stance: out.stance,
        phase_offsets_rad: s.phase_offsets_rad,
        frequency_hz: s.frequency_hz,
        duty_factor: s.duty_factor,
        knee_retraction_timing_fraction: s.knee_retraction_timing_fraction,
        joint_commands_rad: out.joint_commands_rad(),
    }
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<CpgNodeParams>::from_env("cpg")?;
    let p = rt.params().get();
    let mut seen_version = rt.params().version();
    let (mut gait, mut target) = p.targets().map_err(anyhow::Error::msg)?;
    let mut switch = p.switch_targets().map_err(anyhow::Error::msg)?;
    let mut period = period_ns(p.rate_hz).unwrap_or(10_000_000);
    let lockstep = p.lockstep;
    let state_q = if lockstep { qos::lockstep() } else { qos::sensor_data() };
    let out_q = if lockstep { qos::lockstep() } else { qos::command() };
    let state_sub = rt.subscription::<QuadrupedState>("state", state_q)?;
    let gait_sub = rt.subscription::<GaitCommand>("gait_command", qos::command())?;
    let cmd_pub = rt.publisher::<JointState>("joint_command", out_q.clone())?;
    let cpg_pub = rt.publisher::<CpgState>("cpg_state", out_q)?;
    let mut cpg = Cpg::new(&target, &CpgGaitCommand { gait }).map_err(|e| anyhow::anyhow!("{e}"))?;
    rt.info(&format!(
        "CPG at {} Hz: {} f = {} Hz d = {} o_r = {} (α_φ = {}, α_p = {}), {} -> {}",
        p.rate_hz,
        gait_name(gait),
        target.frequency_hz,
        target.duty_factor,
        target.knee_retraction_timing_fraction,
        target.phase_coupling_gain_per_s,
        target.smoothing_rate_per_s,
        state_sub.topic(),
        cmd_pub.topic()
    ));

    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && cmd_pub.subscription_count(rt) >= 1,
        || format!("no plant on {} / {}", state_sub.topic(), cmd_pub.topic()),
    )?;
    if !started {
        return Ok(());
    }

    let (mut answered, mut switches, mut refused) = (0u64, 0u64, 0u64);
    let mut next_tick_ns: Option<i64> = None;
    let mut t0_ns: Option<i64> = None;
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        if rt.params().version() != seen_version {
            seen_version = rt.params().version();
            let np = rt.params().get();
            // Validated by the parameter server already.
            if let Ok((g, t)) = np.targets() {
                if g != gait {
                    switches += 1;
                }
                (gait, target) = (g, t);
            }
            switch = np.switch_targets().unwrap_or(None);
            period = period_ns(np.rate_hz).unwrap_or(period);
            rt.info(&format!("parameters updated: {} f = {} Hz", gait_name(gait), target.frequency_hz));
        }
        while let Some(c) = gait_sub.take() {
            match apply_gait_command(&c, gait, &target) {
                Ok((g, t)) => {
                    if g != gait {
                        switches += 1;
                    }
                    rt.info(&format!(
                        "gait command: {} -> {}, f {} -> {} Hz",
                        gait_name(gait),
                        gait_name(g),
                        target.frequency_hz,
                        t.frequency_hz
                    ));
                    (gait, target) = (g, t);
                }
                Err(e) => {
                    refused += 1;
                    rt.warn(&format!("refused gait command (gait '{}'): {e}; keeping {}", c.gait, gait_name(gait)));
                }
            }
        }
        while let Some(s) = state_sub.take() {
            let t_ns = s.stamp_ns();
            let t0 = *t0_ns.get_or_insert(t_ns);
            if next_tick_ns.is_some_and(|n| t_ns < n) {
                continue;
            }
            next_tick_ns = Some(t_ns + period);
            if let Some((at_s, g, t)) = switch {
                if (t_ns - t0) as f64 * 1e-9 >= at_s - 1e-9 {
                    rt.info(&format!(
                        "scheduled switch at t = {:.3} s: {} -> {} f = {} Hz",
                        at_s,
                        gait_name(gait),
                        gait_name(g),
                        t.frequency_hz
                    ));
                    if g != gait {
                        switches += 1;
                    }
                    (gait, target) = (g, t);
                    switch = None;
                }
            }
            // Commands for [t_k, t_k+1) are the CPG's output at t_k; then advance to t_k+1.
            let out = cpg.output();
            let stamp = Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() };
            let js = JointState {
                header: stamp.clone(),
                name: JOINT_NAMES.iter().map(|n| n.to_string()).collect(),
                position: out.joint_commands_rad().to_vec(),
                velocity: Vec::new(),
                effort: Vec::new(),
            };
            if let Err(e) = cmd_pub.publish(js) {
                rt.warn(&format!("joint command for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9));
            }
            if let Err(e) = cpg_pub.publish(cpg_state_msg(&stamp, gait, &cpg, &out)) {
                rt.warn(&format!("CPG state for t = {:.6} s not published: {e}", t_ns as f64 * 1e-9));
            }
            if let Err(e) = cpg.try_step(&target, &CpgGaitCommand { gait }, period as f64 * 1e-9) {
                rt.warn(&format!("CPG step at t = {:.6} s refused: {e}", t_ns as f64 * 1e-9));
            }
            answered += 1;
        }
    }
    let phases = cpg.phases_rad();
    rt.summary(&serde_json::json!({
        "commands_sent": answered,
        "gait": gait_name(gait),
        "gait_switches": switches,
        "refused_gait_commands": refused,
        "final_phases_rad": phases,
        "final_frequency_hz": cpg.smoothed().frequency_hz,
    }));
    Ok(())
}
