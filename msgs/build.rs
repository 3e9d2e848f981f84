//! Build script: parses the ROS 2 `.msg` files and generates the Rust message types.
//!
//! Inputs (the single source of truth):
//! - `msg/*.msg`                    -> `tendon_msgs::msg::*` (package name read from `package.xml`)
//! - `ros_std/<pkg>/msg/*.msg`      -> `tendon_msgs::<pkg>::msg::*` (verbatim copies of ROS 2 packages)
//! - `tests/fixtures/<pkg>/msg/*.msg` -> `$OUT_DIR/fixture_msgs.rs`, included only by the generator tests.
//!
//! Why by hand: the `.msg` grammar is tiny (comments, `type name [default]`, `TYPE NAME=value`,
//! `[]`/`[N]`/`[<=N]`, `string<=N`, `pkg/Type`), and no maintained crate turns it into serde types from a
//! build script without colcon. `rosidl` needs a ROS install; ros2-client's `msggen` is a CLI binary
//! (not a library), its workspace mode drives colcon, and its output has no definition text, field
//! descriptors or bounds checks, which the bag recorder and the tests here need.
//!
//! Semantics follow `rosidl_adapter.parser` where it matters: the leading block of `#` lines is the
//! message comment; other comment lines attach to the next element; a trailing comment attaches to its
//! element; an indented comment-only line continues the previous element. Unlike rosidl, a `#` inside a
//! quoted default/constant value is not a comment. Fixed arrays longer than 32 (serde's limit) use
//! `serde_big_array` (tuple encoding, no length prefix, as CDR wants) and a hand-written `Default`.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::{env, fs};

type BoxError = Box<dyn std::error::Error>;

/// Longest fixed array serde (and `Default`) handle natively.
const SERDE_ARRAY_LIMIT: usize = 32;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Prim {
    Bool,
    Byte,
    Char,
    F32,
    F64,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
}

impl Prim {
    fn from_ros(s: &str) -> Option<Prim> {
        Some(match s {
            "bool" => Prim::Bool,
            "byte" => Prim::Byte,
            "char" => Prim::Char,
            "float32" => Prim::F32,
            "float64" => Prim::F64,
            "int8" => Prim::I8,
            "uint8" => Prim::U8,
            "int16" => Prim::I16,
            "uint16" => Prim::U16,
            "int32" => Prim::I32,
            "uint32" => Prim::U32,
            "int64" => Prim::I64,
            "uint64" => Prim::U64,
            _ => return None,
        })
    }
    fn ros(self) -> &'static str {
        match self {
            Prim::Bool => "bool",
            Prim::Byte => "byte",
            Prim::Char => "char",
            Prim::F32 => "float32",
            Prim::F64 => "float64",
            Prim::I8 => "int8",
            Prim::U8 => "uint8",
            Prim::I16 => "int16",
            Prim::U16 => "uint16",
            Prim::I32 => "int32",
            Prim::U32 => "uint32",
            Prim::I64 => "int64",
            Prim::U64 => "uint64",
        }
    }
    /// ROS 2 maps both `byte` (IDL octet) and `char` (IDL uint8) to one unsigned byte.
    fn rust(self) -> &'static str {
        match self {
            Prim::Bool => "bool",
            Prim::Byte | Prim::Char | Prim::U8 => "u8",
            Prim::F32 => "f32",
            Prim::F64 => "f64",
            Prim::I8 => "i8",
            Prim::I16 => "i16",
            Prim::U16 => "u16",
            Prim::I32 => "i32",
            Prim::U32 => "u32",
            Prim::I64 => "i64",
            Prim::U64 => "u64",
        }
    }
    fn int_range(self) -> Option<(i128, i128)> {
        Some(match self {
            Prim::Byte | Prim::Char | Prim::U8 => (0, u8::MAX.into()),
            Prim::I8 => (i8::MIN.into(), i8::MAX.into()),
            Prim::I16 => (i16::MIN.into(), i16::MAX.into()),
            Prim::U16 => (0, u16::MAX.into()),
            Prim::I32 => (i32::MIN.into(), i32::MAX.into()),
            Prim::U32 => (0, u32::MAX.into()),
            Prim::I64 => (i64::MIN.into(), i64::MAX.into()),
            Prim::U64 => (0, u64::MAX.into()),
            Prim::Bool | Prim::F32 | Prim::F64 => return None,
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Base {
    Prim(Prim),
    Str { wide: bool, bound: Option<usize> },
    Msg { package: String, name: String },
}

impl Base {
    /// Canonical ROS type string without bound: `float64`, `string`, `wstring`, `pkg/Type`.
    fn ros(&self) -> String {
        match self {
            Base::Prim(p) => p.ros().to_string(),
            Base::Str { wide: false, .. } => "string".to_string(),
            Base::Str { wide: true, .. } => "wstring".to_string(),
            Base::Msg { package, name } => format!("{package}/{name}"),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Array {
    Single,
    Fixed(usize),
    Bounded(usize),
    Unbounded,
}

#[derive(Debug)]
struct Field {
    name: String,
    base: Base,
    array: Array,
    default: Option<String>,
    doc: Vec<String>,
}

#[derive(Debug)]
struct Constant {
    name: String,
    base: Base,
    /// Rust expression of the value, already validated.
    rust_value: String,
    raw_value: String,
    doc: Vec<String>,
}

#[derive(Debug)]
struct MsgSpec {
    package: String,
    name: String,
    path: PathBuf,
    doc: Vec<String>,
    fields: Vec<Field>,
    constants: Vec<Constant>,
}

/// Error with the file and line it came from.
fn err_at(path: &Path, line_no: usize, what: impl std::fmt::Display) -> BoxError {
    format!("{}:{}: {}", path.display(), line_no, what).into()
}

/// Splits `code # comment`, ignoring `#` inside a quoted token.
fn split_comment(line: &str) -> (&str, Option<&str>) {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    let mut prev = ' ';
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None => {
                if c == '#' {
                    return (&line[..i], Some(&line[i + 1..]));
                }
                // A quote opens a string only at the start of a token, so "don't" stays a word.
                if (c == '"' || c == '\'') && (prev.is_whitespace() || "=[,".contains(prev)) {
                    quote = Some(c);
                }
            }
        }
        prev = c;
    }
    (line, None)
}

fn is_field_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_lowercase())
        && s.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !s.contains("__")
        && !s.ends_with('_')
}

fn is_constant_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_uppercase()) && s.chars().all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

fn is_type_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_uppercase()) && s.chars().all(|c| c.is_ascii_alphanumeric())
}

