//! `tendon node list`: the nodes every participant announces on `ros_discovery_info`.

use std::time::Duration;

use clap::{Args, Subcommand};
use tendon_runtime::graph::{NodeGraph, NodeId};

use super::{secs, settle, tool_node, ToolError};

/// `tendon node ...`
#[derive(Debug, Subcommand)]
pub enum NodeCmd {
    /// List the running nodes (fully qualified names), like `ros2 node list`.
    List(NodeListArgs),
}

/// `tendon node list`.
#[derive(Debug, Args)]
pub struct NodeListArgs {
    /// Also list hidden nodes (names starting with '_', e.g. tools).
    #[arg(short, long)]
    pub all: bool,
    /// Print only the number of nodes.
    #[arg(short, long)]
    pub count_nodes: bool,
    /// Time to listen for participants, s. A Fast DDS (rclpy) participant limited to localhost finds a
    /// new participant only with its periodic announcement, every 3 s, so less can miss it.
    #[arg(long, default_value_t = 4.0, value_name = "SECONDS")]
    pub spin_time: f64,
}

pub fn run(cmd: &NodeCmd) -> Result<(), ToolError> {
    match cmd {
        NodeCmd::List(a) => list(a),
    }
}

fn list(a: &NodeListArgs) -> Result<(), ToolError> {
    let min = secs("--spin-time", a.spin_time)?;
    let max = min + Duration::from_secs(2);
    let mut rt = tool_node()?;
    let mut graph = NodeGraph::new(rt.context())?;
    // Then settled: no participant without its node list, and nothing changed for 300 ms.
    let (nodes, _pending): (Vec<NodeId>, usize) = settle(
        &mut rt,
        min,
        Duration::from_millis(300),
        max,
        |_| {
            let pending = graph.pending_participants();
            (graph.nodes(), pending)
        },
        |(_, pending)| *pending == 0,
    );
    let shown: Vec<&NodeId> = nodes.iter().filter(|n| a.all || !n.is_hidden()).collect();
    if a.count_nodes {
        println!("{}", shown.len());
    } else {
        for n in shown {
            println!("{}", n.fully_qualified_name());
        }
    }
    Ok(())
}
