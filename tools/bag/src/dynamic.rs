//! Dynamic CDR decoding/encoding from `.msg` definitions (an MCAP `ros2msg` schema text: the
//! root definition, then `====...\nMSG: pkg/Type\n` sections).
//!
//! CDR (XCDR1, OMG DDS-XTypes §7.4): 4-byte encapsulation header (`00 01` little endian,
//! `00 00` big endian), then fields in order, each primitive aligned to its size counted from
//! after the header; strings are a u32 length including the NUL, the bytes, the NUL; sequences a
//! u32 count then elements; fixed arrays no count; bounded sequences/strings like unbounded ones.
//! Plain XCDR2 (`00 06`/`00 07`) is read too (8-byte primitives aligned to 4).
//! `wstring` is a u32 count of UTF-16 code units, 2 bytes each (Fast-CDR 2; no bag here has one).
//! Service-event schemas (`pkg/srv/X_Event` whose text is the `.srv`) are expanded the way rosidl
//! defines the event type: `info` (service_msgs/ServiceEventInfo), `request[<=1]`, `response[<=1]`.

use std::collections::BTreeMap;

use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Serialize, Serializer};

use crate::error::DynamicError;
use crate::msgdef::{parse_sections, ArrayKind, BaseType, BuiltinSource, DefinitionSource, FieldDef, Primitive, TypeName};

/// A decoded value; structs keep field order (unlike `serde_json::Map` without preserve_order).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    UInt(u64),
    Float(f64),
    String(String),
    Array(Vec<Value>),
    Struct(Vec<(String, Value)>),
}

impl Serialize for Value {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Bool(b) => s.serialize_bool(*b),
            Value::Int(i) => s.serialize_i64(*i),
            Value::UInt(u) => s.serialize_u64(*u),
            Value::Float(f) => s.serialize_f64(*f),
            Value::String(t) => s.serialize_str(t),
            Value::Array(v) => {
                let mut seq = s.serialize_seq(Some(v.len()))?;
                for x in v {
                    seq.serialize_element(x)?;
                }
                seq.end()
            }
            Value::Struct(fields) => {
                let mut m = s.serialize_map(Some(fields.len()))?;
                for (k, v) in fields {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
    }
}

impl Value {
    /// As `serde_json::Value` (object keys then follow serde_json's map order).
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Value::Bool(b) => (*b).into(),
            Value::Int(i) => (*i).into(),
            Value::UInt(u) => (*u).into(),
            Value::Float(f) => serde_json::Number::from_f64(*f).map_or(serde_json::Value::Null, serde_json::Value::Number),
            Value::String(t) => t.clone().into(),
            Value::Array(v) => serde_json::Value::Array(v.iter().map(Value::to_json).collect()),
            Value::Struct(f) => serde_json::Value::Object(f.iter().map(|(k, v)| (k.clone(), v.to_json())).collect()),
        }
    }
    /// A field of a struct by name.
    pub fn get(&self, name: &str) -> Option<&Value> {
        match self {
            Value::Struct(f) => f.iter().find(|(k, _)| k == name).map(|(_, v)| v),
            _ => None,
        }
    }
}

/// A root type and every type it refers to, ready to decode/encode.
#[derive(Debug, Clone)]
pub struct MessageType {
    root: String,
    types: BTreeMap<String, Vec<FieldDef>>,
}

fn split_schema(text: &str) -> Result<Vec<(Option<String>, String)>, DynamicError> {
    let sep = "=".repeat(80);
    let mut out: Vec<(Option<String>, String)> = vec![(None, String::new())];
    let mut expect_name = false;
    for line in text.split('\n') {
        if line.trim_end() == sep {
            expect_name = true;
            continue;
        }
        if expect_name {
            expect_name = false;
            if let Some(n) = line.strip_prefix("MSG: ") {
                out.push((Some(n.trim().to_string()), String::new()));
                continue;
            }
            if let Some(n) = line.strip_prefix("IDL: ") {
                return Err(DynamicError::IdlUnsupported(n.trim().to_string()));
            }
        }
        if let Some(last) = out.last_mut() {
            last.1.push_str(line);
            last.1.push('\n');
        }
    }
    Ok(out)
}

impl MessageType {
    /// Builds from an MCAP schema (`name` = schema name, `text` = schema data).
    pub fn from_schema(name: &str, text: &str) -> Result<Self, DynamicError> {
        Self::from_schema_with(name, text, &BuiltinSource)
    }