fn is_package_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_lowercase()) && s.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

fn parse_usize(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("a bound or array size must be > 0".to_string()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("bad size {s:?}: {e}")),
    }
}

fn parse_type(tok: &str, package: &str) -> Result<(Base, Array), String> {
    let (base_s, array) = match tok.strip_suffix(']') {
        Some(inner_tok) => {
            let open = inner_tok.rfind('[').ok_or_else(|| format!("unbalanced ']' in {tok:?}"))?;
            let inner = &inner_tok[open + 1..];
            let array = if inner.is_empty() {
                Array::Unbounded
            } else if let Some(n) = inner.strip_prefix("<=") {
                Array::Bounded(parse_usize(n)?)
            } else {
                Array::Fixed(parse_usize(inner)?)
            };
            (&inner_tok[..open], array)
        }
        None => (tok, Array::Single),
    };
    let base = if let Some(n) = base_s.strip_prefix("string<=") {
        Base::Str { wide: false, bound: Some(parse_usize(n)?) }
    } else if let Some(n) = base_s.strip_prefix("wstring<=") {
        Base::Str { wide: true, bound: Some(parse_usize(n)?) }
    } else if base_s == "string" {
        Base::Str { wide: false, bound: None }
    } else if base_s == "wstring" {
        Base::Str { wide: true, bound: None }
    } else if let Some(p) = Prim::from_ros(base_s) {
        Base::Prim(p)
    } else if base_s == "Header" {
        Base::Msg { package: "std_msgs".into(), name: "Header".into() }
    } else {
        let parts: Vec<&str> = base_s.split('/').collect();
        let (pkg, name) = match parts.as_slice() {
            [name] => (package, *name),
            [pkg, name] | [pkg, "msg", name] => (*pkg, *name),
            _ => return Err(format!("bad type {base_s:?}")),
        };
        if !is_package_name(pkg) || !is_type_name(name) {
            return Err(format!("unknown type {base_s:?}"));
        }
        Base::Msg { package: pkg.into(), name: name.into() }
    };
    Ok((base, array))
}

