//! `tendon bag record|info|recover|play`. `info` and `recover` are offline (tendon_bag);
//! `record` and `play` run the recorder/player of `tendon-recorder` in this process, taking the
//! same flags as the `bag_recorder` / `bag_player` binaries (and `--ros-args ...`).
//!
//! Exit codes: 0 success; 1 the bag could not be read/written/played; 2 bad command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Subcommand};

/// `tendon bag ...`.
#[derive(Debug, Subcommand)]
pub enum BagCmd {
    /// Record topics into a bag (`tendon bag record --help` for the flags; stop with Ctrl-C).
    #[command(disable_help_flag = true)]
    Record(PassThrough),
    /// Print a bag's files, duration, topics, types and counts (like `ros2 bag info`).
    Info(InfoArgs),
    /// Rewrite damaged/unfinished .mcap files from their readable chunks; rewrite metadata.yaml.
    Recover(RecoverArgs),
    /// Republish a bag with its original timing and QoS (`tendon bag play --help` for the flags).
    #[command(disable_help_flag = true)]
    Play(PassThrough),
}

/// Arguments handed unchanged to the recorder/player.
#[derive(Debug, Args)]
pub struct PassThrough {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, value_name = "ARGS")]
    pub args: Vec<String>,
}

/// `tendon bag info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Bag folder or .mcap file.
    pub bag: PathBuf,
    /// Also print each topic's offered QoS and type hash, and each file's state.
    #[arg(long, short)]
    pub verbose: bool,
}

/// `tendon bag recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// Bag folder.
    pub bag: PathBuf,
}

/// Runs a `bag` subcommand.
pub fn run(cmd: BagCmd) -> ExitCode {
    match cmd {
        BagCmd::Record(p) => tendon_recorder::record_main_named(p.args, "tendon bag record"),
        BagCmd::Play(p) => tendon_recorder::play_main_named(p.args, "tendon bag play"),
        BagCmd::Info(a) => info(&a),
        BagCmd::Recover(a) => recover(&a),
    }
}

fn info(a: &InfoArgs) -> ExitCode {
    let bag = match tendon_bag::Bag::open(&a.bag) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("tendon bag info: error: {e}");
            return ExitCode::from(1);
        }
    };
    let info = bag.info();
    print!("{info}");
    if a.verbose {
        println!();
        for t in &info.topics {
            println!(
                "{} [{}] hash {}",
                t.name,
                t.type_name,
                if t.type_description_hash.is_empty() { "-" } else { &t.type_description_hash }
            );
            for q in &t.offered_qos_profiles {
                println!(
                    "    offered: history {} depth {} reliability {} durability {} liveliness {}",
                    q.history, q.depth, q.reliability, q.durability, q.liveliness
                );
            }
        }
        for f in &info.files {
            println!("file {}: {} messages, {:?}", f.path.display(), f.message_count, f.state);
        }
    }
    for w in &info.warnings {
        eprintln!("tendon bag info: warning: {w}");
    }
    ExitCode::SUCCESS
}

fn recover(a: &RecoverArgs) -> ExitCode {
    match tendon_bag::recover(&a.bag) {
        Ok(r) => {
            for f in &r.files {
                let what = match &f.outcome {
                    tendon_bag::FileOutcome::Intact => "intact".to_string(),
                    tendon_bag::FileOutcome::Rewritten { damaged_copy } => {
                        format!("rewritten (damaged original kept as {})", damaged_copy.display())
                    }
                    tendon_bag::FileOutcome::Unrecoverable => "unrecoverable".to_string(),
                };
                println!(
                    "{}: {what}: {} messages recovered, {} bytes unreadable, {} chunks lost",
                    f.path.display(),
                    f.messages_recovered,
                    f.bytes_unreadable,
                    f.chunks_lost
                );
            }
            let expected = r.messages_expected.map_or(String::new(), |e| format!(" (metadata.yaml said {e})"));
            println!(
                "recovered {} messages{expected}; metadata.yaml {}",
                r.messages_recovered,
                if r.metadata_rewritten { "rewritten" } else { "unchanged" }
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("tendon bag recover: error: {e}");
            ExitCode::from(1)
        }
    }
}
