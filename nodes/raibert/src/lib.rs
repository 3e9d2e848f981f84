//! The Raibert hopper node's adapter (message ↔ law), a [`tendon_contract::Controller`] run by
//! `tendon_runtime::controller`: [`hopper`] (`raibert_node`). No DDS here: the tests drive it through
//! the contract's engine.

pub mod hopper;

#[cfg(test)]
mod tests;
