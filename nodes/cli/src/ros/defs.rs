//! Where the tools find `.msg` definitions for a type known only by name: the types built into
//! `tendon_msgs` first (Tendon's own and the standard ones it copies), then installed packages
//! (`<prefix>/share/<pkg>/msg/<Type>.msg` for each `AMENT_PREFIX_PATH` entry, the active venv, and a
//! `.venv/share` in the current directory or above it), then `TENDON_MSG_PATH` share dirs.

use std::path::PathBuf;

use tendon_bag::{dynamic::MessageType, schema_text, BuiltinSource, ChainSource, DirSource, MapSource, TypeName};

use super::ToolError;

/// The share directories searched, in order.
pub fn share_roots() -> Vec<PathBuf> {
    let mut roots = Vec::new();
    let split = |v: &str| v.split(':').filter(|s| !s.is_empty()).map(PathBuf::from).collect::<Vec<_>>();
    if let Ok(v) = std::env::var("TENDON_MSG_PATH") {
        roots.extend(split(&v));
    }
    if let Ok(v) = std::env::var("AMENT_PREFIX_PATH") {
        roots.extend(split(&v).into_iter().map(|p| p.join("share")));
    }
    if let Ok(v) = std::env::var("VIRTUAL_ENV") {
        roots.push(PathBuf::from(v).join("share"));
    }
    if let Ok(mut d) = std::env::current_dir() {
        loop {
            let c = d.join(".venv").join("share");
            if c.is_dir() {
                roots.push(c);
                break;
            }
            if !d.pop() {
                break;
            }
        }
    }
    roots.dedup();
    roots
}

/// The full type (root and every nested type) for `type_name` (`pkg/msg/Type` or `pkg/Type`).
pub fn message_type(type_name: &str) -> Result<MessageType, ToolError> {
    let t = TypeName::parse(type_name).map_err(|_| {
        ToolError::input(format!("'{type_name}' is not a message type name (pkg/msg/Type)"))
    })?;
    if t.ns != "msg" {
        return Err(ToolError::input(format!("'{type_name}' is not a message type (pkg/msg/Type)")));
    }
    let mut builtin = MapSource::new();
    for (name, text) in tendon_msgs::all_definitions() {
        builtin.insert(name, text);
    }
    let roots = share_roots();
    let dirs = DirSource::new(roots.clone());
    let chain = ChainSource::new(vec![&builtin, &dirs, &BuiltinSource]);
    let full = t.full();
    let text = schema_text(&full, &chain).map_err(|e| {
        let searched: Vec<String> = roots.iter().map(|r| r.display().to_string()).collect();
        ToolError::input(format!(
            "no definition for {full}: {e} (searched tendon_msgs and {}; set AMENT_PREFIX_PATH or TENDON_MSG_PATH)",
            if searched.is_empty() { "no share directories".to_string() } else { searched.join(", ") }
        ))
    })?;
    MessageType::from_schema(&full, &text).map_err(|e| ToolError::input(format!("definition of {full}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_types_resolve_and_bad_names_are_input_errors() {
        assert!(message_type("tendon_msgs/msg/StiffnessCommand").is_ok());
        assert!(message_type("std_msgs/String").is_ok());
        let e = message_type("no_such_pkg/msg/Nope").err().map(|e| (e.code, e.message));
        assert!(matches!(&e, Some((2, m)) if m.contains("no_such_pkg/msg/Nope")), "{e:?}");
        assert_eq!(message_type("String").err().map(|e| e.code), Some(2));
        assert_eq!(message_type("std_srvs/srv/Trigger").err().map(|e| e.code), Some(2));
    }
}
