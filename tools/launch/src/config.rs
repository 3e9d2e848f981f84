//! Parsing and validating a launch file into a [`LaunchConfig`].
//!
//! The file is walked by hand rather than through `serde` derives so every error can name the key
//! path (`launch[1].node.param[0].from`) and the node; YAML syntax errors keep serde's line/column.
//! The whole file is validated and every executable resolved here, before anything is started.

use std::collections::{BTreeMap, HashMap};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use serde_yaml_ng::{Mapping, Value};

use super::error::LaunchError;
use super::params;

/// A parsed, validated launch file. Build it with [`super::load`].
#[derive(Debug, Clone)]
pub struct LaunchConfig {
    /// The launch file it came from.
    pub file: PathBuf,
    /// Launch arguments after CLI overrides, in declaration order.
    pub args: Vec<(String, String)>,
    /// Nodes in file order (the order they are started in).
    pub nodes: Vec<NodeSpec>,
    /// Top-level `duration_s`: wall-clock limit, then a clean stop.
    pub duration_s: Option<f64>,
    /// The top-level `record:` section became the last node (`bag_recorder`, `stop_last`); this
    /// is its index in `nodes`.
    pub recorder: Option<usize>,
}

impl LaunchConfig {
    /// The hosts the file places nodes on, sorted (empty for a single-host launch).
    pub fn hosts(&self) -> Vec<String> {
        let mut h: Vec<String> = self.nodes.iter().filter_map(|n| n.host.clone()).collect();
        h.sort();
        h.dedup();
        h
    }

    /// The part of the launch that runs on `host`: its nodes (and the recorder if it records there).
    /// Every node must name a host once any does, so no node is started twice or never.
    pub fn for_host(&self, host: &str) -> Result<LaunchConfig, LaunchError> {
        let hosts = self.hosts();
        let option = "--host";
        if hosts.is_empty() {
            return Err(LaunchError::InvalidOption {
                option,
                reason: format!("{} places no node on a host (add `host: NAME` to its nodes)", self.file.display()),
            });
        }
        let unplaced: Vec<&str> = self.nodes.iter().filter(|n| n.host.is_none()).map(|n| n.label.as_str()).collect();
        if !unplaced.is_empty() {
            return Err(LaunchError::InvalidOption {
                option,
                reason: format!("nodes without `host:` in a launch that places nodes on hosts: {}", unplaced.join(", ")),
            });
        }
        if !hosts.iter().any(|h| h == host) {
            return Err(LaunchError::InvalidOption {
                option,
                reason: format!("no node runs on host '{host}' (hosts: {})", hosts.join(", ")),
            });
        }
        let mut out = self.clone();
        out.nodes.retain(|n| n.host.as_deref() == Some(host));
        out.recorder = out.nodes.iter().position(|n| n.stop_last);
        Ok(out)
    }
}

/// One node of the launch, fully resolved.
#[derive(Debug, Clone)]
pub struct NodeSpec {
    /// Informational `pkg`.
    pub pkg: Option<String>,
    /// `exec` as written (after substitution).
    pub exec: String,
    /// The resolved executable.
    pub exe_path: PathBuf,
    /// Node name (`[A-Za-z][A-Za-z0-9_]*`).
    pub name: String,
    /// Normalised namespace, starting with `/` (`/` = root).
    pub namespace: String,
    /// Fully-qualified name, e.g. `/sea/plant`.
    pub fq_name: String,
    /// The name used in log prefixes and summaries: `name`, or `fq_name` when two nodes share a name.
    pub label: String,
    /// If it exits before shutdown was requested, the launch stops and fails.
    pub required: bool,
    /// `on_exit: shutdown`: its exit with status 0 ends the launch normally.
    pub shutdown_on_exit: bool,
    /// `respawn: true` (ROS 2 launch's name): an exit before shutdown was requested restarts the node
    /// after `respawn_delay_s` instead of stopping the launch (`on_exit: shutdown` with status 0 still ends it).
    pub respawn: bool,
    /// `respawn_delay` (ROS 2 launch's name), s: wait this long before restarting.
    pub respawn_delay_s: f64,
    /// Merged parameter tree (nested form), written under `ros__parameters`.
    pub params: Mapping,
    /// Remappings `from` → `to`, in order.
    pub remaps: Vec<(String, String)>,
    /// Extra environment, in order.
    pub env: Vec<(String, String)>,
    /// Key path of the node in the file (`launch[1].node`).
    pub at: String,
    /// The node's own arguments, before `--ros-args` (the recorder's flags).
    pub args: Vec<String>,
    /// Asked to stop only after every other node has exited (the recorder, so it records their
    /// final messages).
    pub stop_last: bool,
    /// `host: NAME`: the machine it runs on in a distributed launch (`tendon launch --host NAME`
    /// starts only that host's nodes); `None` runs wherever the launch runs.
    pub host: Option<String>,
}

