//! The CPG node's adapter (message ↔ law), a [`tendon_contract::Controller`] run by
//! `tendon_runtime::controller`: [`gait`] (`cpg_node`). No DDS here: the tests drive it through the
//! contract's engine.

pub mod gait;

#[cfg(test)]
mod tests;
