//! Typed node parameters served as ROS 2 parameters.
//!
//! A node describes its parameters as one serde struct `P` (units in the field names, `deny_unknown_fields`,
//! a `validate()`); the runtime flattens it to ROS 2's dotted names (`plant.mass_kg`), overlays the launch
//! config's params file and `-p` arguments, declares every leaf on the node, and refuses a later `set`
//! that does not deserialize into `P` or fails `P::validate` — with the reason, and without applying it.

use std::{
    collections::BTreeMap,
    path::Path,
    sync::{
        atomic::{AtomicU64, Ordering},
        Arc, Mutex,
    },
};

use ros2_client::ParameterValue;
use serde::{de::DeserializeOwned, Serialize};
use serde_json::{Map, Number, Value as Json};

use crate::RuntimeError;

/// What a node's parameter struct must provide.
pub trait NodeParams: Serialize + DeserializeOwned + Default + Clone + Send + Sync + 'static {
    /// Says what is wrong (with the offending value and the allowed range) or `Ok`.
    fn validate(&self) -> Result<(), String>;
}

/// Flattens a JSON object into dotted leaves. Arrays of scalars stay leaves (ROS 2 array parameters);
/// arrays of objects are indexed (`segments.0.until_s`), since ROS 2 has no parameter of that shape.
pub fn flatten(v: &Json) -> BTreeMap<String, Json> {
    fn rec(prefix: &str, v: &Json, out: &mut BTreeMap<String, Json>) {
        let key = |k: &str| if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
        match v {
            Json::Object(m) => m.iter().for_each(|(k, v)| rec(&key(k), v, out)),
            Json::Array(a) if a.iter().any(|x| x.is_object() || x.is_array()) => {
                a.iter().enumerate().for_each(|(i, v)| rec(&key(&i.to_string()), v, out))
            }
            Json::Null => {}
            leaf => {
                out.insert(prefix.to_string(), leaf.clone());
            }
        }
    }
    let mut out = BTreeMap::new();
    rec("", v, &mut out);
    out
}

/// Inverse of [`flatten`]: objects whose keys are exactly 0..n become arrays.
pub fn unflatten(flat: &BTreeMap<String, Json>) -> Json {
    let mut root = Json::Object(Map::new());
    for (k, v) in flat {
        let mut cur = &mut root;
        let parts: Vec<&str> = k.split('.').collect();
        for (i, p) in parts.iter().enumerate() {
            let Json::Object(m) = cur else { break };
            if i + 1 == parts.len() {
                m.insert((*p).to_string(), v.clone());
                break;
            }
            cur = m.entry((*p).to_string()).or_insert_with(|| Json::Object(Map::new()));
        }
    }
    fn arrays(v: Json) -> Json {
        match v {
            Json::Object(m) => {
                let n = m.len();
                let indexed = n > 0 && (0..n).all(|i| m.contains_key(&i.to_string()));
                if indexed {
                    let mut m = m;
                    Json::Array((0..n).filter_map(|i| m.remove(&i.to_string())).map(arrays).collect())
                } else {
                    Json::Object(m.into_iter().map(|(k, v)| (k, arrays(v))).collect())
                }
            }
            other => other,
        }
    }
    arrays(root)
}

/// A ROS 2 parameter value as JSON (what serde sees).
pub fn to_json(v: &ParameterValue) -> Json {
    let nums = |x: &[f64]| Json::Array(x.iter().map(|f| Number::from_f64(*f).map_or(Json::Null, Json::Number)).collect());
    match v {
        ParameterValue::NotSet => Json::Null,
        ParameterValue::Boolean(b) => Json::Bool(*b),
        ParameterValue::Integer(i) => Json::from(*i),
        ParameterValue::Double(f) => Number::from_f64(*f).map_or(Json::Null, Json::Number),
        ParameterValue::String(s) => Json::String(s.clone()),
        ParameterValue::ByteArray(b) => Json::Array(b.iter().map(|x| Json::from(*x)).collect()),
        ParameterValue::BooleanArray(b) => Json::Array(b.iter().map(|x| Json::Bool(*x)).collect()),
        ParameterValue::IntegerArray(a) => Json::Array(a.iter().map(|x| Json::from(*x)).collect()),
        ParameterValue::DoubleArray(a) => nums(a),
        ParameterValue::StringArray(a) => Json::Array(a.iter().map(|x| Json::String(x.clone())).collect()),
    }
}