/// Top-level keys. `record` is parsed by [`parse_record`].
const TOP_KEYS: &[&str] = &["launch", "duration_s", "record"];
/// Keys of the `record:` section.
const RECORD_KEYS: &[&str] = &[
    "enabled",
    "name",
    "topics",
    "all",
    "regex",
    "exclude",
    "output",
    "max_bag_size_bytes",
    "max_bag_duration_s",
    "discovery_settle_s",
    "include_hidden_topics",
    "host",
];
const ENTRY_KEYS: &[&str] = &["arg", "node"];
const ARG_KEYS: &[&str] = &["name", "default", "description"];
const NODE_KEYS: &[&str] =
    &["pkg", "exec", "name", "namespace", "required", "on_exit", "respawn", "respawn_delay", "param", "remap", "env", "host"];

struct Ctx<'a> {
    file: &'a Path,
    vars: HashMap<String, String>,
    declared: Vec<String>,
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a bool",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a map",
        Value::Tagged(_) => "a tagged value",
    }
}

impl Ctx<'_> {
    fn file(&self) -> PathBuf {
        self.file.to_path_buf()
    }

    fn wrong_type(&self, at: &str, expected: &str, found: &Value) -> LaunchError {
        LaunchError::WrongType { file: self.file(), at: at.to_string(), expected: expected.to_string(), found: kind(found).to_string() }
    }

    fn map<'v>(&self, v: &'v Value, at: &str) -> Result<&'v Mapping, LaunchError> {
        match v {
            Value::Mapping(m) => Ok(m),
            other => Err(self.wrong_type(at, "a map", other)),
        }
    }

    fn list<'v>(&self, v: &'v Value, at: &str) -> Result<&'v [Value], LaunchError> {
        match v {
            Value::Sequence(s) => Ok(s),
            other => Err(self.wrong_type(at, "a list", other)),
        }
    }

    /// Checks that all keys are strings from `allowed`; returns them as a string-keyed view.
    fn keys<'v>(&self, m: &'v Mapping, at: &str, allowed: &[&str]) -> Result<BTreeMap<&'v str, &'v Value>, LaunchError> {
        let mut out = BTreeMap::new();
        for (k, v) in m {
            let Value::String(key) = k else {
                return Err(self.wrong_type(&format!("{at} (a key)"), "a string key", k));
            };
            if !allowed.contains(&key.as_str()) {
                return Err(LaunchError::UnknownKey {
                    file: self.file(),
                    at: at.to_string(),
                    key: key.clone(),
                    allowed: allowed.join(", "),
                });
            }
            out.insert(key.as_str(), v);
        }
        Ok(out)
    }

    fn missing(&self, at: &str, key: &str) -> LaunchError {
        LaunchError::MissingKey { file: self.file(), at: at.to_string(), key: key.to_string() }
    }

    /// A string value with `$(var ..)` substituted.
    fn string(&self, v: &Value, at: &str) -> Result<String, LaunchError> {
        match v {
            Value::String(s) => Ok(self.subst(s, at)?.0),
            other => Err(self.wrong_type(at, "a string", other)),
        }
    }

    /// A scalar (string, number or bool) rendered as a string, substituted.
    fn scalar_string(&self, v: &Value, at: &str) -> Result<String, LaunchError> {
        match v {
            Value::String(s) => Ok(self.subst(s, at)?.0),
            Value::Number(n) => Ok(n.to_string()),
            Value::Bool(b) => Ok(b.to_string()),
            other => Err(self.wrong_type(at, "a string, number or bool", other)),
        }
    }

    fn bool(&self, v: &Value, at: &str) -> Result<bool, LaunchError> {
        match v {
            Value::Bool(b) => Ok(*b),
            Value::String(s) => match self.subst(s, at)?.0.as_str() {
                "true" => Ok(true),
                "false" => Ok(false),
                _ => Err(self.wrong_type(at, "a bool", v)),
            },
            other => Err(self.wrong_type(at, "a bool", other)),
        }
    }

    /// Replaces every `$(var NAME)` in `s`. Returns the result and whether anything was replaced.
    fn subst(&self, s: &str, at: &str) -> Result<(String, bool), LaunchError> {
        let mut out = String::with_capacity(s.len());
        let mut rest = s;
        let mut changed = false;
        while let Some(start) = rest.find("$(") {
            out.push_str(&rest[..start]);
            let after = &rest[start + 2..];
            let Some(end) = after.find(')') else {
                return Err(LaunchError::UnsupportedSubstitution {
                    file: self.file(),
                    at: at.to_string(),
                    text: rest[start..].to_string(),
                });
            };
            let body = &after[..end];
            let words: Vec<&str> = body.split_whitespace().collect();
            match words.as_slice() {
                ["var", name] => match self.vars.get(*name) {
                    Some(value) => out.push_str(value),
                    None => {
                        return Err(LaunchError::UnknownVar {
                            file: self.file(),
                            at: at.to_string(),
                            var: (*name).to_string(),
                            declared: list_or_none(&self.declared),
                        })
                    }
                },
                _ => {
                    return Err(LaunchError::UnsupportedSubstitution { file: self.file(), at: at.to_string(), text: format!("$({body})") })
                }
            }
            changed = true;
            rest = &after[end + 1..];
        }
        out.push_str(rest);
        Ok((out, changed))
    }

    /// Substitutes inside every string of a parameter value. A string that contained a
    /// substitution is re-read as a YAML scalar, so `value: $(var seed)` with `seed:=7` is the int 7
    /// (as in ROS 2 launch).
    fn subst_value(&self, v: &Value, at: &str) -> Result<Value, LaunchError> {
        Ok(match v {
            Value::String(s) => {
                let (text, changed) = self.subst(s, at)?;
                if changed {
                    match serde_yaml_ng::from_str::<Value>(&text) {
                        Ok(parsed @ (Value::Bool(_) | Value::Number(_) | Value::String(_))) => parsed,
                        _ => Value::String(text),
                    }
                } else {
                    Value::String(text)
                }
            }
            Value::Sequence(items) => Value::Sequence(
                items.iter().enumerate().map(|(i, item)| self.subst_value(item, &format!("{at}[{i}]"))).collect::<Result<_, _>>()?,
            ),
            Value::Mapping(m) => {
                let mut out = Mapping::new();
                for (k, item) in m {
                    let sub = match k {
                        Value::String(key) => format!("{at}.{key}"),
                        _ => at.to_string(),
                    };
                    out.insert(k.clone(), self.subst_value(item, &sub)?);
                }
                Value::Mapping(out)
            }
            other => other.clone(),
        })
    }
}

