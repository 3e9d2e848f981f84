//! ros2-style graph tools: `tendon node`, `tendon topic`, `tendon param`. Each verb opens one hidden
//! node (`_tendon_cli_<pid>`, like ros2cli's `_ros2cli_*`), waits for discovery, does its job and
//! exits. DDS stays in `tendon-runtime`; message decoding/encoding is `tendon_bag::dynamic`.
//!
//! Exit codes: 0 done; 1 the graph did not answer (no publisher, service timeout, a refused set);
//! 2 bad input (command line, YAML, type or field names) — reported before any DDS entity is made.

pub mod defs;
pub mod node;
pub mod param;
pub mod topic;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tendon_runtime::{args::RosArgs, NodeParams, Runtime};

/// The tools' node has no parameters of its own.
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ToolParams {}

impl NodeParams for ToolParams {
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// A tool failure: what to print and the exit code.
#[derive(Debug)]
pub struct ToolError {
    pub code: u8,
    pub message: String,
}

impl ToolError {
    /// Bad input (exit 2).
    pub fn input(msg: impl std::fmt::Display) -> Self {
        ToolError { code: 2, message: msg.to_string() }
    }
    /// The graph did not do what was asked (exit 1).
    pub fn graph(msg: impl std::fmt::Display) -> Self {
        ToolError { code: 1, message: msg.to_string() }
    }
}

impl From<tendon_runtime::RuntimeError> for ToolError {
    fn from(e: tendon_runtime::RuntimeError) -> Self {
        ToolError::graph(e)
    }
}

/// Prints the error with the verb's prefix and turns it into the exit code.
pub fn finish(verb: &str, r: Result<(), ToolError>) -> ExitCode {
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tendon {verb}: error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}

/// Starts the tool's hidden node.
pub fn tool_node() -> Result<Runtime<ToolParams>, ToolError> {
    let args = RosArgs { node_name: Some(format!("_tendon_cli_{}", std::process::id())), ..RosArgs::default() };
    Ok(Runtime::<ToolParams>::new("_tendon_cli", args)?)
}

/// Spins until `snapshot` is `complete` and has stayed equal for `stable` (discovery settled), at
/// least `min` and at most `max` after the start. Returns the last snapshot.
pub fn settle<T: PartialEq>(
    rt: &mut Runtime<ToolParams>,
    min: Duration,
    stable: Duration,
    max: Duration,
    mut snapshot: impl FnMut(&mut Runtime<ToolParams>) -> T,
    complete: impl Fn(&T) -> bool,
) -> T {
    let start = Instant::now();
    let mut last = snapshot(rt);
    let mut since = Instant::now();
    loop {
        rt.spin_once(Duration::from_millis(50));
        let now = snapshot(rt);
        if now != last {
            last = now;
            since = Instant::now();
        }
        let el = start.elapsed();
        if el >= max || (el >= min && since.elapsed() >= stable && complete(&last)) || rt.shutdown_requested() {
            return last;
        }
    }
}

/// Seconds as a `Duration`, refusing negative or non-finite values.
pub fn secs(flag: &str, s: f64) -> Result<Duration, ToolError> {
    if s.is_finite() && s >= 0.0 {
        Ok(Duration::from_secs_f64(s))
    } else {
        Err(ToolError::input(format!("{flag} must be a finite number of seconds >= 0, got {s}")))
    }
}
