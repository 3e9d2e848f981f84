//! ROS 2 parameter trees: normalising `param:` values, merging, reading ROS 2 params files and
//! writing the per-node params file of the launch contract.
//!
//! A tree is a YAML mapping whose keys are parameter-name tokens; a dotted name (`plant.mass_kg`) is
//! the same parameter as the nested form (`plant: {mass_kg: ..}`), as in ROS 2 params files, so both
//! are normalised to the nested form before merging. Leaves are bool, int, float, string, or a list
//! of one of those (ROS 2 parameters have no null, no nested lists, no lists of maps).

use serde_yaml_ng::{Mapping, Value};

/// A parameter-tree problem; the caller adds file and key path.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ParamProblem {
    /// Dotted path inside the value where the problem is ("" = the value itself).
    pub sub_path: String,
    pub reason: String,
}

fn problem(sub_path: &str, reason: impl Into<String>) -> ParamProblem {
    ParamProblem { sub_path: sub_path.to_string(), reason: reason.into() }
}

/// Checks one name token of a parameter (between dots).
fn check_token(token: &str, sub_path: &str) -> Result<(), ParamProblem> {
    if token.is_empty() {
        return Err(problem(sub_path, "empty parameter name segment"));
    }
    if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(problem(sub_path, format!("parameter name segment '{token}' may only contain [A-Za-z0-9_]")));
    }
    Ok(())
}

/// Splits a (possibly dotted) parameter name into validated tokens.
pub(crate) fn split_name(name: &str) -> Result<Vec<String>, ParamProblem> {
    let tokens: Vec<String> = name.split('.').map(str::to_string).collect();
    for t in &tokens {
        check_token(t, name)?;
    }
    Ok(tokens)
}

fn join(base: &str, key: &str) -> String {
    if base.is_empty() {
        key.to_string()
    } else {
        format!("{base}.{key}")
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "bool",
        Value::Number(n) if n.is_f64() => "float",
        Value::Number(_) => "int",
        Value::String(_) => "string",
        Value::Sequence(_) => "list",
        Value::Mapping(_) => "map",
        Value::Tagged(_) => "tagged value",
    }
}

/// Validates a parameter value and returns it in normal form (maps with dotted keys nested).
pub(crate) fn normalise(value: &Value, sub_path: &str) -> Result<Value, ParamProblem> {
    match value {
        Value::Bool(_) | Value::Number(_) | Value::String(_) => Ok(value.clone()),
        Value::Null => Err(problem(sub_path, "a parameter value cannot be null")),
        Value::Tagged(t) => Err(problem(sub_path, format!("YAML tag '{}' is not allowed in a parameter value", t.tag))),
        Value::Sequence(items) => {
            let mut first: Option<&'static str> = None;
            for (i, item) in items.iter().enumerate() {
                let k = kind(item);
                if !matches!(k, "bool" | "int" | "float" | "string") {
                    return Err(problem(
                        &format!("{sub_path}[{i}]"),
                        format!("list elements must be bool, int, float or string, found {k}"),
                    ));
                }
                match first {
                    None => first = Some(k),
                    Some(f) if f != k => {
                        return Err(problem(
                            &format!("{sub_path}[{i}]"),
                            format!("list elements must share one type (first is {f}, this is {k})"),
                        ))
                    }
                    Some(_) => {}
                }
            }
            Ok(value.clone())
        }
        Value::Mapping(map) => {
            let mut out = Mapping::new();
            for (k, v) in map {
                let Value::String(key) = k else {
                    return Err(problem(sub_path, format!("parameter names must be strings, found {}", kind(k))));
                };
                let here = join(sub_path, key);
                let tokens = split_name(key).map_err(|p| problem(&here, p.reason))?;
                let normal = normalise(v, &here)?;
                insert_path(&mut out, &tokens, normal);
            }
            Ok(Value::Mapping(out))
        }
    }
}

