//! Starting, watching and stopping the node processes of a launch.
//!
//! Children are spawned from the calling thread (`PR_SET_PDEATHSIG` fires when the *thread* that
//! forked dies, so `run` must be called from a thread that lives as long as the launch — it blocks,
//! so it does), each in its own process group so a terminal Ctrl-C reaches only the launcher. The
//! calling thread then polls the children; one thread per pipe forwards output line by line.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use nix::sys::signal::{killpg, Signal};
use nix::unistd::Pid;
use serde_yaml_ng::Value;

use super::config::{LaunchConfig, NodeSpec};
use super::error::LaunchError;
use super::params;

/// How to run a launch (what the CLI flags set).
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Seconds between SIGINT and SIGKILL when stopping.
    pub grace_s: f64,
    /// Wall-clock limit; overrides the file's `duration_s`.
    pub duration_s: Option<f64>,
    /// `(node, parameter, value)` applied after the file's params. `node` is the label, name or
    /// fully-qualified name; a dotted parameter name sets a nested parameter.
    pub extra_params: Vec<(String, String, Value)>,
    /// Do not forward node output nor print launcher progress (logs still go to `log_dir`).
    pub quiet: bool,
    /// If set, every node's raw output is also written to `<log_dir>/<fq name, '/'→'.'>.log`.
    pub log_dir: Option<PathBuf>,
    /// Set it to `true` (from a signal handler, another thread) to request a clean stop.
    pub stop: Option<Arc<AtomicBool>>,
    /// Start only the nodes placed on this host (`host:`); `None` starts every node here.
    pub host: Option<String>,
}

impl Default for LaunchOptions {
    fn default() -> Self {
        Self { grace_s: 5.0, duration_s: None, extra_params: Vec::new(), quiet: false, log_dir: None, stop: None, host: None }
    }
}

/// Why the launch stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// The `stop` flag was set (SIGINT/SIGTERM to the `tendon` binary).
    Requested,
    /// The duration limit passed.
    Duration { duration_s: f64 },
    /// An `on_exit: shutdown` node exited with status 0.
    NodeShutdown { node: String },
    /// A required node exited before shutdown was requested.
    RequiredNodeExited { node: String },
    /// Every node exited on its own (none required, or the launch was empty).
    AllExited,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Requested => write!(f, "stop requested"),
            Self::Duration { duration_s } => write!(f, "duration of {duration_s} s reached"),
            Self::NodeShutdown { node } => {
                write!(f, "node '{node}' exited with status 0 (on_exit: shutdown)")
            }
            Self::RequiredNodeExited { node } => write!(f, "required node '{node}' exited"),
            Self::AllExited => write!(f, "all nodes exited"),
        }
    }
}

/// How a node process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitKind {
    /// Exited with this status.
    Code(i32),
    /// Killed by this signal.
    Signal(i32),
    /// Could not be reaped even after SIGKILL.
    Unknown,
}

impl ExitKind {
    fn from_status(s: ExitStatus) -> Self {
        match (s.code(), s.signal()) {
            (Some(c), _) => Self::Code(c),
            (None, Some(sig)) => Self::Signal(sig),
            (None, None) => Self::Unknown,
        }
    }
}

impl std::fmt::Display for ExitKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Code(c) => write!(f, "status {c}"),
            Self::Signal(s) => match Signal::try_from(*s) {
                Ok(sig) => write!(f, "signal {s} ({})", sig.as_str()),
                Err(_) => write!(f, "signal {s}"),
            },
            Self::Unknown => write!(f, "unknown status (not reaped)"),
        }
    }
}

/// The end of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeExit {
    /// Label (log prefix) of the node.
    pub node: String,
    pub fq_name: String,
    pub pid: u32,
    pub status: ExitKind,
    /// It exited before the launch decided to stop.
    pub before_stop: bool,
    /// It was still running `grace_s` after SIGINT and was SIGKILLed.
    pub killed_after_grace: bool,
    /// How many times it was respawned (`respawn: true`); `pid` and `status` are the last process's.
    pub respawns: u32,
}

