//! `bag_recorder [--all | --topics T.. | --regex RE] [--exclude RE] [-o DIR] [-b BYTES] [-d S] [--ros-args ..]`:
//! records DDS topics into a rosbag2-layout MCAP bag. See the crate README.

fn main() -> std::process::ExitCode {
    tendon_recorder::record_main(std::env::args().skip(1).collect())
}
