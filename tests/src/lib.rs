//! Test harness for Tendon's multi-process tests (`tests/tests/`).
//!
//! - [`Netns`]: a private named network namespace per test (only `lo`, multicast routed to it);
//!   every DDS participant a test starts runs in one. [`Netns::connect_veth`] joins two of them
//!   as two "hosts".
//! - [`bin`]: the workspace binaries built with the same profile as the test.
//! - [`Proc`] / [`TestDir`]: children with output in files, bounded waits, log tails in errors.
//! - [`venv_python`] / [`run_python_in`]: real rclpy from the venv made by `scripts/setup-venv.sh`;
//!   [`venv_python_or_skip`]: skip without it, except under `TENDON_REQUIRE_VENV` (scripts/test.sh).
//! - [`run_experiment`]: `tendon experiment NAME` in a namespace; fails on any figure that does not hold.
//!
//! Needs root (`ip netns`), as the test machines and CI are.
//!
//! ```no_run
//! use std::time::Duration;
//! use tendon_tests::{bin, Netns, Proc, TestDir};
//! # fn main() -> anyhow::Result<()> {
//! let dir = TestDir::new("plant_smoke")?;
//! let ns = Netns::new("plant")?;
//! ns.assert_isolated()?;
//! let mut cmd = ns.command(bin("plant_simulator"));
//! cmd.arg("--help");
//! let mut p = Proc::spawn(&dir, "plant", cmd)?;
//! p.wait_success(Duration::from_secs(10))?;
//! # Ok(()) }
//! ```

pub mod bins;
pub mod experiment;
pub mod hosts;
pub mod netns;
pub mod proc;
pub mod python;

