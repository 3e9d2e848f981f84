//! `bag_player <bag> [--rate R] [--loop] [--topics T..] [--clock [HZ]] ... [--ros-args ..]`:
//! republishes a bag with its original timing and QoS. See the crate README.

fn main() -> std::process::ExitCode {
    tendon_recorder::play_main(std::env::args().skip(1).collect())
}
