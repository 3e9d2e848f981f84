//! Helpers for the launcher tests: stand-in node executables are small shell scripts written into
//! a temp dir (real processes; this tests the launcher, not the nodes). Every wait has a timeout.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::io::Read;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub fn tendon() -> &'static str {
    env!("CARGO_BIN_EXE_tendon")
}

/// Writes an executable `#!/bin/sh` script.
pub fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

pub struct Running {
    pub child: Child,
    out: Option<JoinHandle<String>>,
    err: Option<JoinHandle<String>>,
}

pub struct Finished {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

fn drain(mut r: impl Read + Send + 'static) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = r.read_to_string(&mut s);
        s
    })
}

pub fn spawn_tendon(args: &[&str]) -> Running {
    let mut child = Command::new(tendon()).args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let out = Some(drain(child.stdout.take().unwrap()));
    let err = Some(drain(child.stderr.take().unwrap()));
    Running { child, out, err }
}

impl Running {
    /// Waits for exit (SIGKILL + panic after `timeout`).
    pub fn finish(mut self, timeout: Duration) -> Finished {
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                let stdout = self.out.take().unwrap().join().unwrap();
                let stderr = self.err.take().unwrap().join().unwrap();
                return Finished { status, stdout, stderr, elapsed: start.elapsed() };
            }
            if start.elapsed() > timeout {
                let _ = self.child.kill();
                let _ = self.child.wait();
                let stderr = self.err.take().unwrap().join().unwrap_or_default();
                panic!("tendon did not exit within {timeout:?}; stderr:\n{stderr}");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

pub fn run_tendon(args: &[&str], timeout: Duration) -> Finished {
    spawn_tendon(args).finish(timeout)
}

/// Polls `cond` every 10 ms; false if it did not hold within `timeout`.
pub fn wait_for(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    cond()
}

/// Alive = exists in /proc and is not a zombie (an orphan zombie may wait for a lazy init to reap it).
pub fn pid_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => false,
        Ok(stat) => {
            let state = stat.rsplit_once(") ").and_then(|(_, rest)| rest.chars().next());
            !matches!(state, Some('Z') | Some('X') | None)
        }
    }
}

/// Waits until `path` holds a pid and returns it.
pub fn read_pid(path: &Path, timeout: Duration) -> u32 {
    let mut pid = None;
    assert!(
        wait_for(timeout, || {
            pid = std::fs::read_to_string(path).ok().and_then(|s| s.trim().parse().ok());
            pid.is_some()
        }),
        "no pid in {} within {timeout:?}",
        path.display()
    );
    pid.unwrap()
}

/// A node that writes its pid, traps SIGINT (prints and exits 0) and otherwise idles.
pub fn trap_node(dir: &Path, name: &str) -> PathBuf {
    let pidfile = dir.join(format!("{name}.pid"));
    script(
        dir,
        &format!("{name}.sh"),
        &format!("trap 'echo got SIGINT; exit 0' INT\necho $$ > {}\nwhile true; do sleep 0.05; done", pidfile.display()),
    )
}
