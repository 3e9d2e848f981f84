fn main() -> std::process::ExitCode {
    tendon_cli::cli::main(std::env::args_os())
}
