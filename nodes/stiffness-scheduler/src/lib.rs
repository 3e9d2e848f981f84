//! Stiffness scheduler node adapters, one per profile (`profile` parameter), all on the controller
//! runtime with one parameter set ([`SchedulerNodeParams`]):
//! * `direct` ([`amasc::DirectScheduler`]): `stiffness_command`s (applied at their header stamp) and
//!   the timed `direct.*` requests → [`amasc_control::StiffnessScheduler`] → `impedance` for the AMASC
//!   set-point law;
//! * `phase` ([`phase::PhaseScheduler`]): the virtual leg's landing profile → `scheduled_stiffness`;
//! * `terrain` ([`terrain::TerrainScheduler`]): the hopper's terrain adaptation → `leg_stiffness`;
//! * `frequency` ([`frequency::FrequencyScheduler`]): the quadruped's leg variant from a sweep table.
//!
//! Each answers every state on its tick grid with its output stamped the same t_k (chained lockstep).
//! The profiles themselves are the pure `stiffness_schedule` crate.

pub mod amasc;
pub mod frequency;
pub mod phase;
pub mod terrain;

use amasc_control::{
    calibration::{self, Calibration},
    SchedulerParams,
};
use serde::{Deserialize, Serialize};
use stiffness_schedule::{DirectParams, ProfileKind};
use tendon_contract::RunParams;

/// The node's default name (all profiles).
pub const NODE_NAME: &str = "stiffness_scheduler";

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SchedulerNodeParams {
    /// Where requests come from besides live commands. It picks the node's inputs and outputs, so it
    /// is read once, at start.
    #[schemars(extend("readOnly" = true))]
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

/// The node's own checks (the runtime's are in `RunParams`).
pub fn validate(p: &SchedulerNodeParams, _: &RunParams) -> Result<(), String> {
    if !(p.fiberglass_rate_n_per_m.is_finite() && p.fiberglass_rate_n_per_m > 0.0) {
        return Err(format!("fiberglass_rate_n_per_m must be finite and > 0, got {}", p.fiberglass_rate_n_per_m));
    }
    p.direct.validate()?;
    p.phase.validate()?;
    p.terrain.validate().map_err(|e| format!("terrain: {e}"))?;
    p.frequency.validate()?;
    p.law()?.validate().map_err(|e| e.to_string())
}
