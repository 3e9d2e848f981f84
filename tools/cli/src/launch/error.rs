//! Errors of loading, planning and running a launch. Every variant carries the file and the key path
//! (`launch[1].node.param[0]`) or node it is about, so the message alone locates the problem.

use std::path::PathBuf;

/// Why a launch file could not be loaded or a launch could not be started.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("{}: cannot read file: {source}", file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}:{line}:{column}: malformed YAML: {message}", file.display())]
    Yaml { file: PathBuf, line: usize, column: usize, message: String },

    #[error("{}: {at}: unknown key '{key}' (allowed: {allowed})", file.display())]
    UnknownKey { file: PathBuf, at: String, key: String, allowed: String },

    #[error("{}: {at}: missing required key '{key}'", file.display())]
    MissingKey { file: PathBuf, at: String, key: String },

    #[error("{}: {at}: expected {expected}, found {found}", file.display())]
    WrongType { file: PathBuf, at: String, expected: String, found: String },

    #[error("{}: {at}: invalid {kind} '{value}': {reason}", file.display())]
    InvalidName { file: PathBuf, at: String, kind: &'static str, value: String, reason: String },

    #[error("{}: {at}: invalid value: {reason}", file.display())]
    InvalidValue { file: PathBuf, at: String, reason: String },

    #[error("{}: {second_at}: duplicate node '{fq_name}' (first defined at {first_at})", file.display())]
    DuplicateNode { file: PathBuf, fq_name: String, first_at: String, second_at: String },

    #[error("{}: {at}: unknown launch argument in '$(var {var})' (declared: {declared})", file.display())]
    UnknownVar { file: PathBuf, at: String, var: String, declared: String },

    #[error("{}: {at}: unsupported substitution '{text}' (only '$(var NAME)' is supported)", file.display())]
    UnsupportedSubstitution { file: PathBuf, at: String, text: String },

    #[error("{}: launch argument '{name}' has no default and was not given (pass {name}:=VALUE)", file.display())]
    ArgWithoutValue { file: PathBuf, name: String },

    #[error("{}: unknown launch argument '{name}' given on the command line (declared: {declared})", file.display())]
    UnknownArg { file: PathBuf, name: String, declared: String },

    #[error("unknown node executable '{exec}' for node '{node}' (looked in {} and PATH)", dir.display())]
    UnknownExecutable { exec: String, node: String, dir: PathBuf },

    #[error("unknown node executable '{exec}' for node '{node}' (no executable file at {})", path.display())]
    ExecutableNotFound { exec: String, node: String, path: PathBuf },

    #[error("{}: {at}: params file {} does not exist or cannot be read: {source}", file.display(), params_file.display())]
    ParamsFileRead {
        file: PathBuf,
        at: String,
        params_file: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: {at}: params file {} has no section for node '{fq_name}' (sections: {sections})", file.display(), params_file.display())]
    ParamsFileNoSection { file: PathBuf, at: String, params_file: PathBuf, fq_name: String, sections: String },

    #[error("extra parameter '{param}' names node '{node}', which is not in the launch (nodes: {nodes})")]
    UnknownNodeForParam { node: String, param: String, nodes: String },

    #[error("invalid extra parameter '{param}' for node '{node}': {reason}")]
    InvalidExtraParam { node: String, param: String, reason: String },

    #[error("invalid launch option {option}: {reason}")]
    InvalidOption { option: &'static str, reason: String },

    #[error("cannot create the launch's private directory: {0}")]
    TempDir(#[source] std::io::Error),

    #[error("cannot write params file {} for node '{node}': {source}", path.display())]
    WriteParams {
        node: String,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("cannot serialise the parameters of node '{node}': {message}")]
    SerialiseParams { node: String, message: String },

    #[error("cannot open log file {}: {source}", path.display())]
    LogFile {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("cannot start node '{node}' ({}): {source}", exe.display())]
    Spawn {
        node: String,
        exe: PathBuf,
        #[source]
        source: std::io::Error,
    },
}
