//! Writes a small sample bag (for checking it with other readers): `write_sample <bag_dir>`.
use tendon_bag::{BagWriter, MapSource, TopicInfo, WriterOptions};

const STRING: &str = "string data\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const SEA: &str = "std_msgs/Header header\nfloat64 motor_angle_rad\nfloat32[3] temperatures_c\nint32[] fault_codes\nbool saturated\n";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: write_sample <bag_dir>")?;
    let defs = MapSource::new()
        .with("std_msgs/msg/String", STRING)
        .with("builtin_interfaces/msg/Time", TIME)
        .with("std_msgs/msg/Header", HEADER)
        .with("tendon_msgs/msg/SeaState", SEA);
    let mut w = BagWriter::create(std::path::Path::new(&dir), WriterOptions::default())?;
    let s = w.add_topic(&TopicInfo::new("/chatter", "std_msgs/msg/String"), &defs)?;
    let sea = w.add_topic(&TopicInfo::new("/sea/state", "tendon_msgs/msg/SeaState"), &defs)?;
    let sea_t = tendon_bag::dynamic::MessageType::from_schema(
        "tendon_msgs/msg/SeaState",
        &tendon_bag::schema_text("tendon_msgs/msg/SeaState", &defs)?,
    )?;
    let str_t = tendon_bag::dynamic::MessageType::from_schema("std_msgs/msg/String", STRING)?;
    for i in 0..100u64 {
        let t = 1_700_000_000_000_000_000 + i * 10_000_000;
        w.write(s, t, t, &str_t.encode_yaml(&format!("{{data: 'hello {i}'}}"))?, i as u32)?;
        let y = format!("{{header: {{stamp: {{sec: {i}, nanosec: 5}}, frame_id: leg}}, motor_angle_rad: {}, temperatures_c: [1, 2, 3], fault_codes: [{i}, 7], saturated: true}}", i as f64 * 0.5);
        w.write(sea, t + 1, t + 1, &sea_t.encode_yaml(&y)?, i as u32)?;
    }
    let md = w.finish()?;
    println!("wrote {} messages to {dir}", md.message_count);
    Ok(())
}
