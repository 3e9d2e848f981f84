//! Parameters as a schema: every parameter declared once, on its struct.
//!
//! A node's parameter struct derives [`JsonSchema`] (schemars) beside serde. From that one
//! declaration come, per dotted ROS 2 name ([`flatten`]): the type and default (from `Default`), the
//! description (the field's doc comment), the unit (`x-unit`, else the name's suffix: `_n_per_m` →
//! N/m), the range (`#[schemars(range(min = .., max = ..))]`, and `exclusiveMinimum` /
//! `exclusiveMaximum` through `extend`), the allowed names of an enum, and the read-only flag
//! (`readOnly`, JSON Schema's keyword). The runtime builds rclpy's `ParameterDescriptor`s from the
//! same [`ParamDecl`]s that [`ParamDecl::check`] refuses a set with, and the docs
//! (`docs/parameters.md`) are rendered from them too, so descriptors, checks and docs cannot drift.
//!
//! Cross-field rules (`min <= max`, a rate that must divide another) stay in the struct's
//! `validate()`; say them in the doc comment, or in `x-constraints` text. [`range_probe`] probes a
//! declared range against `validate()` at its edges, so the two cannot disagree either.

use std::collections::BTreeMap;

use schemars::{generate::SchemaSettings, JsonSchema};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use serde_json::{Map, Number, Value as Json};

/// A ROS 2 parameter type (`rcl_interfaces/msg/ParameterType`, without byte arrays).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Bool,
    Integer,
    Double,
    String,
    BoolArray,
    IntegerArray,
    DoubleArray,
    StringArray,
}

impl Kind {
    /// The kind of a JSON leaf as [`flatten`] gives it (`None`: not a parameter value).
    pub fn of(v: &Json) -> Option<Kind> {
        Some(match v {
            Json::Bool(_) => Kind::Bool,
            Json::Number(n) if n.is_f64() => Kind::Double,
            Json::Number(_) => Kind::Integer,
            Json::String(_) => Kind::String,
            Json::Array(a) => match a.first() {
                Some(Json::Bool(_)) => Kind::BoolArray,
                Some(Json::String(_)) => Kind::StringArray,
                Some(Json::Number(_)) if a.iter().any(|x| x.is_f64()) => Kind::DoubleArray,
                Some(Json::Number(_)) => Kind::IntegerArray,
                // An empty list is declared as a double array (the only empty lists are of numbers).
                None => Kind::DoubleArray,
                _ => return None,
            },
            _ => return None,
        })
    }

    /// As `ros2 param describe` names it.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Bool => "boolean",
            Kind::Integer => "integer",
            Kind::Double => "double",
            Kind::String => "string",
            Kind::BoolArray => "boolean array",
            Kind::IntegerArray => "integer array",
            Kind::DoubleArray => "double array",
            Kind::StringArray => "string array",
        }
    }

    /// Numbers (or arrays of them): the kinds a range applies to.
    pub fn is_numeric(self) -> bool {
        matches!(self, Kind::Integer | Kind::Double | Kind::IntegerArray | Kind::DoubleArray)
    }

    pub fn is_array(self) -> bool {
        matches!(self, Kind::BoolArray | Kind::IntegerArray | Kind::DoubleArray | Kind::StringArray)
    }
}

/// One end of a range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    pub value: f64,
    /// `>` / `<` instead of `>=` / `<=`.
    pub exclusive: bool,
}

/// One allowed value of a string parameter, with the variant's doc comment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    pub value: String,
    pub description: String,
}

/// One parameter, as declared by its struct (`--describe-params=json` prints a list of these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamDecl {
    /// Dotted ROS 2 name (`force_loop.kp_v_per_m`).
    pub name: String,
    pub kind: Kind,
    /// The default (the struct's `Default`, or the node's defaults for a served set).
    pub default: Json,
    /// The field's doc comment (for an enum's tag, the enum field's).
    pub description: String,
    /// SI unit (`x-unit`, else from the name's suffix); `None` for unitless values and names.
    pub unit: Option<String>,
    /// Lower and upper bound; for arrays, of every element.
    pub min: Option<Bound>,
    pub max: Option<Bound>,
    /// The allowed values of a string (an enum), empty = any string.
    pub choices: Vec<Choice>,
    /// Fixed once the node has started: a set is refused.
    pub read_only: bool,
    /// Rules the range cannot say (`x-constraints`), e.g. "<= max_stiffness_n_per_m".
    pub constraints: String,
}

fn fmt_num(v: f64) -> String {
    if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        // Shortest text that reads back as the same f64 (`{}` does that), without a trailing ".0".
        format!("{v}")
    }
}

impl ParamDecl {
    /// The range as text: `[0, 1]`, `(0, 10]`, `>= 0`, `> 0`, `<= 5`; empty without bounds.
    pub fn range_text(&self) -> String {
        match (self.min, self.max) {
            (Some(lo), Some(hi)) => format!(
                "{}{}, {}{}",
                if lo.exclusive { "(" } else { "[" },
                fmt_num(lo.value),
                fmt_num(hi.value),
                if hi.exclusive { ")" } else { "]" }
            ),
            (Some(lo), None) => format!("{} {}", if lo.exclusive { ">" } else { ">=" }, fmt_num(lo.value)),
            (None, Some(hi)) => format!("{} {}", if hi.exclusive { "<" } else { "<=" }, fmt_num(hi.value)),
            (None, None) => String::new(),
        }
    }

