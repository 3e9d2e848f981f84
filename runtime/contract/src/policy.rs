//! One written policy for bad input, the same in every node.
//!
//! Each input of a controller (the driving state included) has a [`Policy`], chosen by the parameter
//! `inputs.<name>.policy`. It decides what the tick uses when the input is
//! * **missing**: no message stamped t_k arrived within `upstream_timeout_s` (chained lockstep);
//! * **late**: it arrived after its tick was given up on (always dropped; only counted and logged);
//! * **non-finite**: a NaN or ±inf in any floating-point field ([`non_finite_field`]);
//! * **out of range**: the node's own check for that input refused it.
//!
//! `hold_last` uses the last good message (before any, the node sees none and keeps its start-up
//! behaviour), `zero` uses the
//! zero message (every field 0, stamped t_k), and `safe` answers the whole tick with the node's safe
//! output instead of calling its law. Every choice is logged with its reason (the first time and then
//! at powers of two per input and reason, so a fault at 1 kHz does not flood the log) and counted.

use serde::{ser, Deserialize, Serialize};
use std::fmt;

/// What a tick uses in place of a missing or bad input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// The last good message (none before any arrived).
    HoldLast,
    /// The zero message (all fields 0), stamped t_k.
    Zero,
    /// The node's safe output for the whole tick (e.g. 0 V on the motor).
    Safe,
}

impl Policy {
    pub fn name(self) -> &'static str {
        match self {
            Policy::HoldLast => "hold_last",
            Policy::Zero => "zero",
            Policy::Safe => "safe",
        }
    }
}

/// Why an input was not used as it came.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Nothing stamped t_k within the upstream timeout.
    Missing,
    /// A non-finite value in this field (dotted path, e.g. `stamp` or `values.3`).
    NonFinite(String),
    /// The node's check refused it, with its reason.
    OutOfRange(String),
}

impl Fault {
    pub fn kind(&self) -> &'static str {
        match self {
            Fault::Missing => "missing",
            Fault::NonFinite(_) => "non_finite",
            Fault::OutOfRange(_) => "out_of_range",
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::Missing => write!(f, "missing"),
            Fault::NonFinite(field) => write!(f, "non-finite {field}"),
            Fault::OutOfRange(why) => write!(f, "out of range: {why}"),
        }
    }
}

/// Per-input counts, in the run summary and on `/diagnostics`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputCounters {
    /// Messages that arrived.
    pub received: u64,
    /// Used as they came.
    pub used: u64,
    pub missing: u64,
    /// Arrived after their tick was given up on, or stamped before the tick they reached.
    pub late: u64,
    pub non_finite: u64,
    pub out_of_range: u64,
    /// Ticks that used the last good message in place of a faulty or missing one.
    pub held: u64,
    /// Ticks that used the zero message.
    pub zeroed: u64,
    /// Ticks answered with the safe output because of this input.
    pub safe: u64,
}

impl InputCounters {
    /// Counts one fault (not its consequence: see `held`/`zeroed`/`safe`).
    pub fn count(&mut self, f: &Fault) {
        match f {
            Fault::Missing => self.missing += 1,
            Fault::NonFinite(_) => self.non_finite += 1,
            Fault::OutOfRange(_) => self.out_of_range += 1,
        }
    }

    /// How often this kind of fault has been seen (for log rate limiting).
    pub fn seen(&self, f: &Fault) -> u64 {
        match f {
            Fault::Missing => self.missing,
            Fault::NonFinite(_) => self.non_finite,
            Fault::OutOfRange(_) => self.out_of_range,
        }
    }
}

/// Log the n-th occurrence? The first, then 2, 4, 8, …
pub fn worth_logging(n: u64) -> bool {
    n <= 1 || n.is_power_of_two()
}

/// The dotted path of the first non-finite `f32`/`f64` in `v` (through structs, sequences, tuples,
/// maps), or `None`. A serde walk, so it covers every generated message without per-type code; it
/// allocates only for the path of a field it reports.
pub fn non_finite_field<T: Serialize + ?Sized>(v: &T) -> Option<String> {
    let mut s = Scan { path: Vec::new(), found: None };
    // The scanner's only error is "found": it stops the walk early.
    let _ = v.serialize(&mut s);
    s.found
}

struct Scan {
    path: Vec<String>,
    found: Option<String>,
}

#[derive(Debug)]
struct Stop;
impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("non-finite value found")
    }
}
impl std::error::Error for Stop {}
impl ser::Error for Stop {
    fn custom<M: fmt::Display>(_: M) -> Self {
        Stop
    }
}

impl Scan {
    fn float(&mut self, x: f64) -> Result<(), Stop> {
        if x.is_finite() {
            Ok(())
        } else {
            self.found = Some(if self.path.is_empty() { "value".into() } else { self.path.join(".") });
            Err(Stop)
        }
    }
    fn field<T: Serialize + ?Sized>(&mut self, name: String, v: &T) -> Result<(), Stop> {
        self.path.push(name);
        let r = v.serialize(&mut *self);
        self.path.pop();
        r
    }
}