/// `base` + a path inside a value (`a.b`, `[1]`, `a[2]`).
fn sub_at(base: &str, sub: &str) -> String {
    if sub.is_empty() || sub.starts_with('[') {
        format!("{base}{sub}")
    } else {
        format!("{base}.{sub}")
    }
}

fn list_or_none(items: &[String]) -> String {
    if items.is_empty() {
        "none".to_string()
    } else {
        items.join(", ")
    }
}

/// A host label: `[A-Za-z0-9][A-Za-z0-9_.-]*` (a host name or any tag the user runs `--host` with).
fn check_host(host: &str) -> Result<(), String> {
    match host.chars().next() {
        None => Err("must not be empty".into()),
        Some(c) if !c.is_ascii_alphanumeric() => Err("must start with a letter or digit".into()),
        _ => match host.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-'))) {
            Some(bad) => Err(format!("character '{bad}' is not allowed ([A-Za-z0-9_.-])")),
            None => Ok(()),
        },
    }
}

/// The optional `host:` key of a node or of `record:`.
fn parse_host(ctx: &Ctx<'_>, keys: &BTreeMap<&str, &Value>, at: &str) -> Result<Option<String>, LaunchError> {
    let Some(v) = keys.get("host") else { return Ok(None) };
    let hat = format!("{at}.host");
    let host = ctx.string(v, &hat)?;
    check_host(&host).map_err(|reason| LaunchError::InvalidName {
        file: ctx.file(),
        at: hat,
        kind: "host",
        value: host.clone(),
        reason,
    })?;
    Ok(Some(host))
}

/// `[A-Za-z][A-Za-z0-9_]*`.
pub(crate) fn check_node_name(name: &str) -> Result<(), String> {
    let mut chars = name.chars();
    match chars.next() {
        None => return Err("must not be empty".into()),
        Some(c) if !c.is_ascii_alphabetic() => return Err("must start with a letter ([A-Za-z][A-Za-z0-9_]*)".into()),
        Some(_) => {}
    }
    if let Some(bad) = chars.find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(format!("character '{bad}' is not allowed ([A-Za-z][A-Za-z0-9_]*)"));
    }
    Ok(())
}

/// ROS namespace rules; a relative namespace (`sea`) is made absolute (`/sea`).
fn normalise_namespace(ns: &str) -> Result<String, String> {
    if ns.is_empty() || ns == "/" {
        return Ok("/".into());
    }
    let abs = if ns.starts_with('/') { ns.to_string() } else { format!("/{ns}") };
    if abs.ends_with('/') {
        return Err("must not end with '/'".into());
    }
    for token in abs[1..].split('/') {
        if token.is_empty() {
            return Err("must not contain '//'".into());
        }
        let mut chars = token.chars();
        if let Some(c) = chars.next() {
            if !(c.is_ascii_alphabetic() || c == '_') {
                return Err(format!("token '{token}' must start with a letter or '_'"));
            }
        }
        if let Some(bad) = chars.find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
            return Err(format!("character '{bad}' is not allowed in token '{token}'"));
        }
    }
    Ok(abs)
}

fn check_topic(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("must not be empty".into());
    }
    if let Some(bad) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '~' | '{' | '}'))) {
        return Err(format!("character '{bad}' is not allowed in a topic name"));
    }
    Ok(())
}

