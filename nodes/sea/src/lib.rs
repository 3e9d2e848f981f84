//! SEA node adapters (message ↔ law), each a [`tendon_contract::Controller`] run by
//! `tendon_runtime::controller`: [`impedance`] (`sea_impedance_node`) and [`force_reference`]
//! (`force_reference_node`). No DDS here: the tests drive them through the contract's engine.

pub mod force_reference;
pub mod impedance;
