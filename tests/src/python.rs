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

/// True when `TENDON_REQUIRE_VENV` is set and not "0" (scripts/test.sh sets it, having built the
/// venv): a test that needs the venv must then fail instead of skipping.
pub fn venv_required() -> bool {
    std::env::var_os("TENDON_REQUIRE_VENV").is_some_and(|v| !v.is_empty() && v != "0")
}

/// For a test that may skip without the venv: the venv's python, or None after printing
/// "skipped: …" — or an error if [`venv_required`].
pub fn venv_python_or_skip(test: &str) -> Result<Option<PathBuf>> {
    match venv_python() {
        Some(py) => Ok(Some(py)),
        None if venv_required() => Err(anyhow::anyhow!(
            "{test}: TENDON_REQUIRE_VENV is set but there is no test venv at {} (run scripts/setup-venv.sh)",
            venv_dir().display()
        )),
        None => {
            eprintln!("{test}: skipped: no test venv at {} (scripts/setup-venv.sh)", venv_dir().display());
            Ok(None)
        }
    }
}

/// Spawns `<venv python> -u <script> <args>` inside `netns` (so rclpy's participant stays inside),
/// logging to `dir` under `name`.
pub fn run_python_in(netns: &Netns, dir: &TestDir, name: &str, script: &Path, args: &[&str]) -> Result<Proc> {
    let py = require_venv_python()?;
    let mut cmd = netns.command(py);
    cmd.arg("-u").arg(script).args(args);
    Proc::spawn(dir, name, cmd)
}
