//! A Tendon bag as the measured record (no DDS: the bag is written here with tendon-bag, the real
//! `tendon_msgs` SeaState/SeaCommand definitions, stamps on the 1 kHz grid): the model's `bag:`
//! mapping reads back exactly the samples written; a topic or field the bag lacks is named.
//! The stack version (plant node → recorder → `tendon gap`) is tests/tests/gap_stack.rs.

mod common;
use common::*;
use tendon_bag::dynamic::MessageType;
use tendon_bag::{schema_text, BagWriter, MapSource, TopicInfo, WriterOptions};
use tendon_gap::{ModelFile, Record};

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";

fn msg(name: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../msgs/msg/{name}.msg"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Writes `rec` (SEA: u, x1, f_a) as /sea/command and /sea/state; `with_command` false leaves the
/// command topic out.
fn write_bag(dir: &std::path::Path, rec: &Record, with_command: bool) {
    let defs = MapSource::new()
        .with("builtin_interfaces/msg/Time", TIME)
        .with("std_msgs/msg/Header", HEADER)
        .with("tendon_msgs/msg/SeaState", &msg("SeaState"))
        .with("tendon_msgs/msg/SeaCommand", &msg("SeaCommand"));
    let ty =
        |n: &str| MessageType::from_schema(n, &schema_text(n, &defs).unwrap_or_else(|e| panic!("{e}"))).unwrap_or_else(|e| panic!("{e}"));
    let (st, ct) = (ty("tendon_msgs/msg/SeaState"), ty("tendon_msgs/msg/SeaCommand"));
    let mut w = BagWriter::create(dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let sc = w.add_topic(&TopicInfo::new("/sea/state", "tendon_msgs/msg/SeaState"), &defs).unwrap_or_else(|e| panic!("{e}"));
    let cc = with_command
        .then(|| w.add_topic(&TopicInfo::new("/sea/command", "tendon_msgs/msg/SeaCommand"), &defs).unwrap_or_else(|e| panic!("{e}")));
    for k in 0..rec.len() {
        let ns = (rec.time[k] * 1e9).round() as u64;
        let stamp = format!("{{stamp: {{sec: {}, nanosec: {}}}, frame_id: knee}}", ns / 1_000_000_000, ns % 1_000_000_000);
        let s = st
            .encode_yaml(&format!(
                "{{header: {stamp}, joint: knee, motor_position_m: {:?}, force_n: {:?}}}",
                rec.outputs[0][k], rec.outputs[1][k]
            ))
            .unwrap_or_else(|e| panic!("{e}"));
        // Log time = wall arrival (made up, late by 0.3 ms): the header stamp is what counts.
        w.write(sc, ns + 300_000, ns, &s, k as u32).unwrap_or_else(|e| panic!("{e}"));
        if let Some(cc) = cc {
            let c = ct
                .encode_yaml(&format!("{{header: {stamp}, joint: knee, motor_command_v: {:?}}}", rec.inputs[0][k]))
                .unwrap_or_else(|e| panic!("{e}"));
            w.write(cc, ns + 400_000, ns, &c, k as u32).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
}

fn truth() -> Record {
    let mut r = sea_truth(&[], &[1.0], 7);
    let n = 2000;
    r.time.truncate(n);
    r.inputs[0].truncate(n);
    for o in &mut r.outputs {
        o.truncate(n);
    }
    r
}

#[test]
fn a_tendon_bag_reads_back_the_samples_written() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let rec = truth();
    let bag = dir.path().join("run");
    write_bag(&bag, &rec, true);
    let got = Record::load(&sea_model(), &bag).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(got.len(), rec.len());
    for k in 0..rec.len() {
        assert!((got.time[k] - rec.time[k]).abs() < 1e-9, "t[{k}] {} vs {}", got.time[k], rec.time[k]);
    }
    assert_eq!(got.inputs, rec.inputs, "u");
    assert_eq!(got.outputs, rec.outputs, "x1, f_a");
}

#[test]
fn a_bag_without_a_mapped_topic_or_field_is_named() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let rec = truth();
    let bag = dir.path().join("no_command");
    write_bag(&bag, &rec, false);
    let e = Record::load(&sea_model(), &bag).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("topic `/sea/command` is not in the bag") && e.contains("/sea/state"), "{e}");

    let full = dir.path().join("full");
    write_bag(&full, &rec, true);
    let text = std::fs::read_to_string(models_dir().join("sea_bench.yaml")).unwrap_or_else(|e| panic!("{e}"));
    let bad = ModelFile::from_yaml(&text.replace("field: force_n", "field: load_n"), "bad.yaml").unwrap_or_else(|e| panic!("{e}"));
    let e = Record::load(&bad, &full).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("`/sea/state` has no numeric field `load_n`"), "{e}");
}
