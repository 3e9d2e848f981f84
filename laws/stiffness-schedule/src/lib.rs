//! Stiffness scheduling, one module per profile: where a stiffness request comes from, besides live
//! `StiffnessCommand`s (which every profile accepts and which override it until its next entry).
//! Pure: no DDS, no clock. The node `nodes/stiffness-scheduler` adapts messages to these.

pub mod direct;
pub mod frequency;
pub mod phase;
pub mod terrain;

use serde::{Deserialize, Serialize};

pub use direct::{DirectParams, DirectProfile};

/// The scheduler node's `profile` parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ProfileKind {
    /// Timed list of requests ([`direct`]), plus live commands.
    #[default]
    Direct,
    /// Landing (seed 004 §4.2): touchdown → ramp → stance K_virtual, started by the contact event
    /// ([`phase`]), for the virtual leg.
    Phase,
    /// Terrain adaptation for the Raibert hopper (issue 6, seed 001 §2): ground stiffness from each
    /// stance, leg stiffness changed in flight so leg + ground in series stay at K_s* ([`terrain`]).
    Terrain,
    /// Gait frequency for the quadruped (seed 002 §VI-C): the leg variant a sweep table says is
    /// best at the CPG's f, sent to the plant and (Table I preset) to the CPG ([`frequency`]).
    Frequency,
}
