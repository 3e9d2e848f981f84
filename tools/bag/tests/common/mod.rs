//! Embedded `.msg` texts (copies of the ROS 2 originals plus a made-up Tendon type).
#![allow(dead_code)]

use std::path::PathBuf;

use tendon_bag::MapSource;

pub const STRING: &str = "# This was originally provided as an example message.\n# It is deprecated as of Foxy\n# It is recommended to create your own semantically meaningful message.\n# However if you would like to continue using this please use the equivalent in example_msgs.\n\nstring data\n";
pub const TIME: &str = "# This message communicates ROS Time defined here:\n# https://design.ros2.org/articles/clock_and_time.html\n\n# The seconds component, valid over all int32 values.\nint32 sec\n\n# The nanoseconds component, valid in the range [0, 10e9).\nuint32 nanosec\n";
pub const HEADER: &str = "# Standard metadata for higher-level stamped data types.\n# This is generally used to communicate timestamped data\n# in a particular coordinate frame.\n\n# Two-integer timestamp that is expressed as seconds and nanoseconds.\nbuiltin_interfaces/Time stamp\n\n# Transform frame with which this data is associated.\nstring frame_id\n";
pub const SEA_STATE: &str = "# Series elastic actuator state (made up for the tests).\nuint8 MODE_IDLE=0\nuint8 MODE_TORQUE=1\nstd_msgs/Header header\nfloat64 motor_angle_rad\nfloat64 spring_deflection_m\nfloat32[3] temperatures_c\nint32[] fault_codes\nuint8 mode\nbool saturated\n";

pub fn defs() -> MapSource {
    MapSource::new()
        .with("std_msgs/msg/String", STRING)
        .with("builtin_interfaces/msg/Time", TIME)
        .with("std_msgs/msg/Header", HEADER)
        .with("tendon_msgs/msg/SeaState", SEA_STATE)
}

pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap_or_else(|e| panic!("tempdir: {e}"))
}

pub fn shared_bags() -> PathBuf {
    std::env::var_os("TENDON_ROSBAG2_BAGS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/rosbag2-bags"))
}

/// A std_msgs/String CDR payload of exactly `total` bytes (header + length + text + NUL).
pub fn string_cdr(total: usize, fill: u8) -> Vec<u8> {
    let text_len = total - 9;
    let mut v = vec![0, 1, 0, 0];
    v.extend_from_slice(&((text_len + 1) as u32).to_le_bytes());
    v.extend(std::iter::repeat_n(fill, text_len));
    v.push(0);
    v
}
