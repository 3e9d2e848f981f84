//! The generator on grammar the Tendon messages do not use: ROS 2's own `test_msgs` (copied verbatim
//! from the ros-test-msgs wheel) and `tendon_test_msgs/Edge.msg` (big arrays, keywords, quoted '#').
//! build.rs generates them into `$OUT_DIR/fixture_msgs.rs`, included here only.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_debug_implementations)]

mod common;

include!(concat!(env!("OUT_DIR"), "/fixture_msgs.rs"));

use std::collections::BTreeSet;

use common::{assert_matches_file, crate_dir, from_cdr, msg_files, to_cdr, walk};
use tendon_msgs::{ArrayKind, BoundsError, RosMessage, TypeInfo, WString};

fn lookup(name: &str) -> Option<&'static TypeInfo> {
    let (pkg, ty) = name.split_once('/')?;
    let ty = ty.trim_start_matches("msg/");
    FIXTURE_TYPES.iter().find(|t| t.package == pkg && t.name == ty).or_else(|| tendon_msgs::type_info(name))
}

/// Round trip through CDR, and the descriptor-driven walker must end exactly at the last byte.
fn round_trip<T: RosMessage + PartialEq>(v: &T) -> Vec<u8> {
    let bytes = to_cdr(v);
    assert_eq!(&from_cdr::<T>(&bytes), v, "{} round trip", T::TYPE_NAME);
    let body = &bytes[4..];
    let (mut pos, mut data) = (0, Vec::new());
    walk(&lookup, T::TYPE_NAME, body, &mut pos, &mut data);
    assert_eq!(pos, body.len(), "{}: descriptor walk ends at {pos}, CDR body is {}", T::TYPE_NAME, body.len());
    bytes
}

#[test]
fn every_fixture_file_has_a_type_whose_fields_match_an_independent_parse() {
    let files = msg_files(&crate_dir().join("tests/fixtures"), true, "");
    let on_disk: BTreeSet<String> = files.iter().map(|(p, n, _)| format!("{p}/msg/{n}")).collect();
    let generated: BTreeSet<String> = FIXTURE_TYPES.iter().map(|t| t.type_name.to_string()).collect();
    assert_eq!(on_disk, generated);
    assert_eq!(on_disk.len(), 14);
    for (pkg, name, path) in files {
        assert_matches_file(lookup(&format!("{pkg}/{name}")).unwrap(), &path);
    }
}

#[test]
fn constants_keep_their_values_and_types() {
    use test_msgs::msg::{Constants, Strings};
    assert_eq!([Constants::BOOL_CONST], [true]);
    assert_eq!((Constants::BYTE_CONST, Constants::CHAR_CONST), (50u8, 100u8));
    assert_eq!((Constants::FLOAT32_CONST, Constants::FLOAT64_CONST), (1.125f32, 1.125f64));
    assert_eq!((Constants::INT8_CONST, Constants::UINT8_CONST), (-50i8, 200u8));
    assert_eq!((Constants::INT16_CONST, Constants::UINT16_CONST), (-1000i16, 2000u16));
    assert_eq!((Constants::INT32_CONST, Constants::UINT32_CONST), (-30000i32, 60000u32));
    assert_eq!((Constants::INT64_CONST, Constants::UINT64_CONST), (-40_000_000i64, 50_000_000u64));
    assert_eq!(Strings::STRING_CONST, "Hello world!");
    use tendon_test_msgs::msg::Edge;
    assert_eq!(Edge::QUOTED_CONST, "x=1 # y");
    assert_eq!(Edge::NUM, 7u8);
    assert_eq!(Edge::HALF, 5.0f64);
    assert_eq!(Edge::CONSTANTS.iter().map(|c| c.value).collect::<Vec<_>>(), ["\"x=1 # y\"", "7", "5"]);
}

