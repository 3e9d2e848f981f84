//! Paths of the workspace's binaries in the target dir this test was built into.
//!
//! The test command (`scripts/test.sh`) runs `cargo build --release --workspace --bins --tests` before
//! `cargo test --release`, so normally nothing is built here. When a binary is missing (a
//! developer ran `cargo test -p tendon-tests` alone), the first [`bin`] call in the process builds
//! all workspace binaries with the same profile, once, under a file lock.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use anyhow::{bail, Context, Result};

/// `target/<profile>/`: the directory holding the binaries, derived from the running test
/// executable (`target/<profile>/deps/<test>-<hash>`).
pub fn profile_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("current_exe")?;
    let mut dir = exe.parent().context("test executable has no parent dir")?.to_path_buf();
    if dir.file_name().is_some_and(|n| n == "deps") {
        dir.pop();
    }
    Ok(dir)
}

/// The target dir (`CARGO_TARGET_DIR` of the build that made this test).
pub fn target_dir() -> Result<PathBuf> {
    let p = profile_dir()?;
    Ok(p.parent().context("profile dir has no parent")?.to_path_buf())
}

/// Cargo profile name for a `target/<dir>` name (`debug` is the `dev` profile).
pub fn profile_name(profile_dir: &Path) -> String {
    match profile_dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") | None => "dev".to_owned(),
        Some(other) => other.to_owned(),
    }
}

/// The workspace root (parent of this crate).
pub fn repo_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

static BUILT: OnceLock<Result<(), String>> = OnceLock::new();

fn build_bins(profile_dir: &Path) -> Result<()> {
    let target = profile_dir.parent().context("profile dir has no parent")?;
    std::fs::create_dir_all(target)?;
    // Several test processes may miss a binary at once: one builds, the others wait and then find
    // cargo's no-op.
    let lock = File::create(target.join(".tendon-tests-build.lock"))?;
    lock.lock().context("locking the binary build")?;
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let profile = profile_name(profile_dir);
    eprintln!("tendon-tests: building workspace binaries (--profile {profile}) into {}", target.display());
    let status = Command::new(&cargo)
        // --tests too: the same feature unification as `cargo test`, so neither build undoes the other.
        .args(["build", "--bins", "--tests", "--workspace", "--profile", &profile])
        .env("CARGO_TARGET_DIR", target)
        .current_dir(repo_root())
        .status()
        .with_context(|| format!("running {cargo:?} build"))?;
    if !status.success() {
        bail!("cargo build --bins --tests --profile {profile} failed: {status}");
    }
    Ok(())
}

/// Path of workspace binary `name`, building the binaries first if it is missing.
pub fn try_bin(name: &str) -> Result<PathBuf> {
    let dir = profile_dir()?;
    let path = dir.join(name);
    if path.is_file() {
        return Ok(path);
    }
    if std::env::var_os("TENDON_TESTS_NO_BUILD").is_some() {
        bail!("{} missing and TENDON_TESTS_NO_BUILD is set", path.display());
    }
    BUILT.get_or_init(|| build_bins(&dir).map_err(|e| format!("{e:#}"))).clone().map_err(anyhow::Error::msg)?;
    if !path.is_file() {
        bail!("{} still missing after building the workspace binaries: no such [[bin]]?", path.display());
    }
    Ok(path)
}

/// Like [`try_bin`], panicking with the reason (for test bodies).
pub fn bin(name: &str) -> PathBuf {
    match try_bin(name) {
        Ok(p) => p,
        Err(e) => panic!("binary {name}: {e:#}"),
    }
}