fn is_executable(p: &Path) -> bool {
    std::fs::metadata(p).map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0).unwrap_or(false)
}

/// The directory searched first for bare executable names: the one holding the running binary.
pub fn node_dir() -> PathBuf {
    std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf)).unwrap_or_else(|| PathBuf::from("."))
}

/// Resolves `exec`: a path (with `/`) is taken relative to the launch file's directory; a bare
/// name is looked up next to the `tendon` binary, then on `PATH`.
fn resolve_exe(exec: &str, launch_dir: &Path, node: &str) -> Result<PathBuf, LaunchError> {
    if exec.contains('/') {
        let p = Path::new(exec);
        let path = if p.is_absolute() {
            p.to_path_buf()
        } else {
            // components() drops the `.` of `./x`, so commands print cleanly.
            launch_dir.join(p).components().collect()
        };
        return if is_executable(&path) {
            Ok(path)
        } else {
            Err(LaunchError::ExecutableNotFound { exec: exec.into(), node: node.into(), path })
        };
    }
    let dir = node_dir();
    let beside = dir.join(exec);
    if !exec.is_empty() && is_executable(&beside) {
        return Ok(beside);
    }
    if !exec.is_empty() {
        if let Some(path_var) = std::env::var_os("PATH") {
            for d in std::env::split_paths(&path_var) {
                let cand = d.join(exec);
                if is_executable(&cand) {
                    return Ok(cand);
                }
            }
        }
    }
    Err(LaunchError::UnknownExecutable { exec: exec.into(), node: node.into(), dir })
}

/// Parses and validates `text` (the contents of `file`) with CLI launch arguments `args`.
pub(crate) fn parse(file: &Path, text: &str, args: &[(String, String)]) -> Result<LaunchConfig, LaunchError> {
    let root: Value = serde_yaml_ng::from_str(text).map_err(|e| {
        let (line, column) = e.location().map(|l| (l.line(), l.column())).unwrap_or((0, 0));
        LaunchError::Yaml { file: file.to_path_buf(), line, column, message: e.to_string() }
    })?;
    let mut ctx = Ctx { file, vars: HashMap::new(), declared: Vec::new() };
    let top = ctx.map(&root, "top level")?;
    let top = ctx.keys(top, "top level", TOP_KEYS)?;
    let duration_s = match top.get("duration_s") {
        None => None,
        Some(v) => {
            let d = v.as_f64().ok_or_else(|| ctx.wrong_type("duration_s", "a number of seconds", v))?;
            if !(d.is_finite() && d > 0.0) {
                return Err(LaunchError::InvalidValue {
                    file: file.to_path_buf(),
                    at: "duration_s".into(),
                    reason: format!("must be a positive number of seconds, got {d}"),
                });
            }
            Some(d)
        }
    };
    let entries = top.get("launch").ok_or_else(|| ctx.missing("top level", "launch"))?;
    let entries = ctx.list(entries, "launch")?;

    // Pass 1: entries' shape and launch arguments (defaults may use earlier arguments).
    let mut node_entries: Vec<(String, &Mapping)> = Vec::new();
    let mut defaults: Vec<(String, Option<String>, String)> = Vec::new();
    for (i, entry) in entries.iter().enumerate() {
        let at = format!("launch[{i}]");
        let m = ctx.map(entry, &at)?;
        let keys = ctx.keys(m, &at, ENTRY_KEYS)?;
        if keys.len() != 1 {
            return Err(LaunchError::InvalidValue {
                file: file.to_path_buf(),
                at,
                reason: format!("each entry must have exactly one of the keys {} (found {})", ENTRY_KEYS.join(", "), keys.len()),
            });
        }
        if let Some(arg) = keys.get("arg") {
            let at = format!("{at}.arg");
            let am = ctx.map(arg, &at)?;
            let ak = ctx.keys(am, &at, ARG_KEYS)?;
            let name_v = ak.get("name").ok_or_else(|| ctx.missing(&at, "name"))?;
            let name = match name_v {
                Value::String(s) => s.clone(),
                other => return Err(ctx.wrong_type(&format!("{at}.name"), "a string", other)),
            };
            check_node_name(&name).map_err(|reason| LaunchError::InvalidName {
                file: file.to_path_buf(),
                at: format!("{at}.name"),
                kind: "argument name",
                value: name.clone(),
                reason,
            })?;
            if defaults.iter().any(|(n, _, _)| *n == name) {
                return Err(LaunchError::InvalidValue {
                    file: file.to_path_buf(),
                    at: format!("{at}.name"),
                    reason: format!("launch argument '{name}' is declared twice"),
                });
            }
            if let Some(d) = ak.get("description") {
                if !matches!(d, Value::String(_)) {
                    return Err(ctx.wrong_type(&format!("{at}.description"), "a string", d));
                }
            }
            let default = match ak.get("default") {
                None => None,
                Some(Value::String(s)) => Some(s.clone()),
                Some(Value::Number(n)) => Some(n.to_string()),
                Some(Value::Bool(b)) => Some(b.to_string()),
                Some(other) => return Err(ctx.wrong_type(&format!("{at}.default"), "a string, number or bool", other)),
            };
            defaults.push((name, default, at));
        } else if let Some(node) = keys.get("node") {
            let at = format!("{at}.node");
            node_entries.push((at.clone(), ctx.map(node, &at)?));
        }
    }
    ctx.declared = defaults.iter().map(|(n, _, _)| n.clone()).collect();
    for (name, _) in args {
        if !ctx.declared.contains(name) {
            return Err(LaunchError::UnknownArg { file: file.to_path_buf(), name: name.clone(), declared: list_or_none(&ctx.declared) });
        }
    }
    let mut resolved_args = Vec::new();
    for (name, default, at) in &defaults {
        // The last CLI value wins, like repeated `name:=value` in ros2 launch.
        let value = match args.iter().rev().find(|(n, _)| n == name) {
            Some((_, v)) => v.clone(),
            None => match default {
                Some(d) => ctx.subst(d, &format!("{at}.default"))?.0,
                None => return Err(LaunchError::ArgWithoutValue { file: file.to_path_buf(), name: name.clone() }),
            },
        };
        ctx.vars.insert(name.clone(), value.clone());
        resolved_args.push((name.clone(), value));
    }

    // Pass 2: nodes.
    // Absolute, so a relative `exec: ./x` never turns into a PATH lookup when spawned.
    let abs_file = std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf());
    let launch_dir = abs_file.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("/"));
    let mut nodes: Vec<NodeSpec> = Vec::new();
    for (at, m) in node_entries {
        let node = parse_node(&ctx, &at, m, &launch_dir)?;
        if let Some(first) = nodes.iter().find(|n| n.fq_name == node.fq_name) {
            return Err(LaunchError::DuplicateNode {
                file: file.to_path_buf(),
                fq_name: node.fq_name,
                first_at: first.at.clone(),
                second_at: at,
            });
        }
        nodes.push(node);
    }
    let mut recorder = None;
    if let Some(v) = top.get("record") {
        if let Some(rec) = parse_record(&ctx, v, &launch_dir)? {
            if let Some(first) = nodes.iter().find(|n| n.fq_name == rec.fq_name) {
                return Err(LaunchError::DuplicateNode {
                    file: file.to_path_buf(),
                    fq_name: rec.fq_name,
                    first_at: first.at.clone(),
                    second_at: "record".into(),
                });
            }
            // The lockstep start barrier (`Runtime::wait_for_ready`) waits for the recorder too.
            for n in &mut nodes {
                n.env.push(("TENDON_EXTRA_READY".into(), "1".into()));
            }
            recorder = Some(nodes.len());
            nodes.push(rec);
        }
    }
    // Executables are resolved only once the whole file is known to be valid.
    for node in &mut nodes {
        node.exe_path = resolve_exe(&node.exec, &launch_dir, &node.name)?;
    }
    let labels: Vec<String> = nodes
        .iter()
        .map(|n| if nodes.iter().filter(|o| o.name == n.name).count() > 1 { n.fq_name.clone() } else { n.name.clone() })
        .collect();
    for (node, label) in nodes.iter_mut().zip(labels) {
        node.label = label;
    }
    Ok(LaunchConfig { file: file.to_path_buf(), args: resolved_args, nodes, duration_s, recorder })
}

