//! Bag recording and replay over DDS: the `bag_recorder` node (discovery-driven raw CDR capture
//! into [`tendon_bag::BagWriter`]) and the player (`tendon bag play`). See README.md.

pub mod defs;
pub mod play;
pub mod record;

use std::process::ExitCode;

use clap::Parser;
use tendon_runtime::{args::RosArgs, Runtime};

pub use play::{PlayArgs, PlayControl, PlaySummary};
pub use record::{RecordArgs, RecordSummary, RecorderParams};

#[derive(Debug, Parser)]
#[command(name = "bag_recorder", about = "Record DDS topics into a rosbag2-layout MCAP bag")]
struct RecordCli {
    #[command(flatten)]
    args: RecordArgs,
}

#[derive(Debug, Parser)]
#[command(name = "bag_player", about = "Republish a bag with its original timing and QoS")]
struct PlayCli {
    #[command(flatten)]
    args: PlayArgs,
}

fn split_ros_args(args: Vec<String>, prog: &str) -> Result<(RosArgs, Vec<String>), ExitCode> {
    match RosArgs::parse(args) {
        Ok(r) => {
            let mut own = vec![prog.to_string()];
            own.extend(r.node_args.iter().cloned());
            Ok((r, own))
        }
        Err(e) => {
            eprintln!("{prog}: error: {e}");
            Err(ExitCode::from(2))
        }
    }
}

/// `bag_recorder` / `tendon bag record`: `args` without the program name. Exit 0 on a clean
/// stop (SIGINT), 2 on bad arguments, 1 on a failure (unwritable output, DDS error).
pub fn record_main(args: Vec<String>) -> ExitCode {
    record_main_named(args, "bag_recorder")
}

/// As [`record_main`], naming the command `prog` in help and errors.
pub fn record_main_named(args: Vec<String>, prog: &str) -> ExitCode {
    let (ros, own) = match split_ros_args(args, prog) {
        Ok(x) => x,
        Err(c) => return c,
    };
    let cli = match RecordCli::try_parse_from(&own) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    if let Err(e) = record::Selection::from_args(&cli.args) {
        eprintln!("{prog}: error: {e:#}");
        return ExitCode::from(2);
    }
    let mut rt = match Runtime::<RecorderParams>::new("bag_recorder", ros) {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{prog}: error: {e}");
            return ExitCode::from(1);
        }
    };
    match record::run(&mut rt, &cli.args) {
        Ok(s) => {
            rt.summary(&s.to_json());
            ExitCode::SUCCESS
        }
        Err(e) => {
            rt.error(&format!("{e:#}"));
            eprintln!("{prog}: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// `bag_player` / `tendon bag play`. Exit 0 after playing, 2 on bad arguments, 1 when the bag
/// cannot be opened or played.
pub fn play_main(args: Vec<String>) -> ExitCode {
    play_main_named(args, "bag_player")
}

/// As [`play_main`], naming the command `prog`.
pub fn play_main_named(args: Vec<String>, prog: &str) -> ExitCode {
    let (ros, own) = match split_ros_args(args, prog) {
        Ok(x) => x,
        Err(c) => return c,
    };
    let cli = match PlayCli::try_parse_from(&own) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    // Open the bag before joining DDS, so a bad path fails fast and clearly.
    if let Err(e) = tendon_bag::Bag::open(&cli.args.bag) {
        eprintln!("{prog}: error: cannot open bag {}: {e}", cli.args.bag.display());
        return ExitCode::from(1);
    }
    let mut rt = match Runtime::<RecorderParams>::new("bag_player", ros) {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{prog}: error: {e}");
            return ExitCode::from(1);
        }
    };
    let ctl = PlayControl::default();
    match play::run(&mut rt, &cli.args, &ctl) {
        Ok(s) => {
            rt.summary(&serde_json::to_value(&s).unwrap_or_default());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{prog}: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
