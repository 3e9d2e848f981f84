//! The five bags from rosbag2's own test resources (shared/rosbag2-bags) open, count, order and
//! decode; their stored type hashes and schema layout are reproduced.

use std::path::PathBuf;

use tendon_bag::dynamic::MessageType;
use tendon_bag::{schema_text, type_hash, Bag, BuiltinSource, ChainSource, MapSource, MessageFilter};

fn bags_dir() -> PathBuf {
    let dir = std::env::var_os("TENDON_ROSBAG2_BAGS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/rosbag2-bags"));
    assert!(dir.join("talker").exists(), "shared rosbag2 bags not found at {}", dir.display());
    dir
}

const BAGS: [&str; 5] = ["talker", "cdr_test", "wbag", "bag_with_topics_and_service_events", "test_bag_for_seek"];

#[test]
fn every_bag_opens_with_metadata_counts() {
    for name in BAGS {
        let bag = Bag::open(&bags_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let info = bag.info();
        let md = bag.metadata().unwrap_or_else(|| panic!("{name}: no metadata"));
        assert_eq!(info.message_count, md.message_count, "{name}");
        for t in &md.topics_with_message_count {
            let got = info
                .topics
                .iter()
                .find(|x| x.name == t.topic_metadata.name)
                .unwrap_or_else(|| panic!("{name}: topic {} missing", t.topic_metadata.name));
            assert_eq!(got.message_count, t.message_count, "{name} {}", t.topic_metadata.name);
        }
        assert!(info.warnings.is_empty(), "{name}: {:?}", info.warnings);
        // Message iteration yields exactly the counted messages.
        let mut n = 0u64;
        for m in bag.messages(&MessageFilter::default()).unwrap_or_else(|e| panic!("{e}")) {
            m.unwrap_or_else(|e| panic!("{name}: {e}"));
            n += 1;
        }
        assert_eq!(n, md.message_count, "{name}");
        let text = info.to_string();
        assert!(text.contains(&format!("Messages:          {}", md.message_count)), "{text}");
    }
}

#[test]
fn metadata_versions_are_4_6_7_8() {
    let mut v: Vec<u32> =
        BAGS.iter().map(|n| Bag::open(&bags_dir().join(n)).ok().and_then(|b| b.metadata().map(|m| m.version)).unwrap_or(0)).collect();
    v.sort_unstable();
    assert_eq!(v, vec![4, 4, 6, 7, 8]);
}

#[test]
fn split_wbag_reads_as_one_time_ordered_stream() {
    let bag = Bag::open(&bags_dir().join("wbag")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bag.info().files.len(), 5);
    let msgs: Vec<_> =
        bag.messages(&MessageFilter::default()).unwrap_or_else(|e| panic!("{e}")).map(|m| m.unwrap_or_else(|e| panic!("{e}"))).collect();
    assert_eq!(msgs.len(), 6074);
    assert!(msgs.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    // The files span 1000..=2998 ns; this test bag's metadata.yaml claims start 2623 and
    // duration 411 (it describes only the last file), so times come from the files.
    assert_eq!(msgs.first().map(|m| m.log_time_ns), Some(1000));
    assert_eq!(msgs.last().map(|m| m.log_time_ns), Some(2998));
    assert_eq!(bag.info().duration_ns, 1998);
    assert_eq!(bag.metadata().map(|m| (m.starting_time_ns, m.duration_ns)), Some((2623, 411)));
    // Topic filter and regex.
    let f = MessageFilter { topics: Some(vec!["AAA".into()]), topic_regex: Some("B+".into()), ..Default::default() };
    let n = bag.messages(&f).unwrap_or_else(|e| panic!("{e}")).count();
    assert_eq!(n, 804 + 742);
    // Start offset: the stream starts at or after start + offset.
    let f = MessageFilter { start_offset_ns: 200, ..Default::default() };
    let first = bag.messages(&f).unwrap_or_else(|e| panic!("{e}")).next();
    assert!(first.is_some_and(|m| m.is_ok_and(|m| m.log_time_ns >= 1000 + 200)));
}

/// Decodes every message of every bag, and re-encodes it to the same bytes (padding aside).
#[test]
fn every_message_decodes_and_reencodes() {
    let mut decoded = 0usize;
    let mut padding_only = 0usize;
    for name in BAGS {
        let bag = Bag::open(&bags_dir().join(name)).unwrap_or_else(|e| panic!("{e}"));
        for m in bag.messages(&MessageFilter::default()).unwrap_or_else(|e| panic!("{e}")) {
            let m = m.unwrap_or_else(|e| panic!("{e}"));
            let (schema, enc) = bag.schema_for(&m.topic).unwrap_or_else(|| panic!("no schema for {}", m.topic));
            assert_eq!(enc, "ros2msg");
            let t = MessageType::from_schema(&m.type_name, schema).unwrap_or_else(|e| panic!("{name} {}: {e}", m.type_name));
            let v = t.decode(&m.data).unwrap_or_else(|e| panic!("{name} {}: {e}", m.topic));
            let back = t.encode(&v.to_json()).unwrap_or_else(|e| panic!("{name} {}: {e}", m.topic));
            // Fast DDS may pad the end to 4 bytes and leave non-zero padding bytes.
            assert!(back.len() <= m.data.len() && m.data.len() - back.len() < 4, "{name} {}: {} vs {}", m.topic, back.len(), m.data.len());
            // Differences may only be padding: Fast DDS leaves stale bytes there (seen in
            // two talker /rosout messages); ours are zero and decode to the same value.
            let diffs: Vec<usize> = (0..back.len()).filter(|&i| back[i] != m.data[i]).collect();
            if !diffs.is_empty() {
                assert!(diffs.iter().all(|&i| back[i] == 0), "{name} {}: non-padding difference", m.topic);
                assert_eq!(t.decode(&back).ok(), Some(v.clone()));
                padding_only += 1;
            }
            decoded += 1;
        }
    }
    assert_eq!(decoded, 20 + 7 + 6074 + 10 + 5);
    // Byte-identical re-encoding except two messages with stale padding bytes.
    assert_eq!(padding_only, 2);
}

#[test]
fn service_event_decodes_request_and_response() {
    let bag = Bag::open(&bags_dir().join("bag_with_topics_and_service_events")).unwrap_or_else(|e| panic!("{e}"));
    let (schema, _) = bag.schema_for("/test_service1/_service_event").unwrap_or_else(|| panic!("schema"));
    let t = MessageType::from_schema("test_msgs/srv/BasicTypes_Event", schema).unwrap_or_else(|e| panic!("{e}"));
    let f = MessageFilter { topics: Some(vec!["/test_service1/_service_event".into()]), ..Default::default() };
    let mut kinds = Vec::new();
    for m in bag.messages(&f).unwrap_or_else(|e| panic!("{e}")) {
        let m = m.unwrap_or_else(|e| panic!("{e}"));
        let v = t.decode(&m.data).unwrap_or_else(|e| panic!("{e}"));
        let info = v.get("info").unwrap_or_else(|| panic!("info"));
        kinds.push(info.get("event_type").cloned());
        let req = v.get("request").unwrap_or_else(|| panic!("request"));
        let resp = v.get("response").unwrap_or_else(|| panic!("response"));
        // Each event carries exactly one of request/response (rosidl: bounded sequence <= 1).
        let len = |x: &tendon_bag::dynamic::Value| match x {
            tendon_bag::dynamic::Value::Array(a) => a.len(),
            _ => 99,
        };
        assert_eq!(len(req) + len(resp), 1, "{}", serde_json::to_string(&v).unwrap_or_default());
    }
    assert_eq!(kinds.len(), 4);
}

/// Individual `.msg` texts from a schema's `MSG:` sections.
fn sections(root: &str, schema: &str) -> MapSource {
    let sep = format!("\n{}\nMSG: ", "=".repeat(80));
    let mut parts = schema.split(&sep);
    let mut src = MapSource::new().with(root, parts.next().unwrap_or(""));
    for p in parts {
        let (name, text) = p.split_once('\n').unwrap_or((p, ""));
        src.insert(name, text);
    }
    src
}

#[test]
fn type_hashes_match_the_bags() {
    let bag = Bag::open(&bags_dir().join("bag_with_topics_and_service_events")).unwrap_or_else(|e| panic!("{e}"));
    let mut checked = 0;
    for t in &bag.info().topics {
        if t.schema.is_empty() {
            continue;
        }
        let defs = sections(&t.type_name, &t.schema);
        let chain = ChainSource::new(vec![&defs, &BuiltinSource]);
        let h = type_hash(&t.type_name, &chain).unwrap_or_else(|e| panic!("{}: {e}", t.type_name));
        assert_eq!(h, t.type_description_hash, "{}", t.type_name);
        checked += 1;
    }
    assert_eq!(checked, 5); // 2 Strings topics, 2 service events, write_split
}

#[test]
fn schema_layout_reproduces_rosbag2() {
    let bag = Bag::open(&bags_dir().join("cdr_test")).unwrap_or_else(|e| panic!("{e}"));
    let (schema, _) = bag.schema_for("/array_topic").unwrap_or_else(|| panic!("schema"));
    assert!(schema.contains("MSG: test_msgs/BasicTypes"));
    let defs = sections("test_msgs/msg/Arrays", schema);
    let rebuilt = schema_text("test_msgs/msg/Arrays", &defs).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rebuilt, schema);
}

/// The talker bag (metadata v4) stores no hashes; these are rosidl's, as computed by the
/// `rosbags` Python package (hash_rihs01) for Jazzy, from the same definitions.
#[test]
fn talker_types_hash_like_rosidl() {
    let bag = Bag::open(&bags_dir().join("talker")).unwrap_or_else(|e| panic!("{e}"));
    for (topic, want) in [
        ("/rosout", "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac"),
        ("/parameter_events", "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204"),
        ("/topic", "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"),
    ] {
        let t = bag.info().topics.iter().find(|t| t.name == topic).unwrap_or_else(|| panic!("{topic}"));
        let defs = sections(&t.type_name, &t.schema);
        assert_eq!(type_hash(&t.type_name, &defs).ok().as_deref(), Some(want), "{topic}");
    }
}