fn parse_node(ctx: &Ctx<'_>, at: &str, m: &Mapping, launch_dir: &Path) -> Result<NodeSpec, LaunchError> {
    let file = ctx.file();
    // Name the node in every message that comes after we know its name, unknown keys included.
    let early_at = match m.get("name") {
        Some(Value::String(n)) if check_node_name(n).is_ok() => format!("{at} (node '{n}')"),
        _ => at.to_string(),
    };
    let keys = ctx.keys(m, &early_at, NODE_KEYS)?;
    let name_v = keys.get("name").ok_or_else(|| ctx.missing(at, "name"))?;
    let name = ctx.string(name_v, &format!("{at}.name"))?;
    check_node_name(&name).map_err(|reason| LaunchError::InvalidName {
        file: file.clone(),
        at: format!("{at}.name"),
        kind: "node name",
        value: name.clone(),
        reason,
    })?;
    // From here on the node's name is part of every key path.
    let at = format!("{at} (node '{name}')");
    let at = at.as_str();
    let exec_v = keys.get("exec").ok_or_else(|| ctx.missing(at, "exec"))?;
    let exec = ctx.string(exec_v, &format!("{at}.exec"))?;
    if exec.is_empty() {
        return Err(LaunchError::InvalidValue { file, at: format!("{at}.exec"), reason: "must not be empty".into() });
    }
    let pkg = keys.get("pkg").map(|v| ctx.string(v, &format!("{at}.pkg"))).transpose()?;
    let ns_raw = keys.get("namespace").map(|v| ctx.string(v, &format!("{at}.namespace"))).transpose()?.unwrap_or_else(|| "/".into());
    let namespace = normalise_namespace(&ns_raw).map_err(|reason| LaunchError::InvalidName {
        file: file.clone(),
        at: format!("{at}.namespace"),
        kind: "namespace",
        value: ns_raw.clone(),
        reason,
    })?;
    let fq_name = if namespace == "/" { format!("/{name}") } else { format!("{namespace}/{name}") };
    let required = keys.get("required").map(|v| ctx.bool(v, &format!("{at}.required"))).transpose()?.unwrap_or(true);
    let host = parse_host(ctx, &keys, at)?;
    let respawn = keys.get("respawn").map(|v| ctx.bool(v, &format!("{at}.respawn"))).transpose()?.unwrap_or(false);
    let respawn_delay_s = match keys.get("respawn_delay") {
        None => 0.0,
        Some(v) => {
            let s = ctx.scalar_string(v, &format!("{at}.respawn_delay"))?;
            match s.trim().parse::<f64>() {
                Ok(d) if d.is_finite() && (0.0..=3600.0).contains(&d) => d,
                _ => {
                    return Err(LaunchError::InvalidValue {
                        file,
                        at: format!("{at}.respawn_delay"),
                        reason: format!("must be a number of seconds in [0, 3600], got '{s}'"),
                    })
                }
            }
        }
    };
    let shutdown_on_exit = match keys.get("on_exit") {
        None => false,
        Some(v) => {
            let s = ctx.string(v, &format!("{at}.on_exit"))?;
            if s != "shutdown" {
                return Err(LaunchError::InvalidValue {
                    file,
                    at: format!("{at}.on_exit"),
                    reason: format!("only 'shutdown' is supported, got '{s}'"),
                });
            }
            true
        }
    };

    let mut params = Mapping::new();
    if let Some(list) = keys.get("param") {
        let pat = format!("{at}.param");
        for (i, item) in ctx.list(list, &pat)?.iter().enumerate() {
            let iat = format!("{pat}[{i}]");
            let im = ctx.map(item, &iat)?;
            let ik = ctx.keys(im, &iat, &["name", "value", "from"])?;
            if let Some(from) = ik.get("from") {
                if ik.len() != 1 {
                    return Err(LaunchError::InvalidValue { file, at: iat, reason: "a 'from' entry takes no other keys".into() });
                }
                let rel = ctx.string(from, &format!("{iat}.from"))?;
                let tree = load_params_file(ctx, &format!("{iat}.from"), &launch_dir.join(&rel), &fq_name)?;
                params::merge_tree(&mut params, tree);
                continue;
            }
            let pname_v = ik.get("name").ok_or_else(|| ctx.missing(&iat, "name"))?;
            let pname = ctx.string(pname_v, &format!("{iat}.name"))?;
            let value_v = ik.get("value").ok_or_else(|| ctx.missing(&iat, "value"))?;
            let tokens = params::split_name(&pname).map_err(|p| LaunchError::InvalidName {
                file: file.clone(),
                at: format!("{iat}.name"),
                kind: "parameter name",
                value: pname.clone(),
                reason: p.reason,
            })?;
            let value = ctx.subst_value(value_v, &format!("{iat}.value"))?;
            let value = params::normalise(&value, "").map_err(|p| LaunchError::InvalidValue {
                file: file.clone(),
                at: sub_at(&format!("{iat}.value"), &p.sub_path),
                reason: p.reason,
            })?;
            params::insert_path(&mut params, &tokens, value);
        }
    }

    let mut remaps = Vec::new();
    if let Some(list) = keys.get("remap") {
        let rat = format!("{at}.remap");
        for (i, item) in ctx.list(list, &rat)?.iter().enumerate() {
            let iat = format!("{rat}[{i}]");
            let ik = ctx.keys(ctx.map(item, &iat)?, &iat, &["from", "to"])?;
            let mut pair = Vec::new();
            for key in ["from", "to"] {
                let v = ik.get(key).ok_or_else(|| ctx.missing(&iat, key))?;
                let s = ctx.string(v, &format!("{iat}.{key}"))?;
                check_topic(&s).map_err(|reason| LaunchError::InvalidName {
                    file: file.clone(),
                    at: format!("{iat}.{key}"),
                    kind: "remap name",
                    value: s.clone(),
                    reason,
                })?;
                pair.push(s);
            }
            let to = pair.pop().unwrap_or_default();
            let from = pair.pop().unwrap_or_default();
            remaps.push((from, to));
        }
    }

    let mut env = Vec::new();
    if let Some(v) = keys.get("env") {
        let eat = format!("{at}.env");
        for (k, val) in ctx.map(v, &eat)? {
            let Value::String(key) = k else {
                return Err(ctx.wrong_type(&format!("{eat} (a key)"), "a string key", k));
            };
            if key.is_empty() || key.contains('=') || key.contains('\0') {
                return Err(LaunchError::InvalidName {
                    file,
                    at: eat,
                    kind: "environment variable name",
                    value: key.clone(),
                    reason: "must be non-empty without '=' or NUL".into(),
                });
            }
            env.push((key.clone(), ctx.scalar_string(val, &format!("{eat}.{key}"))?));
        }
    }

    Ok(NodeSpec {
        pkg,
        exec,
        exe_path: PathBuf::new(),
        name: name.clone(),
        namespace,
        fq_name,
        label: name,
        required,
        shutdown_on_exit,
        respawn,
        respawn_delay_s,
        params,
        remaps,
        env,
        at: at.to_string(),
        args: Vec::new(),
        stop_last: false,
        host,
    })
}