/// JSON leaf → ROS 2 parameter value; `None` for shapes ROS 2 cannot hold.
pub fn from_json(v: &Json) -> Option<ParameterValue> {
    Some(match v {
        Json::Bool(b) => ParameterValue::Boolean(*b),
        Json::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64()?),
        Json::Number(n) => ParameterValue::Double(n.as_f64()?),
        Json::String(s) => ParameterValue::String(s.clone()),
        Json::Array(a) if a.iter().all(Json::is_boolean) && !a.is_empty() => {
            ParameterValue::BooleanArray(a.iter().filter_map(Json::as_bool).collect())
        }
        Json::Array(a) if a.iter().all(Json::is_i64) && !a.is_empty() => {
            ParameterValue::IntegerArray(a.iter().filter_map(Json::as_i64).collect())
        }
        Json::Array(a) if a.iter().all(Json::is_number) => ParameterValue::DoubleArray(a.iter().filter_map(Json::as_f64).collect()),
        Json::Array(a) if a.iter().all(Json::is_string) => {
            ParameterValue::StringArray(a.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
        }
        _ => return None,
    })
}

/// Overlays `value` on the default's leaf `name`, keeping the default's type (an integer is accepted for
/// a double, as rcl does when loading YAML; anything else must match).
fn overlay(flat: &mut BTreeMap<String, Json>, name: &str, value: Json, node: &str) -> Result<(), RuntimeError> {
    let Some(old) = flat.get(name) else {
        return Err(RuntimeError::UnknownParameter { node: node.to_string(), name: name.to_string() });
    };
    let value = match (old, &value) {
        (Json::Number(o), Json::Number(n)) if o.is_f64() && !n.is_f64() => {
            n.as_f64().and_then(Number::from_f64).map_or(value, Json::Number)
        }
        (Json::Array(o), Json::Array(n)) if o.iter().any(Json::is_f64) || o.is_empty() => {
            Json::Array(n.iter().map(|x| x.as_f64().and_then(Number::from_f64).map_or(x.clone(), Json::Number)).collect())
        }
        _ => value,
    };
    if json_kind(old) != json_kind(&value) {
        return Err(RuntimeError::ParameterType {
            node: node.to_string(),
            name: name.to_string(),
            expected: json_kind(old),
            got: json_kind(&value),
        });
    }
    flat.insert(name.to_string(), value);
    Ok(())
}

fn json_kind(v: &Json) -> &'static str {
    match v {
        Json::Null => "null",
        Json::Bool(_) => "bool",
        Json::Number(n) if n.is_f64() => "double",
        Json::Number(_) => "integer",
        Json::String(_) => "string",
        Json::Array(a) => match a.first() {
            Some(Json::Bool(_)) => "bool array",
            Some(Json::String(_)) => "string array",
            Some(Json::Number(n)) if n.is_f64() => "double array",
            Some(Json::Number(_)) => "integer array",
            _ => "array",
        },
        Json::Object(_) => "group",
    }
}

/// YAML → JSON (params files, `-p` values). Refuses what JSON and the typed parameters cannot hold —
/// `.nan`, `.inf`, null — naming where it is, instead of dropping it silently.
pub fn yaml_to_json(v: &serde_yaml_ng::Value) -> Result<Json, String> {
    use serde_yaml_ng::Value as Y;
    fn rec(v: &Y, path: &str) -> Result<Json, String> {
        let at = |p: &str| if p.is_empty() { "value".to_string() } else { format!("'{p}'") };
        Ok(match v {
            Y::Null => return Err(format!("{}: null is not a parameter value", at(path))),
            Y::Bool(b) => Json::Bool(*b),
            Y::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Json::from(i)
                } else if let Some(u) = n.as_u64() {
                    Json::from(u)
                } else {
                    let f = n.as_f64().unwrap_or(f64::NAN);
                    Number::from_f64(f).map(Json::Number).ok_or_else(|| format!("{}: {f} is not a finite number", at(path)))?
                }
            }
            Y::String(s) => Json::String(s.clone()),
            Y::Sequence(a) => Json::Array(a.iter().enumerate().map(|(i, x)| rec(x, &format!("{path}[{i}]"))).collect::<Result<_, _>>()?),
            Y::Mapping(m) => {
                let mut out = Map::new();
                for (k, x) in m {
                    let key = match k {
                        Y::String(s) => s.clone(),
                        Y::Number(n) => n.to_string(),
                        Y::Bool(b) => b.to_string(),
                        other => return Err(format!("{}: key {other:?} is not a name", at(path))),
                    };
                    let sub = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
                    out.insert(key, rec(x, &sub)?);
                }
                Json::Object(out)
            }
            Y::Tagged(t) => rec(&t.value, path)?,
        })
    }
    rec(v, "")
}