    /// Everything the ROS 2 descriptor cannot carry in its typed fields, as one line: unit, an
    /// exclusive or one-sided range, the allowed names, per-element ranges of arrays, other rules.
    pub fn constraints_text(&self) -> String {
        let mut parts = Vec::new();
        if let Some(u) = &self.unit {
            parts.push(format!("unit: {u}"));
        }
        let r = self.range_text();
        if !r.is_empty() {
            parts.push(if self.kind.is_array() { format!("each element {r}") } else { format!("range {r}") });
        }
        if !self.choices.is_empty() {
            let names: Vec<&str> = self.choices.iter().map(|c| c.value.as_str()).collect();
            parts.push(format!("one of: {}", names.join(", ")));
        }
        if !self.constraints.is_empty() {
            parts.push(self.constraints.clone());
        }
        if self.read_only {
            parts.push("read-only (fixed at start)".into());
        }
        parts.join("; ")
    }

    fn unit_suffix(&self) -> String {
        self.unit.as_ref().map(|u| format!(" {u}")).unwrap_or_default()
    }

    /// Is `v` (already in the parameter's JSON kind) inside the declaration? The reason names the
    /// parameter, the value and what is allowed.
    pub fn check(&self, v: &Json) -> Result<(), String> {
        let kind = Kind::of(v);
        // An empty list fits any array kind.
        let empty_list = v.as_array().is_some_and(Vec::is_empty) && self.kind.is_array();
        if kind != Some(self.kind) && !empty_list {
            return Err(format!("{} must be {}, got {}", self.name, self.kind.name(), kind.map_or("a group or null", Kind::name)));
        }
        let outside = |x: f64| {
            self.min.is_some_and(|b| if b.exclusive { x <= b.value } else { x < b.value })
                || self.max.is_some_and(|b| if b.exclusive { x >= b.value } else { x > b.value })
                || !x.is_finite()
        };
        let values: Vec<&Json> = match v {
            Json::Array(a) => a.iter().collect(),
            other => vec![other],
        };
        for (i, x) in values.iter().enumerate() {
            if let Some(f) = x.as_f64().filter(|_| self.kind.is_numeric()) {
                if (self.min.is_some() || self.max.is_some()) && outside(f) {
                    let at = if self.kind.is_array() { format!("[{i}]") } else { String::new() };
                    return Err(format!(
                        "{}{at} = {}{} is outside its range {}{}",
                        self.name,
                        fmt_num(f),
                        self.unit_suffix(),
                        self.range_text(),
                        self.unit_suffix()
                    ));
                }
            }
            if let (Some(s), false) = (x.as_str(), self.choices.is_empty()) {
                if !self.choices.iter().any(|c| c.value == s) {
                    let names: Vec<&str> = self.choices.iter().map(|c| c.value.as_str()).collect();
                    return Err(format!("{} = '{s}' is not one of: {}", self.name, names.join(", ")));
                }
            }
        }
        Ok(())
    }

    /// Would a set at run time be accepted? [`Self::check`] plus the read-only flag.
    pub fn check_set(&self, v: &Json) -> Result<(), String> {
        if self.read_only {
            return Err(format!("{} is read-only: it is fixed when the node starts (set it in the params file or with -p)", self.name));
        }
        self.check(v)
    }
}

// ---------------------------------------------------------------------------------------------
// Flat names
// ---------------------------------------------------------------------------------------------