/// The `record:` section → a `bag_recorder` node (flags as its own arguments), or `None` when
/// `enabled: false`. `output` is relative to the launch file's folder; ending in `/` it is the
/// folder in which a `<launch file stem>_<UTC time>` bag is created, otherwise the bag itself.
fn parse_record(ctx: &Ctx<'_>, v: &Value, launch_dir: &Path) -> Result<Option<NodeSpec>, LaunchError> {
    let at = "record";
    let file = ctx.file();
    let keys = ctx.keys(ctx.map(v, at)?, at, RECORD_KEYS)?;
    if let Some(e) = keys.get("enabled") {
        if !ctx.bool(e, "record.enabled")? {
            return Ok(None);
        }
    }
    let invalid = |at: &str, reason: String| LaunchError::InvalidValue { file: file.clone(), at: at.to_string(), reason };
    let mut args = Vec::new();
    let all = keys.get("all").map(|v| ctx.bool(v, "record.all")).transpose()?.unwrap_or(false);
    if all {
        args.push("--all".to_string());
    }
    if let Some(list) = keys.get("topics") {
        let topics = ctx.list(list, "record.topics")?;
        if !topics.is_empty() {
            args.push("--topics".into());
        }
        for (i, t) in topics.iter().enumerate() {
            let tat = format!("record.topics[{i}]");
            let t = ctx.string(t, &tat)?;
            check_topic(&t).map_err(|reason| LaunchError::InvalidName {
                file: file.clone(),
                at: tat.clone(),
                kind: "topic name",
                value: t.clone(),
                reason,
            })?;
            args.push(t);
        }
    }
    for (key, flag) in [("regex", "--regex"), ("exclude", "--exclude")] {
        if let Some(v) = keys.get(key) {
            let kat = format!("record.{key}");
            let re = ctx.string(v, &kat)?;
            regex::Regex::new(&re).map_err(|e| invalid(&kat, format!("not a valid regex: {e}")))?;
            args.push(flag.into());
            args.push(re);
        }
    }
    if !all && !keys.contains_key("regex") && !args.iter().any(|a| a == "--topics") {
        return Err(invalid(at, "give 'all: true', a non-empty 'topics' list or a 'regex'".into()));
    }
    if keys.get("include_hidden_topics").map(|v| ctx.bool(v, "record.include_hidden_topics")).transpose()? == Some(true) {
        args.push("--include-hidden-topics".into());
    }
    if let Some(v) = keys.get("output") {
        let out = ctx.string(v, "record.output")?;
        if out.is_empty() {
            return Err(invalid("record.output", "must not be empty".into()));
        }
        let dir_only = out.ends_with('/');
        // Lexically normalised (`launch-configs/../bags` → `bags`) so the summary path reads well.
        let mut path = PathBuf::new();
        for c in launch_dir.join(&out).components() {
            match c {
                std::path::Component::ParentDir => {
                    path.pop();
                }
                std::path::Component::CurDir => {}
                other => path.push(other),
            }
        }
        args.push(if dir_only { "--output-dir" } else { "--output" }.into());
        args.push(path.display().to_string());
    }
    let positive = |key: &str| -> Result<Option<f64>, LaunchError> {
        let kat = format!("record.{key}");
        match keys.get(key) {
            None => Ok(None),
            Some(v) => {
                let x = match v {
                    Value::Number(n) => n.as_f64(),
                    Value::String(s) => ctx.subst(s, &kat)?.0.trim().parse::<f64>().ok(),
                    _ => None,
                }
                .ok_or_else(|| ctx.wrong_type(&kat, "a number", v))?;
                if !(x.is_finite() && x > 0.0) {
                    return Err(invalid(&kat, format!("must be a positive number, got {x}")));
                }
                Ok(Some(x))
            }
        }
    };
    if let Some(b) = positive("max_bag_size_bytes")? {
        args.push("--max-bag-size".into());
        args.push(format!("{}", b.round() as u64));
    }
    if let Some(d) = positive("max_bag_duration_s")? {
        args.push("--max-bag-duration".into());
        args.push(d.to_string());
    }
    if let Some(d) = positive("discovery_settle_s")? {
        args.push("--discovery-settle-s".into());
        args.push(d.to_string());
    }
    let name = keys.get("name").map(|v| ctx.string(v, "record.name")).transpose()?.unwrap_or_else(|| "bag_recorder".into());
    check_node_name(&name).map_err(|reason| LaunchError::InvalidName {
        file: file.clone(),
        at: "record.name".into(),
        kind: "node name",
        value: name.clone(),
        reason,
    })?;
    let stem = ctx.file.file_stem().and_then(|s| s.to_str()).unwrap_or("tendon").to_string();
    Ok(Some(NodeSpec {
        pkg: None,
        exec: "bag_recorder".into(),
        exe_path: PathBuf::new(),
        fq_name: format!("/{name}"),
        label: name.clone(),
        name,
        namespace: "/".into(),
        required: true,
        shutdown_on_exit: false,
        respawn: false,
        respawn_delay_s: 0.0,
        params: Mapping::new(),
        remaps: Vec::new(),
        env: vec![("TENDON_LAUNCH_NAME".into(), stem)],
        at: at.into(),
        args,
        stop_last: true,
        host: parse_host(ctx, &keys, at)?,
    }))
}

