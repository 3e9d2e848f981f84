//! Typed node parameters served as ROS 2 parameters.
//!
//! A node describes its parameters as one serde struct `P` (units in the field names, `deny_unknown_fields`,
//! a `validate()`) that also derives `JsonSchema`: its doc comments, ranges, units and read-only flags
//! are the parameters' declaration ([`tendon_contract::schema`]). The runtime flattens `P` to ROS 2's
//! dotted names (`plant.mass_kg`), overlays the launch config's params file and `-p` arguments, declares
//! every leaf on the node with a descriptor built from its [`ParamDecl`] (what rclpy's
//! `describe_parameters` returns), and refuses a later `set` that is read-only, outside its declared
//! range, does not deserialize into `P` or fails `P::validate` — with the reason, and without applying it.

use std::{
    collections::BTreeMap,
    path::Path,
    sync::{
        atomic::{AtomicBool, AtomicU64, Ordering},
        Arc, Mutex,
    },
};

use ros2_client::{
    parameters::{NumericRange, ParameterDescriptor, ParameterType},
    ParameterValue,
};
use serde::{de::DeserializeOwned, Serialize};
use serde_json::{Map, Number, Value as Json};
pub use tendon_contract::schema::{flatten, unflatten, Kind, ParamDecl};
use tendon_contract::JsonSchema;

use crate::RuntimeError;

/// What a node's parameter struct must provide: serde, the schema (`#[derive(JsonSchema)]`: each
/// field's doc comment, `#[schemars(range(..))]`, `readOnly`, `x-unit`), and the cross-field rules.
pub trait NodeParams: Serialize + DeserializeOwned + JsonSchema + Default + Clone + Send + Sync + 'static {
    /// Says what is wrong (with the offending value and the allowed range) or `Ok`. Single-field
    /// ranges belong in the schema too (the runtime checks those first, and a test probes that the
    /// two agree: `--describe-params=check`).
    fn validate(&self) -> Result<(), String>;
}

/// The declarations of `P`'s parameters (defaults from `P::default()`).
pub fn declarations<P: NodeParams>() -> Result<Vec<ParamDecl>, String> {
    tendon_contract::schema::declarations(&P::default())
}

/// The ROS 2 descriptor of a declared parameter: description, read-only flag, the range (inclusive
/// in ROS 2: an exclusive bound is given as its value, a missing side as ±inf / i64::MIN..MAX) and,
/// as `additional_constraints`, what the typed fields cannot say (unit, exclusive ends, choices).
pub fn descriptor(d: &ParamDecl) -> ParameterDescriptor {
    let range = match d.kind {
        _ if d.min.is_none() && d.max.is_none() => NumericRange::NotSpecified,
        Kind::Double => NumericRange::FloatingPointRange {
            from_value: d.min.map_or(f64::NEG_INFINITY, |b| b.value),
            to_value: d.max.map_or(f64::INFINITY, |b| b.value),
            step: 0.0,
        },
        Kind::Integer => {
            // Integers: an exclusive end is the next integer inside.
            let lo = d.min.map_or(i64::MIN, |b| if b.exclusive { b.value.floor() as i64 + 1 } else { b.value.ceil() as i64 });
            let hi = d.max.map_or(i64::MAX, |b| if b.exclusive { b.value.ceil() as i64 - 1 } else { b.value.floor() as i64 });
            NumericRange::IntegerRange { from_value: lo, to_value: hi, step: 0 }
        }
        // ROS 2 ranges are for scalars; an array's element range is in the constraints text.
        _ => NumericRange::NotSpecified,
    };
    ParameterDescriptor {
        name: d.name.clone(),
        param_type: match d.kind {
            Kind::Bool => ParameterType::Bool,
            Kind::Integer => ParameterType::Integer,
            Kind::Double => ParameterType::Double,
            Kind::String => ParameterType::String,
            Kind::BoolArray => ParameterType::BoolArray,
            Kind::IntegerArray => ParameterType::IntegerArray,
            Kind::DoubleArray => ParameterType::DoubleArray,
            Kind::StringArray => ParameterType::StringArray,
        },
        description: d.description.clone(),
        additional_constraints: d.constraints_text(),
        read_only: d.read_only,
        dynamic_typing: false,
        range,
    }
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

/// `use_sim_time`, which every node has: the runtime reads it once, at start (the `/clock` reader and
/// the node's `Clock` are made then), so a later set is refused rather than silently ignored.
pub fn use_sim_time_decl(value: bool) -> ParamDecl {
    ParamDecl {
        name: "use_sim_time".into(),
        kind: Kind::Bool,
        default: Json::Bool(value),
        description: "Read time from /clock (rosgraph_msgs/msg/Clock) instead of the wall clock. Lockstep nodes \
                      use their input's stamps either way."
            .into(),
        unit: None,
        min: None,
        max: None,
        choices: Vec::new(),
        read_only: true,
        constraints: String::new(),
    }
}

/// `--describe-params[=MODE]` → `Some(MODE)` (`markdown` if none given).
pub fn describe_flag(arg: &str) -> Option<&str> {
    match arg.strip_prefix("--describe-params")? {
        "" => Some("markdown"),
        m => m.strip_prefix('='),
    }
}

/// Prints `P`'s declaration for `--describe-params=MODE`; returns the exit code.
pub fn describe_main<P: NodeParams>(exe: &str, node: &str, mode: &str) -> i32 {
    let decls = match declarations::<P>() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("[fatal] {exe}: parameter schema: {e}");
            return 1;
        }
    };
    match mode {
        "markdown" => {
            print!("{}", describe_markdown(exe, node, &decls));
            0
        }
        "json" => match serde_json::to_string_pretty(&decls) {
            Ok(s) => {
                println!("{s}");
                0
            }
            Err(e) => {
                eprintln!("[fatal] {exe}: {e}");
                1
            }
        },
        "check" => match tendon_contract::schema::range_probe(&P::default(), P::validate) {
            Ok(p) => {
                for line in p.schema_only.iter().chain(&p.cross_field) {
                    println!("{exe}: note: {line}");
                }
                for line in &p.errors {
                    println!("{exe}: error: {line}");
                }
                if p.errors.is_empty() {
                    println!("{exe}: {} parameters, every declared range agrees with validate()", decls.len());
                    0
                } else {
                    1
                }
            }
            Err(e) => {
                eprintln!("[fatal] {exe}: {e}");
                1
            }
        },
        other => {
            eprintln!("[fatal] {exe}: --describe-params={other}: expected markdown, json or check");
            2
        }
    }
}