pub use bins::{bin, profile_dir, repo_root, target_dir, try_bin};
pub use experiment::{figure, run_experiment};
pub use netns::{Netns, VethLink};
pub use proc::{wait_until, Proc, TestDir};
pub use python::{require_venv_python, run_python_in, venv_dir, venv_python, venv_python_or_skip, venv_required};

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use anyhow::{ensure, Result};

    use super::*;

    fn netns_names() -> Result<Vec<String>> {
        let out = std::process::Command::new("ip").args(["netns", "list"]).output()?;
        Ok(String::from_utf8_lossy(&out.stdout).lines().filter_map(|l| l.split_whitespace().next().map(str::to_owned)).collect())
    }

    #[test]
    fn parse_link_names_strips_peer_suffix() {
        let text = "1: lo: <LOOPBACK,UP> mtu 65536\\    link/loopback 00:00\n\
                    5: tnd7a@if4: <BROADCAST,MULTICAST,UP> mtu 1500\\    link/ether 1a:5a";
        assert_eq!(netns::parse_link_names(text), ["lo", "tnd7a"]);
    }

    #[test]
    fn new_namespace_has_only_lo_up_with_multicast() -> Result<()> {
        let ns = Netns::new("isolation")?;
        ns.assert_isolated()?;
        assert_eq!(ns.interfaces()?, ["lo"]);
        let lo = ns.ip(&["-o", "link", "show", "lo"])?;
        ensure!(lo.contains("UP") && lo.contains("MULTICAST"), "lo flags: {lo}");
        // The host itself has more than lo here; the namespace must not see any of it.
        let seen = ns.run_checked("ip", &["-o", "addr"])?;
        ensure!(seen.lines().all(|l| l.contains(": lo ")), "addresses inside: {seen}");
        Ok(())
    }

    #[test]
    fn multicast_route_points_at_lo() -> Result<()> {
        let ns = Netns::new("mcast")?;
        let routes = ns.ip(&["route", "show", "table", "main"])?;
        ensure!(routes.lines().any(|l| l.starts_with("224.0.0.0/4 dev lo")), "routes: {routes:?}");
        let get = ns.ip(&["route", "get", "239.255.0.1"])?;
        ensure!(get.contains("dev lo"), "239.255.0.1 (DDS discovery group) routes via: {get}");
        Ok(())
    }

    #[test]
    fn command_sets_loopback_env_and_runs_inside() -> Result<()> {
        let ns = Netns::new("env")?;
        let out = ns
            .command("sh")
            .args(["-c", "echo $ROS_AUTOMATIC_DISCOVERY_RANGE $TENDON_ONLY_LOOPBACK; readlink /proc/self/ns/net"])
            .output()?;
        ensure!(out.status.success(), "{out:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("LOCALHOST 1"));
        let inside = lines.next().unwrap_or_default().to_owned();
        let host = std::fs::read_link("/proc/self/ns/net")?.to_string_lossy().into_owned();
        ensure!(!inside.is_empty() && inside != host, "inside {inside} vs host {host}");
        Ok(())
    }

    #[test]
    fn veth_pair_joins_two_namespaces_and_nothing_else() -> Result<()> {
        let a = Netns::new("host-a")?;
        let b = Netns::new("host-b")?;
        // Before linking, b's address is unreachable from a (the check can fail).
        ensure!(a.run_checked("ping", &["-c", "1", "-W", "1", "10.200.7.2"]).is_err(), "ping before link");
        let link = Netns::connect_veth(&a, &b, 7)?;
        assert_eq!(link.b_addr.to_string(), "10.200.7.2");
        let out = a.run_checked("ping", &["-c", "1", "-W", "1", &link.b_addr.to_string()])?;
        ensure!(out.contains("1 received"), "{out}");
        let out = b.run_checked("ping", &["-c", "1", "-W", "1", &link.a_addr.to_string()])?;
        ensure!(out.contains("1 received"), "{out}");
        // Now a has a way out (to b only), so the isolation check must say so.
        assert_eq!(a.interfaces()?, ["lo", "tnd7a"]);
        ensure!(a.assert_isolated().is_err(), "assert_isolated passed with a veth present");
        // The veth ends never appear on the host.
        let host = std::process::Command::new("ip").args(["-o", "link"]).output()?;
        ensure!(!String::from_utf8_lossy(&host.stdout).contains("tnd7"), "veth visible on the host");
        Ok(())
    }

    #[test]
    fn drop_kills_processes_inside_and_deletes_namespace() -> Result<()> {
        let dir = TestDir::new("drop_cleanup")?;
        let ns = Netns::new("drop")?;
        let name = ns.name().to_owned();
        let mut cmd = ns.command("sleep");
        cmd.arg("30");
        let mut p = Proc::spawn(&dir, "sleeper", cmd)?;
        p.set_kill_on_drop(false); // prove the namespace's Drop does it
        let pid = i32::try_from(p.pid())?;
        wait_until(Duration::from_secs(5), Duration::from_millis(10), || ns.pids().map(|v| v.contains(&pid)).unwrap_or(false))?;
        ensure!(netns_names()?.contains(&name));
        let t = Instant::now();
        drop(ns);
        let status = p.wait_timeout(Duration::from_secs(3))?;
        ensure!(t.elapsed() < Duration::from_secs(3), "cleanup took {:?}", t.elapsed());
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(9), "status {status}");
        ensure!(!netns_names()?.contains(&name), "{name} still listed");
        Ok(())
    }

    #[test]
    fn proc_interrupt_delivers_sigint() -> Result<()> {
        let dir = TestDir::new("sigint")?;
        let mut cmd = std::process::Command::new("sh");
        // The trap proves the child saw SIGINT (not a kill) and could shut down its own way.
        cmd.args(["-c", "trap 'echo got-int; exit 7' INT; echo ready; while :; do sleep 0.05; done"]);
        let mut p = Proc::spawn(&dir, "trapper", cmd)?;
        p.wait_for_output("ready", Duration::from_secs(5))?;
        p.interrupt()?;
        let status = p.wait_timeout(Duration::from_secs(5))?;
        assert_eq!(status.code(), Some(7));
        ensure!(p.stdout()?.contains("got-int"));
        Ok(())
    }

    #[test]
    fn proc_timeout_error_carries_log_tails() -> Result<()> {
        let dir = TestDir::new("timeout_tails")?;
        let mut cmd = std::process::Command::new("sh");
        cmd.args(["-c", "echo out-marker; echo err-marker >&2; sleep 30"]);
        let mut p = Proc::spawn(&dir, "slow", cmd)?;
        p.wait_for_output("err-marker", Duration::from_secs(5))?;
        let t = Instant::now();
        let err = match p.wait_timeout(Duration::from_millis(200)) {
            Ok(s) => anyhow::bail!("exited unexpectedly: {s}"),
            Err(e) => format!("{e:#}"),
        };
        ensure!(t.elapsed() < Duration::from_secs(2), "timeout overshot: {:?}", t.elapsed());
        ensure!(err.contains("out-marker") && err.contains("err-marker"), "{err}");
        // A failing exit is an error too, with the tails.
        let mut cmd = std::process::Command::new("sh");
        cmd.args(["-c", "echo why-it-failed >&2; exit 3"]);
        let mut f = Proc::spawn(&dir, "failing", cmd)?;
        let err = format!("{:#}", f.wait_success(Duration::from_secs(5)).err().unwrap_or_else(|| anyhow::anyhow!("")));
        ensure!(err.contains("why-it-failed") && err.contains("exit status: 3"), "{err}");
        Ok(())
    }

    #[test]
    fn test_dir_is_kept_when_the_test_panics_and_removed_otherwise() -> Result<()> {
        let ok_path = {
            let d = TestDir::new("removed")?;
            std::fs::write(d.path().join("x.log"), "x")?;
            d.path().to_owned()
        };
        ensure!(!ok_path.exists(), "{} not removed", ok_path.display());
        let caught = std::panic::catch_unwind(|| {
            let d = TestDir::new("kept").map_err(|e| e.to_string());
            let path = d.as_ref().map(|d| d.path().to_owned()).map_err(|e| e.clone());
            std::panic::panic_any(path)
        });
        let payload = caught.err().ok_or_else(|| anyhow::anyhow!("no panic"))?;
        let kept = payload
            .downcast_ref::<std::result::Result<std::path::PathBuf, String>>()
            .ok_or_else(|| anyhow::anyhow!("payload type"))?
            .clone()
            .map_err(anyhow::Error::msg)?;
        ensure!(kept.is_dir(), "{} removed despite the panic", kept.display());
        std::fs::remove_dir_all(&kept)?;
        Ok(())
    }

    #[test]
    fn wait_until_times_out_and_succeeds() {
        let t = Instant::now();
        assert!(wait_until(Duration::from_millis(100), Duration::from_millis(10), || false).is_err());
        let e = t.elapsed();
        assert!(e >= Duration::from_millis(100) && e < Duration::from_millis(500), "{e:?}");
        let mut n = 0;
        assert!(wait_until(Duration::from_secs(1), Duration::from_millis(1), || {
            n += 1;
            n == 3
        })
        .is_ok());
        assert_eq!(n, 3);
    }

    #[test]
    fn profile_dir_is_the_binaries_dir() -> Result<()> {
        let p = profile_dir()?;
        ensure!(p.join("deps").is_dir(), "{} has no deps/", p.display());
        let expected = if cfg!(debug_assertions) { "dev" } else { "release" };
        assert_eq!(bins::profile_name(&p), expected);
        ensure!(repo_root().join("Cargo.toml").is_file());
        Ok(())
    }

    /// The venv's python runs inside the namespace and sees only lo. Fails when the venv is
    /// missing if `TENDON_REQUIRE_VENV=1` (set by scripts/test.sh); otherwise says it skipped.
    #[test]
    fn venv_python_runs_inside_namespace() -> Result<()> {
        if crate::venv_python_or_skip("venv_python_runs_inside_namespace")?.is_none() {
            return Ok(());
        }
        let dir = TestDir::new("venv_python")?;
        let ns = Netns::new("py")?;
        let script = dir.path().join("ifs.py");
        std::fs::write(
            &script,
            "import os, socket, tendon_msgs.msg\n\
             print(sorted(n for _, n in socket.if_nameindex()), os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])\n",
        )?;
        let mut p = run_python_in(&ns, &dir, "ifs", &script, &[])?;
        p.wait_success(Duration::from_secs(30))?;
        assert_eq!(p.stdout()?.trim(), "['lo'] LOCALHOST");
        Ok(())
    }
}
