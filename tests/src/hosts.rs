//! Test hosts for multi-host runs (issue 16): network namespaces joined by veth pairs with private
//! 10.200.x.y addresses and no route anywhere else, each with the ROS 2 discovery environment of the
//! processes it starts, and `tendon launch CONFIG --host NAME` run on each of them.

use std::{
    net::Ipv4Addr,
    path::{Path, PathBuf},
    time::Duration,
};

use anyhow::{ensure, Context, Result};

use crate::{bin, repo_root, Netns, Proc, TestDir};
use tendon_bag::{Bag, MessageFilter};

/// One test host: its namespace, its interface addresses and the discovery environment of every
/// process started on it.
#[derive(Debug)]
pub struct Host {
    pub name: &'static str,
    pub ns: Netns,
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
    pub range: &'static str,
    /// `TENDON_DDS_NETWORKS`.
    pub addrs: Vec<Ipv4Addr>,
    /// `ROS_STATIC_PEERS`.
    pub peers: Vec<Ipv4Addr>,
    /// Its veth interfaces (where faults go).
    pub ifaces: Vec<String>,
}

fn join(ips: &[Ipv4Addr], sep: &str) -> String {
    ips.iter().map(Ipv4Addr::to_string).collect::<Vec<_>>().join(sep)
}

impl Host {
    pub fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> std::process::Command {
        let mut cmd = self.ns.command(program);
        cmd.env("ROS_AUTOMATIC_DISCOVERY_RANGE", self.range)
            .env("TENDON_DDS_NETWORKS", join(&self.addrs, ","))
            .env_remove("TENDON_ONLY_LOOPBACK");
        if self.peers.is_empty() {
            cmd.env_remove("ROS_STATIC_PEERS");
        } else {
            cmd.env("ROS_STATIC_PEERS", join(&self.peers, ";"));
        }
        cmd
    }
}

fn sh(ns: &Netns, script: &str) -> Result<()> {
    ns.run_checked("sh", &["-c", script]).map(drop)
}

/// A namespace without IPv6 (no router solicitations on the links: only our traffic crosses them).
pub fn host_ns(tag: &str) -> Result<Netns> {
    let ns = Netns::new(tag)?;
    sh(&ns, "echo 1 > /proc/sys/net/ipv6/conf/all/disable_ipv6; echo 1 > /proc/sys/net/ipv6/conf/default/disable_ipv6")?;
    Ok(ns)
}

/// a — b — c: veth a–b (10.200.1.0/24) and b–c (10.200.2.0/24), b forwards, a and c route through b.
/// Every host names the other two as static peers.
pub fn line_of_three() -> Result<[Host; 3]> {
    let (a, b, c) = (host_ns("host-a")?, host_ns("host-b")?, host_ns("host-c")?);
    let ab = Netns::connect_veth(&a, &b, 1)?;
    let bc = Netns::connect_veth(&b, &c, 2)?;
    sh(&b, "echo 1 > /proc/sys/net/ipv4/ip_forward")?;
    a.ip(&["route", "add", "10.200.2.0/24", "via", &ab.b_addr.to_string()])?;
    c.ip(&["route", "add", "10.200.1.0/24", "via", &bc.a_addr.to_string()])?;
    // c reaches a only through b: two hops.
    c.run_checked("ping", &["-c", "1", "-W", "2", &ab.a_addr.to_string()]).context("c cannot reach a through b")?;
    let range = "LOCALHOST";
    Ok([
        Host { name: "a", ns: a, range, addrs: vec![ab.a_addr], peers: vec![ab.b_addr, bc.b_addr], ifaces: vec![ab.a_if] },
        Host {
            name: "b",
            ns: b,
            range,
            addrs: vec![ab.b_addr, bc.a_addr],
            peers: vec![ab.a_addr, bc.b_addr],
            ifaces: vec![ab.b_if, bc.a_if],
        },
        Host { name: "c", ns: c, range, addrs: vec![bc.b_addr], peers: vec![ab.a_addr, bc.a_addr], ifaces: vec![bc.b_if] },
    ])
}