/// Strips matching quotes and the `\"`/`\'`/`\\` escapes, as rosidl does for string values.
fn unquote(s: &str) -> String {
    let s = s.trim();
    let inner = match s.chars().next() {
        Some(q @ ('"' | '\'')) if s.len() >= 2 && s.ends_with(q) => &s[1..s.len() - 1],
        _ => s,
    };
    let mut out = String::with_capacity(inner.len());
    let mut chars = inner.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some(n @ ('"' | '\'' | '\\')) => out.push(n),
                Some(n) => {
                    out.push('\\');
                    out.push(n);
                }
                None => out.push('\\'),
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Validates one scalar value and returns it as a Rust expression.
fn scalar_value(base: &Base, raw: &str) -> Result<String, String> {
    let raw = raw.trim();
    match base {
        Base::Prim(Prim::Bool) => match raw {
            "true" | "True" | "1" => Ok("true".into()),
            "false" | "False" | "0" => Ok("false".into()),
            _ => Err(format!("bad bool {raw:?}")),
        },
        Base::Prim(p @ (Prim::F32 | Prim::F64)) => {
            let v: f64 = raw.parse().map_err(|e| format!("bad float {raw:?}: {e}"))?;
            if !v.is_finite() {
                return Err(format!("non-finite float {raw:?}"));
            }
            // Debug prints the shortest text that round-trips, always with '.' or 'e'.
            Ok(if *p == Prim::F32 { format!("{:?}", v as f32) } else { format!("{v:?}") })
        }
        Base::Prim(p) => {
            let v: i128 = raw.parse().map_err(|e| format!("bad integer {raw:?}: {e}"))?;
            let (lo, hi) = p.int_range().ok_or("not an integer type")?;
            if v < lo || v > hi {
                return Err(format!("{v} out of range for {}", p.ros()));
            }
            Ok(v.to_string())
        }
        Base::Str { bound, wide } => {
            let s = unquote(raw);
            let len = if *wide { s.encode_utf16().count() } else { s.len() };
            if let Some(b) = bound {
                if len > *b {
                    return Err(format!("string value {s:?} longer than bound {b}"));
                }
            }
            Ok(format!("{s:?}"))
        }
        Base::Msg { .. } => Err("nested messages take no value".into()),
    }
}

/// Splits `[a, "b,c", d]` into its elements.
fn split_list(raw: &str) -> Result<Vec<String>, String> {
    let inner =
        raw.trim().strip_prefix('[').and_then(|s| s.strip_suffix(']')).ok_or_else(|| format!("array default must be [..], got {raw:?}"))?;
    if inner.trim().is_empty() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in inner.chars() {
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
                cur.push(c);
            }
            None if c == ',' => out.push(std::mem::take(&mut cur)),
            None => {
                if c == '"' || c == '\'' {
                    quote = Some(c);
                }
                cur.push(c);
            }
        }
    }
    out.push(cur);
    Ok(out)
}

/// Parses (and so validates) a default value; codegen does not use it (`Default` gives zeros).
fn check_default(base: &Base, array: Array, raw: &str) -> Result<(), String> {
    if let Base::Msg { .. } = base {
        return Err("nested message fields take no default".into());
    }
    match array {
        Array::Single => scalar_value(base, raw).map(drop),
        Array::Fixed(_) | Array::Bounded(_) | Array::Unbounded => {
            let items = split_list(raw)?;
            match array {
                Array::Fixed(n) if items.len() != n => return Err(format!("{} values for a fixed array of {n}", items.len())),
                Array::Bounded(n) if items.len() > n => return Err(format!("{} values for a sequence bounded by {n}", items.len())),
                _ => {}
            }
            items.iter().try_for_each(|v| scalar_value(base, v).map(drop))
        }
    }
}

