//! Which interfaces and peers a participant uses, from ROS 2's own discovery variables, so a lab's
//! network set-up carries over to Tendon unchanged:
//!
//! - `ROS_AUTOMATIC_DISCOVERY_RANGE`: `SUBNET` (multicast on the chosen interfaces), `LOCALHOST` (this
//!   host only), `OFF` (no other participant at all), `SYSTEM_DEFAULT` (RustDDS's own: every interface).
//! - `ROS_STATIC_PEERS`: `;`-separated addresses or host names that get unicast discovery, so hosts are
//!   found without multicast. Ignored under `OFF`, as in ROS 2.
//! - `ROS_DOMAIN_ID` ([`crate::node::domain_id`]).
//! - `TENDON_DDS_NETWORKS` (Tendon's own): `,`-separated interface addresses. It narrows the interfaces
//!   used for data and, under `SUBNET`, for multicast.
//!
//! Unset range: `SUBNET` on `TENDON_DDS_NETWORKS` if that is set, else `LOCALHOST`. That default differs
//! from ROS 2 (whose is `SUBNET`) on purpose: a Tendon node sends nothing beyond its host unless told to,
//! and ROS 2 itself means to make `LOCALHOST` its default.

use std::net::{IpAddr, Ipv4Addr, ToSocketAddrs};

use crate::RuntimeError;

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    Subnet,
    Localhost,
    Off,
    SystemDefault,
}

/// What the participant is built with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Settings {
    pub range: Range,
    /// Interfaces whose addresses are advertised for unicast (data and discovery); `None` = all.
    pub unicast_networks: Option<Vec<IpAddr>>,
    /// Interfaces for multicast; `None` = as `unicast_networks`, empty = none.
    pub multicast_networks: Option<Vec<IpAddr>>,
    /// Unicast discovery destinations (resolved `ROS_STATIC_PEERS`).
    pub static_peers: Vec<IpAddr>,
    /// Announce to the well-known ports on 127.0.0.1, for same-host peers without loopback multicast.
    pub same_host: bool,
}

const LOOPBACK: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

fn parse_range(s: &str) -> Result<Range, RuntimeError> {
    match s.trim().to_ascii_uppercase().as_str() {
        "SUBNET" => Ok(Range::Subnet),
        "LOCALHOST" => Ok(Range::Localhost),
        "OFF" => Ok(Range::Off),
        "SYSTEM_DEFAULT" => Ok(Range::SystemDefault),
        _ => {
            Err(RuntimeError::BadArgs(format!("ROS_AUTOMATIC_DISCOVERY_RANGE '{s}' is not one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT")))
        }
    }
}

fn parse_networks(spec: &str) -> Result<Vec<IpAddr>, RuntimeError> {
    spec.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<IpAddr>().map_err(|_| RuntimeError::BadArgs(format!("TENDON_DDS_NETWORKS: '{s}' is not an IP address"))))
        .collect()
}

/// `ROS_STATIC_PEERS` entries: an IPv4 address, or a name resolved to its IPv4 addresses (RustDDS's
/// unicast transport is IPv4 only). `resolve` is injected so tests need no resolver.
fn parse_peers(spec: &str, resolve: &dyn Fn(&str) -> std::io::Result<Vec<IpAddr>>) -> Result<Vec<IpAddr>, RuntimeError> {
    let mut out = Vec::new();
    for p in spec.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        let ips: Vec<IpAddr> = match p.parse::<IpAddr>() {
            Ok(ip) => vec![ip],
            Err(_) => resolve(p).map_err(|e| RuntimeError::BadArgs(format!("ROS_STATIC_PEERS: cannot resolve '{p}': {e}")))?,
        };
        let v4: Vec<IpAddr> = ips.into_iter().filter(IpAddr::is_ipv4).collect();
        if v4.is_empty() {
            return Err(RuntimeError::BadArgs(format!("ROS_STATIC_PEERS: '{p}' has no IPv4 address (DDS here is IPv4 only)")));
        }
        for ip in v4 {
            if !out.contains(&ip) {
                out.push(ip);
            }
        }
    }
    Ok(out)
}

fn system_resolve(host: &str) -> std::io::Result<Vec<IpAddr>> {
    Ok((host, 0).to_socket_addrs()?.map(|a| a.ip()).collect())
}

/// The settings for these variable values (`None` = unset). Also returns the warnings to log.
pub fn settings_from(
    range: Option<&str>,
    networks: Option<&str>,
    peers: Option<&str>,
    resolve: &dyn Fn(&str) -> std::io::Result<Vec<IpAddr>>,
) -> Result<(Settings, Vec<String>), RuntimeError> {
    let networks = networks.map(parse_networks).transpose()?.filter(|n| !n.is_empty());
    let range = match range.map(str::trim).filter(|s| !s.is_empty()) {
        Some(r) => parse_range(r)?,
        None if networks.is_some() => Range::Subnet,
        None => Range::Localhost,
    };
    let mut warnings = Vec::new();
    let mut static_peers = peers.map(|p| parse_peers(p, resolve)).transpose()?.unwrap_or_default();
    let s = match range {
        Range::Off => {
            if !static_peers.is_empty() {
                warnings.push("ROS_STATIC_PEERS is ignored: ROS_AUTOMATIC_DISCOVERY_RANGE=OFF".to_string());
                static_peers.clear();
            }
            Settings { range, unicast_networks: Some(vec![LOOPBACK]), multicast_networks: Some(Vec::new()), static_peers, same_host: false }
        }
        Range::Localhost => {
            // Multicast stays on this host. Static peers must be able to reach us, so then the
            // other interfaces are advertised for unicast too.
            let unicast = if static_peers.is_empty() {
                if networks.as_ref().is_some_and(|n| n.iter().any(|ip| !ip.is_loopback())) {
                    warnings.push(
                        "TENDON_DDS_NETWORKS names non-loopback interfaces, but ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps \
                         this node to 127.0.0.1"
                            .to_string(),
                    );
                }
                Some(vec![LOOPBACK])
            } else {
                networks.clone().map(|mut n| {
                    if !n.contains(&LOOPBACK) {
                        n.push(LOOPBACK);
                    }
                    n
                })
            };
            Settings { range, unicast_networks: unicast, multicast_networks: Some(vec![LOOPBACK]), static_peers, same_host: true }
        }
        Range::Subnet | Range::SystemDefault => {
            Settings { range, unicast_networks: networks, multicast_networks: None, static_peers, same_host: true }
        }
    };
    Ok((s, warnings))
}