/// Two hosts on one veth pair, multicast discovery on it (`SUBNET`).
pub fn pair() -> Result<[Host; 2]> {
    let (a, b) = (host_ns("host-a")?, host_ns("host-b")?);
    let l = Netns::connect_veth(&a, &b, 1)?;
    let range = "SUBNET";
    Ok([
        Host { name: "a", ns: a, range, addrs: vec![l.a_addr], peers: vec![], ifaces: vec![l.a_if] },
        Host { name: "b", ns: b, range, addrs: vec![l.b_addr], peers: vec![], ifaces: vec![l.b_if] },
    ])
}

pub fn config(name: &str) -> PathBuf {
    repo_root().join("launch-configs").join(name)
}

/// The one bag folder under `dir`.
pub fn bag_in(dir: &Path) -> Result<PathBuf> {
    let found: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("no bag folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    ensure!(found.len() == 1, "expected one bag in {}, found {found:?}", dir.display());
    Ok(found[0].clone())
}

/// The CDR payloads on `topic`, in recorded order.
pub fn payloads(bag: &Path, topic: &str) -> Result<Vec<Vec<u8>>> {
    let bag = Bag::open(bag)?;
    let filter = MessageFilter { topics: Some(vec![topic.to_string()]), ..Default::default() };
    bag.messages(&filter)?.map(|m| Ok(m?.data)).collect()
}

/// Message for message, byte for byte, on every topic of `topics`; returns the counts.
pub fn same_messages(one: &Path, split: &Path, topics: &[&str]) -> Result<Vec<usize>> {
    let mut counts = Vec::new();
    for t in topics {
        let (x, y) = (payloads(one, t)?, payloads(split, t)?);
        ensure!(!x.is_empty(), "{t}: nothing recorded on one host");
        ensure!(x.len() == y.len(), "{t}: {} messages on one host, {} across hosts", x.len(), y.len());
        if let Some(i) = x.iter().zip(&y).position(|(m, n)| m != n) {
            anyhow::bail!("{t}: message {i} of {} differs across hosts", x.len());
        }
        counts.push(x.len());
    }
    Ok(counts)
}

/// `plant: KEY = VALUE` from a launch's stdout (the plant's summary).
pub fn plant_summary(out: &str, key: &str) -> Option<f64> {
    out.lines().find_map(|l| l.strip_prefix(&format!("plant: {key} = "))?.trim().parse().ok())
}

/// Runs `cfg` with `args` on every host (`--host NAME`), the plant's host last; waits for the plant's
/// end (its launch ends: `on_exit: shutdown`), then stops the other hosts' launches with SIGINT, as a
/// user would. Returns the plant host's stdout.
pub fn run_split(dir: &TestDir, hosts: &[&Host], plant_host: &str, cfg: &Path, args: &[String]) -> Result<String> {
    let mut others = Vec::new();
    let mut plant = None;
    for h in hosts {
        let mut cmd = h.command(bin("tendon"));
        cmd.arg("launch").arg(cfg).arg("--host").arg(h.name).args(args);
        let p = Proc::spawn(dir, &format!("launch-{}", h.name), cmd)?;
        if h.name == plant_host {
            plant = Some(p);
        } else {
            others.push(p);
        }
    }
    let mut plant = plant.context("no plant host")?;
    plant.wait_success(Duration::from_secs(120)).with_context(|| {
        let tails: Vec<String> = others.iter().map(Proc::tails).collect();
        format!("the plant's host; the others:\n{}", tails.join("\n"))
    })?;
    for p in &others {
        p.interrupt()?;
    }
    for p in &mut others {
        p.wait_success(Duration::from_secs(30))?;
    }
    plant.stdout()
}

/// The same file on one host (every node here, loopback only).
pub fn run_one_host(dir: &TestDir, cfg: &Path, args: &[String]) -> Result<String> {
    let ns = Netns::new("one-host")?;
    ns.assert_isolated()?;
    let mut cmd = ns.command(bin("tendon"));
    cmd.arg("launch").arg(cfg).args(args);
    let mut l = Proc::spawn(dir, "launch-one", cmd)?;
    l.wait_success(Duration::from_secs(120))?;
    l.stdout()
}

pub fn args(list: &[(&str, String)]) -> Vec<String> {
    list.iter().map(|(k, v)| format!("{k}:={v}")).collect()
}
