//! The test venv with real ROS 2 (rclpy from PyPI, plus `tendon_msgs` built into it) made by
//! `scripts/setup-venv.sh`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::{Netns, Proc, TestDir};

/// The venv: `TENDON_VENV` if set, else `<repo>/.venv`.
pub fn venv_dir() -> PathBuf {
    std::env::var_os("TENDON_VENV").map(PathBuf::from).unwrap_or_else(|| crate::repo_root().join(".venv"))
}

/// The venv's python, if `scripts/setup-venv.sh` has built `tendon_msgs` into it (its stamp file).
pub fn venv_python() -> Option<PathBuf> {
    let dir = venv_dir();
    let py = dir.join("bin").join("python3");
    (py.is_file() && dir.join(".tendon-msgs.stamp").is_file()).then_some(py)
}

/// Like [`venv_python`], with an error saying how to make the venv.
pub fn require_venv_python() -> Result<PathBuf> {
    venv_python().with_context(|| format!("no test venv at {} (run scripts/setup-venv.sh)", venv_dir().display()))
}

/// Spawns `<venv python> -u <script> <args>` inside `netns` (so rclpy's participant stays inside),
/// logging to `dir` under `name`.
pub fn run_python_in(netns: &Netns, dir: &TestDir, name: &str, script: &Path, args: &[&str]) -> Result<Proc> {
    let py = require_venv_python()?;
    let mut cmd = netns.command(py);
    cmd.arg("-u").arg(script).args(args);
    Proc::spawn(dir, name, cmd)
}