/// The settings from this process's environment.
pub fn settings() -> Result<(Settings, Vec<String>), RuntimeError> {
    let var = |k: &str| std::env::var(k).ok();
    settings_from(
        var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref(),
        var("TENDON_DDS_NETWORKS").as_deref(),
        var("ROS_STATIC_PEERS").as_deref(),
        &system_resolve,
    )
}

impl Settings {
    /// Applies them to a participant builder.
    pub fn apply(&self, b: rustdds::DomainParticipantBuilder) -> rustdds::DomainParticipantBuilder {
        let b = match &self.unicast_networks {
            Some(n) => b.with_only_networks(n.clone()),
            None => b,
        };
        b.same_host_loopback(self.same_host).discovery_peers(rustdds::DiscoveryPeers {
            multicast_networks: self.multicast_networks.clone(),
            static_peers: self.static_peers.clone(),
            off: self.range == Range::Off,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_dns(h: &str) -> std::io::Result<Vec<IpAddr>> {
        match h {
            "robot.local" => Ok(vec!["10.0.0.7".parse().unwrap(), "fe80::1".parse().unwrap()]),
            "v6only" => Ok(vec!["fe80::1".parse().unwrap()]),
            _ => Err(std::io::Error::new(std::io::ErrorKind::NotFound, "no such host")),
        }
    }
    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    #[test]
    fn unset_is_loopback_only_and_networks_alone_mean_subnet_on_them() {
        let (s, w) = settings_from(None, None, None, &no_dns).unwrap();
        assert_eq!(s.range, Range::Localhost);
        assert_eq!(s.unicast_networks, Some(vec![LOOPBACK]));
        assert_eq!(s.multicast_networks, Some(vec![LOOPBACK]));
        assert!(w.is_empty());
        let (s, _) = settings_from(None, Some("10.200.1.1"), None, &no_dns).unwrap();
        assert_eq!(s.range, Range::Subnet);
        assert_eq!(s.unicast_networks, Some(vec![ip("10.200.1.1")]));
        assert_eq!(s.multicast_networks, None, "multicast follows the unicast interfaces");
    }

    #[test]
    fn subnet_without_networks_uses_every_interface() {
        let (s, _) = settings_from(Some("subnet"), None, None, &no_dns).unwrap();
        assert_eq!((s.unicast_networks, s.multicast_networks, s.same_host), (None, None, true));
    }

    #[test]
    fn localhost_with_peers_advertises_the_networks_but_multicasts_on_loopback() {
        let (s, _) = settings_from(Some("LOCALHOST"), Some("10.200.1.1"), Some("10.200.1.2; robot.local;10.200.1.2"), &no_dns).unwrap();
        assert_eq!(s.static_peers, vec![ip("10.200.1.2"), ip("10.0.0.7")], "deduplicated, IPv4 only");
        assert_eq!(s.unicast_networks, Some(vec![ip("10.200.1.1"), LOOPBACK]));
        assert_eq!(s.multicast_networks, Some(vec![LOOPBACK]));
        let (s, w) = settings_from(Some("LOCALHOST"), Some("10.200.1.1"), None, &no_dns).unwrap();
        assert_eq!(s.unicast_networks, Some(vec![LOOPBACK]));
        assert_eq!(w.len(), 1, "the contradiction is said: {w:?}");
    }

    #[test]
    fn off_ignores_peers_and_multicast() {
        let (s, w) = settings_from(Some("OFF"), None, Some("10.0.0.1"), &no_dns).unwrap();
        assert!(s.static_peers.is_empty() && !s.same_host);
        assert_eq!(s.multicast_networks, Some(vec![]));
        assert!(w[0].contains("ignored"), "{w:?}");
    }

    #[test]
    fn bad_values_name_the_variable() {
        let e = settings_from(Some("LAN"), None, None, &no_dns).unwrap_err().to_string();
        assert!(e.contains("ROS_AUTOMATIC_DISCOVERY_RANGE 'LAN'"), "{e}");
        let e = settings_from(None, Some("10.0.0"), None, &no_dns).unwrap_err().to_string();
        assert!(e.contains("TENDON_DDS_NETWORKS: '10.0.0'"), "{e}");
        let e = settings_from(None, None, Some("nohost"), &no_dns).unwrap_err().to_string();
        assert!(e.contains("cannot resolve 'nohost'"), "{e}");
        let e = settings_from(None, None, Some("v6only"), &no_dns).unwrap_err().to_string();
        assert!(e.contains("no IPv4"), "{e}");
    }
}
