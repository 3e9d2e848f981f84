//! The `terrain` profile (issue 6, seed 001 §2): terrain adaptation for the Raibert hopper.
//! `state` (`tendon_msgs/msg/HopperState`) → [`stiffness_schedule::terrain::StiffnessSchedule`] → `leg_stiffness`
//! (`tendon_msgs/msg/StiffnessCommand`, stamped t_k: chained lockstep, `raibert_node` with
//! `stiffness_source: upstream` waits for it).
//!
//! Each stance feeds the ground fit `F_n = k_g p + b_g ṗ` (foot load cell against penetration) and the
//! knee fit `F = K̂_leg Δx`; at lift-off the schedule sets `K_leg = 1/(1/K_s* − 1/k̂_g)` so the vertical
//! stiffness of leg and ground in series stays at `K_s*` (`terrain.*` = `raibert::ScheduleParams`).
//! The new value is published from lift-off on, i.e. in flight only: the controller holds the
//! stiffness latched at touchdown through the stance, and the AMASC pretension (rate-limited) moves only
//! while the leg is unloaded. A contact loss shorter than `MIN_STANCE_S` after touchdown is a foot
//! rebound and does not end the stance. `terrain.enabled: false` keeps `K_s*` (clamped to the leg range):
//! the same graph without adaptation.
//! Safe output: the schedule's current leg stiffness (unchanged by a bad sample).

use stiffness_schedule::terrain::{ScheduleParams, StiffnessSchedule};
use tendon_contract::{Backend, Binder, Controller, Io, Out, OutputSpec, RunParams, Tick};
use tendon_msgs::msg::{HopperState, StiffnessCommand};

use crate::SchedulerNodeParams;

/// A stance shorter than this is a foot rebound, not a hop, s.
const MIN_STANCE_S: f64 = 0.05;

#[derive(Debug)]
pub struct TerrainScheduler {
    tp: ScheduleParams,
    sched: StiffnessSchedule,
    out: Out<StiffnessCommand>,
    touchdown_ns: Option<i64>,
    answered: u64,
    stances: u64,
    last_k: f64,
}

impl TerrainScheduler {
    fn send(&mut self, tick: &Tick, io: &mut Io<'_>) {
        let k = self.sched.leg_stiffness_n_per_m(&self.tp);
        io.publish(
            &self.out,
            StiffnessCommand {
                header: tick.header.clone(),
                joint: "knee".into(),
                stiffness_n_per_m: k,
                damping_n_s_per_m: 38.0,
                setpoint_m: 0.0,
                ramp_time_s: 0.0,
            },
        );
        self.answered += 1;
    }
}

impl Controller for TerrainScheduler {
    const NAME: &'static str = crate::NODE_NAME;
    type Params = SchedulerNodeParams;
    type State = HopperState;

    fn run_defaults() -> RunParams {
        RunParams::at(1000.0)
    }
    fn validate(p: &SchedulerNodeParams, run: &RunParams) -> Result<(), String> {
        crate::validate(p, run)
    }
    fn new<B: Backend>(p: &SchedulerNodeParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        let sched = StiffnessSchedule::new();
        let last_k = sched.leg_stiffness_n_per_m(&p.terrain);
        Ok(TerrainScheduler {
            tp: p.terrain,
            sched,
            out: b.output(OutputSpec::answer("leg_stiffness"))?,
            touchdown_ns: None,
            answered: 0,
            stances: 0,
            last_k,
        })
    }
    fn describe(&self) -> String {
        let tp = &self.tp;
        format!(
            "profile terrain: series target K_s* {:.0} N/m, leg range {:?} N/m, adaptation {}, leg correction {}",
            tp.target_series_stiffness_n_per_m, tp.leg_stiffness_range_n_per_m, tp.enabled, tp.leg_correction
        )
    }

    fn update(&mut self, tick: &Tick, s: &HopperState, io: &mut Io<'_>) -> Result<(), String> {
        // dt is not used: the schedule counts stances.
        let t_ns = tick.t_ns;
        if s.in_contact {
            self.touchdown_ns.get_or_insert(t_ns);
            self.sched.stance_sample(&self.tp, s.foot_normal_force_n, s.foot_penetration_m, s.foot_penetration_rate_m_per_s);
            let compression = s.knee_setpoint_m - s.leg_extension_m;
            let force = if s.knee_tangent_stiffness_n_per_m > 0.0 { s.knee_spring_force_n } else { s.knee_stiffness_n_per_m * compression };
            self.sched.leg_sample(force, compression, s.knee_stiffness_n_per_m);
        } else if let Some(td) = self.touchdown_ns {
            if (t_ns - td) as f64 * 1e-9 >= MIN_STANCE_S {
                // Lift-off: the new leg stiffness, from now on (flight only).
                self.sched.liftoff(&self.tp);
                self.touchdown_ns = None;
                self.stances += 1;
                let k = self.sched.leg_stiffness_n_per_m(&self.tp);
                let stances = self.stances;
                if (k - self.last_k).abs() > 1.0 && (stances <= 3 || stances.is_power_of_two() || (k - self.last_k).abs() > 500.0) {
                    io.info(format!(
                        "t = {:.3} s: lift-off {stances}: ground {:?} N/m, leg ratio {:.3} -> K_leg {k:.0} N/m",
                        tick.t_s(),
                        self.sched.ground().map(|g| g.stiffness_n_per_m.round()),
                        self.sched.leg_ratio()
                    ));
                }
                self.last_k = k;
            }
        }
        self.send(tick, io);
        Ok(())
    }

    fn safe_output(&mut self, tick: &Tick, _: Option<&HopperState>, io: &mut Io<'_>) {
        self.send(tick, io);
    }

    fn params_changed(&mut self, p: &SchedulerNodeParams, _: &RunParams) -> Result<Option<String>, String> {
        self.tp = p.terrain;
        Ok(None)
    }

    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "stiffness_commands_sent": self.answered,
            "stances": self.stances,
            "ground_stiffness_estimate_n_per_m": self.sched.ground().map(|g| g.stiffness_n_per_m),
            "leg_ratio": self.sched.leg_ratio(),
            "leg_stiffness_n_per_m": self.sched.leg_stiffness_n_per_m(&self.tp),
        })
    }
}