/// What a finished launch reports.
#[derive(Debug, Clone)]
pub struct LaunchOutcome {
    /// The `TENDON_LAUNCH_ID` every node saw.
    pub launch_id: String,
    pub stop_reason: StopReason,
    /// `TENDON_SUMMARY` objects, grouped by node in launch order, in arrival order per node.
    pub summaries: Vec<(String, serde_json::Value)>,
    /// One entry per node, in launch order.
    pub exit: Vec<NodeExit>,
    /// The node the failure is about (the one that stopped the launch first), if it failed.
    pub failed_node: Option<String>,
    /// One message per failed node, naming the node and its status; empty on a clean stop.
    pub problems: Vec<String>,
}

impl LaunchOutcome {
    /// A clean stop: every node exited 0 when asked (or as allowed before).
    pub fn success(&self) -> bool {
        self.failed_node.is_none()
    }
}

/// One node's process, ready to start.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedNode {
    pub label: String,
    pub fq_name: String,
    pub exe: PathBuf,
    /// Arguments after the executable (the `--ros-args ...` of the contract).
    pub args: Vec<String>,
    pub params_file: PathBuf,
    /// Contents of `params_file`.
    pub params_yaml: String,
    /// Extra environment (the node's `env:` then `TENDON_LAUNCH_ID`).
    pub env: Vec<(String, String)>,
}

/// File name of a node's params file / log file stem: `/sea/plant` → `sea.plant` (`.` cannot occur
/// in names, so distinct nodes get distinct files).
fn file_stem(fq_name: &str) -> String {
    fq_name.trim_start_matches('/').replace('/', ".")
}

fn find_node(cfg: &LaunchConfig, node: &str, param: &str) -> Result<usize, LaunchError> {
    let names = || cfg.nodes.iter().map(|n| n.fq_name.clone()).collect::<Vec<_>>().join(", ");
    if let Some(i) = cfg.nodes.iter().position(|n| n.fq_name == node || n.label == node) {
        return Ok(i);
    }
    let by_name: Vec<usize> = (0..cfg.nodes.len()).filter(|&i| cfg.nodes[i].name == node).collect();
    match by_name.as_slice() {
        [i] => Ok(*i),
        [] => Err(LaunchError::UnknownNodeForParam { node: node.into(), param: param.into(), nodes: names() }),
        _ => Err(LaunchError::InvalidExtraParam {
            node: node.into(),
            param: param.into(),
            reason: format!("several nodes are named '{node}'; use the fully-qualified name ({})", names()),
        }),
    }
}

/// The launch as this host runs it: with `opts.host`, only that host's nodes, and only the extra
/// parameters for them (each is still checked against the whole launch, so a misspelt node is an
/// error on every host).
fn on_this_host(cfg: &LaunchConfig, opts: &LaunchOptions) -> Result<(LaunchConfig, LaunchOptions), LaunchError> {
    let Some(host) = &opts.host else { return Ok((cfg.clone(), opts.clone())) };
    let local = cfg.for_host(host)?;
    let mut o = opts.clone();
    o.extra_params.clear();
    for p in &opts.extra_params {
        let i = find_node(cfg, &p.0, &p.1)?;
        if cfg.nodes[i].host.as_deref() == Some(host.as_str()) {
            o.extra_params.push(p.clone());
        }
    }
    Ok((local, o))
}

/// The processes `run` would start, with params files placed in `params_dir`.
pub fn plan(cfg: &LaunchConfig, opts: &LaunchOptions, params_dir: &Path, launch_id: &str) -> Result<Vec<PlannedNode>, LaunchError> {
    let (cfg, opts) = on_this_host(cfg, opts)?;
    let (cfg, opts) = (&cfg, &opts);
    let mut trees: Vec<serde_yaml_ng::Mapping> = cfg.nodes.iter().map(|n| n.params.clone()).collect();
    for (node, param, value) in &opts.extra_params {
        let i = find_node(cfg, node, param)?;
        let bad = |reason: String| LaunchError::InvalidExtraParam { node: node.clone(), param: param.clone(), reason };
        let tokens = params::split_name(param).map_err(|p| bad(p.reason))?;
        let value = params::normalise(value, param).map_err(|p| bad(p.reason))?;
        if let Some(tree) = trees.get_mut(i) {
            params::insert_path(tree, &tokens, value);
        }
    }
    cfg.nodes.iter().zip(trees).map(|(n, tree)| plan_node(n, &tree, params_dir, launch_id)).collect()
}

