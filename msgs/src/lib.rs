//! Tendon's ROS 2 messages, generated at build time from the `.msg` files (the single source of truth).
//!
//! - `tendon_msgs::msg::*` from `msgs/msg/*.msg` (the ament package `tendon_msgs`).
//! - `tendon_msgs::<pkg>::msg::*` from verbatim copies of standard ROS 2 definitions in `msgs/ros_std/`
//!   (`builtin_interfaces`, `std_msgs`, `rosgraph_msgs`, `sensor_msgs`, `diagnostic_msgs`, `geometry_msgs`).
//!
//! Every type derives serde in `.msg` field order, which is the order ROS 2 CDR serialises, so
//! `cdr_encoding` (what ros2-client/RustDDS use) produces the bytes rclpy produces. Mapping:
//! `byte`/`char`/`uint8` -> `u8`, `string` (bounded or not) -> `String`, `wstring` -> [`WString`],
//! `T[]`/`T[<=N]` -> `Vec<T>`, `T[N]` -> `[T; N]`; bounds are checked by [`RosMessage::check_bounds`].
//! An empty `.msg` gets rosidl's one-byte `structure_needs_at_least_one_member`.
//! `.msg` default values are parsed and exposed in [`FieldDesc::default`], but `Default` gives zeros.

// Generated code names this crate as `::tendon_msgs`, so the same code also compiles inside tests.
extern crate self as tendon_msgs;

use std::fmt;

mod time;
pub use time::TimeError;

include!(concat!(env!("OUT_DIR"), "/tendon_msgs.rs"));

/// Messages that carry the simulation tick t_k they belong to (lockstep matching). build.rs
/// implements it for every message whose first field is `std_msgs/Header header`.
pub trait Stamped {
    fn stamp_ns(&self) -> i64;
}

/// Header-first messages: build.rs implements it beside [`Stamped`], so runtimes can read and set the
/// header of any of them without per-type code.
pub trait Headed: Stamped {
    fn header(&self) -> &std_msgs::msg::Header;
    fn header_mut(&mut self) -> &mut std_msgs::msg::Header;
}

/// `builtin_interfaces/Time` as integer ns since the epoch (exact). The one definition in the workspace.
pub fn time_to_ns(t: &builtin_interfaces::msg::Time) -> i64 {
    i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
}

/// Inverse of [`time_to_ns`], exact for every `sec` that fits an `i32` (saturating outside).
pub fn ns_to_time(ns: i64) -> builtin_interfaces::msg::Time {
    let sec = ns.div_euclid(1_000_000_000);
    let nanosec = ns.rem_euclid(1_000_000_000);
    builtin_interfaces::msg::Time {
        sec: i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX }),
        nanosec: u32::try_from(nanosec).unwrap_or(0),
    }
}

impl Stamped for rosgraph_msgs::msg::Clock {
    fn stamp_ns(&self) -> i64 {
        time_to_ns(&self.clock)
    }
}

/// Implemented by every generated message type.
pub trait RosMessage: serde::Serialize + serde::de::DeserializeOwned + Clone + Default + std::fmt::Debug + Send + 'static {
    /// "pkg/msg/Type"
    const TYPE_NAME: &'static str;
    /// package and bare type name, e.g. ("tendon_msgs", "SeaState")
    const PACKAGE: &'static str;
    const NAME: &'static str;
    /// the .msg text exactly as in the file
    const DEFINITION: &'static str;
    /// The fields in `.msg` (and CDR) order.
    const FIELDS: &'static [FieldDesc];
    /// The constants in `.msg` order.
    const CONSTANTS: &'static [ConstantDesc];

    /// Checks `string<=N` and `T[<=N]` bounds, recursively; a peer would reject an oversize value.
    fn check_bounds(&self) -> Result<(), BoundsError>;
}

/// How a field repeats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// `T`
    Single,
    /// `T[N]`: exactly N elements, no length on the wire.
    Fixed(usize),
    /// `T[<=N]`: at most N elements, u32 length on the wire.
    Bounded(usize),
    /// `T[]`: u32 length on the wire.
    Unbounded,
}

/// One field of a message, as declared in the `.msg` file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldDesc {
    pub name: &'static str,
    /// Element type: a primitive (`float64`, `byte`, ...), `string`, `wstring`, or a message as
    /// `pkg/Type` (the bare `Header` resolved to `std_msgs/Header`, a bare `Type` to its own package).
    pub ros_type: &'static str,
    /// N of `string<=N` / `wstring<=N`.
    pub string_bound: Option<usize>,
    pub array: ArrayKind,
    /// The default value text as written in the `.msg` file.
    pub default: Option<&'static str>,
}

/// One constant of a message (`TYPE NAME=value`); the Rust value is an associated `const`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConstantDesc {
    pub name: &'static str,
    pub ros_type: &'static str,
    /// The value text as written in the `.msg` file.
    pub value: &'static str,
}

/// Everything the registry knows about one generated type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeInfo {
    /// "pkg/msg/Type"
    pub type_name: &'static str,
    pub package: &'static str,
    pub name: &'static str,
    pub definition: &'static str,
    pub fields: &'static [FieldDesc],
    pub constants: &'static [ConstantDesc],
}

