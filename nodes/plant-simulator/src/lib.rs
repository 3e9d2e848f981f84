//! The plant nodes as message ↔ physics adapters on the one plant runtime.
//!
//! Each module is one node: its parameter struct (flat, with the timing fields every plant has —
//! `mode`, `plant_rate_hz`, `publish_rate_hz`, `command_rate_hz`, `clock_rate_hz`, `sim_duration_s`,
//! `lockstep.{timeout_s, safe_command, startup_timeout_s, startup_min_ready}`, see
//! [`tendon_contract::plant::LoopParams`]) and a [`tendon_contract::plant::Plant`]: what a command
//! does to the `sim_plant` physics, what its safe command is, and what the state message says.
//! Timing, start-up, timeouts, diagnostics and the summary are the plant runtime's
//! (`tendon_contract::plant::PlantEngine`, driven over DDS by `tendon_runtime::plant`), so each binary
//! is one line. No DDS here: every adapter is unit-tested on the pure engine.

/// `amasc_plant`: the seed 001 AMASC.
pub mod amasc;
/// `hopper_plant`: the issue 6 planar hopper (AMASC or ideal knee, terrain segments).
pub mod hopper;
/// `imposed_output.*` of the SEA plant node: x3(t) for `SeaLoad::Imposed` (seed 003 §4.3.3).
pub mod imposed;
/// `quadruped_plant`: the seed 002 planar quadruped.
pub mod quadruped;
/// `plant_simulator`: the seed 003 Bowden-cable SEA.
pub mod sea;
/// `virtual_leg_plant`: the seed 004 virtual leg.
pub mod virtual_leg;

#[cfg(test)]
mod testing;

pub use tendon_contract::plant::{LockstepParams, LoopParams, Mode, RealtimeLoopParams, SafeCommand};
