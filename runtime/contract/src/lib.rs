//! The node contracts, pure: the lockstep rules ([`lockstep`]), the per-input policy for missing,
//! late, non-finite and out-of-range input ([`policy`]), the [`Controller`] trait with the
//! [`Engine`] that runs one tick of it, and the [`plant::Plant`] trait with the
//! [`plant::PlantEngine`] that runs a plant's loop. No DDS, no clock: the DDS driver (`tendon-runtime`'s
//! `controller` and `plant` modules) only moves messages between topics and the engine, so everything a node does
//! with its input is unit-tested here and in each node's library. Parameters are declared once, as a
//! schema ([`schema`]): descriptors, set checks and docs all come from it.

pub mod controller;
pub mod lockstep;
pub mod plant;
pub mod policy;
pub mod realtime;
pub mod schema;

pub use controller::{
    Answer, Backend, Binder, Controller, Engine, In, InputKind, InputParams, InputSpec, Io, LogLine, Out, OutputKind, OutputSpec,
    RealtimeParams, RunParams, Served, Tick,
};
pub use policy::{non_finite_field, Fault, InputCounters, Policy};
pub use schema::{Kind as ParamKind, ParamDecl};
/// The schema derive every parameter struct carries (`#[derive(JsonSchema)]`).
pub use schemars::{self, JsonSchema};
pub use tendon_msgs::{ns_to_time, time_to_ns, Headed, RosMessage, Stamped};

/// A message the contract can carry: every generated type whose first field is a `Header`.
pub trait Msg: RosMessage + Headed {}
impl<T: RosMessage + Headed> Msg for T {}
