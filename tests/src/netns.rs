//! Private named network namespaces, one per test (or per simulated host).
//!
//! Why: every process that opens a DDS participant must run where discovery traffic cannot reach a
//! real network. A fresh namespace has only `lo`; we bring it up with multicast and route
//! 224.0.0.0/4 to it so DDS multicast discovery works and stays inside. Several "hosts" are
//! several namespaces joined by veth pairs with private addresses (10.200.x.y) that exist only
//! inside them.

use std::net::Ipv4Addr;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::OnceLock;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

use crate::wait_until;

/// Name prefix of every namespace this harness creates: `tendon-<pid>-<n>-<tag>`.
pub const NETNS_PREFIX: &str = "tendon-";

static NEXT_ID: AtomicU32 = AtomicU32::new(0);
static SWEPT: OnceLock<()> = OnceLock::new();

/// A named network namespace that exists for the lifetime of this value.
///
/// `Drop` SIGKILLs every process still inside it and deletes it.
#[derive(Debug)]
pub struct Netns {
    name: String,
}

/// The two ends of a veth pair made by [`Netns::connect_veth`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VethLink {
    /// Interface name inside `a`.
    pub a_if: String,
    /// Interface name inside `b`.
    pub b_if: String,
    /// `10.200.<subnet>.1`, assigned to `a_if` (/24).
    pub a_addr: Ipv4Addr,
    /// `10.200.<subnet>.2`, assigned to `b_if` (/24).
    pub b_addr: Ipv4Addr,
}

/// Runs `ip <args>` and returns its stdout; the error carries stderr.
fn ip(args: &[&str]) -> Result<String> {
    run_checked("ip", args)
}

