//! `.msg` definitions: parsing, where they come from ([`DefinitionSource`]), the full schema text
//! rosbag2 stores in MCAP (`ros2msg` encoding), and the RIHS01 type hash (REP-2011).
//!
//! Schema layout (rosbag2_storage_mcap `MessageDefinitionCache::get_full_text`): the root type's
//! file text unchanged, then each dependency once, depth-first, each type's dependencies in
//! sorted order, each as `"\n" + "="×80 + "\nMSG: pkg/Type\n" + text`.
//!
//! Type hash (rosidl_generator_type_description `calculate_type_hash`): SHA-256 of
//! `json.dumps({"type_description": T, "referenced_type_descriptions": [sorted by name]})`
//! with `", "`/`": "` separators, no default values, constants excluded. `.msg` `char` is
//! IDL `uint8` (type id 3) and bounded sequences carry their bound as `capacity`; both were
//! confirmed against the hashes rosbag2 stored in the shared bags.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use sha2::{Digest, Sha256};

use crate::error::DefinitionError;

/// Where `.msg` texts come from. `type_name` is given as `pkg/msg/Type` (or `pkg/srv/Type`);
/// implementations should also accept `pkg/Type`.
pub trait DefinitionSource {
    fn definition(&self, type_name: &str) -> Option<String>;
}

impl<F: Fn(&str) -> Option<String>> DefinitionSource for F {
    fn definition(&self, type_name: &str) -> Option<String> {
        self(type_name)
    }
}

/// Reads `<root>/<pkg>/msg/<Type>.msg` (and `<root>/<pkg>/srv/<Type>.srv`) from share roots, the
/// way installed ROS packages lay them out (`<prefix>/share`), first root wins.
#[derive(Debug, Clone, Default)]
pub struct DirSource {
    pub roots: Vec<PathBuf>,
}

impl DirSource {
    pub fn new<P: Into<PathBuf>>(roots: impl IntoIterator<Item = P>) -> Self {
        Self { roots: roots.into_iter().map(Into::into).collect() }
    }
}

impl DefinitionSource for DirSource {
    fn definition(&self, type_name: &str) -> Option<String> {
        let t = TypeName::parse(type_name).ok()?;
        let ext = if t.ns == "msg" { "msg" } else { t.ns.as_str() };
        self.roots.iter().find_map(|root| {
            let p = root.join(&t.pkg).join(&t.ns).join(format!("{}.{}", t.name, ext));
            std::fs::read_to_string(p).ok()
        })
    }
}

/// Tries each source in turn.
#[derive(Default)]
pub struct ChainSource<'a> {
    pub sources: Vec<&'a dyn DefinitionSource>,
}

impl std::fmt::Debug for ChainSource<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ChainSource({} sources)", self.sources.len())
    }
}

impl<'a> ChainSource<'a> {
    pub fn new(sources: Vec<&'a dyn DefinitionSource>) -> Self {
        Self { sources }
    }
}

impl DefinitionSource for ChainSource<'_> {
    fn definition(&self, type_name: &str) -> Option<String> {
        self.sources.iter().find_map(|s| s.definition(type_name))
    }
}

/// In-memory definitions keyed by type name (any accepted form); handy for embedded `.msg` texts.
#[derive(Debug, Clone, Default)]
pub struct MapSource {
    map: BTreeMap<String, String>,
}

impl MapSource {
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds a definition; returns self for chaining. An unparsable name is stored as given.
    pub fn with(mut self, type_name: &str, text: &str) -> Self {
        self.insert(type_name, text);
        self
    }
    pub fn insert(&mut self, type_name: &str, text: &str) {
        let key = TypeName::parse(type_name).map(|t| t.full()).unwrap_or_else(|_| type_name.to_string());
        self.map.insert(key, text.to_string());
    }
}

impl DefinitionSource for MapSource {
    fn definition(&self, type_name: &str) -> Option<String> {
        let key = TypeName::parse(type_name).ok()?.full();
        self.map.get(&key).cloned()
    }
}