fn parse_msg(package: &str, name: &str, path: &Path, text: &str) -> Result<MsgSpec, BoxError> {
    let mut spec = MsgSpec {
        package: package.into(),
        name: name.into(),
        path: path.into(),
        doc: Vec::new(),
        fields: Vec::new(),
        constants: Vec::new(),
    };
    let lines: Vec<String> = text.lines().map(|l| l.replace('\t', " ")).collect();
    // rosidl: the file comment is every leading line that starts with '#'.
    let body_start = lines.iter().position(|l| !l.starts_with('#')).unwrap_or(lines.len());
    spec.doc = lines[..body_start].iter().map(|l| l.trim_start_matches('#').to_string()).collect();

    let mut pending: Vec<String> = Vec::new();
    // Which element the last line defined, so an indented comment can continue it.
    let mut last_is_field: Option<bool> = None;
    let mut names = BTreeSet::new();
    for (idx, line) in lines.iter().enumerate().skip(body_start) {
        let line_no = idx + 1;
        let (code, comment) = split_comment(line);
        let comment = comment.map(|c| c.trim_start_matches('#').trim_end().to_string());
        if code.trim().is_empty() {
            if let Some(c) = comment {
                let indented = !code.is_empty();
                let last_doc = match (indented, last_is_field) {
                    (true, Some(true)) => spec.fields.last_mut().map(|f| &mut f.doc),
                    (true, Some(false)) => spec.constants.last_mut().map(|k| &mut k.doc),
                    _ => None,
                };
                match last_doc {
                    Some(doc) => doc.push(c),
                    None => pending.push(c),
                }
            }
            continue;
        }
        let code = code.trim();
        let (ty, rest) = code.split_once(' ').ok_or_else(|| err_at(path, line_no, "expected `type name`"))?;
        let rest = rest.trim_start();
        let (base, array) = parse_type(ty, package).map_err(|e| err_at(path, line_no, e))?;
        let mut doc = std::mem::take(&mut pending);
        doc.extend(comment);

        let constant = rest.split_once('=').filter(|(n, _)| !n.trim().contains(' '));
        if let Some((cname, value)) = constant {
            let cname = cname.trim();
            if !is_constant_name(cname) {
                return Err(err_at(path, line_no, format!("bad constant name {cname:?}")));
            }
            if array != Array::Single || matches!(base, Base::Msg { .. }) {
                return Err(err_at(path, line_no, "constants must be of a primitive or string type"));
            }
            let raw_value = value.trim().to_string();
            let rust_value = scalar_value(&base, &raw_value).map_err(|e| err_at(path, line_no, e))?;
            if !names.insert(cname.to_string()) {
                return Err(err_at(path, line_no, format!("duplicate name {cname:?}")));
            }
            spec.constants.push(Constant { name: cname.into(), base, rust_value, raw_value, doc });
            last_is_field = Some(false);
        } else {
            let (fname, default) = match rest.split_once(' ') {
                Some((n, d)) if !d.trim().is_empty() => (n, Some(d.trim().to_string())),
                Some((n, _)) => (n, None),
                None => (rest, None),
            };
            if !is_field_name(fname) {
                return Err(err_at(path, line_no, format!("bad field name {fname:?}")));
            }
            if let Some(d) = &default {
                check_default(&base, array, d).map_err(|e| err_at(path, line_no, e))?;
            }
            if !names.insert(fname.to_string()) {
                return Err(err_at(path, line_no, format!("duplicate name {fname:?}")));
            }
            spec.fields.push(Field { name: fname.into(), base, array, default, doc });
            last_is_field = Some(true);
        }
    }
    Ok(spec)
}

/// Where one ROS package's types live in Rust.
struct PackageSet {
    package: String,
    /// Module path of the package's `msg` module, e.g. `::tendon_msgs::std_msgs::msg`.
    rust_path: String,
    /// Module path relative to the generated file, e.g. `std_msgs::msg` or `msg`.
    local_mod: Vec<String>,
    msgs: Vec<MsgSpec>,
}

fn read_package_dir(package: &str, dir: &Path) -> Result<Vec<MsgSpec>, BoxError> {
    let mut files: Vec<PathBuf> = fs::read_dir(dir)?.map(|e| e.map(|e| e.path())).collect::<Result<_, _>>()?;
    files.retain(|p| p.extension().is_some_and(|e| e == "msg"));
    files.sort();
    let mut out = Vec::new();
    for path in files {
        let name = path.file_stem().and_then(|s| s.to_str()).ok_or_else(|| format!("bad file name {}", path.display()))?.to_string();
        if !is_type_name(&name) {
            return Err(format!("{}: message names are CamelCase", path.display()).into());
        }
        let text = fs::read_to_string(&path)?;
        out.push(parse_msg(package, &name, &path, &text)?);
    }
    Ok(out)
}