/// One binary's section of `docs/parameters.md`.
pub fn describe_markdown(exe: &str, node: &str, decls: &[ParamDecl]) -> String {
    format!(
        "## `{exe}`\n\nDefault node name `{node}`; {} parameters (and `use_sim_time`).\n\n{}\n",
        decls.len(),
        tendon_contract::schema::markdown_table(decls)
    )
}

/// The live parameter set of a node: the typed struct, its flat form, its declarations, and a version
/// bumped on every change.
#[derive(Debug)]
pub struct ParamShared<P> {
    node: String,
    decls: BTreeMap<String, ParamDecl>,
    flat: Mutex<BTreeMap<String, Json>>,
    typed: Mutex<P>,
    version: AtomicU64,
    /// While ros2-client declares the parameters (it runs the validator on each start value), a
    /// read-only one is not refused: it is being fixed, not set.
    declaring: AtomicBool,
}

impl<P: NodeParams> ParamShared<P> {
    /// Builds from defaults + overrides (in order), checking each against its declaration (read-only
    /// ones may be set here: this is the start) and validating the result.
    pub fn build(node: &str, overrides: Vec<(String, Json)>) -> Result<Arc<Self>, RuntimeError> {
        let invalid = |reason: String| RuntimeError::InvalidParameters { node: node.to_string(), reason };
        let defaults = serde_json::to_value(P::default()).map_err(|e| invalid(e.to_string()))?;
        let decls: BTreeMap<String, ParamDecl> = declarations::<P>().map_err(invalid)?.into_iter().map(|d| (d.name.clone(), d)).collect();
        let mut flat = flatten(&defaults);
        for (name, value) in overrides {
            overlay(&mut flat, &name, value, node)?;
            if let (Some(d), Some(v)) = (decls.get(&name), flat.get(&name)) {
                d.check(v).map_err(invalid)?;
            }
        }
        let typed = typed_from(&flat).and_then(|p: P| p.validate().map(|_| p)).map_err(invalid)?;
        Ok(Arc::new(ParamShared {
            node: node.to_string(),
            decls,
            flat: Mutex::new(flat),
            typed: Mutex::new(typed),
            version: AtomicU64::new(0),
            declaring: AtomicBool::new(false),
        }))
    }

    /// Brackets the node's creation, when ros2-client validates each declared start value.
    pub fn set_declaring(&self, on: bool) {
        self.declaring.store(on, Ordering::SeqCst);
    }

    /// See [`Self::set_declaring`].
    pub fn declaring(&self) -> bool {
        self.declaring.load(Ordering::SeqCst)
    }

    /// The declaration of `name` (every declared leaf has one).
    pub fn decl(&self, name: &str) -> Option<&ParamDecl> {
        self.decls.get(name)
    }

    /// What `describe_parameters` answers for `name`.
    pub fn descriptor(&self, name: &str) -> Option<ParameterDescriptor> {
        self.decls.get(name).map(descriptor)
    }

    /// The leaves to declare on the ROS 2 node.
    pub fn declarations(&self) -> Vec<(String, ParameterValue)> {
        let flat = self.flat.lock().unwrap_or_else(|e| e.into_inner());
        flat.iter().filter_map(|(k, v)| from_json(v).map(|p| (k.clone(), p))).collect()
    }

