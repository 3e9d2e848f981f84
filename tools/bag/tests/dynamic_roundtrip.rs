//! Dynamic CDR codec: encode → decode is the identity on representable values; errors name
//! the offending field.

mod common;

use proptest::prelude::*;
use tendon_bag::dynamic::{MessageType, Value};
use tendon_bag::{schema_text, DynamicError};

const ALL: &str = "bool b\nbyte y\nchar c\nint8 i8v\nuint8 u8v\nint16 i16v\nuint16 u16v\nint32 i32v\nuint32 u32v\nint64 i64v\nuint64 u64v\nfloat32 f32v\nfloat64 f64v\nstring s\nstring<=5 bs\nwstring ws\nint16[2] fixed\nfloat64[] seq\nstring[<=3] strs\nInner[] inners\nInner one\nEmpty e\n================================================================================\nMSG: p/Inner\nuint8 a\nfloat64 d\n================================================================================\nMSG: p/Empty\n";

fn all_type() -> MessageType {
    MessageType::from_schema("p/msg/All", ALL).unwrap_or_else(|e| panic!("{e}"))
}

proptest! {
    #[test]
    fn decode_of_encode_is_identity(
        b in any::<bool>(), i8v in any::<i8>(), u16v in any::<u16>(), i32v in any::<i32>(),
        u64v in any::<u64>(), i64v in any::<i64>(), f32v in -1e30f32..1e30, f64v in any::<f64>().prop_filter("finite", |x| x.is_finite()),
        s in "[a-zA-Z0-9 ]{0,40}", bs in "[a-z]{0,5}", ws in "[a-zé€]{0,6}",
        seq in proptest::collection::vec(-1e9f64..1e9, 0..20),
        strs in proptest::collection::vec("[a-z]{0,4}", 0..=3),
        inners in proptest::collection::vec((any::<u8>(), -1e6f64..1e6), 0..5),
    ) {
        let t = all_type();
        let json = serde_json::json!({
            "b": b, "y": 7, "c": 65, "i8v": i8v, "u8v": 255, "i16v": -3, "u16v": u16v,
            "i32v": i32v, "u32v": 4_000_000_000u32, "i64v": i64v, "u64v": u64v,
            "f32v": f32v, "f64v": f64v, "s": s, "bs": bs, "ws": ws, "fixed": [1, -2], "seq": seq,
            "strs": strs,
            "inners": inners.iter().map(|(a, d)| serde_json::json!({"a": a, "d": d})).collect::<Vec<_>>(),
            "one": {"a": 1},
        });
        let bytes = t.encode(&json).unwrap_or_else(|e| panic!("{e}"));
        let v = t.decode(&bytes).unwrap_or_else(|e| panic!("{e}"));
        prop_assert_eq!(v.get("i64v"), Some(&Value::Int(i64v)));
        prop_assert_eq!(v.get("u64v"), Some(&Value::UInt(u64v)));
        prop_assert_eq!(v.get("f64v"), Some(&Value::Float(f64v)));
        prop_assert_eq!(v.get("f32v"), Some(&Value::Float(f64::from(f32v))));
        prop_assert_eq!(v.get("ws"), Some(&Value::String(ws.clone())));
        prop_assert_eq!(v.get("e"), Some(&Value::Struct(vec![])));
        // Re-encoding the decoded value gives the same bytes.
        let again = t.encode(&v.to_json()).unwrap_or_else(|e| panic!("{e}"));
        prop_assert_eq!(again, bytes);
    }

    #[test]
    fn decoding_garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let t = all_type();
        let mut b = vec![0, 1, 0, 0];
        b.extend(bytes);
        let _ = t.decode(&b);
    }
}

#[test]
fn encode_errors_name_the_field() {
    let t = all_type();
    match t.encode_yaml("{one: {a: 300}}") {
        Err(DynamicError::WrongType { field, .. }) => assert_eq!(field, "p/msg/All.one.a"),
        other => panic!("{other:?}"),
    }
    match t.encode_yaml("{bs: toolong}") {
        Err(DynamicError::WrongType { field, .. }) => assert_eq!(field, "p/msg/All.bs"),
        other => panic!("{other:?}"),
    }
    match t.encode_yaml("{one: {zz: 1}}") {
        Err(DynamicError::UnknownFields { type_name, fields }) => {
            assert_eq!(type_name, "p/msg/Inner");
            assert_eq!(fields, vec!["zz".to_string()]);
        }
        other => panic!("{other:?}"),
    }
    match t.encode_yaml("{s: [1]}") {
        Err(DynamicError::WrongType { field, expected, .. }) => {
            assert_eq!(field, "p/msg/All.s");
            assert_eq!(expected, "a string");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_fields_default_to_zero() {
    let d = common::defs();
    let text = schema_text("tendon_msgs/msg/SeaState", &d).unwrap_or_else(|e| panic!("{e}"));
    let t = MessageType::from_schema("tendon_msgs/msg/SeaState", &text).unwrap_or_else(|e| panic!("{e}"));
    let b = t.encode_yaml("").unwrap_or_else(|e| panic!("{e}"));
    // header: sec, nanosec, frame_id "" (len 1 + NUL), pad to 8, two f64, 3 × f32, seq count 0, mode, saturated.
    assert_eq!(b.len(), 4 + 4 + 4 + 4 + 1 + 3 + 8 + 8 + 12 + 4 + 1 + 1);
    let v = t.decode(&b).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v.get("motor_angle_rad"), Some(&Value::Float(0.0)));
    assert_eq!(v.get("temperatures_c"), Some(&Value::Array(vec![Value::Float(0.0); 3])));
    let yaml = serde_yaml_ng::to_string(&v).unwrap_or_default();
    // Field order is the .msg order.
    assert!(yaml.find("header").unwrap_or(99) < yaml.find("motor_angle_rad").unwrap_or(0), "{yaml}");
}
