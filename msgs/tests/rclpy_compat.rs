//! Byte comparison with real ROS 2 (rclpy 9 / rmw_fastrtps from the PyPI wheels).
//!
//! Skipped, with the reason printed, when the venv is absent. Set `TENDON_ROS_VENV` (default
//! `/tmp/msgsvenv`); make it with
//! `python3 -m venv /tmp/msgsvenv && /tmp/msgsvenv/bin/pip install ros-rclpy ros-rmw-fastrtps-cpp ros-std-msgs ros-test-msgs ros-sensor-msgs ros-diagnostic-msgs ros-geometry-msgs ros-rosgraph-msgs`.
//! Only `rclpy.serialization` is used (no context, no node, no participant); Python still runs in a
//! private network namespace (`unshare -n`) so nothing could leave the machine even by mistake.
//! rclpy's output has uninitialised padding and trailing bytes, so bytes are compared at the data
//! positions the descriptor walker finds, and the rest only has to be padding.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_debug_implementations)]

mod common;

include!(concat!(env!("OUT_DIR"), "/fixture_msgs.rs"));

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use common::{from_cdr, to_cdr, walk};
use tendon_msgs::{RosMessage, TypeInfo};

const SCRIPT: &str = r#"
import sys, importlib
from rclpy.serialization import serialize_message, deserialize_message
for line in sys.stdin:
    ty, hexdata = line.split()
    pkg, _, name = ty.split('/')
    if hexdata == 'native':
        # A message built by Python itself, with its .msg defaults.
        cls = getattr(importlib.import_module(pkg + '.msg'), name)
        m = cls()
        if name == 'Header':
            m.stamp.sec = 7; m.stamp.nanosec = 8; m.frame_id = 'odom'
        print(serialize_message(m).hex(), flush=True)
        continue
    try:
        cls = getattr(importlib.import_module(pkg + '.msg'), name)
    except Exception as e:
        print('MISSING', e, flush=True); continue
    try:
        m = deserialize_message(bytes.fromhex(hexdata), cls)
        print(serialize_message(m).hex(), flush=True)
    except Exception as e:
        print('ERR', repr(e).replace('\n', ' '), flush=True)
"#;

fn lookup(name: &str) -> Option<&'static TypeInfo> {
    let (pkg, ty) = name.split_once('/')?;
    let ty = ty.trim_start_matches("msg/");
    FIXTURE_TYPES.iter().find(|t| t.package == pkg && t.name == ty).or_else(|| tendon_msgs::type_info(name))
}

fn python() -> Result<PathBuf, String> {
    let venv = std::env::var("TENDON_ROS_VENV").unwrap_or_else(|_| "/tmp/msgsvenv".into());
    let py = PathBuf::from(&venv).join("bin/python3");
    if !py.exists() {
        return Err(format!("no ROS 2 venv at {venv} (set TENDON_ROS_VENV)"));
    }
    let ok = Command::new("unshare").args(["-n", "true"]).status().map(|s| s.success()).unwrap_or(false);
    if !ok {
        return Err("`unshare -n` unavailable: refusing to start rclpy outside a private network namespace".into());
    }
    let probe = Command::new("unshare")
        .args(["-n"])
        .arg(&py)
        .args(["-c", "import rclpy.serialization, std_msgs.msg, test_msgs.msg"])
        .output()
        .map_err(|e| e.to_string())?;
    if !probe.status.success() {
        return Err(format!("venv lacks rclpy/std_msgs/test_msgs: {}", String::from_utf8_lossy(&probe.stderr)));
    }
    Ok(py)
}

/// Sends (type, payload hex) lines to rclpy; returns one reply line per request.
fn ask_rclpy(py: &PathBuf, requests: &[(String, String)]) -> Vec<String> {
    let mut child = Command::new("unshare")
        .arg("-n")
        .arg(py)
        .args(["-c", SCRIPT])
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    {
        let mut stdin = child.stdin.take().unwrap();
        for (ty, hex) in requests {
            writeln!(stdin, "{ty} {hex}").unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "python failed");
    String::from_utf8(out.stdout).unwrap().lines().map(str::to_string).collect()
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap()).collect()
}

fn data_mask(type_name: &str, payload: &[u8]) -> (usize, Vec<bool>) {
    let (mut pos, mut data) = (0, Vec::new());
    walk(&lookup, type_name, &payload[4..], &mut pos, &mut data);
    (pos, data)
}

