//! The virtual-leg node's adapter (message ↔ law), a [`tendon_contract::Controller`] run by
//! `tendon_runtime::controller`: [`leg`] (`virtual_leg_node`). No DDS here: the tests drive it through
//! the contract's engine.

pub mod leg;

#[cfg(test)]
mod tests;