/// Reads a ROS 2 params file and merges (in file order) every section that applies to `fq_name`.
fn load_params_file(ctx: &Ctx<'_>, at: &str, path: &Path, fq_name: &str) -> Result<Mapping, LaunchError> {
    let text = std::fs::read_to_string(path).map_err(|source| LaunchError::ParamsFileRead {
        file: ctx.file(),
        at: at.to_string(),
        params_file: path.to_path_buf(),
        source,
    })?;
    let root: Value = serde_yaml_ng::from_str(&text).map_err(|e| {
        let (line, column) = e.location().map(|l| (l.line(), l.column())).unwrap_or((0, 0));
        LaunchError::Yaml { file: path.to_path_buf(), line, column, message: e.to_string() }
    })?;
    // Errors inside the params file are reported against that file.
    let pctx = Ctx { file: path, vars: HashMap::new(), declared: Vec::new() };
    let top = pctx.map(&root, "top level")?;
    let mut tree = Mapping::new();
    let mut sections = Vec::new();
    let mut matched = false;
    for (k, v) in top {
        let Value::String(key) = k else {
            return Err(pctx.wrong_type("top level (a key)", "a node name", k));
        };
        sections.push(key.clone());
        let sm = pctx.map(v, key)?;
        let sk = pctx.keys(sm, key, &["ros__parameters"])?;
        let Some(rp) = sk.get("ros__parameters") else {
            return Err(pctx.missing(key, "ros__parameters"));
        };
        if !params::section_matches(key, fq_name) {
            continue;
        }
        matched = true;
        let rp_at = format!("{key}.ros__parameters");
        let normal = params::normalise(rp, "").map_err(|p| LaunchError::InvalidValue {
            file: path.to_path_buf(),
            at: sub_at(&rp_at, &p.sub_path),
            reason: p.reason,
        })?;
        match normal {
            Value::Mapping(m) => params::merge_tree(&mut tree, m),
            other => return Err(pctx.wrong_type(&rp_at, "a map", &other)),
        }
    }
    if !matched {
        return Err(LaunchError::ParamsFileNoSection {
            file: ctx.file(),
            at: at.to_string(),
            params_file: path.to_path_buf(),
            fq_name: fq_name.to_string(),
            sections: list_or_none(&sections),
        });
    }
    Ok(tree)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_names_follow_the_ros_rule() {
        assert!(check_node_name("plant").is_ok());
        assert!(check_node_name("Plant_2").is_ok());
        assert!(check_node_name("2plant").is_err());
        assert!(check_node_name("_plant").is_err());
        assert!(check_node_name("pl-ant").is_err());
        assert!(check_node_name("").is_err());
    }

    #[test]
    fn namespaces_are_normalised_and_checked() {
        assert_eq!(normalise_namespace("sea").ok(), Some("/sea".to_string()));
        assert_eq!(normalise_namespace("/").ok(), Some("/".to_string()));
        assert_eq!(normalise_namespace("/a/b_c").ok(), Some("/a/b_c".to_string()));
        assert!(normalise_namespace("/a/").is_err());
        assert!(normalise_namespace("/a//b").is_err());
        assert!(normalise_namespace("/1a").is_err());
    }

    #[test]
    fn substitution_in_a_param_value_keeps_the_yaml_type() {
        let mut ctx = Ctx { file: Path::new("x.yaml"), vars: HashMap::new(), declared: vec!["seed".into()] };
        ctx.vars.insert("seed".into(), "7".into());
        let v = ctx.subst_value(&Value::String("$(var seed)".into()), "v").ok();
        assert_eq!(v, Some(Value::Number(7.into())));
        let v = ctx.subst_value(&Value::String("run_$(var seed)".into()), "v").ok();
        assert_eq!(v, Some(Value::String("run_7".into())));
        assert!(ctx.subst("$(env HOME)", "v").is_err());
        assert!(ctx.subst("$(var nope)", "v").is_err());
    }
}
