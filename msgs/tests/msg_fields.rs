//! Proof that the Rust types match the `.msg` files field by field, and that every file has a type.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeSet;

use common::{assert_matches_file, crate_dir, msg_files};
use tendon_msgs::{ArrayKind, RosMessage};

fn lib_files() -> Vec<(String, String, std::path::PathBuf)> {
    let mut files = msg_files(&crate_dir().join("msg"), false, "tendon_msgs");
    files.extend(msg_files(&crate_dir().join("ros_std"), true, ""));
    files
}

#[test]
fn every_msg_file_has_a_generated_type_and_vice_versa() {
    let on_disk: BTreeSet<String> = lib_files().iter().map(|(p, n, _)| format!("{p}/msg/{n}")).collect();
    let generated: BTreeSet<String> = tendon_msgs::all_definitions().iter().map(|(t, _)| t.to_string()).collect();
    assert_eq!(on_disk, generated);
    // The set equality above covers every file; these guard against a directory silently not read.
    let std_count = on_disk.iter().filter(|t| !t.starts_with("tendon_msgs/")).count();
    assert_eq!(std_count, 11, "the 11 standard types in ros_std/");
    assert!(on_disk.len() - std_count >= 4, "tendon_msgs has at least the 4 foundation messages");
    let info_names: BTreeSet<String> = tendon_msgs::all_types().iter().map(|t| t.type_name.to_string()).collect();
    assert_eq!(info_names, generated);
}

#[test]
fn generated_fields_match_an_independent_parse_of_every_msg_file() {
    for (pkg, name, path) in lib_files() {
        let info = tendon_msgs::type_info(&format!("{pkg}/{name}")).expect("generated");
        assert_matches_file(info, &path);
    }
}

#[test]
fn registry_accepts_both_type_name_forms() {
    let text = std::fs::read_to_string(crate_dir().join("msg/SeaState.msg")).unwrap();
    assert_eq!(tendon_msgs::definition("tendon_msgs/msg/SeaState"), Some(text.as_str()));
    assert_eq!(tendon_msgs::definition("tendon_msgs/SeaState"), Some(text.as_str()));
    assert_eq!(tendon_msgs::definition("tendon_msgs/srv/SeaState"), None);
    assert_eq!(tendon_msgs::definition("tendon_msgs/Nope"), None);
    assert_eq!(tendon_msgs::definition("SeaState"), None);
    let sorted: Vec<&str> = tendon_msgs::all_definitions().iter().map(|(t, _)| *t).collect();
    let mut expect = sorted.clone();
    expect.sort_unstable();
    assert_eq!(sorted, expect);
}

#[test]
fn trait_constants_name_the_type() {
    use tendon_msgs::msg::{ForceCommand, SeaCommand, SeaState, StiffnessCommand};
    assert_eq!(SeaState::TYPE_NAME, "tendon_msgs/msg/SeaState");
    assert_eq!((SeaState::PACKAGE, SeaState::NAME), ("tendon_msgs", "SeaState"));
    assert_eq!(SeaCommand::TYPE_NAME, "tendon_msgs/msg/SeaCommand");
    assert_eq!(ForceCommand::TYPE_NAME, "tendon_msgs/msg/ForceCommand");
    assert_eq!(StiffnessCommand::TYPE_NAME, "tendon_msgs/msg/StiffnessCommand");
    assert_eq!(tendon_msgs::rosgraph_msgs::msg::Clock::TYPE_NAME, "rosgraph_msgs/msg/Clock");
    assert_eq!(tendon_msgs::std_msgs::msg::Header::FIELDS[0].ros_type, "builtin_interfaces/Time");
    let js = tendon_msgs::sensor_msgs::msg::JointState::FIELDS;
    assert_eq!(js[1].array, ArrayKind::Unbounded);
    assert_eq!(js.iter().map(|f| f.name).collect::<Vec<_>>(), ["header", "name", "position", "velocity", "effort"]);
}

/// The API other crates are written against: paths, field names and Rust types.
#[test]
fn public_api_paths_and_field_types() {
    use tendon_msgs::builtin_interfaces::msg::{Duration, Time};
    use tendon_msgs::diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue};
    use tendon_msgs::std_msgs::msg::Header;
    let header = Header { stamp: Time { sec: 1_i32, nanosec: 2_u32 }, frame_id: String::from("base") };
    let s = tendon_msgs::msg::SeaState {
        header: header.clone(),
        joint: "knee".into(),
        motor_position_m: 0.0,
        motor_velocity_m_per_s: 0.0,
        output_position_m: 0.0,
        output_velocity_m_per_s: 0.0,
        spring_deflection_m: 0.0,
        force_n: 0.0,
        motor_force_n: 0.0,
        motor_command_v: 0.0,
    };
    let _ = tendon_msgs::msg::SeaCommand {
        header: s.header.clone(),
        joint: s.joint.clone(),
        motor_command_v: 1.0,
        force_reference_n: 2.0,
        spring_length_reference_m: 3.0,
    };
    let _ = tendon_msgs::msg::ForceCommand { header: header.clone(), joint: "knee".into(), force_n: 1.0 };
    let _ = tendon_msgs::msg::StiffnessCommand {
        header: header.clone(),
        joint: "knee".into(),
        stiffness_n_per_m: 1.0,
        damping_n_s_per_m: 0.0,
        setpoint_m: 0.0,
        ramp_time_s: 0.0,
    };
    let _ = tendon_msgs::rosgraph_msgs::msg::Clock { clock: Time::default() };
    let status = DiagnosticStatus {
        level: DiagnosticStatus::WARN,
        name: "sea".into(),
        message: "hot".into(),
        hardware_id: "m1".into(),
        values: vec![KeyValue { key: "t".into(), value: "80".into() }],
    };
    let arr = DiagnosticArray { header, status: vec![status] };
    assert_eq!(arr.status[0].level, 1_u8);
    assert_eq!((DiagnosticStatus::OK, DiagnosticStatus::ERROR, DiagnosticStatus::STALE), (0, 2, 3));
    let _ = Duration { sec: -1, nanosec: 5 };
    let _ = tendon_msgs::std_msgs::msg::Float64 { data: 1.0 };
    let _ = tendon_msgs::std_msgs::msg::String { data: "x".into() };
    let _ = tendon_msgs::geometry_msgs::msg::Vector3 { x: 1.0, y: 2.0, z: 3.0 };
}

#[test]
fn ros2msg_schema_appends_each_dependency_once() {
    let schema = tendon_msgs::ros2msg_schema("diagnostic_msgs/msg/DiagnosticArray").unwrap();
    let sep = format!("\n{}\nMSG: ", "=".repeat(80));
    let parts: Vec<&str> = schema.split(&sep).collect();
    let heads: Vec<&str> = parts[1..].iter().map(|p| p.lines().next().unwrap()).collect();
    // Depth first, each dependency's own dependencies right after it, each type once.
    assert_eq!(heads, ["diagnostic_msgs/DiagnosticStatus", "diagnostic_msgs/KeyValue", "std_msgs/Header", "builtin_interfaces/Time"]);
    assert!(schema.starts_with(tendon_msgs::definition("diagnostic_msgs/DiagnosticArray").unwrap()));
    assert_eq!(
        tendon_msgs::ros2msg_schema("builtin_interfaces/Time").unwrap(),
        tendon_msgs::definition("builtin_interfaces/Time").unwrap()
    );
}