fn run_checked(program: &str, args: &[&str]) -> Result<String> {
    let out = Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("cannot run `{program}` (is iproute2 installed? are we root?)"))?;
    if !out.status.success() {
        bail!("`{program} {}` failed ({}): {}", args.join(" "), out.status, String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Interface names from `ip -o link` output (`2: veth0@if3: <...>` → `veth0`).
pub fn parse_link_names(ip_o_link: &str) -> Vec<String> {
    ip_o_link
        .lines()
        .filter_map(|line| {
            let mut parts = line.splitn(3, ": ");
            parts.next()?;
            let name = parts.next()?;
            Some(name.split('@').next().unwrap_or(name).trim().to_owned())
        })
        .filter(|n| !n.is_empty())
        .collect()
}

fn sanitize_tag(tag: &str) -> String {
    let s: String = tag.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).take(40).collect();
    if s.is_empty() {
        "t".to_owned()
    } else {
        s
    }
}

/// Deletes `tendon-<pid>-…` namespaces left by test processes that died without running `Drop`
/// (SIGKILL, abort). Only namespaces whose creating pid is gone are touched, so concurrent test
/// runs are safe.
fn sweep_stale() {
    let Ok(list) = ip(&["netns", "list"]) else { return };
    for line in list.lines() {
        let Some(name) = line.split_whitespace().next() else { continue };
        let Some(rest) = name.strip_prefix(NETNS_PREFIX) else { continue };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else { continue };
        if !std::path::Path::new(&format!("/proc/{pid}")).exists() {
            let ns = Netns { name: name.to_owned() };
            drop(ns); // kills leftovers and deletes
        }
    }
}

impl Netns {
    /// Creates `tendon-<pid>-<n>-<tag>` with `lo` up, multicast on and 224.0.0.0/4 routed to `lo`.
    pub fn new(tag: &str) -> Result<Netns> {
        SWEPT.get_or_init(sweep_stale);
        let n = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        let name = format!("{NETNS_PREFIX}{}-{n}-{}", std::process::id(), sanitize_tag(tag));
        ip(&["netns", "add", &name]).context("creating the test network namespace (needs root)")?;
        // From here on Drop cleans up, also when the setup below fails.
        let ns = Netns { name };
        ns.ip(&["link", "set", "lo", "up"])?;
        ns.ip(&["link", "set", "lo", "multicast", "on"])?;
        ns.ip(&["route", "add", "224.0.0.0/4", "dev", "lo"])?;
        Ok(ns)
    }

    /// The namespace's name as `ip netns` knows it.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// A `Command` that runs `program` inside the namespace (`ip netns exec <name> <program>`),
    /// with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` and `TENDON_ONLY_LOOPBACK=1` set.
    /// `ip netns exec` execs the program, so the child's pid is the program's own.
    /// Remove `TENDON_ONLY_LOOPBACK` for multi-host tests that talk over a veth link.
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut cmd = Command::new("ip");
        cmd.arg("netns")
            .arg("exec")
            .arg(&self.name)
            .arg(program)
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env("TENDON_ONLY_LOOPBACK", "1")
            .stdin(Stdio::null());
        cmd
    }

    /// Runs `ip -n <name> <args>` and returns stdout.
    pub fn ip(&self, args: &[&str]) -> Result<String> {
        let mut full = vec!["-n", self.name.as_str()];
        full.extend_from_slice(args);
        ip(&full)
    }

    /// Runs `program args` inside the namespace to completion and returns stdout (error on a
    /// non-zero exit). For short tools only (`ping -c 1 -W 1`, `ip`, `ss`): it has no timeout of
    /// its own, so give the tool one.
    pub fn run_checked(&self, program: &str, args: &[&str]) -> Result<String> {
        let mut full = vec!["netns", "exec", self.name.as_str(), program];
        full.extend_from_slice(args);
        ip(&full)
    }

    /// Names of the interfaces inside the namespace.
    pub fn interfaces(&self) -> Result<Vec<String>> {
        Ok(parse_link_names(&self.ip(&["-o", "link"])?))
    }

    /// Errors unless `lo` is the only interface, i.e. no packet can leave the namespace.
    pub fn assert_isolated(&self) -> Result<()> {
        let ifs = self.interfaces()?;
        if ifs != ["lo"] {
            bail!("namespace {} is not isolated: interfaces {:?}", self.name, ifs);
        }
        Ok(())
    }

    /// Pids of the processes currently inside the namespace.
    pub fn pids(&self) -> Result<Vec<i32>> {
        Ok(ip(&["netns", "pids", &self.name])?.split_whitespace().filter_map(|p| p.parse().ok()).collect())
    }

    /// Joins two of our namespaces with a veth pair: `a` gets `10.200.<subnet>.1/24`, `b` gets
    /// `.2/24`, both ends up. The link exists only between these two namespaces. Use a distinct
    /// `subnet` per pair of the same namespace.
    pub fn connect_veth(a: &Netns, b: &Netns, subnet: u8) -> Result<VethLink> {
        let link = VethLink {
            a_if: format!("tnd{subnet}a"),
            b_if: format!("tnd{subnet}b"),
            a_addr: Ipv4Addr::new(10, 200, subnet, 1),
            b_addr: Ipv4Addr::new(10, 200, subnet, 2),
        };
        // Created directly inside the two namespaces: the ends never appear in the host's.
        ip(&["link", "add", &link.a_if, "netns", &a.name, "type", "veth", "peer", "name", &link.b_if, "netns", &b.name])
            .context("creating the veth pair")?;
        a.ip(&["addr", "add", &format!("{}/24", link.a_addr), "dev", &link.a_if])?;
        b.ip(&["addr", "add", &format!("{}/24", link.b_addr), "dev", &link.b_if])?;
        a.ip(&["link", "set", &link.a_if, "up"])?;
        b.ip(&["link", "set", &link.b_if, "up"])?;
        Ok(link)
    }

    /// Drops `percent` % of the packets this namespace sends out of `iface`, at random (nftables
    /// `numgen random`; netem is not in these kernels), 100 = every packet (a partition). Replaces any
    /// earlier rule of ours on the namespace; [`Self::clear_drops`] restores the link.
    pub fn drop_outgoing(&self, iface: &str, percent: u32) -> Result<()> {
        anyhow::ensure!(percent <= 100, "drop {percent} %?");
        self.clear_drops()?;
        let rule = if percent == 100 {
            format!("oifname \"{iface}\" drop")
        } else {
            format!("oifname \"{iface}\" numgen random mod 100 < {percent} drop")
        };
        let script = format!(
            "table inet {FAULT_TABLE} {{\n chain out {{\n  type filter hook output priority 0; policy accept;\n  {rule}\n }}\n}}\n"
        );
        let file = std::env::temp_dir().join(format!("{}-fault.nft", self.name));
        std::fs::write(&file, script)?;
        let r = self.run_checked("nft", &["-f", &file.display().to_string()]);
        let _ = std::fs::remove_file(&file);
        r.context("nft (apt-get install nftables)").map(drop)
    }

    /// Removes the rule of [`Self::drop_outgoing`], if any.
    pub fn clear_drops(&self) -> Result<()> {
        let tables = self.run_checked("nft", &["list", "tables"]).context("nft (apt-get install nftables)")?;
        if tables.lines().any(|l| l.trim() == format!("table inet {FAULT_TABLE}")) {
            self.run_checked("nft", &["delete", "table", "inet", FAULT_TABLE])?;
        }
        Ok(())
    }
}

/// The nftables table [`Netns::drop_outgoing`] owns.
const FAULT_TABLE: &str = "tendon_fault";

impl Drop for Netns {
    fn drop(&mut self) {
        // Bounded: two rounds of SIGKILL over at most 2 s, then delete regardless.
        for _ in 0..2 {
            let pids = self.pids().unwrap_or_default();
            if pids.is_empty() {
                break;
            }
            for pid in pids {
                let _ = kill(Pid::from_raw(pid), Signal::SIGKILL);
            }
            let _ = wait_until(Duration::from_secs(1), Duration::from_millis(20), || self.pids().map(|p| p.is_empty()).unwrap_or(true));
        }
        if let Err(e) = ip(&["netns", "del", &self.name]) {
            eprintln!("tendon-tests: could not delete namespace {}: {e:#}", self.name);
        }
    }
}
