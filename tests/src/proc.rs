//! Child processes with their output in files, bounded waits, and log tails in every error, so a
//! failing multi-process test explains itself in a CI log.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

/// Lines of each log shown in error messages and on a panicking drop.
pub const TAIL_LINES: usize = 40;

/// Polls `cond` every `poll` until it returns true; errors after `timeout`.
pub fn wait_until(timeout: Duration, poll: Duration, mut cond: impl FnMut() -> bool) -> Result<()> {
    let start = Instant::now();
    loop {
        if cond() {
            return Ok(());
        }
        if start.elapsed() >= timeout {
            bail!("condition not met within {:.3} s", timeout.as_secs_f64());
        }
        std::thread::sleep(poll.min(timeout.saturating_sub(start.elapsed())));
    }
}

static NEXT_DIR: AtomicU32 = AtomicU32::new(0);

/// A per-test directory for process logs and scratch files.
///
/// Lives under `<target>/tendon-test-logs/` (so it is git-ignored and easy to find after a CI
/// run). Removed on drop when the test passes; kept, and its path printed, when the thread is
/// panicking, when [`TestDir::keep`] was called, or when `TENDON_KEEP_LOGS=1`.
#[derive(Debug)]
pub struct TestDir {
    path: PathBuf,
    keep: bool,
}

impl TestDir {
    /// Creates `<target>/tendon-test-logs/<name>-<pid>-<n>/`.
    pub fn new(name: &str) -> Result<TestDir> {
        let base =
            crate::bins::target_dir().map(|t| t.join("tendon-test-logs")).unwrap_or_else(|_| std::env::temp_dir().join("tendon-test-logs"));
        let n = NEXT_DIR.fetch_add(1, Ordering::Relaxed);
        let safe: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '-' }).collect();
        let path = base.join(format!("{safe}-{}-{n}", std::process::id()));
        if path.exists() {
            fs::remove_dir_all(&path).with_context(|| format!("clearing {}", path.display()))?;
        }
        fs::create_dir_all(&path).with_context(|| format!("creating {}", path.display()))?;
        let keep = std::env::var_os("TENDON_KEEP_LOGS").is_some_and(|v| v == "1");
        Ok(TestDir { path, keep })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Keep the directory after the test.
    pub fn keep(&mut self) {
        self.keep = true;
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if self.keep || std::thread::panicking() {
            eprintln!("tendon-tests: logs kept in {}", self.path.display());
        } else {
            let _ = fs::remove_dir_all(&self.path);
        }
    }
}