fn plan_node(n: &NodeSpec, tree: &serde_yaml_ng::Mapping, params_dir: &Path, launch_id: &str) -> Result<PlannedNode, LaunchError> {
    let params_file = params_dir.join(format!("{}.yaml", file_stem(&n.fq_name)));
    let params_yaml =
        params::params_file_yaml(&n.fq_name, tree).map_err(|message| LaunchError::SerialiseParams { node: n.label.clone(), message })?;
    let mut args = n.args.clone();
    args.extend([
        "--ros-args".to_string(),
        "-r".into(),
        format!("__node:={}", n.name),
        "-r".into(),
        format!("__ns:={}", n.namespace),
        "--params-file".into(),
        params_file.display().to_string(),
    ]);
    for (from, to) in &n.remaps {
        args.push("-r".into());
        args.push(format!("{from}:={to}"));
    }
    let mut env = n.env.clone();
    env.push(("TENDON_LAUNCH_ID".into(), launch_id.to_string()));
    Ok(PlannedNode { label: n.label.clone(), fq_name: n.fq_name.clone(), exe: n.exe_path.clone(), args, params_file, params_yaml, env })
}

fn new_launch_id() -> String {
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
    format!("{:x}-{:x}", std::process::id(), nanos)
}

fn shell_quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "/_-.:=,+@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// What `tendon launch --dry-run` prints: each node's command line, environment additions and
/// params file, with `<params-dir>` standing for the private directory a real run creates.
pub fn dry_run(cfg: &LaunchConfig, opts: &LaunchOptions) -> Result<String, LaunchError> {
    validate_options(opts)?;
    let (cfg, opts) = on_this_host(cfg, opts)?;
    let (cfg, opts) = (&cfg, &opts);
    let planned = plan(cfg, opts, Path::new("<params-dir>"), "<launch-id>")?;
    let mut out = String::new();
    let duration = opts.duration_s.or(cfg.duration_s);
    out.push_str(&format!("# launch file: {}\n", cfg.file.display()));
    for (k, v) in &cfg.args {
        out.push_str(&format!("# arg {k} = {v}\n"));
    }
    match duration {
        Some(d) => out.push_str(&format!("# duration_s: {d}\n")),
        None => out.push_str("# duration_s: none\n"),
    }
    for (p, n) in planned.iter().zip(&cfg.nodes) {
        out.push_str(&format!(
            "\n# node {} ({}), required: {}, on_exit: {}{}\n",
            p.label,
            p.fq_name,
            n.required,
            if n.shutdown_on_exit { "shutdown" } else { "-" },
            n.host.as_ref().map_or(String::new(), |h| format!(", host: {h}"))
        ));
        let env: Vec<String> = p.env.iter().map(|(k, v)| format!("{k}={}", shell_quote(v))).collect();
        let mut cmd = vec![shell_quote(&p.exe.display().to_string())];
        cmd.extend(p.args.iter().map(|a| shell_quote(a)));
        out.push_str(&format!("{} {}\n", env.join(" "), cmd.join(" ")));
        out.push_str(&format!("# --- {}\n{}", p.params_file.display(), p.params_yaml));
    }
    Ok(out)
}