macro_rules! ok_scalars {
    ($($f:ident: $t:ty),*) => { $(fn $f(self, _: $t) -> Result<(), Stop> { Ok(()) })* };
}

impl<'a> ser::Serializer for &'a mut Scan {
    type Ok = ();
    type Error = Stop;
    type SerializeSeq = Seq<'a>;
    type SerializeTuple = Seq<'a>;
    type SerializeTupleStruct = Seq<'a>;
    type SerializeTupleVariant = Seq<'a>;
    type SerializeMap = Seq<'a>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    ok_scalars!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32, serialize_i64: i64,
        serialize_u8: u8, serialize_u16: u16, serialize_u32: u32, serialize_u64: u64, serialize_char: char,
        serialize_str: &str, serialize_bytes: &[u8]);
    fn serialize_f32(self, v: f32) -> Result<(), Stop> {
        self.float(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Result<(), Stop> {
        self.float(v)
    }
    fn serialize_none(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(self, _: &'static str, _: u32, _: &'static str, v: &T) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Seq<'a>, Stop> {
        Ok(Seq { s: self, i: 0 })
    }
    fn serialize_tuple(self, _: usize) -> Result<Seq<'a>, Stop> {
        Ok(Seq { s: self, i: 0 })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Seq<'a>, Stop> {
        Ok(Seq { s: self, i: 0 })
    }
    fn serialize_tuple_variant(self, _: &'static str, _: u32, _: &'static str, _: usize) -> Result<Seq<'a>, Stop> {
        Ok(Seq { s: self, i: 0 })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Seq<'a>, Stop> {
        Ok(Seq { s: self, i: 0 })
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, Stop> {
        Ok(self)
    }
    fn serialize_struct_variant(self, _: &'static str, _: u32, _: &'static str, _: usize) -> Result<Self, Stop> {
        Ok(self)
    }
}

impl ser::SerializeStruct for &mut Scan {
    type Ok = ();
    type Error = Stop;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Stop> {
        self.field(key.to_string(), v)
    }
    fn end(self) -> Result<(), Stop> {
        Ok(())
    }
}
impl ser::SerializeStructVariant for &mut Scan {
    type Ok = ();
    type Error = Stop;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Stop> {
        self.field(key.to_string(), v)
    }
    fn end(self) -> Result<(), Stop> {
        Ok(())
    }
}

/// Sequences, tuples and maps: elements are named by index.
struct Seq<'a> {
    s: &'a mut Scan,
    i: usize,
}
impl Seq<'_> {
    fn elem<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Stop> {
        let i = self.i;
        self.i += 1;
        self.s.field(i.to_string(), v)
    }
}
macro_rules! seq_impl {
    ($tr:ident, $m:ident) => {
        impl ser::$tr for Seq<'_> {
            type Ok = ();
            type Error = Stop;
            fn $m<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Stop> {
                self.elem(v)
            }
            fn end(self) -> Result<(), Stop> {
                Ok(())
            }
        }
    };
}
seq_impl!(SerializeSeq, serialize_element);
seq_impl!(SerializeTuple, serialize_element);
seq_impl!(SerializeTupleStruct, serialize_field);
seq_impl!(SerializeTupleVariant, serialize_field);
impl ser::SerializeMap for Seq<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Stop> {
        self.elem(v)
    }
    fn end(self) -> Result<(), Stop> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tendon_msgs::msg::{SeaState, StiffnessCommand};

    #[test]
    fn finds_the_first_non_finite_field_by_its_path() {
        assert_eq!(non_finite_field(&SeaState::default()), None);
        let s = SeaState { spring_deflection_m: f64::NAN, ..SeaState::default() };
        assert_eq!(non_finite_field(&s).as_deref(), Some("spring_deflection_m"));
        let k = StiffnessCommand { stiffness_n_per_m: f64::INFINITY, ..StiffnessCommand::default() };
        assert_eq!(non_finite_field(&k).as_deref(), Some("stiffness_n_per_m"));
        assert_eq!(non_finite_field(&vec![1.0, 2.0, f64::NEG_INFINITY]).as_deref(), Some("2"));
        assert_eq!(non_finite_field(&(1.0f32, [0.0, f64::NAN])).as_deref(), Some("1.1"));
    }

    #[test]
    fn policy_names_are_the_parameter_values() {
        for p in [Policy::HoldLast, Policy::Zero, Policy::Safe] {
            assert_eq!(serde_json::to_value(p).unwrap_or_default(), serde_json::json!(p.name()));
        }
        assert!(worth_logging(1) && worth_logging(2) && !worth_logging(3) && worth_logging(1024));
    }
}