/// The few definitions every ROS 2 install has and that service-event types need; chain it last.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuiltinSource;

const BUILTIN_TIME: &str = "# This message communicates ROS Time defined here:\n# https://design.ros2.org/articles/clock_and_time.html\n\n# The seconds component, valid over all int32 values.\nint32 sec\n\n# The nanoseconds component, valid in the range [0, 10e9).\nuint32 nanosec\n";
const BUILTIN_DURATION: &str = "# Duration defines a period between two time points.\n# Messages of this datatype are of ROS Time following this design:\n# https://design.ros2.org/articles/clock_and_time.html\n\n# Seconds component, range is valid over any possible int32 value.\nint32 sec\n\n# Nanoseconds component in the range of [0, 10e9).\nuint32 nanosec\n";
const SERVICE_EVENT_INFO: &str = "uint8 REQUEST_SENT = 0\nuint8 REQUEST_RECEIVED = 1\nuint8 RESPONSE_SENT = 2\nuint8 RESPONSE_RECEIVED = 3\n\n# The type of event this message represents\nuint8 event_type\n\n# Timestamp for when the event occurred (sent or received time)\nbuiltin_interfaces/Time stamp\n\n# Unique identifier for the client that sent the service request\n# Note, this is only unique for the current session.\n# The size here has to match the size of rmw_dds_common/msg/Gid,\n# but unfortunately we cannot use that message directly due to a\n# circular dependency.\nchar[16] client_gid\n\n# Sequence number for the request\n# Combined with the client ID, this creates a unique ID for the service transaction\nint64 sequence_number\n";

impl DefinitionSource for BuiltinSource {
    fn definition(&self, type_name: &str) -> Option<String> {
        match TypeName::parse(type_name).ok()?.full().as_str() {
            "builtin_interfaces/msg/Time" => Some(BUILTIN_TIME.into()),
            "builtin_interfaces/msg/Duration" => Some(BUILTIN_DURATION.into()),
            "service_msgs/msg/ServiceEventInfo" => Some(SERVICE_EVENT_INFO.into()),
            _ => None,
        }
    }
}

/// A parsed interface type name: package, namespace (`msg`, `srv`, `action`) and type.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TypeName {
    pub pkg: String,
    pub ns: String,
    pub name: String,
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic()) && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

impl TypeName {
    /// Accepts `pkg/Type`, `pkg/msg/Type`, `pkg/srv/Type`, `pkg/action/Type`.
    pub fn parse(s: &str) -> Result<Self, DefinitionError> {
        let parts: Vec<&str> = s.split('/').collect();
        let (pkg, ns, name) = match parts.as_slice() {
            [p, n] => (*p, "msg", *n),
            [p, ns, n] if matches!(*ns, "msg" | "srv" | "action") => (*p, *ns, *n),
            _ => return Err(DefinitionError::BadTypeName(s.to_string())),
        };
        if !is_ident(pkg) || !is_ident(name) {
            return Err(DefinitionError::BadTypeName(s.to_string()));
        }
        Ok(Self { pkg: pkg.into(), ns: ns.into(), name: name.into() })
    }
    /// `pkg/msg/Type`, the form used in MCAP schema names and type hashes.
    pub fn full(&self) -> String {
        format!("{}/{}/{}", self.pkg, self.ns, self.name)
    }
    /// `pkg/Type` for messages (as in `.msg` fields and `MSG:` lines), else the full form.
    pub fn short(&self) -> String {
        if self.ns == "msg" {
            format!("{}/{}", self.pkg, self.name)
        } else {
            self.full()
        }
    }
    /// `(base service, role)` for `pkg/srv/X_Request|_Response|_Event`.
    fn service_part(&self) -> Option<(TypeName, &'static str)> {
        if self.ns != "srv" {
            return None;
        }
        for role in ["_Request", "_Response", "_Event"] {
            if let Some(base) = self.name.strip_suffix(role) {
                return Some((TypeName { pkg: self.pkg.clone(), ns: "srv".into(), name: base.into() }, role));
            }
        }
        None
    }
}

