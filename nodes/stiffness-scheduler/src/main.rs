//! Stiffness scheduler node. Profile `direct` (the AMASC part): `stiffness_command` (`tendon_msgs/msg/StiffnessCommand`, from
//! any publisher — rclpy, `tendon topic pub`, `tendon_probe`) and the `profile`'s own requests →
//! [`amasc_control::StiffnessScheduler`] → `impedance` (`tendon_msgs/msg/AmascImpedance`: ramped K*,
//! b*, x2*, the rate-limited pretension target, scheduled and achieved stiffness).
//!
//! Chained lockstep: answers each `state` on its tick grid with an `impedance` stamped the same t_k
//! (the set-point node waits for it). A command with NaN/inf fields, K* ≤ 0, negative damping or
//! ramp is refused with a logged reason (the schedule continues); a K* outside the mechanism's range
//! is accepted, its pretension clamped to the range with a logged warning, and handed to the set-point
//! law to emulate (eq. 7).
//!
//! One binary, one module per profile: `profile` picks which inputs and outputs the node wires
//! (`direct` → [`amasc`]; later profiles add their own module and a `main` arm).

mod amasc;
mod frequency;
mod phase;
mod terrain;

use amasc_control::{
    calibration::{self, Calibration},
    SchedulerParams,
};
use serde::{Deserialize, Serialize};
use stiffness_schedule::{DirectParams, ProfileKind};
use tendon_runtime::{lockstep::period_ns, NodeParams, Runtime};

/// The node reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct SchedulerNodeParams {
    /// Tick rate, Hz (1 kHz: the set-point law's rate).
    #[schemars(range(max = tendon_runtime::lockstep::MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0))]
    pub rate_hz: f64,
    /// Lockstep (reliable state, answer every tick) or real time.
    pub lockstep: bool,
    /// Wait this long (wall) for the plant before giving up, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub startup_timeout_s: f64,
    /// Where requests come from besides live commands.
    pub profile: ProfileKind,
    /// `direct` profile: timed requests.
    pub direct: DirectParams,
    /// Which fits to use (`small_deflection` default; `bench_fit`; `params` = `scheduler.*` as given).
    pub calibration: Calibration,
    /// `a1` of the plant's fiberglass plates for the calibration, N/m (bench 3000, running 30000).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub fiberglass_rate_n_per_m: f64,
    /// The scheduler law (joint, fits, inversion `closed_form` | `numerical`, range, rate limit).
    pub scheduler: SchedulerParams,
    /// `phase` profile (virtual-leg landing, seed 004 §4.2): the touchdown → ramp → stance profile.
    pub phase: phase::PhaseParams,
    /// `terrain` profile (Raibert hopper, issue 6): series-stiffness target, leg range, ground fit.
    pub terrain: stiffness_schedule::terrain::ScheduleParams,
    /// `frequency` profile (quadruped, seed 002 §VI-C): leg variant from a sweep table by gait frequency.
    pub frequency: frequency::FrequencyParams,
}

impl Default for SchedulerNodeParams {
    fn default() -> Self {
        SchedulerNodeParams {
            rate_hz: 1000.0,
            lockstep: true,
            startup_timeout_s: 30.0,
            profile: ProfileKind::Direct,
            direct: DirectParams::default(),
            calibration: Calibration::SmallDeflection,
            fiberglass_rate_n_per_m: sim_plant::amasc::BENCH_FIBERGLASS_RATE_N_PER_M,
            scheduler: SchedulerParams::default(),
            phase: phase::PhaseParams::default(),
            terrain: stiffness_schedule::terrain::ScheduleParams::default(),
            frequency: frequency::FrequencyParams::default(),
        }
    }
}

impl SchedulerNodeParams {
    /// The scheduler params with the calibration applied.
    pub fn law(&self) -> Result<SchedulerParams, String> {
        let mut s = self.scheduler.clone();
        if let Some((three, plate)) =
            calibration::fits(self.calibration, self.fiberglass_rate_n_per_m, s.pretension_range_m).map_err(|e| e.to_string())?
        {
            s.k_eff_fit = three;
            s.spring_fit = plate;
        }
        Ok(s)
    }
}

impl NodeParams for SchedulerNodeParams {
    fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))?;
        if !(self.fiberglass_rate_n_per_m.is_finite() && self.fiberglass_rate_n_per_m > 0.0) {
            return Err(format!("fiberglass_rate_n_per_m must be finite and > 0, got {}", self.fiberglass_rate_n_per_m));
        }
        self.direct.validate()?;
        self.phase.validate()?;
        self.terrain.validate().map_err(|e| format!("terrain: {e}"))?;
        self.frequency.validate()?;
        self.law()?.validate().map_err(|e| e.to_string())
    }
}

fn main() {
    tendon_runtime::run_main("stiffness_scheduler_node", run);
}

fn run() -> anyhow::Result<()> {
    let rt = Runtime::<SchedulerNodeParams>::from_env("stiffness_scheduler")?;
    match rt.params().get().profile {
        ProfileKind::Direct => amasc::run(rt),
        ProfileKind::Phase => phase::run(rt),
        ProfileKind::Terrain => terrain::run(rt),
        ProfileKind::Frequency => frequency::run(rt),
    }
}
