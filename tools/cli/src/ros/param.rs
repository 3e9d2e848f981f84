//! `tendon param list|get|set|describe <node> ...`: a client of the node's standard parameter services
//! (works on Tendon nodes and on rclpy/rclcpp nodes alike). Output follows `ros2 param`.

use clap::{Args, Subcommand};
use tendon_runtime::param_client::{describe_value, parse_value, type_code_name, ParamClient, ParamClientError, ParameterValue};

use super::{secs, tool_node, ToolError};

/// `tendon param ...`
#[derive(Debug, Subcommand)]
pub enum ParamCmd {
    /// List a node's parameter names.
    List(ParamListArgs),
    /// Print one parameter's value.
    Get(ParamGetArgs),
    /// Set one parameter (VALUE is YAML: 1 integer, 1.0 double, true, [1.0, 2.0], text).
    Set(ParamSetArgs),
    /// Print one parameter's type, description and read-only flag.
    Describe(ParamGetArgs),
}

/// Shared by every `param` verb.
#[derive(Debug, Args)]
pub struct Target {
    /// Fully qualified node name, e.g. /sea/sea_controller.
    pub node: String,
    /// Longest wait for the service and its answer, s.
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    pub timeout: f64,
}

/// `tendon param list`.
#[derive(Debug, Args)]
pub struct ParamListArgs {
    #[command(flatten)]
    pub target: Target,
}

/// `tendon param get` / `describe`.
#[derive(Debug, Args)]
pub struct ParamGetArgs {
    #[command(flatten)]
    pub target: Target,
    /// Parameter name (dotted, e.g. force_loop.kp_v_per_m).
    pub name: String,
}

/// `tendon param set`.
#[derive(Debug, Args)]
pub struct ParamSetArgs {
    #[command(flatten)]
    pub target: Target,
    pub name: String,
    #[arg(allow_hyphen_values = true)]
    pub value: String,
}

fn graph_err(e: ParamClientError) -> ToolError {
    match e {
        ParamClientError::BadNodeName(_) => ToolError::input(e),
        other => ToolError::graph(other),
    }
}

pub fn run(cmd: &ParamCmd) -> Result<(), ToolError> {
    let target = match cmd {
        ParamCmd::List(a) => &a.target,
        ParamCmd::Get(a) | ParamCmd::Describe(a) => &a.target,
        ParamCmd::Set(a) => &a.target,
    };
    let timeout = secs("--timeout", target.timeout)?;
    // Check all input before opening DDS.
    let value = match cmd {
        ParamCmd::Set(a) => Some(parse_value(&a.value).map_err(|e| ToolError::input(format!("value for {}: {e}", a.name)))?),
        _ => None,
    };
    let mut rt = tool_node()?;
    let client = ParamClient::new(&mut rt, &target.node).map_err(graph_err)?;
    match (cmd, value) {
        (ParamCmd::List(_), _) => {
            let names = client.list(&mut rt, timeout).map_err(graph_err)?;
            println!("{}:", client.target());
            for n in names {
                println!("  {n}");
            }
        }
        (ParamCmd::Get(a), _) => {
            let v = client.get(&mut rt, std::slice::from_ref(&a.name), timeout).map_err(graph_err)?;
            match v.first() {
                Some(ParameterValue::NotSet) | None => {
                    return Err(ToolError::graph(format!("parameter '{}' not set on {}", a.name, client.target())))
                }
                Some(v) => println!("{}", describe_value(v)),
            }
        }
        (ParamCmd::Describe(a), _) => {
            let d = client.describe(&mut rt, std::slice::from_ref(&a.name), timeout).map_err(graph_err)?;
            let Some(d) = d.first() else {
                return Err(ToolError::graph(format!("{} did not describe '{}'", client.target(), a.name)));
            };
            if d.type_code == 0 {
                return Err(ToolError::graph(format!("parameter '{}' not set on {}", a.name, client.target())));
            }
            println!("Parameter name: {}", d.name);
            println!("  Type: {}", type_code_name(d.type_code));
            if !d.description.is_empty() {
                println!("  Description: {}", d.description);
            }
            println!("  Read only: {}", d.read_only);
        }
        (ParamCmd::Set(a), Some(v)) => {
            let r = client.set(&mut rt, &a.name, v, timeout).map_err(graph_err)?;
            if r.successful {
                println!("Set parameter successful");
            } else {
                return Err(ToolError::graph(format!("Setting parameter '{}' on {} failed: {}", a.name, client.target(), r.reason)));
            }
        }
        (ParamCmd::Set(_), None) => return Err(ToolError::input("no value")),
    }
    Ok(())
}