type DecodeCheck = Box<dyn Fn(&[u8]) -> bool>;

struct Case {
    type_name: &'static str,
    bytes: Vec<u8>,
    /// Deserialises rclpy's bytes and compares with the original value.
    check: DecodeCheck,
}

fn case<T: RosMessage + PartialEq>(v: T) -> Case {
    let bytes = to_cdr(&v);
    Case { type_name: T::TYPE_NAME, bytes, check: Box::new(move |b| from_cdr::<T>(b) == v) }
}

fn basic(k: u8) -> test_msgs::msg::BasicTypes {
    test_msgs::msg::BasicTypes {
        bool_value: true,
        byte_value: k,
        char_value: 65,
        float32_value: 1.5,
        float64_value: -2.25,
        int8_value: -7,
        uint8_value: 250,
        int16_value: -300,
        uint16_value: 65000,
        int32_value: -100_000,
        uint32_value: 4_000_000_000,
        int64_value: -(1 << 50),
        uint64_value: u64::MAX - 1,
    }
}

#[test]
fn rclpy_reads_our_bytes_and_writes_the_same_data() {
    let py = match python() {
        Ok(p) => p,
        Err(reason) => {
            println!("skipped: {reason}");
            return;
        }
    };
    use tendon_msgs::builtin_interfaces::msg::{Duration, Time};
    use tendon_msgs::diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue};
    use tendon_msgs::std_msgs::msg::Header;
    use tendon_msgs::WString;
    let header = Header { stamp: Time { sec: 1_700_000_000, nanosec: 123_456_789 }, frame_id: "base_link".into() };
    let cases = vec![
        case(tendon_msgs::std_msgs::msg::String { data: "hello, ROS".into() }),
        case(tendon_msgs::std_msgs::msg::Float64 { data: -1.0e-3 }),
        case(header.clone()),
        case(Time { sec: -5, nanosec: 999_999_999 }),
        case(Duration { sec: 3, nanosec: 1 }),
        case(tendon_msgs::rosgraph_msgs::msg::Clock { clock: Time { sec: 42, nanosec: 7 } }),
        case(tendon_msgs::geometry_msgs::msg::Vector3 { x: 1.0, y: -2.0, z: 3.5 }),
        case(tendon_msgs::sensor_msgs::msg::JointState {
            header: Header { frame_id: "ab".into(), ..header.clone() },
            name: vec!["abcde".into(), "knee".into()],
            position: vec![1.5, -0.5],
            velocity: vec![0.25],
            effort: vec![],
        }),
        case(DiagnosticArray {
            header: header.clone(),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::ERROR,
                name: "sea/knee".into(),
                message: "over temperature".into(),
                hardware_id: "m7".into(),
                values: vec![KeyValue { key: "t_c".into(), value: "81".into() }, KeyValue::default()],
            }],
        }),
        case(basic(3)),
        case(test_msgs::msg::Empty::default()),
        case(test_msgs::msg::Nested { basic_types_value: basic(9) }),
        case(test_msgs::msg::Arrays {
            bool_values: [true, false, true],
            string_values: ["a".into(), "".into(), "ccc".into()],
            basic_types_values: [basic(1), basic(2), basic(3)],
            int64_values: [1, -2, 3],
            alignment_check: 77,
            ..Default::default()
        }),
        case(test_msgs::msg::BoundedSequences {
            int16_values: vec![-1, 2],
            string_values: vec!["x".into()],
            basic_types_values: vec![basic(4)],
            alignment_check: 5,
            ..Default::default()
        }),
        case(test_msgs::msg::UnboundedSequences {
            byte_values: vec![1, 2, 3],
            float64_values: vec![0.5; 3],
            uint16_values: vec![9],
            alignment_check: -9,
            ..Default::default()
        }),
        case(test_msgs::msg::Strings {
            string_value: "s".into(),
            bounded_string_value: "bounded".into(),
            string_value_default3: "Hello\"world!".into(),
            ..Default::default()
        }),
        case(test_msgs::msg::WStrings {
            wstring_value: WString::from("hé\u{1F600}"),
            array_of_wstrings: [WString::from("a"), WString::default(), WString::from("ハロー")],
            bounded_sequence_of_wstrings: vec![WString::from("b")],
            ..Default::default()
        }),
        case(test_msgs::msg::Builtins { duration_value: Duration::from_nanos(-1), time_value: Time::from_nanos(5_000_000_001) }),
        case(test_msgs::msg::MultiNested {
            array_of_unbounded_sequences: [
                test_msgs::msg::UnboundedSequences { int8_values: vec![1], ..Default::default() },
                Default::default(),
                test_msgs::msg::UnboundedSequences { string_values: vec!["deep".into()], ..Default::default() },
            ],
            bounded_sequence_of_bounded_sequences: vec![Default::default(); 2],
            ..Default::default()
        }),
    ];
    let requests: Vec<(String, String)> = cases.iter().map(|c| (c.type_name.to_string(), hex(&c.bytes))).collect();
    let replies = ask_rclpy(&py, &requests);
    assert_eq!(replies.len(), cases.len());
    for (c, reply) in cases.iter().zip(&replies) {
        assert!(!reply.starts_with("ERR") && !reply.starts_with("MISSING"), "{}: rclpy: {reply}", c.type_name);
        let theirs = unhex(reply);
        let (our_end, ours_data) = data_mask(c.type_name, &c.bytes);
        let (their_end, their_data) = data_mask(c.type_name, &theirs);
        assert_eq!(our_end + 4, c.bytes.len(), "{}: our bytes end where the walker ends", c.type_name);
        assert_eq!(their_end, our_end, "{}: same layout length", c.type_name);
        assert_eq!(their_data, ours_data, "{}: same data positions", c.type_name);
        assert_eq!(&theirs[..4], &c.bytes[..4], "{}: encapsulation header", c.type_name);
        for (i, is_data) in ours_data.iter().enumerate() {
            if *is_data {
                assert_eq!(theirs[4 + i], c.bytes[4 + i], "{}: body byte {i}", c.type_name);
            }
        }
        assert!((c.check)(&theirs), "{}: our decode of rclpy's bytes differs", c.type_name);
    }
    println!("rclpy re-serialised {} messages with identical data bytes", cases.len());
}

