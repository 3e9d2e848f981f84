//! Where the tools find `.msg` definitions for a type known only by name: the recorder's
//! [`Definitions`] (the types built into `tendon_msgs`, then installed packages under
//! `tendon_recorder::defs::share_roots`, then tendon_bag's builtins), so echo/pub and the recorder agree.

use tendon_bag::{dynamic::MessageType, schema_text, TypeName};
use tendon_recorder::defs::Definitions;

use super::ToolError;

/// The full type (root and every nested type) for `type_name` (`pkg/msg/Type` or `pkg/Type`).
pub fn message_type(type_name: &str) -> Result<MessageType, ToolError> {
    let t = TypeName::parse(type_name).map_err(|_| ToolError::input(format!("'{type_name}' is not a message type name (pkg/msg/Type)")))?;
    if t.ns != "msg" {
        return Err(ToolError::input(format!("'{type_name}' is not a message type (pkg/msg/Type)")));
    }
    let defs = Definitions::discover();
    let full = t.full();
    let text = schema_text(&full, &defs.source()).map_err(|e| {
        let searched: Vec<String> = defs.roots().iter().map(|r| r.display().to_string()).collect();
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
