//! The `tendon` command-line tool. `main.rs` only calls [`cli::main`]; each subcommand's logic is
//! a library module (or its own crate: `tendon launch` is `tendon-launch`, `tendon experiment` is
//! `tendon-experiments`) so tests and other subcommands can call it.

pub mod bag;
pub mod cli;
pub mod gap;
pub mod ros;