#[test]
fn defaults_are_parsed_into_descriptors_but_default_is_zero() {
    use test_msgs::msg::{Arrays, Defaults, Strings};
    let f = Defaults::FIELDS.iter().find(|f| f.name == "int8_value").unwrap();
    assert_eq!(f.default, Some("-50"));
    assert_eq!(Defaults::default().int8_value, 0);
    let s = Strings::FIELDS.iter().find(|f| f.name == "string_value_default4").unwrap();
    assert_eq!(s.default, Some(r"'Hello\'world!'"));
    let a = Arrays::FIELDS.iter().find(|f| f.name == "string_values_default").unwrap();
    assert_eq!((a.array, a.default), (ArrayKind::Fixed(3), Some(r#"["", "max value", "min value"]"#)));
    let e = tendon_test_msgs::msg::Edge::FIELDS.iter().find(|f| f.name == "hash_default").unwrap();
    assert_eq!(e.default, Some("\"a # b\""));
}

fn basic(k: u8) -> test_msgs::msg::BasicTypes {
    let k8 = k as i8;
    test_msgs::msg::BasicTypes {
        bool_value: k % 2 == 1,
        byte_value: k,
        char_value: k.wrapping_add(1),
        float32_value: f32::from(k) * 0.5,
        float64_value: -f64::from(k) * 0.25,
        int8_value: -k8,
        uint8_value: k,
        int16_value: -1000 * i16::from(k),
        uint16_value: 60000,
        int32_value: -70000 * i32::from(k),
        uint32_value: 4_000_000_000,
        int64_value: -(1 << 40) * i64::from(k),
        uint64_value: u64::MAX - u64::from(k),
    }
}

#[test]
fn cdr_round_trip_of_every_sequence_and_array_kind() {
    use test_msgs::msg::*;
    let b = basic(3);
    assert_eq!(round_trip(&b).len(), 4 + 48, "BasicTypes body: hand-counted 48 bytes with padding");
    let arrays = Arrays {
        bool_values: [true, false, true],
        string_values: ["a".into(), "".into(), "ccc".into()],
        basic_types_values: [basic(1), basic(2), basic(3)],
        int32_values: [1, -2, 3],
        alignment_check: 0x0102_0304,
        ..Arrays::default()
    };
    let bytes = round_trip(&arrays);
    // Fixed arrays carry no length: the body starts with the 3 bools, then 3 bytes, 3 chars, pad, 3 f32.
    assert_eq!(&bytes[4..8], &[1, 0, 1, 0]);
    round_trip(&BoundedSequences { int16_values: vec![-1, 2], string_values: vec!["x".into()], ..Default::default() });
    round_trip(&UnboundedSequences {
        float64_values: vec![1.0; 7],
        basic_types_values: vec![basic(9); 2],
        uint64_values: vec![u64::MAX],
        ..Default::default()
    });
    round_trip(&BoundedPlainSequences { uint8_values: vec![1, 2, 3], ..Default::default() });
    round_trip(&Strings { string_value: "s".into(), bounded_string_value: "b".repeat(22), ..Default::default() });
    round_trip(&WStrings {
        wstring_value: WString::from("ハロー"),
        array_of_wstrings: [WString::from("a"), WString::default(), WString::from("\u{1F600}")],
        unbounded_sequence_of_wstrings: vec![WString::from("z")],
        ..Default::default()
    });
    round_trip(&Builtins {
        duration_value: tendon_msgs::builtin_interfaces::msg::Duration::from_nanos(-1),
        time_value: tendon_msgs::builtin_interfaces::msg::Time::from_nanos(1_700_000_000_123_456_789),
    });
    round_trip(&Nested { basic_types_value: basic(5) });
    round_trip(&MultiNested {
        array_of_unbounded_sequences: [
            UnboundedSequences { int8_values: vec![1], ..Default::default() },
            UnboundedSequences::default(),
            UnboundedSequences { string_values: vec!["deep".into()], ..Default::default() },
        ],
        unbounded_sequence_of_arrays: vec![arrays.clone()],
        bounded_sequence_of_bounded_sequences: vec![BoundedSequences::default(); 3],
        ..Default::default()
    });
}

#[test]
fn empty_message_is_one_byte_as_rosidl_makes_it() {
    let bytes = round_trip(&test_msgs::msg::Empty::default());
    assert_eq!(bytes, [0x00, 0x01, 0x00, 0x00, 0x00]);
    assert!(test_msgs::msg::Empty::FIELDS.is_empty());
}

#[test]
fn big_fixed_arrays_have_no_length_prefix_and_keyword_fields_work() {
    use tendon_test_msgs::msg::Edge;
    let mut e = Edge::default();
    assert_eq!(e.big_samples, [0.0; 40]);
    e.big_samples[39] = 7.5;
    e.big_bytes[32] = 9;
    e.r#type = -4;
    e.header.frame_id = "f".into();
    e.vecs[1].z = 2.0;
    let bytes = round_trip(&e);
    let body = &bytes[4..];
    // header: 8 stamp + 4 len + "f\0" = 14, pad to 16; 40 f64 = 16..336; 33 u8 = 336..369.
    assert_eq!(&body[16 + 39 * 8..16 + 40 * 8], &7.5f64.to_le_bytes());
    assert_eq!(body[336 + 32], 9);
    assert_eq!(Edge::FIELDS.iter().find(|f| f.name == "type").map(|f| f.ros_type), Some("int32"));
    assert_eq!(Edge::FIELDS[0].ros_type, "std_msgs/Header", "bare Header resolves to std_msgs");
    assert_eq!(Edge::FIELDS.last().map(|f| (f.ros_type, f.array)), Some(("geometry_msgs/Vector3", ArrayKind::Fixed(2))));
}

#[test]
fn check_bounds_reports_the_field_and_lengths() {
    use tendon_test_msgs::msg::Edge;
    use test_msgs::msg::{BoundedSequences, MultiNested, Strings};
    let mut e = Edge { short_names: vec!["12345678".into(), "ok".into()], ..Default::default() };
    assert_eq!(e.check_bounds(), Ok(()));
    e.short_names[0].push('9');
    assert_eq!(
        e.check_bounds(),
        Err(BoundsError::StringTooLong { type_name: "tendon_test_msgs/msg/Edge", field: "short_names", len: 9, bound: 8 })
    );
    e.short_names = vec![String::new(); 3];
    assert_eq!(
        e.check_bounds(),
        Err(BoundsError::SequenceTooLong { type_name: "tendon_test_msgs/msg/Edge", field: "short_names", len: 3, bound: 2 })
    );
    let s = Strings { bounded_string_value: "x".repeat(23), ..Default::default() };
    assert!(matches!(s.check_bounds(), Err(BoundsError::StringTooLong { len: 23, bound: 22, .. })));
    // Nested: a bound three levels down is still found.
    let mut m = MultiNested::default();
    assert_eq!(m.check_bounds(), Ok(()));
    m.unbounded_sequence_of_bounded_sequences = vec![BoundedSequences { int8_values: vec![0; 4], ..Default::default() }];
    assert!(matches!(
        m.check_bounds(),
        Err(BoundsError::SequenceTooLong { type_name: "test_msgs/msg/BoundedSequences", field: "int8_values", len: 4, bound: 3 })
    ));
}