/// The parameters of a node file entry that apply to `fqn`: `/**` first, then the exact name, rcl's order.
pub fn params_file_entries(path: &Path, fqn: &str) -> Result<Vec<(String, Json)>, RuntimeError> {
    let text =
        std::fs::read_to_string(path).map_err(|e| RuntimeError::ParamsFile { path: path.display().to_string(), reason: e.to_string() })?;
    let doc: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&text).map_err(|e| RuntimeError::ParamsFile { path: path.display().to_string(), reason: e.to_string() })?;
    let json = yaml_to_json(&doc).map_err(|reason| RuntimeError::ParamsFile { path: path.display().to_string(), reason })?;
    let Json::Object(top) = json else {
        return Err(RuntimeError::ParamsFile { path: path.display().to_string(), reason: "top level must be a map of node names".into() });
    };
    let base = fqn.rsplit('/').next().unwrap_or(fqn);
    let mut out = Vec::new();
    for key in ["/**", base, fqn] {
        if let Some(entry) = top.get(key) {
            let Some(p) = entry.get("ros__parameters") else {
                return Err(RuntimeError::ParamsFile {
                    path: path.display().to_string(),
                    reason: format!("entry '{key}' has no 'ros__parameters' map"),
                });
            };
            out.extend(flatten(p));
        }
    }
    Ok(out)
}

/// The live parameter set of a node: the typed struct, its flat form, and a version bumped on every change.
#[derive(Debug)]
pub struct ParamShared<P> {
    node: String,
    flat: Mutex<BTreeMap<String, Json>>,
    typed: Mutex<P>,
    version: AtomicU64,
}

impl<P: NodeParams> ParamShared<P> {
    /// Builds from defaults + overrides (in order), validating the result.
    pub fn build(node: &str, overrides: Vec<(String, Json)>) -> Result<Arc<Self>, RuntimeError> {
        let defaults = serde_json::to_value(P::default())
            .map_err(|e| RuntimeError::InvalidParameters { node: node.to_string(), reason: e.to_string() })?;
        let mut flat = flatten(&defaults);
        for (name, value) in overrides {
            overlay(&mut flat, &name, value, node)?;
        }
        let typed = typed_from(&flat)
            .and_then(|p: P| p.validate().map(|_| p))
            .map_err(|reason| RuntimeError::InvalidParameters { node: node.to_string(), reason })?;
        Ok(Arc::new(ParamShared { node: node.to_string(), flat: Mutex::new(flat), typed: Mutex::new(typed), version: AtomicU64::new(0) }))
    }

    /// The leaves to declare on the ROS 2 node.
    pub fn declarations(&self) -> Vec<(String, ParameterValue)> {
        let flat = self.flat.lock().unwrap_or_else(|e| e.into_inner());
        flat.iter().filter_map(|(k, v)| from_json(v).map(|p| (k.clone(), p))).collect()
    }

    /// Would setting `name` to `value` give a valid `P`? Returns it without applying.
    pub fn check(&self, name: &str, value: &ParameterValue) -> Result<P, String> {
        let mut flat = self.flat.lock().unwrap_or_else(|e| e.into_inner()).clone();
        overlay(&mut flat, name, to_json(value), &self.node).map_err(|e| e.to_string())?;
        let p: P = typed_from(&flat)?;
        p.validate()?;
        Ok(p)
    }