/// Last `n` lines of a file (empty if unreadable).
pub fn tail(path: &Path, n: usize) -> String {
    let text = fs::read(path).map(|b| String::from_utf8_lossy(&b).into_owned()).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// A spawned child whose stdout and stderr go to `<dir>/<name>.stdout` / `.stderr`.
///
/// On drop it is SIGKILLed and reaped unless it already exited or `set_kill_on_drop(false)`; if the
/// thread is panicking, the tails of its logs are printed so the test failure shows them.
#[derive(Debug)]
pub struct Proc {
    name: String,
    child: Child,
    stdout_path: PathBuf,
    stderr_path: PathBuf,
    status: Option<ExitStatus>,
    kill_on_drop: bool,
}

impl Proc {
    /// Spawns `cmd` with stdin closed and its output captured to files in `dir`.
    pub fn spawn(dir: &TestDir, name: &str, mut cmd: Command) -> Result<Proc> {
        let stdout_path = dir.path().join(format!("{name}.stdout"));
        let stderr_path = dir.path().join(format!("{name}.stderr"));
        let out = File::create(&stdout_path).with_context(|| format!("creating {}", stdout_path.display()))?;
        let err = File::create(&stderr_path).with_context(|| format!("creating {}", stderr_path.display()))?;
        fs::write(dir.path().join(format!("{name}.cmd")), format!("{cmd:?}\n"))?;
        let child = cmd.stdin(Stdio::null()).stdout(out).stderr(err).spawn().with_context(|| format!("spawning {name}: {cmd:?}"))?;
        Ok(Proc { name: name.to_owned(), child, stdout_path, stderr_path, status: None, kill_on_drop: true })
    }

    /// The name given at spawn.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// OS pid of the child.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether drop kills the child if it still runs (default true).
    pub fn set_kill_on_drop(&mut self, on: bool) {
        self.kill_on_drop = on;
    }

    /// Exit status if it has exited, without blocking.
    pub fn try_status(&mut self) -> Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait().with_context(|| format!("polling {}", self.name))?;
        }
        Ok(self.status)
    }

    /// Waits at most `timeout` for the child to exit; the error on timeout carries the log tails
    /// (the child keeps running: drop or [`Proc::kill`] ends it).
    pub fn wait_timeout(&mut self, timeout: Duration) -> Result<ExitStatus> {
        let start = Instant::now();
        loop {
            if let Some(s) = self.try_status()? {
                return Ok(s);
            }
            if start.elapsed() >= timeout {
                bail!("{} still running after {:.1} s\n{}", self.name, timeout.as_secs_f64(), self.tails());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Waits at most `timeout` and errors (with log tails) unless the exit status is 0.
    pub fn wait_success(&mut self, timeout: Duration) -> Result<()> {
        let s = self.wait_timeout(timeout)?;
        if !s.success() {
            bail!("{} exited with {s}\n{}", self.name, self.tails());
        }
        Ok(())
    }

    /// Sends SIGINT (what Ctrl-C sends; nodes should shut down cleanly on it).
    pub fn interrupt(&self) -> Result<()> {
        self.signal(Signal::SIGINT)
    }

    /// Sends `sig` to the child.
    pub fn signal(&self, sig: Signal) -> Result<()> {
        let pid = i32::try_from(self.child.id()).context("pid out of range")?;
        kill(Pid::from_raw(pid), sig).with_context(|| format!("sending {sig} to {}", self.name))?;
        Ok(())
    }

    /// SIGKILLs the child (if still running) and reaps it.
    pub fn kill(&mut self) -> Result<ExitStatus> {
        if let Some(s) = self.try_status()? {
            return Ok(s);
        }
        let _ = self.child.kill();
        let s = self.child.wait().with_context(|| format!("reaping {}", self.name))?;
        self.status = Some(s);
        Ok(s)
    }

    /// Everything written to stdout so far.
    pub fn stdout(&self) -> Result<String> {
        Ok(String::from_utf8_lossy(&fs::read(&self.stdout_path)?).into_owned())
    }

    /// Everything written to stderr so far.
    pub fn stderr(&self) -> Result<String> {
        Ok(String::from_utf8_lossy(&fs::read(&self.stderr_path)?).into_owned())
    }

    /// Paths of the stdout and stderr logs.
    pub fn log_paths(&self) -> (&Path, &Path) {
        (&self.stdout_path, &self.stderr_path)
    }

    /// Waits until `needle` appears in stdout or stderr; errors (with tails) after `timeout` or if
    /// the child exits first without printing it.
    pub fn wait_for_output(&mut self, needle: &str, timeout: Duration) -> Result<()> {
        let start = Instant::now();
        loop {
            let found = |p: &Proc| {
                p.stdout().map(|s| s.contains(needle)).unwrap_or(false) || p.stderr().map(|s| s.contains(needle)).unwrap_or(false)
            };
            if found(self) {
                return Ok(());
            }
            if let Some(s) = self.try_status()? {
                if found(self) {
                    return Ok(());
                }
                bail!("{} exited ({s}) without printing {needle:?}\n{}", self.name, self.tails());
            }
            if start.elapsed() >= timeout {
                bail!("{} did not print {needle:?} within {:.1} s\n{}", self.name, timeout.as_secs_f64(), self.tails());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The last [`TAIL_LINES`] lines of both logs, labelled, for error messages.
    pub fn tails(&self) -> String {
        format!(
            "--- {name} stdout (tail, {o}) ---\n{}\n--- {name} stderr (tail, {e}) ---\n{}\n--- end {name} ---",
            tail(&self.stdout_path, TAIL_LINES),
            tail(&self.stderr_path, TAIL_LINES),
            name = self.name,
            o = self.stdout_path.display(),
            e = self.stderr_path.display(),
        )
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let running = matches!(self.child.try_wait(), Ok(None));
        if running && self.kill_on_drop {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
        if std::thread::panicking() {
            eprintln!("{}", self.tails());
        }
    }
}
