//! ROS 2 name rules (node names, namespaces, topic names, remapping), so a bad name is refused with
//! a reason before DDS sees it.

use crate::RuntimeError;

fn valid_token(t: &str) -> bool {
    let mut c = t.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
        && !t.contains("__")
}

/// `[A-Za-z_][A-Za-z0-9_]*`, no `__`.
pub fn validate_node_name(name: &str) -> Result<(), RuntimeError> {
    if valid_token(name) {
        Ok(())
    } else {
        Err(RuntimeError::BadName { name: name.to_string(), reason: "node names are [A-Za-z_][A-Za-z0-9_]* without '__'" })
    }
}

/// Absolute, `/`-separated valid tokens, no trailing slash (except `/` itself). A relative one gets a leading `/`.
pub fn normalize_namespace(ns: &str) -> Result<String, RuntimeError> {
    let ns = if ns.starts_with('/') { ns.to_string() } else { format!("/{ns}") };
    if ns == "/" {
        return Ok(ns);
    }
    let body = ns.trim_start_matches('/');
    if ns.ends_with('/') || body.split('/').any(|t| !valid_token(t)) {
        return Err(RuntimeError::BadName { name: ns, reason: "namespaces are /-separated [A-Za-z_][A-Za-z0-9_]* tokens" });
    }
    Ok(ns)
}

/// Resolves a topic name as rcl does: absolute stays, `~/x` is under the node, `x` is under the namespace.
pub fn resolve(name: &str, namespace: &str, node: &str) -> Result<String, RuntimeError> {
    let full = if let Some(rest) = name.strip_prefix("~/") {
        join(&join(namespace, node), rest)
    } else if name.starts_with('/') {
        name.to_string()
    } else {
        join(namespace, name)
    };
    let body = full.trim_start_matches('/');
    if full.ends_with('/') || body.is_empty() || body.split('/').any(|t| !valid_token(t)) {
        return Err(RuntimeError::BadName { name: name.to_string(), reason: "topic names are /-separated [A-Za-z_][A-Za-z0-9_]* tokens" });
    }
    Ok(full)
}

fn join(a: &str, b: &str) -> String {
    if a.ends_with('/') {
        format!("{a}{b}")
    } else {
        format!("{a}/{b}")
    }
}

/// Applies the first matching `from:=to` rule (both sides resolved like the name itself), else returns the resolved name.
pub fn remap(name: &str, namespace: &str, node: &str, rules: &[(String, String)]) -> Result<String, RuntimeError> {
    let full = resolve(name, namespace, node)?;
    for (from, to) in rules {
        if resolve(from, namespace, node)? == full {
            return resolve(to, namespace, node);
        }
    }
    Ok(full)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_follows_rcl() {
        assert_eq!(resolve("state", "/sea", "plant").ok().as_deref(), Some("/sea/state"));
        assert_eq!(resolve("/clock", "/sea", "plant").ok().as_deref(), Some("/clock"));
        assert_eq!(resolve("~/diag", "/sea", "plant").ok().as_deref(), Some("/sea/plant/diag"));
        assert_eq!(resolve("state", "/", "plant").ok().as_deref(), Some("/state"));
        assert!(resolve("bad name", "/", "n").is_err());
        assert!(resolve("9lives", "/", "n").is_err());
    }

    #[test]
    fn remap_matches_resolved_names() {
        let rules = vec![("command".to_string(), "/other/cmd".to_string())];
        assert_eq!(remap("/sea/command", "/sea", "p", &rules).ok().as_deref(), Some("/other/cmd"));
        assert_eq!(remap("state", "/sea", "p", &rules).ok().as_deref(), Some("/sea/state"));
    }

    #[test]
    fn names_are_validated() {
        assert!(validate_node_name("plant_1").is_ok());
        assert!(validate_node_name("1plant").is_err());
        assert!(validate_node_name("a-b").is_err());
        assert_eq!(normalize_namespace("sea").ok().as_deref(), Some("/sea"));
        assert!(normalize_namespace("/sea/").is_err());
    }
}
