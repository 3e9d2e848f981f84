//! The loop thread's scheduling (`realtime.thread_priority`, `lock_memory`, `cpu_affinity`): applied
//! once, by [`apply`], on the thread that runs the loop, before it starts. Every refusal is kept with
//! its errno text (the node warns and goes on); what was obtained is read back from the OS.
//!
//! The one module with `unsafe`: libc calls (nix has no SCHED_FIFO setter, and enabling its
//! `sched`/`mman`/`time` features would rebuild rustdds); each block says why it is sound.
#![allow(unsafe_code)]

use tendon_contract::realtime::{SchedOutcome, SchedRequest, MAX_CPU};

fn errno_text() -> String {
    let e = std::io::Error::last_os_error();
    e.to_string()
}

/// Applies `req` to the calling thread (and mlockall to the process). Nothing is touched when
/// nothing is asked.
pub fn apply(req: &SchedRequest) -> SchedOutcome {
    let lock_memory = if req.lock_memory {
        // SAFETY: mlockall takes flags only.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            Ok(true)
        } else {
            Err(errno_text())
        }
    } else {
        Ok(false)
    };

    let cpu_affinity = if req.cpu_affinity.is_empty() {
        current_affinity()
    } else {
        // SAFETY: a zeroed cpu_set_t is an empty set; CPU_SET is bounded by the checked MAX_CPU.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        for &c in req.cpu_affinity.iter().filter(|&&c| c <= MAX_CPU) {
            unsafe { libc::CPU_SET(c as usize, &mut set) };
        }
        // pid 0: the calling thread.
        if unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) } == 0 {
            current_affinity()
        } else {
            Err(errno_text())
        }
    };

    let policy = if req.thread_priority > 0 {
        let param = libc::sched_param { sched_priority: req.thread_priority };
        // SAFETY: the calling thread's own handle and a valid param.
        let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            current_policy()
        } else {
            Err(std::io::Error::from_raw_os_error(rc).to_string())
        }
    } else {
        current_policy()
    };
    // The loop waits on samples that RustDDS's own threads receive and deliver: at normal priority
    // they queue behind any busy process, so they get the loop's priority too.
    let helper_threads = if req.thread_priority > 0 && policy.is_ok() { fifo_other_threads(req.thread_priority) } else { Ok(0) };
    SchedOutcome { requested: req.clone(), policy, lock_memory, cpu_affinity, helper_threads }
}

/// Puts every other thread of this process (`/proc/self/task`) at SCHED_FIFO `prio`; threads
/// created later inherit the creator's policy. Returns how many were set.
fn fifo_other_threads(prio: i32) -> Result<usize, String> {
    // SAFETY: gettid takes no arguments.
    let me = unsafe { libc::gettid() };
    let tasks = std::fs::read_dir("/proc/self/task").map_err(|e| format!("/proc/self/task: {e}"))?;
    let mut n = 0;
    for t in tasks.flatten() {
        let Some(tid) = t.file_name().to_str().and_then(|s| s.parse::<libc::pid_t>().ok()) else { continue };
        if tid == me {
            continue;
        }
        let param = libc::sched_param { sched_priority: prio };
        // SAFETY: a thread id of this process and a valid param; a thread that exited meanwhile
        // gives ESRCH, which is no failure.
        if unsafe { libc::sched_setscheduler(tid, libc::SCHED_FIFO, &param) } == 0 {
            n += 1;
        } else {
            let e = std::io::Error::last_os_error();
            if e.raw_os_error() != Some(libc::ESRCH) {
                return Err(format!("thread {tid}: {e}"));
            }
        }
    }
    Ok(n)
}

fn current_policy() -> Result<(String, i32), String> {
    let mut policy = 0;
    let mut param = libc::sched_param { sched_priority: 0 };
    // SAFETY: out-pointers to locals.
    let rc = unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
    if rc != 0 {
        return Err(std::io::Error::from_raw_os_error(rc).to_string());
    }
    let name = match policy {
        libc::SCHED_FIFO => "SCHED_FIFO",
        libc::SCHED_RR => "SCHED_RR",
        libc::SCHED_OTHER => "SCHED_OTHER",
        libc::SCHED_BATCH => "SCHED_BATCH",
        libc::SCHED_IDLE => "SCHED_IDLE",
        _ => "other",
    };
    Ok((name.to_string(), param.sched_priority))
}

