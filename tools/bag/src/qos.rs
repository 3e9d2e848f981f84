//! QoS profiles as rosbag2 stores them: the `offered_qos_profiles` YAML in MCAP channel metadata
//! and `metadata.yaml`. Versions ≤ 8 write policies as rmw enum integers; version 9 writes
//! their names (`keep_last`, `reliable`, ...) — rosbag2_storage `qos.cpp`.

use serde_yaml_ng::Value;

/// `rmw_time_t`; rosbag2 ≥ Iron writes "infinite" as `RMW_DURATION_INFINITE` = i64::MAX ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosDuration {
    pub sec: u64,
    pub nsec: u64,
}

impl QosDuration {
    pub const INFINITE: Self = Self { sec: 9_223_372_036, nsec: 854_775_807 };
    pub const ZERO: Self = Self { sec: 0, nsec: 0 };
}

/// One offered QoS profile. Policies are rmw enum values:
/// history 0 system_default, 1 keep_last, 2 keep_all, 3 unknown;
/// reliability 0 system_default, 1 reliable, 2 best_effort, 3 unknown, 4 best_available;
/// durability 0 system_default, 1 transient_local, 2 volatile, 3 unknown, 4 best_available;
/// liveliness 0 system_default, 1 automatic, 3 manual_by_topic, 4 unknown, 5 best_available.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosProfileDesc {
    pub history: u8,
    pub depth: u64,
    pub reliability: u8,
    pub durability: u8,
    pub deadline: QosDuration,
    pub lifespan: QosDuration,
    pub liveliness: u8,
    pub liveliness_lease_duration: QosDuration,
    pub avoid_ros_namespace_conventions: bool,
}

