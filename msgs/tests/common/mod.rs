//! Test-side helpers, deliberately independent of build.rs:
//! - a second `.msg` parser (different technique: token scanning, first-'[' split), used to prove the
//!   generated descriptors match the files;
//! - a CDR walker driven by those descriptors, marking which bytes are data and which are padding,
//!   so bytes from rclpy (whose padding is uninitialised memory) can be compared byte for byte.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use tendon_msgs::{ArrayKind, TypeInfo};

pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One `.msg` file found on disk: (package, type name, path).
pub fn msg_files(root: &Path, tree: bool, package: &str) -> Vec<(String, String, PathBuf)> {
    let mut out = Vec::new();
    let dirs: Vec<(String, PathBuf)> = if tree {
        std::fs::read_dir(root)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.join("msg").is_dir())
            .map(|p| (p.file_name().unwrap().to_str().unwrap().to_string(), p.join("msg")))
            .collect()
    } else {
        vec![(package.to_string(), root.to_path_buf())]
    };
    for (pkg, dir) in dirs {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().and_then(|x| x.to_str()) == Some("msg") {
                let name = p.file_stem().unwrap().to_str().unwrap().to_string();
                out.push((pkg.clone(), name, p));
            }
        }
    }
    out.sort();
    out
}

#[derive(Debug, Clone, PartialEq)]
pub struct Decl {
    pub name: String,
    pub ros_type: String,
    pub string_bound: Option<usize>,
    pub array: ArrayKind,
    pub default: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Konst {
    pub name: String,
    pub ros_type: String,
    pub value: String,
}

const PRIMS: [&str; 15] = [
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "string",
    "wstring",
];

/// Removes a `#` comment; a `#` between matching quotes is kept.
fn strip_comment(line: &str) -> String {
    let mut out = String::new();
    let mut open: Option<char> = None;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (open, c) {
            (None, '#') => break,
            (None, '"') | (None, '\'') => open = Some(c),
            (Some(q), _) if c == q => open = None,
            (Some(_), '\\') => {
                out.push(c);
                if let Some(n) = chars.next() {
                    out.push(n);
                }
                continue;
            }
            _ => {}
        }
        out.push(c);
    }
    out
}

/// Parses a `.msg` text into its fields and constants (canonical types as in `FieldDesc`).
pub fn parse(package: &str, text: &str) -> (Vec<Decl>, Vec<Konst>) {
    let mut fields = Vec::new();
    let mut consts = Vec::new();
    for raw in text.lines() {
        let code = strip_comment(raw);
        let code = code.trim();
        if code.is_empty() {
            continue;
        }
        let mut it = code.splitn(2, char::is_whitespace);
        let ty = it.next().unwrap();
        let rest = it.next().expect("a name after the type").trim();

        let (base, array) = match ty.find('[') {
            None => (ty, ArrayKind::Single),
            Some(i) => {
                let inside = ty[i + 1..].trim_end_matches(']');
                let kind = if inside.is_empty() {
                    ArrayKind::Unbounded
                } else if let Some(n) = inside.strip_prefix("<=") {
                    ArrayKind::Bounded(n.parse().unwrap())
                } else {
                    ArrayKind::Fixed(inside.parse().unwrap())
                };
                (&ty[..i], kind)
            }
        };
        let (base, string_bound) = match base.split_once("<=") {
            Some((b, n)) => (b, Some(n.parse::<usize>().unwrap())),
            None => (base, None),
        };
        let ros_type = if PRIMS.contains(&base) {
            base.to_string()
        } else if base == "Header" {
            "std_msgs/Header".to_string()
        } else if base.contains('/') {
            base.replace("/msg/", "/")
        } else {
            format!("{package}/{base}")
        };

        // A constant is `NAME=value` with an upper-case NAME.
        let name_end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
        let name = &rest[..name_end];
        let after = rest[name_end..].trim_start();
        if name.chars().all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_') && after.starts_with('=') {
            consts.push(Konst { name: name.into(), ros_type, value: after[1..].trim().to_string() });
        } else {
            let default = if after.is_empty() { None } else { Some(after.to_string()) };
            fields.push(Decl { name: name.into(), ros_type, string_bound, array, default });
        }
    }
    (fields, consts)
}

