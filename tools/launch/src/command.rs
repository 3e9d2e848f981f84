//! `tendon launch FILE [NAME:=VALUE ...]`: the command-line front end of the launcher (the `tendon`
//! binary only dispatches here). Exit codes: 0 clean stop; 1 the launch ran and failed (a node is
//! named on stderr); 2 bad command line or launch file (nothing was started).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::Args;

/// `tendon launch`.
#[derive(Debug, Args)]
pub struct LaunchArgs {
    /// Launch file (YAML).
    pub file: PathBuf,
    /// Launch arguments overriding the file's `arg:` defaults.
    #[arg(value_name = "NAME:=VALUE")]
    pub args: Vec<String>,
    /// Print the resolved commands and params files; start nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Seconds between SIGINT and SIGKILL when stopping.
    #[arg(long, default_value_t = 5.0, value_name = "SECONDS")]
    pub grace_s: f64,
    /// Wall-clock limit, then a clean stop (overrides the file's `duration_s`).
    #[arg(long, value_name = "SECONDS")]
    pub duration_s: Option<f64>,
    /// Do not forward node output or print progress.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also write each node's raw output to DIR/<node>.log.
    #[arg(long, value_name = "DIR")]
    pub log_dir: Option<PathBuf>,
    /// Start only the nodes with `host: NAME` (a distributed launch: run it once on each host).
    #[arg(long, value_name = "NAME")]
    pub host: Option<String>,
    /// Extra parameter, applied after the file's params (VALUE is YAML; PARAM may be dotted).
    #[arg(long = "param", short = 'p', value_name = "NODE:PARAM=VALUE")]
    pub params: Vec<String>,
}

/// Parses `name:=value`.
pub fn parse_launch_arg(s: &str) -> Result<(String, String), String> {
    match s.split_once(":=") {
        Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
        _ => Err(format!("launch argument '{s}' is not of the form NAME:=VALUE")),
    }
}

/// Parses `node:param=value` (value read as YAML, so `15.5` is a float and `[1, 2]` a list).
pub fn parse_extra_param(s: &str) -> Result<(String, String, serde_yaml_ng::Value), String> {
    let bad = || format!("parameter '{s}' is not of the form NODE:PARAM=VALUE");
    let (node, rest) = s.split_once(':').ok_or_else(bad)?;
    let (param, value) = rest.split_once('=').ok_or_else(bad)?;
    if node.is_empty() || param.is_empty() {
        return Err(bad());
    }
    let value = serde_yaml_ng::from_str(value).map_err(|e| format!("parameter '{s}': value is not valid YAML: {e}"))?;
    Ok((node.to_string(), param.to_string(), value))
}

fn fail(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("tendon launch: error: {msg}");
    ExitCode::from(2)
}

/// Runs `tendon launch` with parsed arguments.
pub fn run(a: &LaunchArgs) -> ExitCode {
    let mut largs = Vec::new();
    for s in &a.args {
        match parse_launch_arg(s) {
            Ok(kv) => largs.push(kv),
            Err(e) => return fail(e),
        }
    }
    let mut extra_params = Vec::new();
    for s in &a.params {
        match parse_extra_param(s) {
            Ok(p) => extra_params.push(p),
            Err(e) => return fail(e),
        }
    }
    let cfg = match crate::load(&a.file, &largs) {
        Ok(c) => c,
        Err(e) => return fail(e),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let opts = crate::LaunchOptions {
        grace_s: a.grace_s,
        duration_s: a.duration_s,
        extra_params,
        quiet: a.quiet,
        log_dir: a.log_dir.clone(),
        stop: Some(Arc::clone(&stop)),
        host: a.host.clone(),
    };
    if a.dry_run {
        return match crate::dry_run(&cfg, &opts) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => fail(e),
        };
    }
    // First SIGINT/SIGTERM: clean stop. A second one exits at once (children then get SIGTERM
    // through PDEATHSIG). The shutdown action must be registered before the flag action.
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let registered = signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)));
        if let Err(e) = registered {
            return fail(format!("cannot install signal handler: {e}"));
        }
    }
    let outcome = match crate::run(&cfg, &opts) {
        Ok(o) => o,
        Err(e) => return fail(e),
    };
    if !outcome.summaries.is_empty() {
        print!("{}", crate::format_summary(&outcome.summaries));
    }
    if outcome.success() {
        if !a.quiet {
            eprintln!("[tendon] clean stop ({})", outcome.stop_reason);
        }
        ExitCode::SUCCESS
    } else {
        for p in &outcome.problems {
            eprintln!("tendon launch: error: {p}");
        }
        ExitCode::from(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn launch_args_and_extra_params_parse() {
        assert_eq!(parse_launch_arg("seed:=7"), Ok(("seed".to_string(), "7".to_string())));
        assert!(parse_launch_arg("seed=7").is_err());
        let p = parse_extra_param("plant:plant.mass_kg=15.5").ok();
        assert_eq!(p, Some(("plant".to_string(), "plant.mass_kg".to_string(), serde_yaml_ng::Value::from(15.5))));
    }
}