impl TypeInfo {
    pub const fn of<T: RosMessage>() -> TypeInfo {
        TypeInfo {
            type_name: T::TYPE_NAME,
            package: T::PACKAGE,
            name: T::NAME,
            definition: T::DEFINITION,
            fields: T::FIELDS,
            constants: T::CONSTANTS,
        }
    }
}

/// A value breaks a `string<=N` or `T[<=N]` bound of its `.msg`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BoundsError {
    #[error("{type_name}.{field}: string of {len} characters exceeds bound {bound}")]
    StringTooLong { type_name: &'static str, field: &'static str, len: usize, bound: usize },
    #[error("{type_name}.{field}: sequence of {len} elements exceeds bound {bound}")]
    SequenceTooLong { type_name: &'static str, field: &'static str, len: usize, bound: usize },
}

/// ROS `wstring`. On the wire (as rmw_fastrtps writes it, checked against rclpy in the tests): a u32
/// count of UTF-16 code units, then each unit widened to a 4-byte `wchar_t`, no terminator.
/// ros2-client's own `WString` writes 2-byte units instead (Cyclone DDS style) and does not
/// interoperate with Fast DDS; this one does.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct WString(pub String);

impl From<&str> for WString {
    fn from(s: &str) -> Self {
        WString(s.to_string())
    }
}

impl serde::Serialize for WString {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = serializer.serialize_seq(Some(self.0.encode_utf16().count()))?;
        for unit in self.0.encode_utf16() {
            seq.serialize_element(&u32::from(unit))?;
        }
        seq.end()
    }
}

impl<'de> serde::Deserialize<'de> for WString {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Units;
        impl<'de> serde::de::Visitor<'de> for Units {
            type Value = WString;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a sequence of UTF-16 code units, one per u32")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<WString, A::Error> {
                let mut units: Vec<u16> = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(4096));
                while let Some(wide) = seq.next_element::<u32>()? {
                    let unit =
                        u16::try_from(wide).map_err(|_| serde::de::Error::custom(format!("wchar {wide:#x} is not a UTF-16 unit")))?;
                    units.push(unit);
                }
                String::from_utf16(&units).map(WString).map_err(serde::de::Error::custom)
            }
        }
        deserializer.deserialize_seq(Units)
    }
}

/// Splits "pkg/msg/Type" or "pkg/Type" into (pkg, Type).
fn split_type_name(type_name: &str) -> Option<(&str, &str)> {
    let mut parts = type_name.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(pkg), Some("msg"), Some(name), None) | (Some(pkg), Some(name), None, None) => Some((pkg, name)),
        _ => None,
    }
}

/// Every generated type, sorted by type name.
pub fn all_types() -> &'static [TypeInfo] {
    GENERATED_TYPES
}

/// Code generic over a message type, run for each generated type by [`visit_all_types`].
pub trait TypeVisitor {
    fn visit<T: RosMessage>(&mut self);
}

/// Runs `v` for every generated type (sorted by type name), so a test over "every message" covers a
/// new `.msg` without being edited.
pub fn visit_all_types<V: TypeVisitor>(v: &mut V) {
    GENERATED_VISIT(v)
}

/// The registry entry of "pkg/msg/Type" or "pkg/Type".
pub fn type_info(type_name: &str) -> Option<&'static TypeInfo> {
    let (pkg, name) = split_type_name(type_name)?;
    GENERATED_TYPES.iter().find(|t| t.package == pkg && t.name == name)
}

/// The `.msg` text of "pkg/msg/Type" or "pkg/Type".
pub fn definition(type_name: &str) -> Option<&'static str> {
    type_info(type_name).map(|t| t.definition)
}

/// (type name "pkg/msg/Type", `.msg` text) for every generated type, sorted by type name.
pub fn all_definitions() -> &'static [(&'static str, &'static str)] {
    GENERATED_DEFINITIONS
}

/// The `ros2msg` schema text rosbag2 writes for a type: its `.msg` text, then every nested type once,
/// depth first, dependencies of each type in sorted order, each as `"\n" + 80 '=' + "\nMSG: pkg/Type\n" + text`.
/// `None` if the type or one of its dependencies is not generated here.
pub fn ros2msg_schema(type_name: &str) -> Option<String> {
    fn append(info: &TypeInfo, seen: &mut Vec<&'static str>, out: &mut String) -> Option<()> {
        let mut deps: Vec<&'static str> = info.fields.iter().map(|f| f.ros_type).filter(|t| t.contains('/')).collect();
        deps.sort_unstable();
        deps.dedup();
        for dep in deps {
            if seen.contains(&dep) {
                continue;
            }
            seen.push(dep);
            let dep_info = type_info(dep)?;
            out.push('\n');
            out.push_str(&"=".repeat(80));
            out.push_str("\nMSG: ");
            out.push_str(dep);
            out.push('\n');
            out.push_str(dep_info.definition);
            append(dep_info, seen, out)?;
        }
        Some(())
    }
    let info = type_info(type_name)?;
    let mut out = info.definition.to_string();
    append(info, &mut Vec::new(), &mut out)?;
    Some(out)
}

#[doc(hidden)]
pub mod __private {
    pub use serde_big_array::BigArray;
}