    /// Like [`Self::from_schema`], looking up types the text lacks in `fallback`.
    pub fn from_schema_with(name: &str, text: &str, fallback: &dyn DefinitionSource) -> Result<Self, DynamicError> {
        let root = TypeName::parse(name)?;
        let sections = split_schema(text)?;
        let mut types: BTreeMap<String, Vec<FieldDef>> = BTreeMap::new();
        let mut root_text = String::new();
        for (n, body) in sections {
            match n {
                None => root_text = body,
                Some(n) => {
                    let t = TypeName::parse(&n)?;
                    let mut secs = parse_sections(&t, &body)?;
                    if !secs.is_empty() {
                        types.insert(t.full(), secs.remove(0).0);
                    }
                }
            }
        }
        let root_full = root.full();
        let mut secs = parse_sections(&root, &root_text)?;
        let role = if root.ns == "srv" { ["_Event", "_Request", "_Response"].into_iter().find(|r| root.name.ends_with(r)) } else { None };
        match (role, secs.len()) {
            (Some(role), n) if n >= 2 => {
                let base = root.name.trim_end_matches(role);
                let req = format!("{}/srv/{}_Request", root.pkg, base);
                let resp = format!("{}/srv/{}_Response", root.pkg, base);
                let resp_fields = secs.remove(1).0;
                let req_fields = secs.remove(0).0;
                types.insert(req.clone(), req_fields);
                types.insert(resp.clone(), resp_fields);
                if role == "_Event" {
                    let nested = |n: &str, t: &str, array| -> Result<FieldDef, DynamicError> {
                        Ok(FieldDef { name: n.into(), base: BaseType::Nested(TypeName::parse(t)?), array })
                    };
                    types.insert(
                        root_full.clone(),
                        vec![
                            nested("info", "service_msgs/msg/ServiceEventInfo", ArrayKind::Single)?,
                            nested("request", &req, ArrayKind::Bounded(1))?,
                            nested("response", &resp, ArrayKind::Bounded(1))?,
                        ],
                    );
                }
            }
            _ => {
                if secs.is_empty() {
                    return Err(DynamicError::UnknownType(root_full));
                }
                types.insert(root_full.clone(), secs.remove(0).0);
            }
        }
        // Resolve every nested type, from the text or the fallback.
        let mut todo: Vec<String> = types.keys().cloned().collect();
        while let Some(t) = todo.pop() {
            let nested: Vec<TypeName> = types
                .get(&t)
                .map(|fs| {
                    fs.iter()
                        .filter_map(|f| match &f.base {
                            BaseType::Nested(n) => Some(n.clone()),
                            BaseType::Primitive(_) => None,
                        })
                        .collect()
                })
                .unwrap_or_default();
            for n in nested {
                let full = n.full();
                if types.contains_key(&full) {
                    continue;
                }
                let text = fallback.definition(&full).ok_or_else(|| DynamicError::UnknownType(full.clone()))?;
                let mut s = parse_sections(&n, &text)?;
                if s.is_empty() {
                    return Err(DynamicError::UnknownType(full));
                }
                types.insert(full.clone(), s.remove(0).0);
                todo.push(full);
            }
        }
        Ok(Self { root: root_full, types })
    }

    pub fn root(&self) -> &str {
        &self.root
    }

    /// Decodes one serialized message (with its encapsulation header).
    pub fn decode(&self, cdr: &[u8]) -> Result<Value, DynamicError> {
        if cdr.len() < 4 {
            return Err(DynamicError::Truncated { field: "encapsulation header".into(), offset: 0, need: 4 - cdr.len() });
        }
        let kind = u16::from_be_bytes([cdr[0], cdr[1]]);
        let (le, max_align) = match kind {
            0x0000 => (false, 8),
            0x0001 => (true, 8),
            0x0006 => (false, 4),
            0x0007 => (true, 4),
            k => return Err(DynamicError::Encapsulation(k)),
        };
        let mut r = Reader { buf: &cdr[4..], pos: 0, le, max_align };
        self.decode_struct(&self.root, &mut r, &self.root, 0)
    }

    fn fields(&self, t: &str) -> Result<&[FieldDef], DynamicError> {
        self.types.get(t).map(Vec::as_slice).ok_or_else(|| DynamicError::UnknownType(t.into()))
    }