impl Default for QosProfileDesc {
    /// rclcpp's default publisher offer: keep_last 10, reliable, volatile, automatic, infinite.
    fn default() -> Self {
        Self {
            history: 1,
            depth: 10,
            reliability: 1,
            durability: 2,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: 1,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

const HISTORY: &[(u8, &str)] = &[(0, "system_default"), (1, "keep_last"), (2, "keep_all"), (3, "unknown")];
const RELIABILITY: &[(u8, &str)] = &[(0, "system_default"), (1, "reliable"), (2, "best_effort"), (3, "unknown"), (4, "best_available")];
const DURABILITY: &[(u8, &str)] = &[(0, "system_default"), (1, "transient_local"), (2, "volatile"), (3, "unknown"), (4, "best_available")];
const LIVELINESS: &[(u8, &str)] = &[(0, "system_default"), (1, "automatic"), (3, "manual_by_topic"), (4, "unknown"), (5, "best_available")];

fn name_of(table: &[(u8, &'static str)], v: u8) -> &'static str {
    table.iter().find(|(k, _)| *k == v).map_or("unknown", |(_, n)| n)
}

fn parse_policy(table: &[(u8, &str)], v: Option<&Value>) -> u8 {
    match v {
        Some(Value::Number(n)) => n.as_u64().and_then(|x| u8::try_from(x).ok()).unwrap_or(0),
        Some(Value::String(s)) => {
            let s = s.to_ascii_lowercase();
            table.iter().find(|(_, n)| *n == s).map_or(0, |(k, _)| *k)
        }
        _ => 0,
    }
}

fn parse_duration(v: Option<&Value>) -> QosDuration {
    let get = |k: &str| v.and_then(|m| m.get(k)).and_then(Value::as_u64).unwrap_or(0);
    let d = QosDuration { sec: get("sec"), nsec: get("nsec") };
    // Foxy-era "infinite" spellings, normalised like rosbag2 does on read.
    let foxy = [(0x7FFF_FFFF, 0xFFFF_FFFF), (0x7FFF_FFFF, 0x7FFF_FFFF), (9_223_372_036, 854_775_807)];
    if foxy.contains(&(d.sec, d.nsec)) {
        QosDuration::INFINITE
    } else {
        d
    }
}

impl QosProfileDesc {
    fn from_value(v: &Value) -> Self {
        Self {
            history: parse_policy(HISTORY, v.get("history")),
            depth: v.get("depth").and_then(Value::as_u64).unwrap_or(0),
            reliability: parse_policy(RELIABILITY, v.get("reliability")),
            durability: parse_policy(DURABILITY, v.get("durability")),
            deadline: parse_duration(v.get("deadline")),
            lifespan: parse_duration(v.get("lifespan")),
            liveliness: parse_policy(LIVELINESS, v.get("liveliness")),
            liveliness_lease_duration: parse_duration(v.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions: v.get("avoid_ros_namespace_conventions").and_then(Value::as_bool).unwrap_or(false),
        }
    }

    /// Lines of one profile at the given indent, first line prefixed by `- `.
    fn yaml_lines(&self, version: u32, indent: &str, out: &mut String) {
        let pol = |table, v: u8| -> String {
            if version >= 9 {
                name_of(table, v).to_string()
            } else {
                v.to_string()
            }
        };
        let dur = |name: &str, d: QosDuration, out: &mut String| {
            out.push_str(&format!("{indent}  {name}:\n{indent}    sec: {}\n{indent}    nsec: {}\n", d.sec, d.nsec));
        };
        out.push_str(&format!("{indent}- history: {}\n", pol(HISTORY, self.history)));
        out.push_str(&format!("{indent}  depth: {}\n", self.depth));
        out.push_str(&format!("{indent}  reliability: {}\n", pol(RELIABILITY, self.reliability)));
        out.push_str(&format!("{indent}  durability: {}\n", pol(DURABILITY, self.durability)));
        dur("deadline", self.deadline, out);
        dur("lifespan", self.lifespan, out);
        out.push_str(&format!("{indent}  liveliness: {}\n", pol(LIVELINESS, self.liveliness)));
        dur("liveliness_lease_duration", self.liveliness_lease_duration, out);
        out.push_str(&format!("{indent}  avoid_ros_namespace_conventions: {}\n", self.avoid_ros_namespace_conventions));
    }
}

/// The YAML string rosbag2 puts in the `offered_qos_profiles` channel metadata (no trailing
/// newline; empty for no profiles).
pub fn qos_to_yaml_string(profiles: &[QosProfileDesc], version: u32) -> String {
    let mut out = String::new();
    for p in profiles {
        p.yaml_lines(version, "", &mut out);
    }
    while out.ends_with('\n') {
        out.pop();
    }
    out
}

/// The block-style list used for `offered_qos_profiles` in a version-9 `metadata.yaml`.
pub(crate) fn qos_yaml_block(profiles: &[QosProfileDesc], indent: &str) -> String {
    let mut out = String::new();
    for p in profiles {
        p.yaml_lines(9, indent, &mut out);
    }
    out
}

/// Parses either form (a YAML string of a list, or an inline list), ints or names.
pub fn qos_from_yaml_value(v: &Value) -> Vec<QosProfileDesc> {
    match v {
        Value::String(s) => qos_from_yaml_str(s),
        Value::Sequence(items) => items.iter().map(QosProfileDesc::from_value).collect(),
        _ => Vec::new(),
    }
}

/// Parses the channel-metadata string form; unparsable text gives no profiles.
pub fn qos_from_yaml_str(s: &str) -> Vec<QosProfileDesc> {
    if s.trim().is_empty() {
        return Vec::new();
    }
    match serde_yaml_ng::from_str::<Value>(s) {
        Ok(Value::Sequence(items)) => items.iter().map(QosProfileDesc::from_value).collect(),
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v8_string_matches_rosbag2_text() {
        // Verbatim from the shared bag_with_topics_and_service_events channel metadata.
        let want = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";
        let parsed = qos_from_yaml_str(want);
        assert_eq!(parsed.len(), 1);
        assert_eq!(parsed[0].durability, 2);
        assert_eq!(qos_to_yaml_string(&parsed, 8), want);
        let v9 = qos_to_yaml_string(&parsed, 9);
        assert!(v9.starts_with("- history: unknown\n  depth: 0\n  reliability: reliable\n  durability: volatile\n"));
        assert_eq!(qos_from_yaml_str(&v9), parsed);
    }
}
