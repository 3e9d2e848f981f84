//! `tendon launch`: start a set of node processes from a YAML launch file (close to the ROS 2
//! launch YAML frontend), forward their output, collect their summaries and stop them cleanly.
//!
//! Contract with the node runtime: each node is started as
//! `<exe> --ros-args -r __node:=<name> -r __ns:=<namespace> --params-file <file> [-r <from>:=<to> ...]`
//! with `TENDON_LAUNCH_ID` set, where `<file>` is a ROS 2 params file
//! `{<fq name>: {ros__parameters: ...}}`; SIGINT asks it to stop; lines
//! `TENDON_SUMMARY <json object>` on its stdout are collected, not forwarded.
//!
//! Stop and exit rules: the launch stops on the `stop` flag (SIGINT/SIGTERM to `tendon`), after
//! `duration_s`, when an `on_exit: shutdown` node exits 0, or when a required node exits (with any
//! status). Stopping sends SIGINT to each running node's process group, waits `grace_s`, then
//! SIGKILLs the group. The launch succeeds only if every node asked to stop exited with status 0
//! (dying of the SIGINT is a failure: the node did not shut down on its own), no required node
//! exited early (except an `on_exit: shutdown` node with 0), and none needed SIGKILL. A node with
//! `required: false` may exit early with any status: that is reported but does not fail the launch.

mod config;
mod error;
mod params;
mod runner;

use std::path::Path;

pub use config::{node_dir, LaunchConfig, NodeSpec};
pub use error::LaunchError;
pub use runner::{
    dry_run, format_float, format_summary, plan, run, ExitKind, LaunchOptions, LaunchOutcome, NodeExit, PlannedNode, StopReason,
};

/// Reads, parses and validates a launch file; `args` are `name:=value` overrides of its `arg:`s.
/// Every executable is resolved here, so a config that loads can be started.
pub fn load(path: &Path, args: &[(String, String)]) -> Result<LaunchConfig, LaunchError> {
    let text = std::fs::read_to_string(path).map_err(|source| LaunchError::Read { file: path.to_path_buf(), source })?;
    config::parse(path, &text, args)
}