    fn decode_struct(&self, t: &str, r: &mut Reader<'_>, path: &str, depth: usize) -> Result<Value, DynamicError> {
        if depth > 64 {
            return Err(DynamicError::Invalid { field: path.into(), reason: "nesting deeper than 64".into() });
        }
        let fields = self.fields(t)?;
        if fields.is_empty() {
            r.read(1, 1, path)?; // rosidl's structure_needs_at_least_one_member
            return Ok(Value::Struct(Vec::new()));
        }
        let mut out = Vec::with_capacity(fields.len());
        for f in fields {
            let p = format!("{path}.{}", f.name);
            let v = match f.array {
                ArrayKind::Single => self.decode_one(&f.base, r, &p, depth)?,
                ArrayKind::Fixed(n) => self.decode_many(&f.base, n as usize, r, &p, depth)?,
                ArrayKind::Bounded(_) | ArrayKind::Unbounded => {
                    let n = r.u32(&p)? as usize;
                    // Every element takes at least one byte: a larger count is corrupt data.
                    if n > r.remaining() {
                        return Err(DynamicError::Truncated { field: p, offset: r.pos, need: n - r.remaining() });
                    }
                    self.decode_many(&f.base, n, r, &p, depth)?
                }
            };
            out.push((f.name.clone(), v));
        }
        Ok(Value::Struct(out))
    }

    fn decode_many(&self, b: &BaseType, n: usize, r: &mut Reader<'_>, p: &str, depth: usize) -> Result<Value, DynamicError> {
        let mut v = Vec::with_capacity(n.min(r.remaining() + 1));
        for _ in 0..n {
            v.push(self.decode_one(b, r, p, depth)?);
        }
        Ok(Value::Array(v))
    }

    fn decode_one(&self, b: &BaseType, r: &mut Reader<'_>, p: &str, depth: usize) -> Result<Value, DynamicError> {
        use Primitive as P;
        let prim = match b {
            BaseType::Nested(t) => return self.decode_struct(&t.full(), r, p, depth + 1),
            BaseType::Primitive(prim) => *prim,
        };
        Ok(match prim {
            P::Bool => Value::Bool(r.read(1, 1, p)?[0] != 0),
            P::Byte | P::Char | P::UInt8 => Value::UInt(u64::from(r.read(1, 1, p)?[0])),
            P::Int8 => Value::Int(i64::from(r.read(1, 1, p)?[0] as i8)),
            P::Int16 => Value::Int(i64::from(r.num::<2>(p).map(i16::from_ne_bytes)?)),
            P::UInt16 => Value::UInt(u64::from(r.num::<2>(p).map(u16::from_ne_bytes)?)),
            P::Int32 => Value::Int(i64::from(r.num::<4>(p).map(i32::from_ne_bytes)?)),
            P::UInt32 => Value::UInt(u64::from(r.num::<4>(p).map(u32::from_ne_bytes)?)),
            P::Int64 => Value::Int(r.num::<8>(p).map(i64::from_ne_bytes)?),
            P::UInt64 => Value::UInt(r.num::<8>(p).map(u64::from_ne_bytes)?),
            P::Float32 => Value::Float(f64::from(r.num::<4>(p).map(f32::from_ne_bytes)?)),
            P::Float64 => Value::Float(r.num::<8>(p).map(f64::from_ne_bytes)?),
            P::String(_) => {
                let n = r.u32(p)? as usize;
                let bytes = r.read(n, 1, p)?;
                let s = bytes.strip_suffix(&[0]).unwrap_or(bytes);
                Value::String(String::from_utf8_lossy(s).into_owned())
            }
            P::WString(_) => {
                let n = r.u32(p)? as usize;
                if n.saturating_mul(2) > r.remaining() {
                    return Err(DynamicError::Truncated { field: p.into(), offset: r.pos, need: n * 2 - r.remaining() });
                }
                let mut units = Vec::with_capacity(n);
                for _ in 0..n {
                    units.push(r.num::<2>(p).map(u16::from_ne_bytes)?);
                }
                while units.last() == Some(&0) {
                    units.pop();
                }
                Value::String(String::from_utf16_lossy(&units))
            }
        })
    }

    /// Encodes a JSON value (e.g. parsed from YAML) as little-endian CDR with header `00 01 00 00`.
    /// Missing fields are zero/empty; unknown fields and wrong types are errors.
    pub fn encode(&self, v: &serde_json::Value) -> Result<Vec<u8>, DynamicError> {
        let mut w = Writer { buf: vec![0, 1, 0, 0] };
        self.encode_struct(&self.root, Some(v), &mut w, &self.root, 0)?;
        Ok(w.buf)
    }

    /// [`Self::encode`] from YAML text (`ros2 topic pub` style: `{data: hello}`).
    pub fn encode_yaml(&self, yaml: &str) -> Result<Vec<u8>, DynamicError> {
        let v: serde_json::Value = if yaml.trim().is_empty() {
            serde_json::Value::Object(serde_json::Map::new())
        } else {
            serde_yaml_ng::from_str(yaml).map_err(|e| DynamicError::Invalid { field: self.root.clone(), reason: format!("YAML: {e}") })?
        };
        self.encode(&v)
    }

