//! Stiffness-scheduler profiles: where the scheduler's requests come from, besides live
//! `StiffnessCommand`s (which every profile accepts and which override it until its next entry).
//! One file per profile; later issues add `phase`, `terrain` and `frequency` here.

pub mod direct;

use serde::{Deserialize, Serialize};

pub use direct::{DirectParams, DirectProfile};

/// The scheduler node's `profile` parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ProfileKind {
    /// Timed list of requests ([`direct`]), plus live commands.
    #[default]
    Direct,
}