/// `ros_std/<pkg>/msg` style tree: one package per sub-folder.
fn read_tree(root: &Path, module_root: &str) -> Result<Vec<PackageSet>, BoxError> {
    let mut sets = Vec::new();
    if !root.is_dir() {
        return Ok(sets);
    }
    let mut pkgs: Vec<PathBuf> = fs::read_dir(root)?.map(|e| e.map(|e| e.path())).collect::<Result<_, _>>()?;
    pkgs.sort();
    for pkg_dir in pkgs {
        let msg_dir = pkg_dir.join("msg");
        if !msg_dir.is_dir() {
            continue;
        }
        let package =
            pkg_dir.file_name().and_then(|s| s.to_str()).ok_or_else(|| format!("bad package dir {}", pkg_dir.display()))?.to_string();
        if !is_package_name(&package) {
            return Err(format!("{}: bad package name", pkg_dir.display()).into());
        }
        sets.push(PackageSet {
            rust_path: format!("{module_root}::{package}::msg"),
            local_mod: vec![package.clone(), "msg".into()],
            msgs: read_package_dir(&package, &msg_dir)?,
            package,
        });
    }
    Ok(sets)
}

fn rust_ident(name: &str) -> String {
    const KEYWORDS: &[&str] = &[
        "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for", "if", "impl", "in", "let", "loop",
        "match", "mod", "move", "mut", "pub", "ref", "return", "static", "struct", "super", "trait", "true", "type", "unsafe", "use",
        "where", "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro", "override", "priv", "typeof",
        "unsized", "virtual", "yield", "try", "gen",
    ];
    if KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

struct Ctx<'a> {
    /// Every package visible to this generation: (package, rust msg module path, type names).
    known: Vec<(&'a str, &'a str, BTreeSet<&'a str>)>,
}

impl Ctx<'_> {
    fn msg_path(&self, package: &str, name: &str) -> Option<String> {
        self.known.iter().find(|(p, _, names)| *p == package && names.contains(name)).map(|(_, path, _)| format!("{path}::{name}"))
    }
    fn base_rust(&self, base: &Base) -> Option<String> {
        Some(match base {
            Base::Prim(p) => p.rust().to_string(),
            Base::Str { wide: false, .. } => "::std::string::String".into(),
            Base::Str { wide: true, .. } => "::tendon_msgs::WString".into(),
            Base::Msg { package, name } => self.msg_path(package, name)?,
        })
    }
}

fn doc_attrs(out: &mut String, indent: &str, doc: &[String]) {
    // Drop leading/trailing empty lines; keep the text as written otherwise.
    let start = doc.iter().position(|l| !l.trim().is_empty()).unwrap_or(doc.len());
    let end = doc.iter().rposition(|l| !l.trim().is_empty()).map_or(start, |i| i + 1);
    for line in &doc[start..end] {
        let _ = writeln!(out, "{indent}#[doc = {line:?}]");
    }
}