fn validate_options(opts: &LaunchOptions) -> Result<(), LaunchError> {
    if !(opts.grace_s.is_finite() && opts.grace_s >= 0.0) {
        return Err(LaunchError::InvalidOption {
            option: "grace_s",
            reason: format!("must be a non-negative number of seconds, got {}", opts.grace_s),
        });
    }
    if let Some(d) = opts.duration_s {
        if !(d.is_finite() && d > 0.0) {
            return Err(LaunchError::InvalidOption {
                option: "duration_s",
                reason: format!("must be a positive number of seconds, got {d}"),
            });
        }
    }
    Ok(())
}

/// The one place that needs `unsafe`: `Command::pre_exec` is unsafe because the closure runs in
/// the forked child before exec, where only async-signal-safe calls are allowed.
#[allow(unsafe_code)]
fn arm_parent_death_signal(cmd: &mut Command, launcher_pid: libc::pid_t) {
    // SAFETY: the closure calls only prctl(2) and getppid(2), both async-signal-safe, and neither
    // allocates nor touches locks; the io::Error is built from a raw errno (no allocation).
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died between fork and prctl: then no signal would ever come.
            if libc::getppid() != launcher_pid {
                return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
            }
            Ok(())
        });
    }
}

struct Running {
    idx: usize,
    child: Child,
    exit: Option<ExitKind>,
    before_stop: bool,
    asked: bool,
    asked_at: Option<Instant>,
    killed_after_grace: bool,
    /// `respawn: true` and it exited: start it again at this time (unless the launch stops first).
    respawn_at: Option<Instant>,
    /// How many times it was respawned.
    respawns: u32,
}

type Summaries = Arc<Mutex<Vec<(usize, String, serde_json::Value)>>>;

struct Forward {
    idx: usize,
    label: String,
    is_stdout: bool,
    quiet: bool,
    log: Option<Arc<Mutex<File>>>,
    summaries: Summaries,
    done: Sender<()>,
}

fn launcher_note(quiet: bool, msg: &str) {
    if !quiet {
        let _ = writeln!(std::io::stderr().lock(), "[tendon] {msg}");
    }
}

impl Forward {
    fn run(self, stream: impl Read) {
        let mut reader = BufReader::new(stream);
        let mut buf = Vec::new();
        loop {
            buf.clear();
            match reader.read_until(b'\n', &mut buf) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(_) => break,
            }
            while matches!(buf.last(), Some(b'\n' | b'\r')) {
                buf.pop();
            }
            let line = String::from_utf8_lossy(&buf);
            if let Some(log) = &self.log {
                let mut f = log.lock().unwrap_or_else(|e| e.into_inner());
                let _ = writeln!(f, "{line}");
            }
            if self.is_stdout {
                if let Some(rest) = line.strip_prefix("TENDON_SUMMARY ") {
                    match serde_json::from_str::<serde_json::Value>(rest.trim()) {
                        Ok(v @ serde_json::Value::Object(_)) => {
                            self.summaries.lock().unwrap_or_else(|e| e.into_inner()).push((self.idx, self.label.clone(), v));
                            continue;
                        }
                        _ => launcher_note(
                            self.quiet,
                            &format!("node '{}': TENDON_SUMMARY line is not a JSON object; forwarded as is", self.label),
                        ),
                    }
                }
            }
            if !self.quiet {
                // One write per line under the lock, so lines of different nodes never mix.
                let text = format!("[{}] {line}\n", self.label);
                if self.is_stdout {
                    let mut out = std::io::stdout().lock();
                    let _ = out.write_all(text.as_bytes());
                    let _ = out.flush();
                } else {
                    let _ = std::io::stderr().lock().write_all(text.as_bytes());
                }
            }
        }
        let _ = self.done.send(());
    }
}

fn signal_group(child: &Child, sig: Signal) {
    if let Ok(pid) = i32::try_from(child.id()) {
        // The child leads its own group (process_group(0)); signalling the group also reaches its
        // subprocesses, like Ctrl-C in a terminal would. It is not reaped yet, so the id is valid.
        let _ = killpg(Pid::from_raw(pid), sig);
    }
}