    /// Applies a set that [`Self::check`] accepted.
    pub fn apply(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        let p = self.check(name, value)?;
        let mut flat = self.flat.lock().unwrap_or_else(|e| e.into_inner());
        overlay(&mut flat, name, to_json(value), &self.node).map_err(|e| e.to_string())?;
        *self.typed.lock().unwrap_or_else(|e| e.into_inner()) = p;
        self.version.fetch_add(1, Ordering::SeqCst);
        Ok(())
    }

    pub fn get(&self) -> P {
        self.typed.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    pub fn version(&self) -> u64 {
        self.version.load(Ordering::SeqCst)
    }
}

fn typed_from<P: DeserializeOwned>(flat: &BTreeMap<String, Json>) -> Result<P, String> {
    serde_json::from_value(unflatten(flat)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        mass_kg: f64,
        count: i64,
    }
    #[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct P {
        gain: f64,
        inner: Inner,
        segments: Vec<Inner>,
        mode: String,
    }
    impl Default for P {
        fn default() -> Self {
            P { gain: 1.0, inner: Inner { mass_kg: 14.0, count: 2 }, segments: vec![Inner { mass_kg: 1.0, count: 1 }], mode: "a".into() }
        }
    }
    impl NodeParams for P {
        fn validate(&self) -> Result<(), String> {
            if self.gain.is_finite() && self.gain > 0.0 {
                Ok(())
            } else {
                Err(format!("gain must be finite and > 0, got {}", self.gain))
            }
        }
    }

    #[test]
    fn flatten_roundtrips() {
        let v = serde_json::to_value(P::default()).unwrap_or_default();
        let f = flatten(&v);
        assert!(f.contains_key("inner.mass_kg") && f.contains_key("segments.0.count"));
        assert_eq!(unflatten(&f), v);
    }

    #[test]
    fn overrides_keep_types_and_refuse_unknown_or_wrong() {
        let s = ParamShared::<P>::build("n", vec![("inner.mass_kg".into(), Json::from(12))]).map(|s| s.get());
        assert_eq!(s.map(|p| p.inner.mass_kg).ok(), Some(12.0));
        let e = ParamShared::<P>::build("n", vec![("nope".into(), Json::from(1))]).err().map(|e| e.to_string());
        assert!(e.unwrap_or_default().contains("nope"));
        let e = ParamShared::<P>::build("n", vec![("mode".into(), Json::from(3))]).err().map(|e| e.to_string());
        assert!(e.unwrap_or_default().contains("mode"));
        let e = ParamShared::<P>::build("n", vec![("gain".into(), Json::from(-1.0))]).err().map(|e| e.to_string());
        assert!(e.unwrap_or_default().contains("gain must be"));
    }

    #[test]
    fn non_finite_and_null_yaml_values_are_refused_by_name() {
        let y: serde_yaml_ng::Value = serde_yaml_ng::from_str("a: {b: .nan}").unwrap_or_default();
        assert!(yaml_to_json(&y).err().unwrap_or_default().contains("'a.b'"));
        let y: serde_yaml_ng::Value = serde_yaml_ng::from_str("a: ~").unwrap_or_default();
        assert!(yaml_to_json(&y).is_err());
        let y: serde_yaml_ng::Value = serde_yaml_ng::from_str("a: [1, 2.5]").unwrap_or_default();
        assert_eq!(yaml_to_json(&y).ok(), Some(serde_json::json!({"a": [1, 2.5]})));
    }

    #[test]
    fn runtime_set_is_validated_before_applying() {
        let Ok(s) = ParamShared::<P>::build("n", vec![]) else { panic!("build") };
        assert!(s.apply("gain", &ParameterValue::Double(-2.0)).is_err());
        assert_eq!(s.get().gain, 1.0);
        assert_eq!(s.version(), 0);
        assert!(s.apply("gain", &ParameterValue::String("x".into())).is_err());
        assert!(s.apply("gain", &ParameterValue::Double(3.0)).is_ok());
        assert_eq!((s.get().gain, s.version()), (3.0, 1));
    }
}