fn gen_msg(out: &mut String, ctx: &Ctx, spec: &MsgSpec, indent: &str) -> Result<(), BoxError> {
    let type_name = format!("{}/msg/{}", spec.package, spec.name);
    let big = |a: Array| matches!(a, Array::Fixed(n) if n > SERDE_ARRAY_LIMIT);
    let needs_manual_default = spec.fields.iter().any(|f| big(f.array));
    let rs_type = |f: &Field| -> Result<String, BoxError> {
        let b = ctx.base_rust(&f.base).ok_or_else(|| {
            format!("{}: field {:?}: type {:?} has no .msg file in this build", spec.path.display(), f.name, f.base.ros())
        })?;
        Ok(match f.array {
            Array::Single => b,
            Array::Fixed(n) => format!("[{b}; {n}]"),
            Array::Bounded(_) | Array::Unbounded => format!("::std::vec::Vec<{b}>"),
        })
    };

    doc_attrs(out, indent, &spec.doc);
    let _ = writeln!(out, "{indent}#[doc = \"\"]");
    let _ = writeln!(
        out,
        "{indent}#[doc = {:?}]",
        format!("ROS 2 type `{type_name}`, generated from `{}`.", spec.path.file_name().and_then(|s| s.to_str()).unwrap_or(""))
    );
    let derives = if needs_manual_default { "Debug, Clone, PartialEq" } else { "Debug, Clone, PartialEq, Default" };
    let _ = writeln!(out, "{indent}#[derive({derives}, ::serde::Serialize, ::serde::Deserialize)]");
    let _ = writeln!(out, "{indent}pub struct {} {{", spec.name);
    for f in &spec.fields {
        doc_attrs(out, &format!("{indent}    "), &f.doc);
        if big(f.array) {
            let _ = writeln!(out, "{indent}    #[serde(with = \"::tendon_msgs::__private::BigArray\")]");
        }
        let _ = writeln!(out, "{indent}    pub {}: {},", rust_ident(&f.name), rs_type(f)?);
    }
    if spec.fields.is_empty() {
        // rosidl gives an empty message this one-byte member, so CDR carries one 0 byte.
        let _ = writeln!(out, "{indent}    /// Placeholder member rosidl adds to an empty message (serialised as one byte).");
        let _ = writeln!(out, "{indent}    pub structure_needs_at_least_one_member: u8,");
    }
    let _ = writeln!(out, "{indent}}}\n");

    if needs_manual_default {
        let _ = writeln!(out, "{indent}impl ::std::default::Default for {} {{", spec.name);
        let _ = writeln!(out, "{indent}    fn default() -> Self {{");
        let _ = writeln!(out, "{indent}        Self {{");
        for f in &spec.fields {
            let v = if big(f.array) {
                "::std::array::from_fn(|_| ::std::default::Default::default())"
            } else {
                "::std::default::Default::default()"
            };
            let _ = writeln!(out, "{indent}            {}: {v},", rust_ident(&f.name));
        }
        let _ = writeln!(out, "{indent}        }}\n{indent}    }}\n{indent}}}\n");
    }

    if !spec.constants.is_empty() {
        let _ = writeln!(out, "{indent}impl {} {{", spec.name);
        for c in &spec.constants {
            doc_attrs(out, &format!("{indent}    "), &c.doc);
            let ty = match &c.base {
                Base::Str { .. } => "&'static str".to_string(),
                b => ctx.base_rust(b).ok_or("constant of message type")?,
            };
            let _ = writeln!(out, "{indent}    pub const {}: {ty} = {};", c.name, c.rust_value);
        }
        let _ = writeln!(out, "{indent}}}\n");
    }

    // RosMessage impl: names, definition, descriptors, bounds check.
    let _ = writeln!(out, "{indent}impl ::tendon_msgs::RosMessage for {} {{", spec.name);
    let _ = writeln!(out, "{indent}    const TYPE_NAME: &'static str = {type_name:?};");
    let _ = writeln!(out, "{indent}    const PACKAGE: &'static str = {:?};", spec.package);
    let _ = writeln!(out, "{indent}    const NAME: &'static str = {:?};", spec.name);
    let abs = fs::canonicalize(&spec.path)?;
    let abs = abs.to_str().ok_or("non-UTF-8 path")?;
    let _ = writeln!(out, "{indent}    const DEFINITION: &'static str = include_str!({abs:?});");
    let _ = writeln!(out, "{indent}    const FIELDS: &'static [::tendon_msgs::FieldDesc] = &[");
    for f in &spec.fields {
        let array = match f.array {
            Array::Single => "Single".to_string(),
            Array::Fixed(n) => format!("Fixed({n})"),
            Array::Bounded(n) => format!("Bounded({n})"),
            Array::Unbounded => "Unbounded".to_string(),
        };
        let bound = match f.base {
            Base::Str { bound: Some(b), .. } => format!("Some({b})"),
            _ => "None".into(),
        };
        let _ = writeln!(
            out,
            "{indent}        ::tendon_msgs::FieldDesc {{ name: {:?}, ros_type: {:?}, string_bound: {bound}, array: ::tendon_msgs::ArrayKind::{array}, default: {:?} }},",
            f.name,
            f.base.ros(),
            f.default
        );
    }
    let _ = writeln!(out, "{indent}    ];");
    let _ = writeln!(out, "{indent}    const CONSTANTS: &'static [::tendon_msgs::ConstantDesc] = &[");
    for c in &spec.constants {
        let _ = writeln!(
            out,
            "{indent}        ::tendon_msgs::ConstantDesc {{ name: {:?}, ros_type: {:?}, value: {:?} }},",
            c.name,
            c.base.ros(),
            c.raw_value
        );
    }
    let _ = writeln!(out, "{indent}    ];");

    // check_bounds: one statement per field that has a bound itself or nests a message.
    let mut checks = String::new();
    for f in &spec.fields {
        let id = rust_ident(&f.name);
        let fname = &f.name;
        if let Array::Bounded(n) = f.array {
            let _ = writeln!(checks, "{indent}        if self.{id}.len() > {n} {{ return Err(::tendon_msgs::BoundsError::SequenceTooLong {{ type_name: Self::TYPE_NAME, field: {fname:?}, len: self.{id}.len(), bound: {n} }}); }}");
        }
        let elem_check = match &f.base {
            Base::Str { wide, bound: Some(b) } => {
                let len = if *wide { "v.0.encode_utf16().count()" } else { "v.len()" };
                Some(format!("if {len} > {b} {{ return Err(::tendon_msgs::BoundsError::StringTooLong {{ type_name: Self::TYPE_NAME, field: {fname:?}, len: {len}, bound: {b} }}); }}"))
            }
            Base::Msg { .. } => Some("::tendon_msgs::RosMessage::check_bounds(v)?;".to_string()),
            _ => None,
        };
        if let Some(body) = elem_check {
            match f.array {
                Array::Single => {
                    let _ = writeln!(checks, "{indent}        {{ let v = &self.{id}; {body} }}");
                }
                _ => {
                    let _ = writeln!(checks, "{indent}        for v in self.{id}.iter() {{ {body} }}");
                }
            }
        }
    }
    let _ = writeln!(out, "{indent}    fn check_bounds(&self) -> ::std::result::Result<(), ::tendon_msgs::BoundsError> {{");
    out.push_str(&checks);
    let _ = writeln!(out, "{indent}        Ok(())\n{indent}    }}");
    let _ = writeln!(out, "{indent}}}\n");
    // Lockstep matching needs each message's t_k: every message whose first field is
    // `std_msgs/Header header` gets it from there, so a new .msg needs no hand-written impl.
    if let Some(f) = spec.fields.first() {
        let is_header = matches!(&f.base, Base::Msg { package, name } if package == "std_msgs" && name == "Header");
        if f.name == "header" && f.array == Array::Single && is_header {
            let _ = writeln!(out, "{indent}impl ::tendon_msgs::Stamped for {} {{", spec.name);
            let _ = writeln!(out, "{indent}    fn stamp_ns(&self) -> i64 {{ ::tendon_msgs::time_to_ns(&self.header.stamp) }}");
            let _ = writeln!(out, "{indent}}}\n");
            let _ = writeln!(out, "{indent}impl ::tendon_msgs::Headed for {} {{", spec.name);
            let _ = writeln!(out, "{indent}    fn header(&self) -> &::tendon_msgs::std_msgs::msg::Header {{ &self.header }}");
            let _ =
                writeln!(out, "{indent}    fn header_mut(&mut self) -> &mut ::tendon_msgs::std_msgs::msg::Header {{ &mut self.header }}");
            let _ = writeln!(out, "{indent}}}\n");
        }
    }
    Ok(())
}