fn current_affinity() -> Result<Vec<u32>, String> {
    // SAFETY: a zeroed set filled by the kernel; CPU_ISSET within CPU_SETSIZE.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) } != 0 {
        return Err(errno_text());
    }
    Ok((0..=MAX_CPU).filter(|&c| unsafe { libc::CPU_ISSET(c as usize, &set) }).collect())
}

/// A one-shot CLOCK_MONOTONIC timerfd on the node's poll loop: the real-time plant's tick wake-up.
/// The poll's own timeout is whole milliseconds (mio rounds up), which put up to 1 ms of jitter on
/// every 1 kHz tick; the timerfd wakes it to the µs while arrivals still wake it too.
pub(crate) struct TickTimer {
    fd: std::os::fd::OwnedFd,
}

impl TickTimer {
    pub(crate) fn new<P: crate::NodeParams>(rt: &mut crate::Runtime<P>) -> Result<Self, String> {
        use std::os::fd::{AsRawFd, FromRawFd};
        // SAFETY: plain syscall; the fd is owned below.
        let raw = unsafe { libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_NONBLOCK | libc::TFD_CLOEXEC) };
        if raw < 0 {
            return Err(format!("timerfd_create: {}", errno_text()));
        }
        let fd = unsafe { std::os::fd::OwnedFd::from_raw_fd(raw) };
        rt.register(&mut rustdds::mio1::unix::SourceFd(&fd.as_raw_fd())).map_err(|e| e.to_string())?;
        Ok(TickTimer { fd })
    }

    /// Fires once, `after` from now (0 disarms it; a due tick is never waited for).
    pub(crate) fn arm(&self, after: std::time::Duration) {
        use std::os::fd::AsRawFd;
        self.clear();
        let ns = after.as_nanos().max(1);
        let value = libc::timespec { tv_sec: (ns / 1_000_000_000) as libc::time_t, tv_nsec: (ns % 1_000_000_000) as libc::c_long };
        let spec = libc::itimerspec { it_interval: libc::timespec { tv_sec: 0, tv_nsec: 0 }, it_value: value };
        // SAFETY: valid fd and spec; the old value is not wanted.
        unsafe { libc::timerfd_settime(self.fd.as_raw_fd(), 0, &spec, std::ptr::null_mut()) };
    }

    /// Reads the expirations away, so the next one makes a new (edge-triggered) event.
    pub(crate) fn clear(&self) {
        use std::os::fd::AsRawFd;
        let mut buf = [0u8; 8];
        // SAFETY: 8-byte buffer for the expiration count; EAGAIN when none.
        unsafe { libc::read(self.fd.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// On a thread of its own (the test harness's threads stay as they are): affinity to the CPUs it
    /// already has is always granted; SCHED_FIFO is granted or refused with a reason, never silently.
    #[test]
    fn a_request_reports_what_it_got_or_why_not() {
        std::thread::spawn(|| {
            let off = apply(&SchedRequest::default());
            assert_eq!(off.lock_memory, Ok(false));
            let cpus = off.cpu_affinity.clone().unwrap();
            assert!(!cpus.is_empty());
            assert_eq!(off.policy.as_ref().map(|p| p.0.as_str()), Ok("SCHED_OTHER"));
            let first = cpus[0];
            let o = apply(&SchedRequest { thread_priority: 10, lock_memory: false, cpu_affinity: vec![first] });
            assert_eq!(o.cpu_affinity, Ok(vec![first]));
            match &o.policy {
                Ok(p) => assert_eq!(p, &("SCHED_FIFO".to_string(), 10)),
                Err(e) => assert!(!e.is_empty() && o.warnings()[0].contains(e.as_str())),
            }
        })
        .join()
        .unwrap();
    }
}
