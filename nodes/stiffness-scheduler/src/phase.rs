//! The landing part of the scheduler (profile `phase`, seed 004 §4.2, Fig. 13): `state`
//! (`VirtualLegState`) → the pure touchdown → ramp → stance profile
//! ([`stiffness_schedule::phase`]) → `scheduled_stiffness` (`StiffnessCommand`, K_virtual for t_k).
//!
//! The ramp is started by the contact event (the ground force crossing
//! `contact_force_threshold_n`), not by a clock. Chained lockstep: every state on the tick grid is
//! answered with a command stamped the same t_k; `virtual_leg_node` with `stiffness.source:
//! upstream` waits for it before it answers the plant. `ramp_time_s` is 0 in every command (the
//! profile itself ramps, one value per tick). Live overrides still go to the leg controller's own
//! `stiffness_command` topic. Safe output: the last stiffness sent (or the touchdown stiffness).

use serde::{Deserialize, Serialize};
use stiffness_schedule::phase::{Phase, PhaseEvent, PhaseProfile, PhaseProfileParams};
use tendon_contract::{Backend, Binder, Controller, Io, Out, OutputSpec, RunParams, Tick};
use tendon_msgs::msg::{StiffnessCommand, VirtualLegState};

use crate::SchedulerNodeParams;

/// `phase.*` parameters (set in the launch file, e.g. `launch-configs/virtual_leg_landing.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseParams {
    /// Leg name written to each command's `joint`.
    pub leg: String,
    /// K_td, K_st, hold, ramp and the contact/liftoff force thresholds (10 → 20 kN/m over 0.2 s).
    pub profile: PhaseProfileParams,
}

impl Default for PhaseParams {
    fn default() -> Self {
        PhaseParams { leg: "left".into(), profile: PhaseProfileParams::default() }
    }
}

impl PhaseParams {
    /// The profile's ranges (K > 0, ramp > 0, contact threshold > liftoff threshold ≥ 0).
    pub fn validate(&self) -> Result<(), String> {
        self.profile.validate().map_err(|e| format!("phase.profile: {e}"))
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Flight => "flight",
        Phase::Landing { .. } => "landing",
        Phase::Stance { .. } => "stance",
    }
}

#[derive(Debug)]
pub struct PhaseScheduler {
    p: PhaseParams,
    profile: PhaseProfile,
    out: Out<StiffnessCommand>,
    answered: u64,
    touchdowns: u64,
    touchdown_s: f64,
    stance_s: f64,
    last_k: f64,
    last_phase: &'static str,
}

impl PhaseScheduler {
    fn send(&mut self, tick: &Tick, k: f64, io: &mut Io<'_>) {
        io.publish(
            &self.out,
            StiffnessCommand {
                header: tick.header.clone(),
                joint: self.p.leg.clone(),
                stiffness_n_per_m: k,
                damping_n_s_per_m: 0.0,
                setpoint_m: 0.0,
                ramp_time_s: 0.0,
            },
        );
        self.answered += 1;
    }
}

impl Controller for PhaseScheduler {
    const NAME: &'static str = crate::NODE_NAME;
    type Params = SchedulerNodeParams;
    type State = VirtualLegState;

    fn run_defaults() -> RunParams {
        RunParams::at(1000.0)
    }
    fn validate(p: &SchedulerNodeParams, run: &RunParams) -> Result<(), String> {
        crate::validate(p, run)
    }
    fn new<B: Backend>(p: &SchedulerNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        Ok(PhaseScheduler {
            p: p.phase.clone(),
            profile: PhaseProfile::default(),
            out: b.output(OutputSpec::answer("scheduled_stiffness"))?,
            answered: 0,
            touchdowns: 0,
            touchdown_s: f64::NAN,
            stance_s: f64::NAN,
            last_k: f64::NAN,
            last_phase: "flight",
        })
    }
    fn describe(&self) -> String {
        let pp = &self.p.profile;
        format!(
            "profile phase: K {:.0} N/m in flight and at touchdown (ground force >= {} N), hold {} s, ramp to {:.0} N/m over {} s, liftoff below {} N",
            pp.touchdown_stiffness_n_per_m, pp.contact_force_threshold_n, pp.hold_s, pp.stance_stiffness_n_per_m, pp.ramp_duration_s, pp.liftoff_force_threshold_n
        )
    }

    fn update(&mut self, tick: &Tick, s: &VirtualLegState, io: &mut Io<'_>) -> Result<(), String> {
        // Same clock as virtual_leg_node's own profile: time from the first state (dt is not used).
        let t = tick.elapsed_s;
        let o = self.profile.step(&self.p.profile, t, s.ground_force_n);
        if let Some(ev) = o.event {
            io.info(format!("phase event {ev:?} at t = {t:.4} s (GRF {:.1} N), K {:.0} N/m", s.ground_force_n, o.stiffness_n_per_m));
            match ev {
                PhaseEvent::Touchdown => {
                    self.touchdowns += 1;
                    if self.touchdown_s.is_nan() {
                        self.touchdown_s = t;
                    }
                }
                PhaseEvent::StanceReached => {
                    if self.stance_s.is_nan() {
                        self.stance_s = t;
                    }
                }
                PhaseEvent::Liftoff => {}
            }
        }
        self.last_phase = phase_name(o.phase);
        self.last_k = o.stiffness_n_per_m;
        self.send(tick, o.stiffness_n_per_m, io);
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, _: Option<&VirtualLegState>, io: &mut Io<'_>) {
        let k = if self.last_k.is_finite() { self.last_k } else { self.p.profile.touchdown_stiffness_n_per_m };
        self.send(tick, k, io);
    }

    fn params_changed(&mut self, p: &SchedulerNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        self.p = p.phase.clone();
        Ok(None)
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "profile": "phase",
            "stiffness_commands_sent": self.answered,
            "touchdowns": self.touchdowns,
            "touchdown_s": self.touchdown_s,
            "stance_reached_s": self.stance_s,
            "last_stiffness_n_per_m": self.last_k,
            "last_phase": self.last_phase,
        })
    }
}