/// Generates the modules of `sets` (resolving nested types against `sets` and `extern_sets`)
/// plus the registry statics `{registry}_TYPES` and `{registry}_DEFINITIONS`.
fn generate(sets: &[PackageSet], extern_sets: &[PackageSet], registry: &str, vis: &str) -> Result<String, BoxError> {
    let ctx = Ctx {
        known: sets
            .iter()
            .chain(extern_sets)
            .map(|s| (s.package.as_str(), s.rust_path.as_str(), s.msgs.iter().map(|m| m.name.as_str()).collect()))
            .collect(),
    };
    let mut out = String::from("// @generated by msgs/build.rs from the .msg files. Do not edit.\n\n");
    let mut registry_items: Vec<(String, String)> = Vec::new();
    for set in sets {
        let mut indent = String::new();
        for (depth, m) in set.local_mod.iter().enumerate() {
            if depth == 0 {
                // .msg comments are plain text, not Markdown: URLs and brackets in them are not links.
                let _ = writeln!(out, "{indent}#[allow(rustdoc::bare_urls, rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]");
            }
            if depth + 1 == set.local_mod.len() {
                let _ = writeln!(out, "{indent}#[doc = {:?}]", format!("Messages of the ROS 2 package `{}`.", set.package));
            }
            let _ = writeln!(out, "{indent}pub mod {m} {{");
            indent.push_str("    ");
        }
        for spec in &set.msgs {
            gen_msg(&mut out, &ctx, spec, &indent)?;
            registry_items.push((format!("{}/msg/{}", spec.package, spec.name), format!("{}::{}", set.rust_path, spec.name)));
        }
        for _ in &set.local_mod {
            indent.truncate(indent.len().saturating_sub(4));
            let _ = writeln!(out, "{indent}}}");
        }
        out.push('\n');
    }
    registry_items.sort();
    let _ = writeln!(out, "/// Every generated type, sorted by ROS type name.");
    let _ = writeln!(out, "{vis} static {registry}_TYPES: &[::tendon_msgs::TypeInfo] = &[");
    for (_, path) in &registry_items {
        let _ = writeln!(out, "    ::tendon_msgs::TypeInfo::of::<{path}>(),");
    }
    let _ = writeln!(out, "];\n");
    let _ = writeln!(out, "/// (ROS type name, .msg text) of every generated type, sorted by type name.");
    let _ = writeln!(out, "{vis} static {registry}_DEFINITIONS: &[(&str, &str)] = &[");
    for (_, path) in &registry_items {
        let _ = writeln!(out, "    (<{path} as ::tendon_msgs::RosMessage>::TYPE_NAME, <{path} as ::tendon_msgs::RosMessage>::DEFINITION),");
    }
    let _ = writeln!(out, "];\n");
    let _ = writeln!(out, "/// Calls `v.visit::<T>()` for every generated type, sorted by type name.");
    let _ = writeln!(out, "#[allow(non_snake_case, dead_code)]");
    let _ = writeln!(out, "{vis} fn {registry}_VISIT<V: ::tendon_msgs::TypeVisitor>(v: &mut V) {{");
    for (_, path) in &registry_items {
        let _ = writeln!(out, "    v.visit::<{path}>();");
    }
    let _ = writeln!(out, "}}");
    Ok(out)
}

