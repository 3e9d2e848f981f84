//! `tendon param list|get|set|describe <node> ...`: a client of the node's standard parameter services
//! (works on Tendon nodes and on rclpy/rclcpp nodes alike). Output follows `ros2 param`.
//! `tendon param describe <node binary>` prints a binary's declaration without DDS (it runs
//! `<binary> --describe-params=json`): the same descriptors its running node would answer.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use tendon_runtime::param_client::{describe_value, parse_value, ParamClient, ParamClientError, ParamDescription, ParameterValue};
use tendon_runtime::params::ParamDecl;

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
    /// Print parameters' type, description, range, unit and read-only flag, from a running node or
    /// from a node binary's declaration.
    Describe(ParamDescribeArgs),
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

/// `tendon param describe`.
#[derive(Debug, Args)]
pub struct ParamDescribeArgs {
    /// A running node (/sea/sea_controller), or a node binary: a path, or a name found next to
    /// `tendon` or on PATH (sea_impedance_node): its declaration, read without DDS.
    pub target: String,
    /// Parameter name (dotted); every parameter if left out.
    pub name: Option<String>,
    /// Longest wait for the service and its answer (running node), s.
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    pub timeout: f64,
}

/// `target` as a node binary, if it is one: an existing file path, or (without a leading '/') an
/// executable next to this `tendon` or on PATH.
fn binary_of(target: &str) -> Option<PathBuf> {
    let p = Path::new(target);
    if target.contains('/') {
        return p.is_file().then(|| p.to_path_buf());
    }
    let beside = std::env::current_exe().ok().and_then(|e| e.parent().map(|d| d.join(target)));
    let on_path = std::env::var_os("PATH").into_iter().flat_map(|v| std::env::split_paths(&v).collect::<Vec<_>>()).map(|d| d.join(target));
    beside.into_iter().chain(on_path).find(|c| c.is_file())
}

/// The declaration a node binary prints with `--describe-params=json`.
fn binary_declarations(exe: &Path) -> Result<Vec<ParamDecl>, ToolError> {
    let out = std::process::Command::new(exe)
        .arg("--describe-params=json")
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| ToolError::input(format!("{}: {e}", exe.display())))?;
    if !out.status.success() {
        return Err(ToolError::input(format!(
            "{} --describe-params=json failed ({}): {}",
            exe.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    serde_json::from_slice(&out.stdout)
        .map_err(|e| ToolError::input(format!("{} is not a Tendon node binary (--describe-params=json: {e})", exe.display())))
}

fn describe_binary(exe: &Path, name: Option<&str>) -> Result<(), ToolError> {
    let decls = binary_declarations(exe)?;
    let mut shown = 0;
    for d in decls.iter().filter(|d| name.is_none_or(|n| n == d.name)) {
        print!("{}", ParamDescription::from_decl(d).text());
        shown += 1;
    }
    match (name, shown) {
        (Some(n), 0) => Err(ToolError::input(format!("{} declares no parameter '{n}'", exe.display()))),
        _ => Ok(()),
    }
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
    if let ParamCmd::Describe(a) = cmd {
        return describe(a);
    }
    let target = match cmd {
        ParamCmd::List(a) => &a.target,
        ParamCmd::Get(a) => &a.target,
        ParamCmd::Set(a) => &a.target,
        ParamCmd::Describe(_) => return Err(ToolError::input("unreachable")),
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
        (ParamCmd::Describe(_), _) => {}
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

/// `tendon param describe TARGET [NAME]`: a binary's declaration, or a running node's descriptors.
fn describe(a: &ParamDescribeArgs) -> Result<(), ToolError> {
    if let Some(exe) = binary_of(&a.target) {
        return describe_binary(&exe, a.name.as_deref());
    }
    let timeout = secs("--timeout", a.timeout)?;
    let mut rt = tool_node()?;
    let client = ParamClient::new(&mut rt, &a.target).map_err(graph_err)?;
    let names = match &a.name {
        Some(n) => vec![n.clone()],
        None => client.list(&mut rt, timeout).map_err(graph_err)?,
    };
    let descs = client.describe(&mut rt, &names, timeout).map_err(graph_err)?;
    for d in &descs {
        if d.type_code == 0 {
            return Err(ToolError::graph(format!("parameter '{}' not set on {}", d.name, client.target())));
        }
        print!("{}", d.text());
    }
    Ok(())
}
