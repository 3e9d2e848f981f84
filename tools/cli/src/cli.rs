//! Command-line parsing and dispatch. One variant of [`Command`] per subcommand; each handler turns
//! flags into a library call and the result into output and an exit code.
//!
//! Exit codes: 0 success; 1 the launch ran and failed (a node is named on stderr); 2 bad command
//! line or launch file (nothing was started).

use std::ffi::OsString;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The `tendon` command line.
#[derive(Debug, Parser)]
#[command(name = "tendon", version, about = "Tendon: run and inspect a Tendon ROS 2 graph")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Start the nodes of a launch file, forward their output, stop them cleanly.
    Launch(tendon_launch::command::LaunchArgs),
    /// Inspect the graph's nodes (`node list`).
    #[command(subcommand)]
    Node(crate::ros::node::NodeCmd),
    /// Inspect and use topics (`topic list|echo|pub|hz`).
    #[command(subcommand)]
    Topic(crate::ros::topic::TopicCmd),
    /// Read and set another node's parameters (`param list|get|set|describe`).
    #[command(subcommand)]
    Param(crate::ros::param::ParamCmd),
    /// Record, inspect, recover and play bags (`bag record|info|recover|play`).
    #[command(subcommand)]
    Bag(crate::bag::BagCmd),
    /// Reproduce a paper figure through the stack (`experiment list`, `experiment NAME --out DIR`).
    Experiment(tendon_experiments::ExperimentArgs),
    /// Find where a model and measured data disagree, name the missing effect, add it (`gap --model M --measured CSV|BAG --out DIR`).
    Gap(crate::gap::GapArgs),
}

/// Entry point of the binary.
pub fn main(args: impl IntoIterator<Item = OsString>) -> ExitCode {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    match cli.command {
        Command::Launch(a) => tendon_launch::command::run(&a),
        Command::Node(c) => crate::ros::finish("node", crate::ros::node::run(&c)),
        Command::Topic(c) => crate::ros::finish("topic", crate::ros::topic::run(&c)),
        Command::Param(c) => crate::ros::finish("param", crate::ros::param::run(&c)),
        Command::Bag(c) => crate::bag::run(c),
        Command::Experiment(a) => tendon_experiments::run(&a),
        Command::Gap(a) => crate::gap::run(&a),
    }
}