/// The package name from `package.xml`, so the ament package and the crate cannot disagree.
fn package_name(manifest_dir: &Path) -> Result<String, BoxError> {
    let xml = fs::read_to_string(manifest_dir.join("package.xml"))?;
    let start = xml.find("<name>").ok_or("package.xml has no <name>")? + "<name>".len();
    let len = xml[start..].find("</name>").ok_or("package.xml: unclosed <name>")?;
    Ok(xml[start..start + len].trim().to_string())
}

fn main() -> Result<(), BoxError> {
    let manifest_dir = PathBuf::from(env::var("CARGO_MANIFEST_DIR")?);
    let out_dir = PathBuf::from(env::var("OUT_DIR")?);
    for p in ["build.rs", "package.xml", "msg", "ros_std", "tests/fixtures"] {
        println!("cargo:rerun-if-changed={p}");
    }

    let own = package_name(&manifest_dir)?;
    let mut lib_sets = vec![PackageSet {
        package: own.clone(),
        rust_path: "::tendon_msgs::msg".into(),
        local_mod: vec!["msg".into()],
        msgs: read_package_dir(&own, &manifest_dir.join("msg"))?,
    }];
    lib_sets.extend(read_tree(&manifest_dir.join("ros_std"), "::tendon_msgs")?);
    let mut seen = BTreeSet::new();
    for s in &lib_sets {
        if !seen.insert(s.package.clone()) {
            return Err(format!("package {} defined twice", s.package).into());
        }
    }
    fs::write(out_dir.join("tendon_msgs.rs"), generate(&lib_sets, &[], "GENERATED", "pub(crate)")?)?;

    // Test fixtures (real test_msgs + edge cases), included only by tests/generator_fixtures.rs.
    let fixture_sets = read_tree(&manifest_dir.join("tests/fixtures"), "crate")?;
    fs::write(out_dir.join("fixture_msgs.rs"), generate(&fixture_sets, &lib_sets, "FIXTURE", "pub")?)?;
    Ok(())
}
