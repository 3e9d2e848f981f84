//! Tendon's node runtime: the only crate that talks to ros2-client. See README.md.

pub mod args;
pub mod clock;
pub mod controller;
pub mod discovery;
pub mod graph;
pub mod plant;
mod ports;
/// The lockstep contract lives in the pure `tendon-contract` crate; re-exported for the nodes.
pub use tendon_contract::lockstep;
pub mod names;
pub mod network;
pub mod node;
pub mod param_client;
pub mod params;
pub mod qos;
pub mod raw;
pub mod sched;
pub mod trigger;

pub use clock::{ns_to_time, time_to_ns, Clock, SimClock, WallClock};
pub use node::{Pub, Runtime, Sub, Wait};
pub use params::NodeParams;
pub use ros2_client::log::LogLevel;

/// Everything that can go wrong setting up or running a node, each naming the culprit.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("bad command-line arguments: {0}")]
    BadArgs(String),
    #[error("invalid name '{name}': {reason}")]
    BadName { name: String, reason: &'static str },
    #[error("ROS_DOMAIN_ID '{0}' is not an integer in 0..=232")]
    BadDomain(String),
    #[error("params file {path}: {reason}")]
    ParamsFile { path: String, reason: String },
    #[error("node {node}: unknown parameter '{name}'")]
    UnknownParameter { node: String, name: String },
    #[error("node {node}: parameter '{name}' must be {expected}, got {got}")]
    ParameterType { node: String, name: String, expected: &'static str, got: &'static str },
    #[error("node {node}: invalid parameters: {reason}")]
    InvalidParameters { node: String, reason: String },
    #[error("DDS: {0}")]
    Dds(String),
    /// A reliable writer's history is full of samples its readers have not acknowledged (DDS flow
    /// control); nothing was sent, retrying later is the remedy.
    #[error("publish on {topic}: would block (readers have not acknowledged the writer's history)")]
    WouldBlock { topic: String },
    #[error("{missing} after {waited_s} s")]
    StartupTimeout { missing: String, waited_s: f64 },
}

/// A node binary's `main`: runs `run` and, on error, prints `[fatal] <node>: <error chain>` and
/// exits 1 (the launcher and the tests read that line).
pub fn run_main(node: &str, run: impl FnOnce() -> anyhow::Result<()>) {
    if let Err(e) = run() {
        fatal(node, e);
    }
}

/// Prints `[fatal] <node>: <error chain>` and exits 1 (what [`run_main`] does on error).
pub fn fatal(node: &str, e: impl Into<anyhow::Error>) -> ! {
    eprintln!("[fatal] {node}: {:#}", e.into());
    std::process::exit(1);
}