/// Merges `value` into `dst` under the nested path `tokens`: maps merge key by key, anything else
/// replaces what was there (later entries override earlier ones).
pub(crate) fn insert_path(dst: &mut Mapping, tokens: &[String], value: Value) {
    let Some((head, rest)) = tokens.split_first() else {
        return;
    };
    let key = Value::String(head.clone());
    if rest.is_empty() {
        merge_value(dst, key, value);
        return;
    }
    let mut nested = Mapping::new();
    insert_path(&mut nested, rest, value);
    merge_value(dst, key, Value::Mapping(nested));
}

fn merge_value(dst: &mut Mapping, key: Value, value: Value) {
    match (dst.get_mut(&key), value) {
        (Some(Value::Mapping(existing)), Value::Mapping(incoming)) => {
            for (k, v) in incoming {
                merge_value(existing, k, v);
            }
        }
        (_, value) => {
            dst.insert(key, value);
        }
    }
}

/// Merges a whole normalised tree into `dst`.
pub(crate) fn merge_tree(dst: &mut Mapping, tree: Mapping) {
    for (k, v) in tree {
        merge_value(dst, k, v);
    }
}

/// Whether a params-file section key (`/sea/plant`, `plant`, `/**`, `/sea/*`, `/**/plant`) applies to
/// the node `fq_name`. `*` matches one name token, `**` any number of them (rcl's rules).
pub(crate) fn section_matches(pattern: &str, fq_name: &str) -> bool {
    let pattern = pattern.strip_prefix('/').unwrap_or(pattern);
    let fq = fq_name.strip_prefix('/').unwrap_or(fq_name);
    let p: Vec<&str> = pattern.split('/').collect();
    let n: Vec<&str> = fq.split('/').collect();
    match_segments(&p, &n)
}

fn match_segments(p: &[&str], n: &[&str]) -> bool {
    match p.split_first() {
        None => n.is_empty(),
        Some((&"**", rest)) => (0..=n.len()).any(|skip| match_segments(rest, &n[skip..])),
        Some((head, rest)) => match n.split_first() {
            Some((nh, nrest)) => (*head == "*" || head == nh) && match_segments(rest, nrest),
            None => false,
        },
    }
}

/// Renders the params file of the contract: `{fq_name: {ros__parameters: tree}}`.
pub(crate) fn params_file_yaml(fq_name: &str, tree: &Mapping) -> Result<String, String> {
    let mut inner = Mapping::new();
    inner.insert(Value::String("ros__parameters".into()), Value::Mapping(tree.clone()));
    let mut top = Mapping::new();
    top.insert(Value::String(fq_name.into()), Value::Mapping(inner));
    serde_yaml_ng::to_string(&Value::Mapping(top)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn y(s: &str) -> Value {
        serde_yaml_ng::from_str(s).unwrap_or(Value::Null)
    }

    #[test]
    fn dotted_and_nested_names_merge_into_one_tree_later_wins() {
        let mut t = Mapping::new();
        insert_path(&mut t, &["plant".into()], normalise(&y("{mass_kg: 14.0, k: 1}"), "").unwrap_or_default());
        insert_path(&mut t, &split_name("plant.mass_kg").unwrap_or_default(), y("15.5"));
        assert_eq!(Value::Mapping(t), y("{plant: {mass_kg: 15.5, k: 1}}"));
    }

    #[test]
    fn mixed_type_list_is_rejected() {
        let err = normalise(&y("[1, 2.5]"), "gains").err();
        assert_eq!(err.map(|e| e.sub_path), Some("gains[1]".to_string()));
    }

    #[test]
    fn wildcards_follow_rcl_rules() {
        assert!(section_matches("/**", "/sea/plant"));
        assert!(section_matches("/sea/plant", "/sea/plant"));
        assert!(section_matches("plant", "/plant"));
        assert!(!section_matches("plant", "/sea/plant"));
        assert!(section_matches("/**/plant", "/sea/plant"));
        assert!(section_matches("/**/plant", "/plant"));
        assert!(section_matches("/sea/*", "/sea/plant"));
        assert!(!section_matches("/sea/*", "/sea/a/plant"));
        assert!(!section_matches("/other/plant", "/sea/plant"));
    }
}