/// Python builds the messages with their .msg defaults; we decode them and see the same values.
#[test]
fn messages_built_by_rclpy_decode_to_the_msg_defaults() {
    let py = match python() {
        Ok(p) => p,
        Err(reason) => {
            println!("skipped: {reason}");
            return;
        }
    };
    let types = ["std_msgs/msg/Header", "test_msgs/msg/Defaults", "test_msgs/msg/Strings", "test_msgs/msg/Arrays"];
    let requests: Vec<(String, String)> = types.iter().map(|t| (t.to_string(), "native".to_string())).collect();
    let replies: Vec<Vec<u8>> = ask_rclpy(&py, &requests).iter().map(|r| unhex(r)).collect();

    let h: tendon_msgs::std_msgs::msg::Header = from_cdr(&replies[0]);
    assert_eq!((h.stamp.sec, h.stamp.nanosec, h.frame_id.as_str()), (7, 8, "odom"));

    let d: test_msgs::msg::Defaults = from_cdr(&replies[1]);
    assert_eq!((d.bool_value, d.byte_value, d.char_value, d.float32_value, d.float64_value), (true, 50, 100, 1.125, 1.125));
    assert_eq!((d.int8_value, d.uint8_value, d.int16_value, d.uint16_value), (-50, 200, -1000, 2000));
    assert_eq!((d.int32_value, d.uint32_value, d.int64_value, d.uint64_value), (-30000, 60000, -40_000_000, 50_000_000));

    let s: test_msgs::msg::Strings = from_cdr(&replies[2]);
    assert_eq!(s.string_value_default1, "Hello world!");
    assert_eq!(s.string_value_default2, "Hello'world!");
    assert_eq!(s.string_value_default3, "Hello\"world!");
    assert_eq!(s.string_value_default4, "Hello'world!");
    assert_eq!(s.string_value_default5, "Hello\"world!");

    let a: test_msgs::msg::Arrays = from_cdr(&replies[3]);
    assert_eq!(a.int64_values_default, [0, i64::MAX, i64::MIN]);
    assert_eq!(a.string_values_default, ["".to_string(), "max value".into(), "min value".into()]);
    // The .msg default is the literal 3.1415 (not π).
    let v: f64 = "3.1415".parse().unwrap();
    assert_eq!(a.float64_values_default, [v, 0.0, -v]);
}