    /// Would setting `name` to `value` give a valid `P`? Returns it without applying. The declaration
    /// (read-only, range, choices) is checked first, then the struct's own `validate()`.
    pub fn check(&self, name: &str, value: &ParameterValue) -> Result<P, String> {
        let mut flat = self.flat.lock().unwrap_or_else(|e| e.into_inner()).clone();
        overlay(&mut flat, name, to_json(value), &self.node).map_err(|e| e.to_string())?;
        if let (Some(d), Some(v)) = (self.decls.get(name), flat.get(name)) {
            if self.declaring() {
                d.check(v)?;
            } else {
                d.check_set(v)?;
            }
        }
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

    #[derive(Debug, Clone, Serialize, Deserialize, PartialEq, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        /// Body mass.
        #[schemars(range(min = 0.5, max = 200.0))]
        mass_kg: f64,
        /// Legs.
        #[schemars(range(min = 1, max = 8), extend("readOnly" = true))]
        count: i64,
    }
    #[derive(Debug, Clone, Serialize, Deserialize, PartialEq, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct P {
        /// Loop gain, V/N.
        #[schemars(range(max = 10.0), extend("exclusiveMinimum" = 0.0, "x-unit" = "V/N"))]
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
        // The declared range is checked first; validate() after it.
        let e = ParamShared::<P>::build("n", vec![("gain".into(), Json::from(-1.0))]).err().map(|e| e.to_string());
        assert!(e.unwrap_or_default().contains("gain = -1 V/N is outside its range (0, 10] V/N"));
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
    fn descriptors_carry_the_declared_description_range_and_flags() {
        let Ok(s) = ParamShared::<P>::build("n", vec![]) else { panic!("build") };
        let Some(g) = s.descriptor("gain") else { panic!("gain") };
        assert_eq!((g.name.as_str(), g.param_type, g.description.as_str()), ("gain", ParameterType::Double, "Loop gain, V/N."));
        assert_eq!(g.range, NumericRange::FloatingPointRange { from_value: 0.0, to_value: 10.0, step: 0.0 });
        assert_eq!(g.additional_constraints, "unit: V/N; range (0, 10]");
        assert!(!g.read_only);
        // Inside an array of groups too; the unit from the name.
        let Some(m) = s.descriptor("segments.0.mass_kg") else { panic!("segments.0.mass_kg") };
        assert_eq!(m.range, NumericRange::FloatingPointRange { from_value: 0.5, to_value: 200.0, step: 0.0 });
        assert_eq!((m.description.as_str(), m.additional_constraints.as_str()), ("Body mass.", "unit: kg; range [0.5, 200]"));
        let Some(c) = s.descriptor("inner.count") else { panic!("inner.count") };
        assert_eq!(c.range, NumericRange::IntegerRange { from_value: 1, to_value: 8, step: 0 });
        assert!(c.read_only);
        let Some(mode) = s.descriptor("mode") else { panic!("mode") };
        assert_eq!((mode.param_type, mode.range), (ParameterType::String, NumericRange::NotSpecified));
    }

    #[test]
    fn a_set_outside_the_declared_range_or_of_a_read_only_parameter_is_refused() {
        let Ok(s) = ParamShared::<P>::build("n", vec![]) else { panic!("build") };
        // The descriptor says (0, 10]: 10 is accepted, 10.5 and 0 are refused with the range named.
        assert!(s.apply("gain", &ParameterValue::Double(10.0)).is_ok());
        assert_eq!(
            s.apply("gain", &ParameterValue::Double(10.5)).err().as_deref(),
            Some("gain = 10.5 V/N is outside its range (0, 10] V/N")
        );
        assert!(s.apply("gain", &ParameterValue::Double(0.0)).is_err());
        assert_eq!(s.get().gain, 10.0);
        assert!(s.apply("segments.0.mass_kg", &ParameterValue::Double(0.4)).is_err());
        // An integer where a double is declared: converted first, then range-checked.
        assert!(s.apply("inner.mass_kg", &ParameterValue::Integer(201)).is_err());
        assert!(s.apply("inner.mass_kg", &ParameterValue::Integer(20)).is_ok());
        // Read-only: refused as a set even in range, but a params file / -p may set it at start.
        let e = s.apply("inner.count", &ParameterValue::Integer(4)).err().unwrap_or_default();
        assert!(e.starts_with("inner.count is read-only"), "{e}");
        let b = ParamShared::<P>::build("n", vec![("inner.count".into(), Json::from(4))]).map(|s| s.get().inner.count);
        assert_eq!(b.ok(), Some(4));
        // While the node declares its parameters, ros2-client validates each start value: a
        // read-only one passes then (in range), and is refused again afterwards.
        s.set_declaring(true);
        assert!(s.check("inner.count", &ParameterValue::Integer(4)).is_ok());
        assert!(s.check("inner.count", &ParameterValue::Integer(9)).is_err());
        s.set_declaring(false);
        assert!(s.check("inner.count", &ParameterValue::Integer(4)).is_err());
        let e = ParamShared::<P>::build("n", vec![("inner.count".into(), Json::from(9))]).err().map(|e| e.to_string());
        assert_eq!(e.as_deref(), Some("node n: invalid parameters: inner.count = 9 is outside its range [1, 8]"));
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