    fn encode_struct(&self, t: &str, v: Option<&serde_json::Value>, w: &mut Writer, path: &str, depth: usize) -> Result<(), DynamicError> {
        if depth > 64 {
            return Err(DynamicError::Invalid { field: path.into(), reason: "nesting deeper than 64".into() });
        }
        let fields = self.fields(t)?;
        let obj = match v {
            None | Some(serde_json::Value::Null) => None,
            Some(serde_json::Value::Object(m)) => Some(m),
            Some(other) => {
                return Err(DynamicError::WrongType { field: path.into(), expected: format!("a mapping for {t}"), got: other.to_string() })
            }
        };
        if let Some(m) = obj {
            let unknown: Vec<String> = m.keys().filter(|k| !fields.iter().any(|f| &f.name == *k)).cloned().collect();
            if !unknown.is_empty() {
                return Err(DynamicError::UnknownFields { type_name: t.into(), fields: unknown });
            }
        }
        if fields.is_empty() {
            w.buf.push(0);
            return Ok(());
        }
        for f in fields {
            let p = format!("{path}.{}", f.name);
            let fv = obj.and_then(|m| m.get(&f.name));
            match f.array {
                ArrayKind::Single => self.encode_one(&f.base, fv, w, &p, depth)?,
                kind => {
                    let items: Vec<&serde_json::Value> = match fv {
                        None | Some(serde_json::Value::Null) => Vec::new(),
                        Some(serde_json::Value::Array(a)) => a.iter().collect(),
                        // Byte strings as base64 are not supported; lists only.
                        Some(other) => return Err(DynamicError::WrongType { field: p, expected: "a list".into(), got: other.to_string() }),
                    };
                    match kind {
                        ArrayKind::Fixed(n) => {
                            let n = n as usize;
                            if !items.is_empty() && items.len() != n {
                                return Err(DynamicError::WrongType {
                                    field: p,
                                    expected: format!("{n} elements"),
                                    got: format!("{} elements", items.len()),
                                });
                            }
                            for i in 0..n {
                                self.encode_one(&f.base, items.get(i).copied(), w, &p, depth)?;
                            }
                        }
                        _ => {
                            if let ArrayKind::Bounded(max) = kind {
                                if items.len() > max as usize {
                                    return Err(DynamicError::WrongType {
                                        field: p,
                                        expected: format!("at most {max} elements"),
                                        got: format!("{} elements", items.len()),
                                    });
                                }
                            }
                            w.u32(items.len() as u32);
                            for it in items {
                                self.encode_one(&f.base, Some(it), w, &p, depth)?;
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn encode_one(&self, b: &BaseType, v: Option<&serde_json::Value>, w: &mut Writer, p: &str, depth: usize) -> Result<(), DynamicError> {
        use serde_json::Value as J;
        use Primitive as P;
        let prim = match b {
            BaseType::Nested(t) => return self.encode_struct(&t.full(), v, w, p, depth + 1),
            BaseType::Primitive(x) => *x,
        };
        let v = match v {
            None | Some(J::Null) => None,
            Some(x) => Some(x),
        };
        let wrong = |expected: &str, got: &J| DynamicError::WrongType { field: p.into(), expected: expected.into(), got: got.to_string() };
        let int = |lo: i128, hi: i128| -> Result<i128, DynamicError> {
            let Some(x) = v else { return Ok(0) };
            let n: Option<i128> = match x {
                J::Number(n) => n.as_i64().map(i128::from).or_else(|| n.as_u64().map(i128::from)),
                J::Bool(b) => Some(i128::from(*b)),
                _ => None,
            };
            let n = n.ok_or_else(|| wrong("an integer", x))?;
            if n < lo || n > hi {
                return Err(wrong(&format!("an integer in [{lo}, {hi}]"), x));
            }
            Ok(n)
        };
        let float = || -> Result<f64, DynamicError> {
            match v {
                None => Ok(0.0),
                Some(J::Number(n)) => n.as_f64().ok_or_else(|| wrong("a number", &J::Number(n.clone()))),
                Some(x) => Err(wrong("a number", x)),
            }
        };
        match prim {
            P::Bool => match v {
                None => w.buf.push(0),
                Some(J::Bool(b)) => w.buf.push(u8::from(*b)),
                Some(x) => return Err(wrong("true or false", x)),
            },
            P::Byte | P::Char | P::UInt8 => w.buf.push(int(0, 255)? as u8),
            P::Int8 => w.buf.push(int(-128, 127)? as i8 as u8),
            P::Int16 => w.put(&(int(i16::MIN.into(), i16::MAX.into())? as i16).to_le_bytes()),
            P::UInt16 => w.put(&(int(0, u16::MAX.into())? as u16).to_le_bytes()),
            P::Int32 => w.put(&(int(i32::MIN.into(), i32::MAX.into())? as i32).to_le_bytes()),
            P::UInt32 => w.put(&(int(0, u32::MAX.into())? as u32).to_le_bytes()),
            P::Int64 => w.put(&(int(i64::MIN.into(), i64::MAX.into())? as i64).to_le_bytes()),
            P::UInt64 => w.put(&(int(0, u64::MAX.into())? as u64).to_le_bytes()),
            P::Float32 => w.put(&(float()? as f32).to_le_bytes()),
            P::Float64 => w.put(&float()?.to_le_bytes()),
            P::String(bound) | P::WString(bound) => {
                let s = match v {
                    None => "",
                    Some(J::String(s)) => s.as_str(),
                    Some(x) => return Err(wrong("a string", x)),
                };
                let wide = matches!(prim, P::WString(_));
                let len = if wide { s.encode_utf16().count() } else { s.len() };
                if let Some(max) = bound {
                    if len > max as usize {
                        return Err(wrong(&format!("a string of at most {max}"), &J::String(s.into())));
                    }
                }
                if wide {
                    w.u32(len as u32);
                    for u in s.encode_utf16() {
                        w.put(&u.to_le_bytes());
                    }
                } else {
                    w.u32(len as u32 + 1);
                    w.buf.extend_from_slice(s.as_bytes());
                    w.buf.push(0);
                }
            }
        }
        Ok(())
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    le: bool,
    max_align: usize,
}

impl<'a> Reader<'a> {
    fn remaining(&self) -> usize {
        self.buf.len().saturating_sub(self.pos)
    }
    fn read(&mut self, n: usize, align: usize, field: &str) -> Result<&'a [u8], DynamicError> {
        let a = align.min(self.max_align).max(1);
        let start = self.pos.div_ceil(a) * a;
        let end = start.checked_add(n).filter(|e| *e <= self.buf.len()).ok_or_else(|| DynamicError::Truncated {
            field: field.into(),
            offset: self.pos + 4,
            need: start.saturating_add(n).saturating_sub(self.buf.len()),
        })?;
        self.pos = end;
        Ok(&self.buf[start..end])
    }
    /// N bytes in native order for `from_ne_bytes`.
    fn num<const N: usize>(&mut self, field: &str) -> Result<[u8; N], DynamicError> {
        let s = self.read(N, N, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if self.le != cfg!(target_endian = "little") {
            a.reverse();
        }
        Ok(a)
    }
    fn u32(&mut self, field: &str) -> Result<u32, DynamicError> {
        self.num::<4>(field).map(u32::from_ne_bytes)
    }
}

struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    fn align(&mut self, a: usize) {
        let body = self.buf.len() - 4;
        let pad = body.div_ceil(a) * a - body;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }
    fn put(&mut self, bytes: &[u8]) {
        self.align(bytes.len());
        self.buf.extend_from_slice(bytes);
    }
    fn u32(&mut self, v: u32) {
        self.put(&v.to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_round_trip_bytes() {
        let t = MessageType::from_schema("std_msgs/msg/String", "string data\n").unwrap_or_else(|e| panic!("{e}"));
        let bytes = t.encode_yaml("{data: hello}").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bytes, [0, 1, 0, 0, 6, 0, 0, 0, b'h', b'e', b'l', b'l', b'o', 0]);
        let v = t.decode(&bytes).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(v.get("data"), Some(&Value::String("hello".into())));
    }

    #[test]
    fn unknown_field_is_named() {
        let t = MessageType::from_schema("std_msgs/msg/String", "string data\n").unwrap_or_else(|e| panic!("{e}"));
        match t.encode_yaml("{dta: x}") {
            Err(DynamicError::UnknownFields { fields, .. }) => {
                assert_eq!(fields, vec!["dta".to_string()])
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn big_endian_decodes() {
        let t = MessageType::from_schema("p/msg/T", "uint8 a\nfloat64 b\n").unwrap_or_else(|e| panic!("{e}"));
        let mut b = vec![0, 0, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0];
        b.extend_from_slice(&2.5f64.to_be_bytes());
        let v = t.decode(&b).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(v.get("a"), Some(&Value::UInt(7)));
        assert_eq!(v.get("b"), Some(&Value::Float(2.5)));
    }
}
