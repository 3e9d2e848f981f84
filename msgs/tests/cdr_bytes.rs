//! CDR bytes of the generated types, compared with bytes computed by hand from the CDR rules:
//! 4-byte header `00 01 00 00` (CDR_LE); alignment counted from after it; a string is a u32 length
//! including the NUL, the bytes, the NUL; primitives aligned to their size.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{from_cdr, to_cdr};
use tendon_msgs::builtin_interfaces::msg::Time;
use tendon_msgs::msg::SeaState;
use tendon_msgs::std_msgs::msg::Header;

#[test]
fn std_msgs_string_bytes() {
    let bytes = to_cdr(&tendon_msgs::std_msgs::msg::String { data: "hi".into() });
    // rclpy serialize_message(String(data='hi')) gave exactly this (0001000003000000686900).
    assert_eq!(bytes, [0x00, 0x01, 0x00, 0x00, 3, 0, 0, 0, b'h', b'i', 0]);
    let empty = to_cdr(&tendon_msgs::std_msgs::msg::String::default());
    assert_eq!(empty, [0x00, 0x01, 0x00, 0x00, 1, 0, 0, 0, 0], "empty string still carries its NUL");
}

#[test]
fn header_bytes() {
    let h = Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "map".into() };
    let bytes = to_cdr(&h);
    #[rustfmt::skip]
    let expect = [
        0x00, 0x01, 0x00, 0x00,     // CDR_LE encapsulation
        1, 0, 0, 0,                 // stamp.sec: i32
        2, 0, 0, 0,                 // stamp.nanosec: u32
        4, 0, 0, 0,                 // frame_id length incl. NUL
        b'm', b'a', b'p', 0,
    ];
    assert_eq!(bytes, expect);
    assert_eq!(from_cdr::<Header>(&bytes), h);
}

#[test]
fn sea_state_bytes_with_padding_before_the_first_float64() {
    let s = SeaState {
        header: Header { stamp: Time { sec: 5, nanosec: 250_000_000 }, frame_id: "base".into() },
        joint: "j1".into(),
        motor_position_m: 0.5,
        motor_velocity_m_per_s: -1.0,
        output_position_m: 2.0,
        output_velocity_m_per_s: 0.25,
        spring_deflection_m: -0.125,
        force_n: 100.0,
        motor_force_n: -3.0,
        motor_command_v: 12.0,
    };
    let bytes = to_cdr(&s);
    let mut expect: Vec<u8> = vec![0x00, 0x01, 0x00, 0x00];
    expect.extend([5, 0, 0, 0]); // body 0..4 sec
    expect.extend([0x80, 0xB2, 0xE6, 0x0E]); // 4..8 nanosec 250e6 = 0x0EE6B280
    expect.extend([5, 0, 0, 0]); // 8..12 "base" + NUL
    expect.extend(b"base\0"); // 12..17
    expect.extend([0, 0, 0]); // 17..20 pad to 4 for the next length
    expect.extend([3, 0, 0, 0]); // 20..24 "j1" + NUL
    expect.extend(b"j1\0"); // 24..27
    expect.extend([0; 5]); // 27..32 pad to 8 for float64
    for v in [0.5f64, -1.0, 2.0, 0.25, -0.125, 100.0, -3.0, 12.0] {
        expect.extend(v.to_le_bytes()); // 32..96 eight float64
    }
    assert_eq!(bytes.len(), 4 + 96);
    assert_eq!(bytes, expect);
    assert_eq!(from_cdr::<SeaState>(&bytes), s);
}

#[test]
fn alignment_counts_from_after_the_encapsulation_header() {
    // frame_id "" (len 1) ends the Header at body offset 13; joint length aligns to 16, and the
    // first float64 (after joint "" ends at 21) aligns to 24: offsets of the body, not of the payload.
    let s = SeaState { force_n: 1.0, ..SeaState::default() };
    let body = &to_cdr(&s)[4..];
    assert_eq!(&body[8..13], &[1, 0, 0, 0, 0]);
    assert_eq!(&body[13..16], &[0, 0, 0]);
    assert_eq!(&body[16..21], &[1, 0, 0, 0, 0]);
    assert_eq!(body.len(), 24 + 8 * 8);
    assert_eq!(&body[24 + 5 * 8..24 + 6 * 8], &1.0f64.to_le_bytes());
}

#[test]
fn joint_state_sequences_carry_u32_counts() {
    let js = tendon_msgs::sensor_msgs::msg::JointState {
        header: Header::default(),
        name: vec!["a".into()],
        position: vec![1.5],
        velocity: vec![],
        effort: vec![],
    };
    let body = to_cdr(&js)[4..].to_vec();
    #[rustfmt::skip]
    let mut expect: Vec<u8> = vec![
        0, 0, 0, 0, 0, 0, 0, 0, // stamp
        1, 0, 0, 0, 0,          // frame_id ""
        0, 0, 0,                // pad
        1, 0, 0, 0,             // name: 1 element
        2, 0, 0, 0, b'a', 0,    // "a"
        0, 0,                   // pad
        1, 0, 0, 0,             // position: 1 element at 28..32, so the f64 at 32 needs no pad
    ];
    expect.extend(1.5f64.to_le_bytes());
    expect.extend([0, 0, 0, 0, 0, 0, 0, 0]); // velocity, effort: 0 elements
    assert_eq!(body, expect);
}

#[test]
fn wstring_is_u32_count_of_utf16_units_each_as_4_bytes() {
    // As rmw_fastrtps writes it: "h😀" is 3 UTF-16 units (a surrogate pair for the emoji).
    let w = tendon_msgs::WString("h\u{1F600}".into());
    let body = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&w).unwrap();
    assert_eq!(body, [3, 0, 0, 0, 0x68, 0, 0, 0, 0x3D, 0xD8, 0, 0, 0x00, 0xDE, 0, 0]);
    let (back, _) = cdr_encoding::from_bytes::<tendon_msgs::WString, byteorder::LittleEndian>(&body).unwrap();
    assert_eq!(back, w);
    // A lone surrogate is not text: refused, not replaced.
    let bad = [1u8, 0, 0, 0, 0x3D, 0xD8, 0, 0];
    assert!(cdr_encoding::from_bytes::<tendon_msgs::WString, byteorder::LittleEndian>(&bad).is_err());
}