/// Flattens a JSON object into dotted leaves. Arrays of scalars stay leaves (ROS 2 array parameters);
/// arrays of objects are indexed (`segments.0.until_s`), since ROS 2 has no parameter of that shape.
pub fn flatten(v: &Json) -> BTreeMap<String, Json> {
    fn rec(prefix: &str, v: &Json, out: &mut BTreeMap<String, Json>) {
        let key = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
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

// ---------------------------------------------------------------------------------------------
// Schema → declarations
// ---------------------------------------------------------------------------------------------

/// The root schema of `P`, subschemas inlined (no `$ref` left for types without recursion).
pub fn schema_of<P: JsonSchema>() -> Json {
    SchemaSettings::draft2020_12().with(|s| s.inline_subschemas = true).into_generator().into_root_schema_for::<P>().to_value()
}

/// The declarations of `P` with `defaults` as the values (one per leaf of [`flatten`]).
pub fn declarations<P: JsonSchema + Serialize>(defaults: &P) -> Result<Vec<ParamDecl>, String> {
    let schema = schema_of::<P>();
    let value = serde_json::to_value(defaults).map_err(|e| e.to_string())?;
    declarations_from(&schema, &value)
}

/// The declarations for the leaves of `value`, described by `schema`.
pub fn declarations_from(schema: &Json, value: &Json) -> Result<Vec<ParamDecl>, String> {
    let walker = Walker { root: schema };
    flatten(value)
        .into_iter()
        .map(|(name, default)| {
            let kind = Kind::of(&default).ok_or_else(|| format!("{name}: {default} is not a parameter value"))?;
            let path: Vec<&str> = name.split('.').collect();
            let found = walker.leaf(schema, value, &path).ok_or_else(|| format!("{name}: not in the schema"))?;
            // An empty default says nothing of its elements: the schema's `items` does.
            let kind = match (kind, found.item_kind) {
                (Kind::DoubleArray, Some(k)) if default.as_array().is_some_and(Vec::is_empty) => k,
                (k, _) => k,
            };
            // A number's unit: `x-unit`, else its name's suffix, else its group's
            // (`hip_amplitude_rad.front_left` is in rad).
            let unit = match found.unit {
                Some(u) if u.is_empty() => None,
                Some(u) => Some(u),
                None if kind.is_numeric() => path.iter().rev().find_map(|seg| unit_from_name(seg)),
                None => None,
            };
            Ok(ParamDecl {
                kind,
                default,
                description: found.description,
                unit,
                min: found.min,
                max: found.max,
                choices: found.choices,
                read_only: found.read_only,
                constraints: found.constraints,
                name,
            })
        })
        .collect()
}

#[derive(Debug, Default)]
struct Found {
    description: String,
    unit: Option<String>,
    min: Option<Bound>,
    max: Option<Bound>,
    choices: Vec<Choice>,
    read_only: bool,
    constraints: String,
    /// An array's element kind as declared (`items.type`), for an empty default.
    item_kind: Option<Kind>,
}

struct Walker<'a> {
    root: &'a Json,
}

fn str_of<'j>(s: &'j Json, k: &str) -> Option<&'j str> {
    s.get(k).and_then(Json::as_str)
}

