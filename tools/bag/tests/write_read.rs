//! Write a bag, read it back: counts, order, bytes, schema layout, hashes, splitting.

mod common;

use common::{defs, shared_bags, string_cdr, tmp};
use tendon_bag::dynamic::MessageType;
use tendon_bag::{schema_text, Bag, BagError, BagWriter, FileState, MapSource, MessageFilter, QosProfileDesc, TopicInfo, WriterOptions};

#[test]
fn round_trip_counts_order_bytes() {
    let dir = tmp();
    let bag_dir = dir.path().join("rt");
    let d = defs();
    let mut w = BagWriter::create(&bag_dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let s = w.add_topic(&TopicInfo::new("/chatter", "std_msgs/msg/String"), &d).unwrap_or_else(|e| panic!("{e}"));
    let h = w.add_topic(&TopicInfo::new("/stamp", "std_msgs/Header"), &d).unwrap_or_else(|e| panic!("{e}"));
    let mut sea_info = TopicInfo::new("/sea/state", "tendon_msgs/msg/SeaState");
    sea_info.offered_qos_profiles = vec![QosProfileDesc { reliability: 2, depth: 1, ..Default::default() }];
    let sea = w.add_topic(&sea_info, &d).unwrap_or_else(|e| panic!("{e}"));
    let sea_t = MessageType::from_schema(
        "tendon_msgs/msg/SeaState",
        &schema_text("tendon_msgs/msg/SeaState", &d).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let hdr_t = MessageType::from_schema("std_msgs/msg/Header", &schema_text("std_msgs/msg/Header", &d).unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut written = Vec::new();
    for i in 0..300u64 {
        let t = 1_700_000_000_000_000_000 + i * 1_000_000; // 1 kHz
        let (ch, data) = match i % 3 {
            0 => (s, string_cdr(20 + (i as usize % 50), b'a' + (i % 26) as u8)),
            1 => (
                h,
                hdr_t
                    .encode_yaml(&format!("{{stamp: {{sec: {}, nanosec: {}}}, frame_id: base}}", i, i * 7))
                    .unwrap_or_else(|e| panic!("{e}")),
            ),
            _ => (
                sea,
                sea_t
                    .encode_yaml(&format!(
                        "{{motor_angle_rad: {}, spring_deflection_m: -0.001, temperatures_c: [30, 31, 32.5], fault_codes: [{}], mode: 1, saturated: true}}",
                        i as f64 * 0.01,
                        i
                    ))
                    .unwrap_or_else(|e| panic!("{e}")),
            ),
        };
        w.write(ch, t, t - 1000, &data, i as u32).unwrap_or_else(|e| panic!("{e}"));
        written.push((ch, t, data));
    }
    let md = w.finish().unwrap_or_else(|e| panic!("{e}"));
    let again = w.finish().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(md, again, "finish is idempotent");
    assert_eq!(md.message_count, 300);
    assert!(w.counts().iter().all(|c| c.given == 100 && c.written == 100));
    drop(w);

    assert!(bag_dir.join("rt_0.mcap").exists());
    let bag = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    let info = bag.info();
    assert_eq!(info.metadata_version, Some(9));
    assert_eq!(info.message_count, 300);
    assert_eq!(info.duration_ns, 299_000_000);
    assert!(info.warnings.is_empty(), "{:?}", info.warnings);
    assert_eq!(info.files[0].state, FileState::Indexed);
    assert_eq!(info.files[0].chunk_compression, vec!["zstd".to_string()]);
    assert!(info.files[0].library.starts_with("tendon-bag/"));
    let sea_topic = info.topics.iter().find(|t| t.name == "/sea/state").unwrap_or_else(|| panic!("sea"));
    assert_eq!(sea_topic.offered_qos_profiles[0].reliability, 2);
    assert_eq!(sea_topic.type_name, "tendon_msgs/msg/SeaState");
    let chatter = info.topics.iter().find(|t| t.name == "/chatter").unwrap_or_else(|| panic!("chatter"));
    assert_eq!(chatter.type_description_hash, "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18");
    assert_eq!(chatter.message_count, 100);

    let read: Vec<_> =
        bag.messages(&MessageFilter::default()).unwrap_or_else(|e| panic!("{e}")).map(|m| m.unwrap_or_else(|e| panic!("{e}"))).collect();
    assert_eq!(read.len(), 300);
    for (m, (ch, t, data)) in read.iter().zip(&written) {
        assert_eq!(m.log_time_ns, *t);
        assert_eq!(m.publish_time_ns, *t - 1000);
        assert_eq!(&m.data, data);
        let want_topic = match ch.0 {
            1 => "/chatter",
            2 => "/stamp",
            _ => "/sea/state",
        };
        assert_eq!(&*m.topic, want_topic);
    }
    // Dynamic decode of what we wrote.
    let last_sea = read.iter().rev().find(|m| &*m.topic == "/sea/state").unwrap_or_else(|| panic!("no sea"));
    let v = sea_t.decode(&last_sea.data).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v.get("fault_codes"), Some(&tendon_bag::dynamic::Value::Array(vec![tendon_bag::dynamic::Value::Int(299)])));
    assert_eq!(v.get("header").and_then(|h| h.get("frame_id")), Some(&tendon_bag::dynamic::Value::String(String::new())));
}

#[test]
fn schema_text_layout_is_rosbag2s() {
    let d = defs();
    let got = schema_text("tendon_msgs/msg/SeaState", &d).unwrap_or_else(|e| panic!("{e}"));
    let sep = format!("\n{}\nMSG: ", "=".repeat(80));
    let want = format!("{}{sep}std_msgs/Header\n{}{sep}builtin_interfaces/Time\n{}", common::SEA_STATE, common::HEADER, common::TIME);
    assert_eq!(got, want);
}

/// A type present in a real rosbag2 bag, written by us, has byte-identical schema data.
#[test]
fn written_schema_equals_real_bag_schema() {
    let real = Bag::open(&shared_bags().join("cdr_test")).unwrap_or_else(|e| panic!("{e}"));
    let (schema, _) = real.schema_for("/array_topic").unwrap_or_else(|| panic!("schema"));
    let sep = format!("\n{}\nMSG: ", "=".repeat(80));
    let mut parts = schema.split(&sep);
    let mut src = MapSource::new().with("test_msgs/msg/Arrays", parts.next().unwrap_or(""));
    for p in parts {
        let (n, t) = p.split_once('\n').unwrap_or((p, ""));
        src.insert(n, t);
    }
    let dir = tmp();
    let bag_dir = dir.path().join("arrays");
    let mut w = BagWriter::create(&bag_dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    w.add_topic(&TopicInfo::new("/array_topic", "test_msgs/msg/Arrays"), &src).unwrap_or_else(|e| panic!("{e}"));
    w.finish().unwrap_or_else(|e| panic!("{e}"));
    let ours = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ours.schema_for("/array_topic").map(|s| s.0), Some(schema));
}

#[test]
fn splits_by_duration_into_complete_files() {
    let dir = tmp();
    let bag_dir = dir.path().join("split");
    let opts = WriterOptions { max_bag_duration_s: Some(0.25), ..Default::default() };
    let d = defs();
    let mut w = BagWriter::create(&bag_dir, opts).unwrap_or_else(|e| panic!("{e}"));
    let a = w.add_topic(&TopicInfo::new("/a", "std_msgs/String"), &d).unwrap_or_else(|e| panic!("{e}"));
    let b = w.add_topic(&TopicInfo::new("/b", "std_msgs/String"), &d).unwrap_or_else(|e| panic!("{e}"));
    for i in 0..1000u64 {
        let ch = if i % 2 == 0 { a } else { b };
        w.write(ch, i * 1_000_000, i * 1_000_000, &string_cdr(100, b'x'), 0).unwrap_or_else(|e| panic!("{e}"));
    }
    let md = w.finish().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(md.relative_file_paths, vec!["split_0.mcap", "split_1.mcap", "split_2.mcap", "split_3.mcap"]);
    assert_eq!(md.files.iter().map(|f| f.message_count).collect::<Vec<_>>(), vec![250, 250, 250, 250]);
    assert_eq!(md.files[1].starting_time_ns, 250_000_000);
    // Each file is a complete MCAP with its own schemas/channels.
    for f in &md.files {
        let one = Bag::open(&bag_dir.join(&f.path)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(one.info().message_count, 250);
        assert_eq!(one.info().topics.len(), 2);
        assert_eq!(one.info().files[0].state, FileState::Indexed);
    }
    let bag = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    let times: Vec<u64> = bag
        .messages(&MessageFilter::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .map(|m| m.map(|m| m.log_time_ns).unwrap_or(u64::MAX))
        .collect();
    assert_eq!(times, (0..1000u64).map(|i| i * 1_000_000).collect::<Vec<_>>());
}

#[test]
fn splits_by_size() {
    let dir = tmp();
    let bag_dir = dir.path().join("bysize");
    let opts = WriterOptions {
        max_bag_size_bytes: Some(64 * 1024),
        compression: tendon_bag::ChunkCompression::None,
        chunk_size_bytes: 8 * 1024,
        ..Default::default()
    };
    let d = defs();
    let mut w = BagWriter::create(&bag_dir, opts).unwrap_or_else(|e| panic!("{e}"));
    let a = w.add_topic(&TopicInfo::new("/a", "std_msgs/String"), &d).unwrap_or_else(|e| panic!("{e}"));
    for i in 0..5000u64 {
        w.write(a, i * 1000, i * 1000, &string_cdr(100, b'y'), 0).unwrap_or_else(|e| panic!("{e}"));
    }
    let md = w.finish().unwrap_or_else(|e| panic!("{e}"));
    // 5000 × ~140 B ≈ 700 KB uncompressed → about 10 files of ≥ 64 KiB.
    assert!(md.files.len() >= 8 && md.files.len() <= 12, "{} files", md.files.len());
    assert_eq!(md.files.iter().map(|f| f.message_count).sum::<u64>(), 5000);
    let bag = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bag.messages(&MessageFilter::default()).map(|m| m.count()).unwrap_or(0), 5000);
}

#[test]
fn drop_finishes_and_errors_carry_data() {
    let dir = tmp();
    let bag_dir = dir.path().join("dropped");
    let d = defs();
    {
        let mut w = BagWriter::create(&bag_dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let a = w.add_topic(&TopicInfo::new("/a", "std_msgs/String"), &d).unwrap_or_else(|e| panic!("{e}"));
        w.write(a, 5, 5, &string_cdr(12, b'z'), 0).unwrap_or_else(|e| panic!("{e}"));
        match w.add_topic(&TopicInfo::new("/b", "other_msgs/Missing"), &d) {
            Err(BagError::Definition { topic, source }) => {
                assert_eq!(topic, "/b");
                assert!(source.to_string().contains("other_msgs/msg/Missing"), "{source}");
            }
            other => panic!("expected Definition error, got {other:?}"),
        }
        match w.add_topic(&TopicInfo::new("/a", "std_msgs/Header"), &d) {
            Err(BagError::TopicTypeConflict { existing, .. }) => {
                assert_eq!(existing, "std_msgs/msg/String")
            }
            other => panic!("expected conflict, got {other:?}"),
        }
    }
    let bag = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bag.metadata().map(|m| m.message_count), Some(1));
    match BagWriter::create(&bag_dir, WriterOptions::default()) {
        Err(BagError::DirNotEmpty { path }) => assert_eq!(path, bag_dir),
        other => panic!("expected DirNotEmpty, got {other:?}"),
    }
}

#[test]
fn single_file_and_folder_without_metadata_open() {
    let dir = tmp();
    let bag_dir = dir.path().join("nometa");
    let d = defs();
    let mut w = BagWriter::create(&bag_dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let a = w.add_topic(&TopicInfo::new("/a", "std_msgs/String"), &d).unwrap_or_else(|e| panic!("{e}"));
    for i in 0..10 {
        w.write(a, i, i, &string_cdr(20, b'q'), 0).unwrap_or_else(|e| panic!("{e}"));
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
    std::fs::remove_file(bag_dir.join("metadata.yaml")).unwrap_or_else(|e| panic!("{e}"));
    let bag = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bag.info().message_count, 10);
    assert!(bag.info().warnings.iter().any(|w| w.contains("no metadata.yaml")));
    let single = Bag::open(&bag_dir.join("nometa_0.mcap")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(single.info().message_count, 10);
    assert!(single.info().warnings.is_empty());
}

/// `DirSource` reads an install's share layout; a service-event topic gets the `.srv` text as
/// schema (as rosbag2 stored it) and rosidl's event-type hash.
#[test]
fn dir_source_and_service_event_topic() {
    let real = Bag::open(&shared_bags().join("bag_with_topics_and_service_events")).unwrap_or_else(|e| panic!("{e}"));
    let ev = real.info().topics.iter().find(|t| t.name == "/test_service1/_service_event").unwrap_or_else(|| panic!("event topic")).clone();
    let share = tmp();
    std::fs::create_dir_all(share.path().join("test_msgs/srv")).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(share.path().join("test_msgs/srv/BasicTypes.srv"), &ev.schema).unwrap_or_else(|e| panic!("{e}"));
    let dir_src = tendon_bag::DirSource::new([share.path()]);
    let chain = tendon_bag::ChainSource::new(vec![&dir_src, &tendon_bag::BuiltinSource]);
    let dir = tmp();
    let bag_dir = dir.path().join("srv");
    let mut w = BagWriter::create(&bag_dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    w.add_topic(&TopicInfo::new(&ev.name, "test_msgs/srv/BasicTypes_Event"), &chain).unwrap_or_else(|e| panic!("{e}"));
    w.finish().unwrap_or_else(|e| panic!("{e}"));
    let ours = Bag::open(&bag_dir).unwrap_or_else(|e| panic!("{e}"));
    let t = &ours.info().topics[0];
    assert_eq!(t.schema, ev.schema);
    assert_eq!(t.type_description_hash, ev.type_description_hash);
    assert_eq!(t.type_description_hash, "RIHS01_5b9988a4805a06ae22dff12903a774ccda710e9514926b826ffc884e3a9a982e");
}