/// Asserts that the generated descriptors of `info` equal the independent parse of its file.
pub fn assert_matches_file(info: &TypeInfo, path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    assert_eq!(info.definition, text, "{}: DEFINITION differs from the file", info.type_name);
    let (fields, consts) = parse(info.package, &text);
    let got: Vec<Decl> = info
        .fields
        .iter()
        .map(|f| Decl {
            name: f.name.into(),
            ros_type: f.ros_type.into(),
            string_bound: f.string_bound,
            array: f.array,
            default: f.default.map(str::to_string),
        })
        .collect();
    assert_eq!(got, fields, "{}: fields differ from {}", info.type_name, path.display());
    let got_c: Vec<Konst> =
        info.constants.iter().map(|c| Konst { name: c.name.into(), ros_type: c.ros_type.into(), value: c.value.into() }).collect();
    assert_eq!(got_c, consts, "{}: constants differ from {}", info.type_name, path.display());
}

/// Walks a CDR body (after the 4-byte encapsulation header) by the descriptors, marking data bytes.
/// Returns the offset just past the message. `lookup` resolves "pkg/Type" to a descriptor.
pub fn walk<'a>(lookup: &dyn Fn(&str) -> Option<&'a TypeInfo>, type_name: &str, body: &[u8], pos: &mut usize, data: &mut Vec<bool>) {
    let info = lookup(type_name).unwrap_or_else(|| panic!("no descriptor for {type_name}"));
    if info.fields.is_empty() {
        mark(data, pos, 1); // rosidl's structure_needs_at_least_one_member
        return;
    }
    for f in info.fields {
        let count = match f.array {
            ArrayKind::Single => 1,
            ArrayKind::Fixed(n) => n,
            ArrayKind::Bounded(_) | ArrayKind::Unbounded => read_u32(body, pos, data) as usize,
        };
        for _ in 0..count {
            match f.ros_type {
                "bool" | "byte" | "char" | "int8" | "uint8" => prim(pos, data, 1),
                "int16" | "uint16" => prim(pos, data, 2),
                "int32" | "uint32" | "float32" => prim(pos, data, 4),
                "int64" | "uint64" | "float64" => prim(pos, data, 8),
                "string" => {
                    let n = read_u32(body, pos, data) as usize;
                    mark(data, pos, n);
                }
                "wstring" => {
                    let n = read_u32(body, pos, data) as usize;
                    mark(data, pos, 4 * n);
                }
                nested => walk(lookup, nested, body, pos, data),
            }
        }
    }
}

fn align(pos: &mut usize, data: &mut Vec<bool>, a: usize) {
    while !(*pos).is_multiple_of(a) {
        if data.len() <= *pos {
            data.resize(*pos + 1, false);
        }
        data[*pos] = false;
        *pos += 1;
    }
}

fn mark(data: &mut Vec<bool>, pos: &mut usize, n: usize) {
    if data.len() < *pos + n {
        data.resize(*pos + n, false);
    }
    data[*pos..*pos + n].iter_mut().for_each(|d| *d = true);
    *pos += n;
}

fn prim(pos: &mut usize, data: &mut Vec<bool>, size: usize) {
    align(pos, data, size);
    mark(data, pos, size);
}

fn read_u32(body: &[u8], pos: &mut usize, data: &mut Vec<bool>) -> u32 {
    align(pos, data, 4);
    let v = u32::from_le_bytes(body[*pos..*pos + 4].try_into().unwrap());
    mark(data, pos, 4);
    v
}

/// CDR little-endian payload with the encapsulation header, as ros2-client/RustDDS write it.
pub fn to_cdr<T: serde::Serialize>(v: &T) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    out.extend(cdr_encoding::to_vec::<T, byteorder::LittleEndian>(v).unwrap());
    out
}

pub fn from_cdr<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> T {
    assert_eq!(&bytes[..4], &[0x00, 0x01, 0x00, 0x00], "CDR_LE header");
    let (v, _) = cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&bytes[4..]).unwrap();
    v
}