/// A primitive `.msg` type. Strings carry their bound (`string<=N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    Bool,
    Byte,
    Char,
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    String(Option<u32>),
    WString(Option<u32>),
}

impl Primitive {
    fn parse(s: &str) -> Option<Self> {
        use Primitive::*;
        let bound = |rest: &str| rest.parse::<u32>().ok();
        Some(match s {
            "bool" => Bool,
            "byte" => Byte,
            "char" => Char,
            "float32" => Float32,
            "float64" => Float64,
            "int8" => Int8,
            "uint8" => UInt8,
            "int16" => Int16,
            "uint16" => UInt16,
            "int32" => Int32,
            "uint32" => UInt32,
            "int64" => Int64,
            "uint64" => UInt64,
            "string" => String(None),
            "wstring" => WString(None),
            _ => {
                if let Some(r) = s.strip_prefix("string<=") {
                    String(Some(bound(r)?))
                } else if let Some(r) = s.strip_prefix("wstring<=") {
                    WString(Some(bound(r)?))
                } else {
                    return None;
                }
            }
        })
    }
    /// FieldType id of `type_description_interfaces` (`char` is IDL uint8, `byte` is octet).
    fn type_id(self) -> u8 {
        use Primitive::*;
        match self {
            Int8 => 2,
            UInt8 | Char => 3,
            Int16 => 4,
            UInt16 => 5,
            Int32 => 6,
            UInt32 => 7,
            Int64 => 8,
            UInt64 => 9,
            Float32 => 10,
            Float64 => 11,
            Bool => 15,
            Byte => 16,
            String(None) => 17,
            WString(None) => 18,
            String(Some(_)) => 21,
            WString(Some(_)) => 22,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BaseType {
    Primitive(Primitive),
    /// Nested message, resolved to its full name (`pkg/msg/Type`).
    Nested(TypeName),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    Single,
    Fixed(u32),
    Bounded(u32),
    Unbounded,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FieldDef {
    pub name: String,
    pub base: BaseType,
    pub array: ArrayKind,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConstantDef {
    pub name: String,
    pub ty: Primitive,
    pub value: String,
}

/// One parsed message (or one half of a service).
#[derive(Debug, Clone, PartialEq)]
pub struct MsgSpec {
    pub type_name: TypeName,
    pub fields: Vec<FieldDef>,
    pub constants: Vec<ConstantDef>,
}

/// One message's fields and constants (a `.srv` has two sections).
pub type Section = (Vec<FieldDef>, Vec<ConstantDef>);

/// Parses `.msg`/`.srv` text into sections split at `---` lines (one for a message).
/// Nested types resolve in `pkg`'s context: `Header` → `std_msgs/Header`, bare `Foo` → `pkg/Foo`.
pub fn parse_sections(type_name: &TypeName, text: &str) -> Result<Vec<Section>, DefinitionError> {
    let mut sections = vec![(Vec::new(), Vec::new())];
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if line == "---" {
            sections.push((Vec::new(), Vec::new()));
            continue;
        }
        let err = |reason: &str| DefinitionError::Parse {
            type_name: type_name.full(),
            line: i + 1,
            text: raw.to_string(),
            reason: reason.to_string(),
        };
        let (ty, rest) = line.split_once(|c: char| c.is_whitespace()).ok_or_else(|| err("expected `type name`"))?;
        let rest = rest.trim_start();
        let name_len = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
        let name = &rest[..name_len];
        if name.is_empty() {
            return Err(err("missing field name"));
        }
        let after = rest[name_len..].trim_start();
        let (base_s, array) = split_array(ty).ok_or_else(|| err("bad array suffix"))?;
        let section = sections.last_mut().ok_or_else(|| err("internal: no section"))?;
        if let Some(value) = after.strip_prefix('=') {
            let prim = Primitive::parse(base_s).ok_or_else(|| err("constant of non-primitive type"))?;
            let value = value.trim();
            let value = if matches!(prim, Primitive::String(_) | Primitive::WString(_)) {
                value.to_string()
            } else {
                value.split('#').next().unwrap_or("").trim().to_string()
            };
            section.1.push(ConstantDef { name: name.to_string(), ty: prim, value });
            continue;
        }
        let base = match Primitive::parse(base_s) {
            Some(p) => BaseType::Primitive(p),
            None => BaseType::Nested(resolve_nested(base_s, &type_name.pkg).ok_or_else(|| err("bad type"))?),
        };
        section.0.push(FieldDef { name: name.to_string(), base, array });
    }
    Ok(sections)
}

fn split_array(ty: &str) -> Option<(&str, ArrayKind)> {
    let Some(open) = ty.find('[') else {
        return Some((ty, ArrayKind::Single));
    };
    let inner = ty[open + 1..].strip_suffix(']')?;
    let kind = if inner.is_empty() {
        ArrayKind::Unbounded
    } else if let Some(n) = inner.strip_prefix("<=") {
        ArrayKind::Bounded(n.trim().parse().ok()?)
    } else {
        ArrayKind::Fixed(inner.trim().parse().ok()?)
    };
    Some((&ty[..open], kind))
}

fn resolve_nested(s: &str, pkg: &str) -> Option<TypeName> {
    if s == "Header" {
        return TypeName::parse("std_msgs/Header").ok();
    }
    if s.contains('/') {
        TypeName::parse(s).ok()
    } else if is_ident(s) {
        Some(TypeName { pkg: pkg.into(), ns: "msg".into(), name: s.into() })
    } else {
        None
    }
}

/// Parses a single message text.
pub fn parse_msg(type_name: &TypeName, text: &str) -> Result<MsgSpec, DefinitionError> {
    let mut sections = parse_sections(type_name, text)?;
    if sections.len() != 1 {
        return Err(DefinitionError::Parse {
            type_name: type_name.full(),
            line: 0,
            text: String::new(),
            reason: "`---` in a message definition".into(),
        });
    }
    let (fields, constants) = sections.remove(0);
    Ok(MsgSpec { type_name: type_name.clone(), fields, constants })
}

const MAX_DEPTH: usize = 50;

/// Looks up a type's text. For `pkg/srv/X_Request|_Response|_Event` it also tries the `.srv`
/// (`pkg/srv/X`) and the `_Event` schema rosbag2 stores (the `.srv` text); halves are cut at `---`.
fn lookup_text(t: &TypeName, src: &dyn DefinitionSource) -> Option<String> {
    let Some((base, role)) = t.service_part() else {
        return src.definition(&t.full());
    };
    let event = format!("{}_Event", base.full());
    let text = [t.full(), base.full(), event].iter().find_map(|n| src.definition(n))?;
    let is_srv = text.lines().any(|l| l.trim() == "---");
    if !is_srv || role == "_Event" {
        // rosbag2 stored the whole .srv text as the `_Event` schema (see the shared bag).
        return Some(text);
    }
    let mut req = String::new();
    let mut resp = String::new();
    let mut in_resp = false;
    for line in text.lines() {
        if !in_resp && line.trim() == "---" {
            in_resp = true;
            continue;
        }
        let out = if in_resp { &mut resp } else { &mut req };
        out.push_str(line);
        out.push('\n');
    }
    Some(if role == "_Request" { req } else { resp })
}

fn nested_deps(t: &TypeName, text: &str) -> Result<BTreeSet<String>, DefinitionError> {
    let mut deps = BTreeSet::new();
    for (fields, _) in parse_sections(t, text)? {
        for f in fields {
            if let BaseType::Nested(n) = f.base {
                deps.insert(n.short());
            }
        }
    }
    Ok(deps)
}

/// The full `ros2msg` schema text rosbag2 stores for `type_name`. Errors name the first
/// definition that cannot be found; nothing partial is returned.
pub fn schema_text(type_name: &str, src: &dyn DefinitionSource) -> Result<String, DefinitionError> {
    let root = TypeName::parse(type_name)?;
    let mut seen = BTreeSet::new();
    fn rec(
        t: &TypeName,
        needed_by: &str,
        src: &dyn DefinitionSource,
        seen: &mut BTreeSet<String>,
        depth: usize,
    ) -> Result<String, DefinitionError> {
        if depth > MAX_DEPTH {
            return Err(DefinitionError::TooDeep { type_name: t.full(), max_depth: MAX_DEPTH });
        }
        let text = lookup_text(t, src).ok_or_else(|| DefinitionError::Missing { type_name: t.full(), needed_by: needed_by.to_string() })?;
        let mut out = text.clone();
        for dep in nested_deps(t, &text)? {
            if seen.insert(dep.clone()) {
                let dt = TypeName::parse(&dep)?;
                out.push('\n');
                out.push_str(&"=".repeat(80));
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                out.push_str(&rec(&dt, &t.full(), src, seen, depth + 1)?);
            }
        }
        Ok(out)
    }
    rec(&root, type_name, src, &mut seen, 0)
}

/// One `IndividualTypeDescription`, hash-relevant parts only.
#[derive(Debug, Clone, PartialEq, Eq)]
struct TypeDesc {
    type_name: String,
    fields: Vec<(String, u8, u64, u64, String)>,
}

fn field_desc(f: &FieldDef) -> (String, u8, u64, u64, String) {
    let (base_id, string_cap, nested) = match &f.base {
        BaseType::Primitive(p) => {
            let cap = match p {
                Primitive::String(Some(n)) | Primitive::WString(Some(n)) => u64::from(*n),
                _ => 0,
            };
            (p.type_id(), cap, String::new())
        }
        BaseType::Nested(t) => (1, 0, t.full()),
    };
    let (inc, cap) = match f.array {
        ArrayKind::Single => (0, 0),
        ArrayKind::Fixed(n) => (48, u64::from(n)),
        ArrayKind::Bounded(n) => (96, u64::from(n)),
        ArrayKind::Unbounded => (144, 0),
    };
    (f.name.clone(), base_id + inc, cap, string_cap, nested)
}

fn describe(fields: &[FieldDef], type_name: String) -> TypeDesc {
    let mut fs: Vec<_> = fields.iter().map(field_desc).collect();
    if fs.is_empty() {
        // rosidl gives empty structs one dummy uint8 member.
        fs.push(("structure_needs_at_least_one_member".into(), 3, 0, 0, String::new()));
    }
    TypeDesc { type_name, fields: fs }
}

fn individual(t: &TypeName, src: &dyn DefinitionSource, needed_by: &str) -> Result<TypeDesc, DefinitionError> {
    let missing = || DefinitionError::Missing { type_name: t.full(), needed_by: needed_by.to_string() };
    if let Some((base, "_Event")) = t.service_part() {
        let text = lookup_text(t, src).ok_or_else(missing)?;
        if text.lines().any(|l| l.trim() == "---") {
            // Synthesised like rosidl: info, request[<=1], response[<=1].
            let nested = |name: &str, full: &str, array| -> Result<FieldDef, DefinitionError> {
                Ok(FieldDef { name: name.into(), base: BaseType::Nested(TypeName::parse(full)?), array })
            };
            let fields = vec![
                nested("info", "service_msgs/msg/ServiceEventInfo", ArrayKind::Single)?,
                nested("request", &format!("{}_Request", base.full()), ArrayKind::Bounded(1))?,
                nested("response", &format!("{}_Response", base.full()), ArrayKind::Bounded(1))?,
            ];
            return Ok(describe(&fields, t.full()));
        }
    }
    let text = lookup_text(t, src).ok_or_else(missing)?;
    let spec = parse_msg(t, &text)?;
    Ok(describe(&spec.fields, t.full()))
}

fn json_str(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    out.push_str(&format!("\\u{:04x}", u));
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn json_desc(d: &TypeDesc, out: &mut String) {
    out.push_str("{\"type_name\": ");
    json_str(&d.type_name, out);
    out.push_str(", \"fields\": [");
    for (i, (name, id, cap, scap, nested)) in d.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        json_str(name, out);
        out.push_str(&format!(", \"type\": {{\"type_id\": {id}, \"capacity\": {cap}, \"string_capacity\": {scap}, \"nested_type_name\": "));
        json_str(nested, out);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// The canonical JSON that RIHS01 hashes (exposed for debugging and tests).
pub fn type_description_json(type_name: &str, src: &dyn DefinitionSource) -> Result<String, DefinitionError> {
    let root = TypeName::parse(type_name)?;
    let top = individual(&root, src, type_name)?;
    let mut refs: BTreeMap<String, TypeDesc> = BTreeMap::new();
    let mut queue: Vec<(String, String)> =
        top.fields.iter().filter(|f| !f.4.is_empty()).map(|f| (f.4.clone(), top.type_name.clone())).collect();
    while let Some((name, needed_by)) = queue.pop() {
        if refs.contains_key(&name) || name == top.type_name {
            continue;
        }
        if refs.len() > 10_000 {
            return Err(DefinitionError::TooDeep { type_name: type_name.into(), max_depth: 10_000 });
        }
        let d = individual(&TypeName::parse(&name)?, src, &needed_by)?;
        queue.extend(d.fields.iter().filter(|f| !f.4.is_empty()).map(|f| (f.4.clone(), name.clone())));
        refs.insert(name, d);
    }
    let mut out = String::from("{\"type_description\": ");
    json_desc(&top, &mut out);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, d) in refs.values().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        json_desc(d, &mut out);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_<sha256 hex>` of `type_name`, as rosidl computes it.
pub fn type_hash(type_name: &str, src: &dyn DefinitionSource) -> Result<String, DefinitionError> {
    let json = type_description_json(type_name, src)?;
    let digest = Sha256::digest(json.as_bytes());
    let mut s = String::from("RIHS01_");
    for b in digest.iter() {
        s.push_str(&format!("{b:02x}"));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    const STRING_MSG: &str = "# This was originally provided as an example message.\n# It is deprecated as of Foxy\n# It is recommended to create your own semantically meaningful message.\n# However if you would like to continue using this please use the equivalent in example_msgs.\n\nstring data\n";

    #[test]
    fn std_msgs_string_hash_matches_rosidl() {
        let src = MapSource::new().with("std_msgs/msg/String", STRING_MSG);
        assert_eq!(
            type_hash("std_msgs/msg/String", &src).ok().as_deref(),
            Some("RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
        );
    }

    #[test]
    fn builtin_time_hash_matches_rosidl() {
        // From rosidl-generated C code: b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197
        assert_eq!(
            type_hash("builtin_interfaces/msg/Time", &BuiltinSource).ok().as_deref(),
            Some("RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197")
        );
    }

    #[test]
    fn missing_dependency_is_named() {
        let src = MapSource::new().with("a_msgs/Outer", "b_msgs/Inner x\n");
        match schema_text("a_msgs/msg/Outer", &src) {
            Err(DefinitionError::Missing { type_name, .. }) => {
                assert_eq!(type_name, "b_msgs/msg/Inner")
            }
            other => panic!("expected Missing, got {other:?}"),
        }
    }

    #[test]
    fn constants_and_bounds_parse() {
        let t = TypeName::parse("p/msg/T").unwrap_or_else(|e| panic!("{e}"));
        let spec =
            parse_msg(&t, "uint8 A = 3 # c\nstring<=5 s \"x\"\nint32[<=4] v\nHeader h\nFoo[2] f\n").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(spec.constants.len(), 1);
        assert_eq!(spec.constants[0].value, "3");
        assert_eq!(spec.fields.len(), 4);
        assert_eq!(spec.fields[1].array, ArrayKind::Bounded(4));
        assert_eq!(spec.fields[2].base, BaseType::Nested(TypeName::parse("std_msgs/Header").unwrap_or_else(|e| panic!("{e}"))));
        assert_eq!(spec.fields[3].base, BaseType::Nested(TypeName::parse("p/Foo").unwrap_or_else(|e| panic!("{e}"))));
    }
}
