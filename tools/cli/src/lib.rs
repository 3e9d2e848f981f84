//! The `tendon` command-line tool. `main.rs` only calls [`cli::main`]; each subcommand's logic is
//! a library module so tests and other subcommands (a later `tendon experiment`) can call it.

pub mod bag;
pub mod cli;
pub mod experiment;
pub mod gap;
pub mod launch;
pub mod ros;