/// Runs the launch to its end. Blocks; must be called from a thread that outlives the launch.
pub fn run(cfg: &LaunchConfig, opts: &LaunchOptions) -> Result<LaunchOutcome, LaunchError> {
    validate_options(opts)?;
    let (cfg, opts) = on_this_host(cfg, opts)?;
    let (cfg, opts) = (&cfg, &opts);
    let dir = tempfile::Builder::new().prefix("tendon-launch-").tempdir().map_err(LaunchError::TempDir)?;
    let launch_id = new_launch_id();
    let planned = plan(cfg, opts, dir.path(), &launch_id)?;
    for p in &planned {
        std::fs::write(&p.params_file, &p.params_yaml).map_err(|source| LaunchError::WriteParams {
            node: p.label.clone(),
            path: p.params_file.clone(),
            source,
        })?;
    }
    let mut logs = Vec::new();
    if let Some(log_dir) = &opts.log_dir {
        std::fs::create_dir_all(log_dir).map_err(|source| LaunchError::LogFile { path: log_dir.clone(), source })?;
        for p in &planned {
            let path = log_dir.join(format!("{}.log", file_stem(&p.fq_name)));
            let f = File::create(&path).map_err(|source| LaunchError::LogFile { path, source })?;
            logs.push(Some(Arc::new(Mutex::new(f))));
        }
    } else {
        logs.resize_with(planned.len(), || None);
    }

    let launcher_pid = libc::pid_t::try_from(std::process::id()).unwrap_or(0);
    let summaries: Summaries = Arc::new(Mutex::new(Vec::new()));
    let (done_tx, done_rx) = mpsc::channel();
    let mut children: Vec<Running> = Vec::new();
    let mut readers = 0usize;
    // Starts node `idx` with its output forwarded (also for a respawn: same params file, same log).
    let spawn = |idx: usize, readers: &mut usize| -> std::io::Result<Child> {
        let p = &planned[idx];
        let mut cmd = Command::new(&p.exe);
        cmd.args(&p.args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).process_group(0);
        for (k, v) in &p.env {
            cmd.env(k, v);
        }
        arm_parent_death_signal(&mut cmd, launcher_pid);
        let mut child = cmd.spawn()?;
        let log = logs.get(idx).cloned().flatten();
        let pipes: [(bool, Option<Box<dyn Read + Send>>); 2] = [
            (true, child.stdout.take().map(|s| Box::new(s) as Box<dyn Read + Send>)),
            (false, child.stderr.take().map(|s| Box::new(s) as Box<dyn Read + Send>)),
        ];
        for (is_stdout, pipe) in pipes {
            if let Some(pipe) = pipe {
                let fwd = Forward {
                    idx,
                    label: p.label.clone(),
                    is_stdout,
                    quiet: opts.quiet,
                    log: log.clone(),
                    summaries: Arc::clone(&summaries),
                    done: done_tx.clone(),
                };
                std::thread::spawn(move || fwd.run(pipe));
                *readers += 1;
            }
        }
        Ok(child)
    };
    for (idx, p) in planned.iter().enumerate() {
        let child = match spawn(idx, &mut readers) {
            Ok(c) => c,
            Err(source) => {
                // No partial launch: take down what was already started.
                for r in &mut children {
                    signal_group(&r.child, Signal::SIGKILL);
                    let _ = r.child.wait();
                }
                return Err(LaunchError::Spawn { node: p.label.clone(), exe: p.exe.clone(), source });
            }
        };
        launcher_note(opts.quiet, &format!("started node '{}' ({}) pid {}", p.label, p.fq_name, child.id()));
        children.push(Running {
            idx,
            child,
            exit: None,
            before_stop: false,
            asked: false,
            asked_at: None,
            killed_after_grace: false,
            respawn_at: None,
            respawns: 0,
        });
    }

    let grace = Duration::from_secs_f64(opts.grace_s);
    let duration_s = opts.duration_s.or(cfg.duration_s);
    let deadline = duration_s.map(|d| Instant::now() + Duration::from_secs_f64(d));
    let mut stop: Option<(StopReason, Instant)> = None;
    let mut trigger: Option<usize> = None;
    let mut kill_time: Option<Instant> = None;
    let poll = Duration::from_millis(10);
    loop {
        for r in children.iter_mut().filter(|r| r.exit.is_none()) {
            let status = match r.child.try_wait() {
                Ok(Some(s)) => ExitKind::from_status(s),
                Ok(None) => continue,
                Err(_) => ExitKind::Unknown,
            };
            r.exit = Some(status);
            if stop.is_some() {
                continue;
            }
            r.before_stop = true;
            let node = &cfg.nodes[r.idx];
            let reason = if node.shutdown_on_exit && status == ExitKind::Code(0) {
                Some(StopReason::NodeShutdown { node: node.label.clone() })
            } else if node.respawn {
                launcher_note(
                    opts.quiet,
                    &format!("node '{}' exited with {status}: respawning in {} s (respawn: true)", node.label, node.respawn_delay_s),
                );
                r.respawn_at = Some(Instant::now() + Duration::from_secs_f64(node.respawn_delay_s));
                None
            } else if node.required {
                trigger = Some(r.idx);
                Some(StopReason::RequiredNodeExited { node: node.label.clone() })
            } else {
                launcher_note(opts.quiet, &format!("node '{}' (not required) exited with {status}", node.label));
                None
            };
            if let Some(reason) = reason {
                launcher_note(opts.quiet, &format!("stopping: {reason}"));
                stop = Some((reason, Instant::now()));
            }
        }
        if stop.is_none() {
            for r in children.iter_mut().filter(|r| r.respawn_at.is_some_and(|at| Instant::now() >= at)) {
                r.respawn_at = None;
                let node = &planned[r.idx];
                match spawn(r.idx, &mut readers) {
                    Ok(child) => {
                        r.respawns += 1;
                        launcher_note(
                            opts.quiet,
                            &format!("respawned node '{}' ({}) pid {} (respawn {})", node.label, node.fq_name, child.id(), r.respawns),
                        );
                        r.child = child;
                        r.exit = None;
                        r.before_stop = false;
                    }
                    Err(e) => launcher_note(opts.quiet, &format!("node '{}': respawn failed: {e}; it stays down", node.label)),
                }
            }
        } else {
            // A stop cancels every pending respawn: the node stays down.
            for r in &mut children {
                r.respawn_at = None;
            }
        }
        let all_done = children.iter().all(|r| r.exit.is_some() && r.respawn_at.is_none());
        if stop.is_none() {
            let reason = if opts.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
                Some(StopReason::Requested)
            } else if deadline.is_some_and(|d| Instant::now() >= d) {
                duration_s.map(|duration_s| StopReason::Duration { duration_s })
            } else if all_done {
                Some(StopReason::AllExited)
            } else {
                None
            };
            if let Some(reason) = reason {
                launcher_note(opts.quiet, &format!("stopping: {reason}"));
                stop = Some((reason, Instant::now()));
            }
        }
        if stop.is_none() {
            std::thread::sleep(poll);
            continue;
        }
        // `stop_last` nodes (the recorder) are asked only once every other node is gone, so
        // they see the others' final messages; each node's grace counts from its own SIGINT.
        let others_running = children.iter().any(|r| r.exit.is_none() && !r.killed_after_grace && !cfg.nodes[r.idx].stop_last);
        for r in children.iter_mut().filter(|r| r.exit.is_none() && !r.asked) {
            if cfg.nodes[r.idx].stop_last && others_running {
                continue;
            }
            signal_group(&r.child, Signal::SIGINT);
            r.asked = true;
            r.asked_at = Some(Instant::now());
        }
        if all_done {
            break;
        }
        for r in
            children.iter_mut().filter(|r| r.exit.is_none() && !r.killed_after_grace && r.asked_at.is_some_and(|a| a.elapsed() >= grace))
        {
            launcher_note(
                opts.quiet,
                &format!("node '{}' still running {} s after SIGINT: sending SIGKILL", cfg.nodes[r.idx].label, opts.grace_s),
            );
            signal_group(&r.child, Signal::SIGKILL);
            r.killed_after_grace = true;
            kill_time = Some(Instant::now());
        }
        let all_killed = children.iter().all(|r| r.exit.is_some() || r.killed_after_grace);
        if all_killed && kill_time.is_some_and(|k| k.elapsed() >= Duration::from_secs(2)) {
            break; // Unkillable (D state): give up waiting; reported as not reaped.
        }
        std::thread::sleep(poll);
    }
    let stop_reason = stop.map(|(r, _)| r).unwrap_or(StopReason::AllExited);
    drop(done_tx);

    // Output may still be in the pipes; a grandchild holding a pipe open must not hang us.
    let wait_until = Instant::now() + Duration::from_secs(2);
    for _ in 0..readers {
        let left = wait_until.saturating_duration_since(Instant::now());
        if done_rx.recv_timeout(left).is_err() {
            break;
        }
    }
    let mut collected = summaries.lock().unwrap_or_else(|e| e.into_inner()).clone();
    collected.sort_by_key(|(idx, _, _)| *idx); // stable: arrival order kept per node
    let summaries = collected.into_iter().map(|(_, l, v)| (l, v)).collect();

    let mut exit = Vec::new();
    let mut problems: Vec<(bool, String, String)> = Vec::new();
    for r in &children {
        let node = &cfg.nodes[r.idx];
        let status = r.exit.unwrap_or(ExitKind::Unknown);
        let label = &node.label;
        let problem = if r.killed_after_grace {
            Some(format!(
                "node '{label}' ({}) did not exit within {} s after SIGINT and was killed with SIGKILL ({status})",
                node.fq_name, opts.grace_s
            ))
        } else if r.exit.is_none() || status == ExitKind::Unknown {
            Some(format!("node '{label}' ({}) could not be reaped", node.fq_name))
        } else if r.before_stop {
            let allowed = !node.required || (node.shutdown_on_exit && status == ExitKind::Code(0));
            (!allowed).then(|| format!("required node '{label}' ({}) exited with {status} before shutdown was requested", node.fq_name))
        } else if status != ExitKind::Code(0) {
            Some(format!("node '{label}' ({}) exited with {status} after being asked to stop", node.fq_name))
        } else {
            None
        };
        if let Some(msg) = problem {
            problems.push((trigger == Some(r.idx), label.clone(), msg));
        }
        exit.push(NodeExit {
            node: label.clone(),
            fq_name: node.fq_name.clone(),
            pid: r.child.id(),
            status,
            before_stop: r.before_stop,
            killed_after_grace: r.killed_after_grace,
            respawns: r.respawns,
        });
    }
    // The node that stopped the launch comes first; the rest in launch order.
    problems.sort_by_key(|(is_trigger, _, _)| !*is_trigger);
    let failed_node = problems.first().map(|(_, l, _)| l.clone());
    drop(dir);
    Ok(LaunchOutcome { launch_id, stop_reason, summaries, exit, failed_node, problems: problems.into_iter().map(|(_, _, m)| m).collect() })
}

/// Formats a summary block: `== summary ==`, then `node: key = value` per entry.
pub fn format_summary(summaries: &[(String, serde_json::Value)]) -> String {
    let mut out = String::from("== summary ==\n");
    for (node, obj) in summaries {
        match obj {
            serde_json::Value::Object(map) => {
                for (k, v) in map {
                    out.push_str(&format!("{node}: {k} = {}\n", format_json(v)));
                }
            }
            other => out.push_str(&format!("{node}: {}\n", format_json(other))),
        }
    }
    out
}

fn format_json(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Number(n) if n.is_f64() => n.as_f64().map(format_float).unwrap_or_default(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Six significant digits, trailing zeros dropped; scientific outside [1e-4, 1e9).
pub fn format_float(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor();
    if !(-4.0..9.0).contains(&mag) {
        return format!("{x:.5e}");
    }
    let decimals = (5.0 - mag).max(0.0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