impl<'a> Walker<'a> {
    /// Follows `$ref` (into `$defs` of the root) until a schema without one.
    fn deref(&self, mut s: &'a Json) -> &'a Json {
        for _ in 0..32 {
            let Some(r) = str_of(s, "$ref") else { return s };
            let Some(next) = r.strip_prefix('#').and_then(|p| self.root.pointer(p)) else {
                return s;
            };
            s = next;
        }
        s
    }

    /// The branches of `oneOf` / `anyOf` / `allOf`, if any.
    fn branches(&self, s: &'a Json) -> Vec<&'a Json> {
        ["oneOf", "anyOf", "allOf"].iter().filter_map(|k| s.get(*k).and_then(Json::as_array)).flatten().map(|b| self.deref(b)).collect()
    }

    /// Could `v` be an instance of `s`? Loose (types, consts, enums, object keys): enough to pick the
    /// branch of a union that a default value took.
    fn matches(&self, s: &'a Json, v: &Json) -> bool {
        let s = self.deref(s);
        if let Some(c) = s.get("const") {
            return c == v;
        }
        if let Some(e) = s.get("enum").and_then(Json::as_array) {
            return e.contains(v);
        }
        let ty_ok = |t: &str| match t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "number" => v.is_number(),
            "integer" => v.is_i64() || v.is_u64(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            _ => true,
        };
        match s.get("type") {
            Some(Json::String(t)) if !ty_ok(t) => return false,
            Some(Json::Array(ts)) if !ts.iter().filter_map(Json::as_str).any(ty_ok) => return false,
            _ => {}
        }
        if let (Some(props), Some(obj)) = (s.get("properties").and_then(Json::as_object), v.as_object()) {
            let closed = s.get("additionalProperties") == Some(&Json::Bool(false));
            for (k, x) in obj {
                match props.get(k) {
                    Some(p) if !self.matches(p, x) => return false,
                    None if closed => return false,
                    _ => {}
                }
            }
        }
        let b = self.branches(s);
        if !b.is_empty() && s.get("allOf").is_none() {
            return b.iter().any(|b| self.matches(b, v));
        }
        true
    }

    /// The schema of `key` inside `s` (for the value `v` at `s`), and, when `key` is the tag of a
    /// tagged enum, its choices (every branch's `const`, with the branch's description).
    fn child(&self, s: &'a Json, v: &Json, key: &str) -> Option<(&'a Json, Vec<Choice>)> {
        let s = self.deref(s);
        if let Some(p) = s.get("properties").and_then(|p| p.get(key)) {
            return Some((p, Vec::new()));
        }
        if let Some(a @ Json::Object(_)) = s.get("additionalProperties") {
            return Some((a, Vec::new()));
        }
        if let Ok(i) = key.parse::<usize>() {
            if let Some(p) = s.get("prefixItems").and_then(|p| p.get(i)) {
                return Some((p, Vec::new()));
            }
            if let Some(it @ Json::Object(_)) = s.get("items") {
                return Some((it, Vec::new()));
            }
        }
        let branches = self.branches(s);
        if branches.is_empty() {
            return None;
        }
        // A tag: every branch fixes `key` to a const.
        let tags: Vec<Choice> = branches
            .iter()
            .filter_map(|b| {
                let c = self.deref(b.get("properties")?.get(key)?).get("const")?.as_str()?;
                Some(Choice { value: c.to_string(), description: str_of(b, "description").unwrap_or_default().to_string() })
            })
            .collect();
        let tags = if tags.len() == branches.len() { tags } else { Vec::new() };
        branches.iter().filter(|b| self.matches(b, v)).find_map(|b| self.child(b, v, key)).map(|(c, mut ch)| {
            if ch.is_empty() {
                ch = tags;
            }
            (c, ch)
        })
    }

    /// Walks `path` from `s` (whose value is `v`) and reads the leaf's declaration.
    fn leaf(&self, s: &'a Json, v: &Json, path: &[&str]) -> Option<Found> {
        let mut parent_desc = String::new();
        let (mut s, mut v) = (s, v.clone());
        let mut tag_choices = Vec::new();
        // `readOnly` on a group (a whole struct) holds for every parameter in it.
        let mut inherited_read_only = false;
        for key in path {
            if let Some(d) = str_of(s, "description").or_else(|| str_of(self.deref(s), "description")) {
                parent_desc = d.to_string();
            }
            inherited_read_only |= [s, self.deref(s)].iter().any(|l| l.get("readOnly") == Some(&Json::Bool(true)));
            let (c, choices) = self.child(s, &v, key)?;
            tag_choices = choices;
            v = match &v {
                Json::Object(m) => m.get(*key).cloned().unwrap_or(Json::Null),
                Json::Array(a) => key.parse::<usize>().ok().and_then(|i| a.get(i).cloned()).unwrap_or(Json::Null),
                _ => Json::Null,
            };
            s = c;
        }
        let mut found = self.read(s, &v, tag_choices, parent_desc);
        found.read_only |= inherited_read_only;
        Some(found)
    }

    fn read(&self, outer: &'a Json, v: &Json, tag_choices: Vec<Choice>, parent_desc: String) -> Found {
        // Metadata from the outermost schema that has it: the field's own keywords sit beside a
        // `$ref` or around the inlined type.
        let mut layers = vec![outer, self.deref(outer)];
        let mut i = 1;
        while i < layers.len() {
            let l = layers[i];
            // The union branch this value took (an untagged `stiffness: medium | 70600.0`).
            if let Some(b) = self.branches(l).into_iter().find(|b| self.matches(b, v)) {
                layers.push(b);
            }
            i += 1;
        }
        let first_str = |k: &str| layers.iter().find_map(|l| str_of(l, k)).map(str::to_string);
        let mut f = Found {
            description: first_str("description").unwrap_or_default(),
            unit: first_str("x-unit"),
            read_only: layers.iter().any(|l| l.get("readOnly") == Some(&Json::Bool(true))),
            constraints: first_str("x-constraints").unwrap_or_default(),
            ..Found::default()
        };
        // Bounds: on the number itself, or on an array's items.
        let mut num_layers: Vec<&Json> = layers.clone();
        for l in &layers {
            if let Some(it @ Json::Object(_)) = l.get("items") {
                num_layers.push(self.deref(it));
            }
        }
        f.item_kind = num_layers[layers.len()..].iter().find_map(|l| match l.get("type").and_then(Json::as_str) {
            Some("integer") => Some(Kind::IntegerArray),
            Some("boolean") => Some(Kind::BoolArray),
            Some("string") => Some(Kind::StringArray),
            Some("number") => Some(Kind::DoubleArray),
            _ => None,
        });
        let num = |k: &str| num_layers.iter().find_map(|l| l.get(k).and_then(Json::as_f64));
        f.min = match (num("minimum"), num("exclusiveMinimum")) {
            (Some(a), Some(b)) if b >= a => Some(Bound { value: b, exclusive: true }),
            (Some(a), _) => Some(Bound { value: a, exclusive: false }),
            (None, Some(b)) => Some(Bound { value: b, exclusive: true }),
            (None, None) => None,
        };
        f.max = match (num("maximum"), num("exclusiveMaximum")) {
            (Some(a), Some(b)) if b <= a => Some(Bound { value: b, exclusive: true }),
            (Some(a), _) => Some(Bound { value: a, exclusive: false }),
            (None, Some(b)) => Some(Bound { value: b, exclusive: true }),
            (None, None) => None,
        };
        // Choices: a string enum (`enum`, or `oneOf` of documented `const`s), or a tag's.
        f.choices = tag_choices;
        if f.choices.is_empty() && v.is_string() {
            for l in &layers {
                if let Some(e) = l.get("enum").and_then(Json::as_array) {
                    f.choices = e.iter().filter_map(Json::as_str).map(|s| Choice { value: s.into(), description: String::new() }).collect();
                    break;
                }
                let consts: Vec<Choice> = self
                    .branches(l)
                    .iter()
                    .filter_map(|b| {
                        let c = b.get("const")?.as_str()?;
                        Some(Choice { value: c.into(), description: str_of(b, "description").unwrap_or_default().into() })
                    })
                    .collect();
                if !consts.is_empty() {
                    f.choices = consts;
                    break;
                }
            }
        }
        if f.description.is_empty() && !f.choices.is_empty() {
            // A tag has no doc of its own: the enum field's says what it picks.
            f.description = parent_desc;
        }
        f
    }
}

// ---------------------------------------------------------------------------------------------
// Units from names
// ---------------------------------------------------------------------------------------------

fn unit_token(t: &str) -> Option<String> {
    let (base, pow) = match t.strip_suffix('2') {
        Some(b) => (b, "²"),
        None => match t.strip_suffix('3') {
            Some(b) => (b, "³"),
            None => (t, ""),
        },
    };
    let sym = match base {
        "n" => "N",
        // Tendon's names: `_nm` is a torque, N m (never nanometres).
        "nm" => "N m",
        "m" => "m",
        "mm" => "mm",
        "s" => "s",
        "ms" => "ms",
        "us" => "µs",
        "ns" => "ns",
        "kg" => "kg",
        "v" => "V",
        "a" => "A",
        "rad" => "rad",
        "deg" => "deg",
        "hz" => "Hz",
        "j" => "J",
        "w" => "W",
        "pct" if pow.is_empty() => "%",
        _ => return None,
    };
    Some(format!("{sym}{pow}"))
}

/// The unit a name ends in, Tendon's convention: `_n_per_m` → N/m, `_v_per_m_s` → V/(m s),
/// `_n_s_per_m` → N s/m, `_per_s` → 1/s, `_hz` → Hz. `None` if the name has no unit suffix.
pub fn unit_from_name(name: &str) -> Option<String> {
    let toks: Vec<&str> = name.split('_').collect();
    // The longest tail that reads as `units [per units]`, keeping at least one word before it.
    for start in 1..toks.len() {
        let tail = &toks[start..];
        let (num, den) = match tail.iter().position(|t| *t == "per") {
            Some(p) => (&tail[..p], &tail[p + 1..]),
            None => (tail, &[][..]),
        };
        if den.contains(&"per") || (num.is_empty() && den.is_empty()) {
            continue;
        }
        let num: Option<Vec<String>> = num.iter().map(|t| unit_token(t)).collect();
        let den: Option<Vec<String>> = den.iter().map(|t| unit_token(t)).collect();
        let (Some(num), Some(den)) = (num, den) else {
            continue;
        };
        if tail.contains(&"per") && den.is_empty() {
            continue;
        }
        let n = if num.is_empty() { "1".to_string() } else { num.join(" ") };
        return Some(match den.len() {
            0 => n,
            1 => format!("{n}/{}", den[0]),
            _ => format!("{n}/({})", den.join(" ")),
        });
    }
    None
}

// ---------------------------------------------------------------------------------------------
// Declared ranges against validate()
// ---------------------------------------------------------------------------------------------

/// A value just inside or outside a bound (relative step 1e-6, at least 1e-6).
fn nudge(b: f64, up: bool, integer: bool) -> f64 {
    let d = if integer { 1.0 } else { (b.abs() * 1e-6).max(1e-6) };
    if up {
        b + d
    } else {
        b - d
    }
}

/// What [`range_probe`] found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RangeProbe {
    /// Disagreements: a value on (or just inside) a declared bound that `validate` refuses, or a side
    /// without a declared bound where `validate` refuses ±1e9 (a bound the schema does not say).
    pub errors: Vec<String>,
    /// A value just outside a declared bound that `validate` accepts: only the schema refuses it
    /// (fine for a parameter `validate` ignores in this configuration, a too-tight bound otherwise).
    pub schema_only: Vec<String>,
    /// A bound's edge refused by the cross-field rule that `x-constraints` names (by design).
    pub cross_field: Vec<String>,
}

/// Probes the declared ranges of `P` against `validate`, one parameter at a time from `base` (every
/// other parameter at its `base` value): on a declared bound (just inside an exclusive one) must be
/// accepted, just outside refused (by deserializing or by `validate`), and a side without a bound must
/// accept ±1e9 unless `x-constraints` names a rule for it (a cross-field rule may also refuse an
/// edge: that is a note).
pub fn range_probe<P: JsonSchema + Serialize + DeserializeOwned>(
    base: &P,
    validate: impl Fn(&P) -> Result<(), String>,
) -> Result<RangeProbe, String> {
    let decls = declarations(base)?;
    let flat = flatten(&serde_json::to_value(base).map_err(|e| e.to_string())?);
    let try_value = |name: &str, x: f64, integer: bool| -> Result<(), String> {
        let mut f = flat.clone();
        let v = if integer {
            Json::from(x as i64)
        } else {
            Number::from_f64(x).map(Json::Number).ok_or_else(|| format!("{x} is not finite"))?
        };
        f.insert(name.to_string(), v);
        let p: P = serde_json::from_value(unflatten(&f)).map_err(|e| e.to_string())?;
        validate(&p)
    };
    let mut out = RangeProbe::default();
    for d in decls.iter().filter(|d| matches!(d.kind, Kind::Integer | Kind::Double)) {
        let int = d.kind == Kind::Integer;
        let inside = format!("it is inside the declared range {}", d.range_text());
        let outside = format!("it is outside the declared range {}", d.range_text());
        let mut probe = |x: f64, must_accept: bool, why: &str| match (try_value(&d.name, x, int), must_accept) {
            (Ok(()), false) => out.schema_only.push(format!("{}: {} accepted, but {why} (only the schema refuses it)", d.name, fmt_num(x))),
            (Err(e), true) if !d.constraints.is_empty() => {
                out.cross_field.push(format!("{}: {} refused ({e}), {why} (cross-field: {})", d.name, fmt_num(x), d.constraints))
            }
            (Err(e), true) => out.errors.push(format!("{}: {} refused ({e}), but {why}", d.name, fmt_num(x))),
            _ => {}
        };
        match d.min {
            Some(b) if b.exclusive => {
                probe(b.value, false, &outside);
                probe(nudge(b.value, true, int), true, &inside);
            }
            Some(b) => {
                probe(nudge(b.value, false, int), false, &outside);
                probe(b.value, true, &inside);
            }
            None if d.constraints.is_empty() => probe(-1e9, true, "no minimum is declared"),
            None => {}
        }
        match d.max {
            Some(b) if b.exclusive => {
                probe(b.value, false, &outside);
                probe(nudge(b.value, false, int), true, &inside);
            }
            Some(b) => {
                probe(nudge(b.value, true, int), false, &outside);
                probe(b.value, true, &inside);
            }
            None if d.constraints.is_empty() => probe(1e9, true, "no maximum is declared"),
            None => {}
        }
    }
    Ok(out)
}

/// [`range_probe`]'s errors and schema-only values in one list: empty = the declared ranges are
/// exactly `validate`'s (edges refused by a declared cross-field rule aside).
pub fn range_mismatches<P: JsonSchema + Serialize + DeserializeOwned>(
    base: &P,
    validate: impl Fn(&P) -> Result<(), String>,
) -> Result<Vec<String>, String> {
    let p = range_probe(base, validate)?;
    let mut all = p.errors;
    all.extend(p.schema_only);
    all.sort();
    Ok(all)
}

// ---------------------------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------------------------

fn md_escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn default_text(v: &Json) -> String {
    match v {
        Json::String(s) => format!("`{s}`"),
        other => format!("`{other}`"),
    }
}

/// A Markdown table of `decls` (name, type, default, unit, range, description); read-only
/// parameters are marked, and enum choices listed with their meaning.
pub fn markdown_table(decls: &[ParamDecl]) -> String {
    let mut s = String::from("| Parameter | Type | Default | Unit | Range | Description |\n|---|---|---|---|---|---|\n");
    for d in decls {
        let mut desc = md_escape(&d.description);
        if !d.choices.is_empty() {
            let documented = d.choices.iter().any(|c| !c.description.is_empty());
            let list: Vec<String> = d
                .choices
                .iter()
                .map(|c| match c.description.trim_end_matches('.') {
                    "" => format!("`{}`", c.value),
                    why => format!("`{}`: {}", c.value, md_escape(why)),
                })
                .collect();
            desc = format!("{desc} One of: {}.", list.join(if documented { "; " } else { ", " })).trim().to_string();
        }
        if !d.constraints.is_empty() {
            desc = format!("{desc} ({})", md_escape(&d.constraints)).trim().to_string();
        }
        if d.read_only {
            desc = format!("**Read-only.** {desc}").trim().to_string();
        }
        let range = d.range_text();
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            d.name,
            d.kind.name(),
            md_escape(&default_text(&d.default)),
            d.unit.as_deref().unwrap_or(""),
            if range.is_empty() {
                String::new()
            } else {
                if d.kind.is_array() {
                    format!("each {range}")
                } else {
                    range
                }
            },
            desc
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    /// Which way it goes.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(rename_all = "snake_case")]
    enum Mode {
        /// Pulls.
        Pull,
        /// Pushes.
        Push,
    }

    /// The load.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
    enum Load {
        /// Nothing moves.
        Clamped,
        /// A mass on a spring.
        Mass {
            /// M, kg.
            #[schemars(extend("exclusiveMinimum" = 0.0))]
            mass_kg: f64,
        },
    }

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        /// Proportional gain.
        #[schemars(range(min = 0.0, max = 1.0e5))]
        kp_v_per_m: f64,
        /// Iterations.
        #[schemars(range(min = 1, max = 10))]
        count: i64,
        /// Knots, s.
        #[schemars(inner(range(min = 0.0)))]
        times_s: Vec<f64>,
    }

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct P {
        /// Control rate.
        #[schemars(extend("exclusiveMinimum" = 0.0))]
        rate_hz: f64,
        /// Lockstep QoS.
        #[schemars(extend("readOnly" = true))]
        lockstep: bool,
        mode: Mode,
        /// Gains.
        inner: Inner,
        /// What x3 is tied to.
        load: Load,
        /// A temperature.
        #[schemars(extend("x-unit" = "K"))]
        temp_s: f64,
    }

    impl Default for P {
        fn default() -> Self {
            P {
                rate_hz: 1000.0,
                lockstep: true,
                mode: Mode::Push,
                inner: Inner { kp_v_per_m: 2000.0, count: 3, times_s: vec![0.0, 1.0] },
                load: Load::Mass { mass_kg: 2.0 },
                temp_s: 300.0,
            }
        }
    }

    fn validate(p: &P) -> Result<(), String> {
        // `is_finite() && > 0` refuses NaN, as a validate() must.
        if !(p.rate_hz.is_finite() && p.rate_hz > 0.0) {
            return Err("rate_hz must be > 0".into());
        }
        if !(0.0..=1e5).contains(&p.inner.kp_v_per_m) {
            return Err("kp".into());
        }
        if !(1..=10).contains(&p.inner.count) {
            return Err("count".into());
        }
        if let Load::Mass { mass_kg } = p.load {
            if !(mass_kg.is_finite() && mass_kg > 0.0) {
                return Err("mass".into());
            }
        }
        Ok(())
    }

    fn decl<'a>(d: &'a [ParamDecl], n: &str) -> &'a ParamDecl {
        d.iter().find(|d| d.name == n).unwrap_or_else(|| panic!("no {n}"))
    }

    #[test]
    fn declarations_carry_description_unit_range_and_flags() {
        let d = declarations(&P::default()).unwrap_or_default();
        let names: Vec<&str> = d.iter().map(|d| d.name.as_str()).collect();
        assert_eq!(
            names,
            ["inner.count", "inner.kp_v_per_m", "inner.times_s", "load.kind", "load.mass_kg", "lockstep", "mode", "rate_hz", "temp_s"]
        );
        let kp = decl(&d, "inner.kp_v_per_m");
        assert_eq!((kp.kind, kp.description.as_str(), kp.unit.as_deref()), (Kind::Double, "Proportional gain.", Some("V/m")));
        assert_eq!((kp.min, kp.max), (Some(Bound { value: 0.0, exclusive: false }), Some(Bound { value: 1e5, exclusive: false })));
        assert_eq!(kp.range_text(), "[0, 100000]");
        let rate = decl(&d, "rate_hz");
        assert_eq!((rate.min, rate.max, rate.unit.as_deref()), (Some(Bound { value: 0.0, exclusive: true }), None, Some("Hz")));
        assert_eq!(rate.range_text(), "> 0");
        assert!(decl(&d, "lockstep").read_only && !rate.read_only);
        let count = decl(&d, "inner.count");
        assert_eq!((count.kind, count.min.map(|b| b.value), count.max.map(|b| b.value)), (Kind::Integer, Some(1.0), Some(10.0)));
        assert_eq!(decl(&d, "inner.times_s").min, Some(Bound { value: 0.0, exclusive: false }));
        // An explicit unit wins over the name's suffix.
        assert_eq!(decl(&d, "temp_s").unit.as_deref(), Some("K"));
        // Enum: its variants and their docs; a tag: every variant, the field's doc.
        let mode = decl(&d, "mode");
        assert_eq!(
            mode.choices.iter().map(|c| (c.value.as_str(), c.description.as_str())).collect::<Vec<_>>(),
            [("pull", "Pulls."), ("push", "Pushes.")]
        );
        let kind = decl(&d, "load.kind");
        assert_eq!(kind.choices.iter().map(|c| c.value.as_str()).collect::<Vec<_>>(), ["clamped", "mass"]);
        assert_eq!(kind.description, "What x3 is tied to.");
        let m = decl(&d, "load.mass_kg");
        assert_eq!((m.description.as_str(), m.min), ("M, kg.", Some(Bound { value: 0.0, exclusive: true })));
    }

    #[test]
    fn check_refuses_outside_the_range_with_the_reason() {
        let d = declarations(&P::default()).unwrap_or_default();
        let kp = decl(&d, "inner.kp_v_per_m");
        assert!(kp.check(&Json::from(0.0)).is_ok() && kp.check(&Json::from(1e5)).is_ok());
        assert_eq!(kp.check(&Json::from(-1.0)).err().as_deref(), Some("inner.kp_v_per_m = -1 V/m is outside its range [0, 100000] V/m"));
        assert!(kp.check(&Json::from(100000.5)).is_err());
        let rate = decl(&d, "rate_hz");
        assert_eq!(rate.check(&Json::from(0.0)).err().as_deref(), Some("rate_hz = 0 Hz is outside its range > 0 Hz"));
        assert!(rate.check(&Json::from(1e-9)).is_ok());
        assert!(rate.check(&Json::from("fast")).err().unwrap_or_default().contains("must be double"));
        let t = decl(&d, "inner.times_s");
        assert_eq!(
            t.check(&serde_json::json!([0.0, -0.5])).err().as_deref(),
            Some("inner.times_s[1] = -0.5 s is outside its range >= 0 s")
        );
        assert!(t.check(&serde_json::json!([])).is_ok());
        assert_eq!(decl(&d, "mode").check(&Json::from("pulls")).err().as_deref(), Some("mode = 'pulls' is not one of: pull, push"));
        let c = decl(&d, "inner.count");
        assert!(c.check(&Json::from(10)).is_ok() && c.check(&Json::from(11)).is_err() && c.check(&Json::from(0)).is_err());
        // Read-only: fine at start (a params file may set it), refused as a set.
        let l = decl(&d, "lockstep");
        assert!(l.check(&Json::Bool(false)).is_ok());
        assert_eq!(l.check_set(&Json::Bool(false)).err().unwrap_or_default().split(':').next(), Some("lockstep is read-only"));
    }

    #[test]
    fn declared_ranges_agree_with_validate() {
        assert_eq!(range_mismatches(&P::default(), validate), Ok(vec![]));
        // A validate that is stricter than the declaration is caught at the edge: kp 0 is declared
        // allowed, this validate refuses it; count 10 is declared allowed, refused here.
        let strict = |p: &P| {
            if p.inner.kp_v_per_m <= 0.0 || p.inner.count >= 10 {
                Err("strict".to_string())
            } else {
                validate(p)
            }
        };
        let m = range_mismatches(&P::default(), strict).unwrap_or_default();
        assert_eq!(m.len(), 2, "{m:?}");
        assert!(m[0].starts_with("inner.count: 10 refused") && m[1].starts_with("inner.kp_v_per_m: 0 refused"), "{m:?}");
        // A validate looser than the declaration: a note, not an error (only the schema refuses).
        let loose = |p: &P| {
            if p.inner.kp_v_per_m < -5.0 {
                Err("kp".to_string())
            } else {
                Ok(())
            }
        };
        let probe = range_probe(&P::default(), loose).unwrap_or_default();
        assert!(probe.schema_only.iter().any(|n| n.starts_with("inner.kp_v_per_m: -0.000001 accepted")), "{probe:?}");
        assert!(!probe.errors.iter().any(|n| n.starts_with("inner.kp_v_per_m")), "{probe:?}");
        // And an undeclared bound: temp_s has none, this validate refuses -1e9.
        let bounded = |p: &P| {
            if p.temp_s < 0.0 {
                Err("cold".to_string())
            } else {
                validate(p)
            }
        };
        let m = range_mismatches(&P::default(), bounded).unwrap_or_default();
        assert_eq!(m, ["temp_s: -1000000000 refused (cold), but no minimum is declared"]);
    }

    #[test]
    fn units_from_name_suffixes() {
        let u = |n| unit_from_name(n);
        assert_eq!(u("kp_v_per_m").as_deref(), Some("V/m"));
        assert_eq!(u("ki_v_per_m_s").as_deref(), Some("V/(m s)"));
        assert_eq!(u("damping_n_s_per_m").as_deref(), Some("N s/m"));
        assert_eq!(u("phase_coupling_gain_per_s").as_deref(), Some("1/s"));
        assert_eq!(u("max_force_n").as_deref(), Some("N"));
        assert_eq!(u("rate_hz").as_deref(), Some("Hz"));
        assert_eq!(u("inertia_kg_m2").as_deref(), Some("kg m²"));
        assert_eq!(u("accel_m_per_s2").as_deref(), Some("m/s²"));
        assert_eq!(u("torque_n_m_per_rad").as_deref(), Some("N m/rad"));
        assert_eq!(u("stall_torque_nm").as_deref(), Some("N m"));
        assert_eq!(u("damping_gain_nm_s_per_rad").as_deref(), Some("N m s/rad"));
        assert_eq!(u("law"), None);
        assert_eq!(u("leg_variant"), None);
        assert_eq!(u("s"), None);
    }

    /// Read once at start.
    #[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
    #[schemars(extend("readOnly" = true))]
    struct Frozen {
        /// Plate rate.
        a1_n_per_m: f64,
        /// Nested.
        inner: FrozenInner,
    }
    #[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
    struct FrozenInner {
        x_m: f64,
    }

    #[test]
    fn read_only_on_a_struct_holds_for_every_parameter_in_it() {
        let d = declarations(&Frozen::default()).unwrap_or_default();
        assert_eq!(d.iter().map(|d| (d.name.as_str(), d.read_only)).collect::<Vec<_>>(), [("a1_n_per_m", true), ("inner.x_m", true)]);
        assert_eq!(d[0].unit.as_deref(), Some("N/m"));
    }

    #[test]
    fn flatten_roundtrips() {
        let v = serde_json::to_value(P::default()).unwrap_or_default();
        let f = flatten(&v);
        assert!(f.contains_key("inner.kp_v_per_m") && f.contains_key("load.kind"));
        assert_eq!(unflatten(&f), v);
    }

    #[test]
    fn markdown_marks_read_only_and_lists_choices() {
        let d = declarations(&P::default()).unwrap_or_default();
        let md = markdown_table(&d);
        assert!(md.contains("| `lockstep` | boolean | `true` |  |  | **Read-only.** Lockstep QoS. |"), "{md}");
        assert!(md.contains("| `rate_hz` | double | `1000.0` | Hz | > 0 | Control rate. |"), "{md}");
        assert!(md.contains("One of: `pull`: Pulls; `push`: Pushes."), "{md}");
    }
}
