//! The ROS graph as DDS discovery (SEDP) sees it: topics with their ROS names (`rt/` stripped) and
//! `pkg/msg/Type` type names, each remote writer's and reader's QoS, and services (`rq/`/`rr/`)
//! listed separately. This is what `tendon topic list -t` and the recorder's "all topics" use.
//!
//! Only endpoints of *other* participants are listed (rustdds keeps its own apart), so a tool's
//! own `/rosout` writer does not show up. SEDP carries no history policy: offered profiles have
//! history "unknown" and depth 0, as `ros2 bag record` stores them.

use std::collections::BTreeMap;

use rustdds::{DomainParticipant, GUID};
use tendon_bag::QosProfileDesc;

use crate::{
    node::Runtime,
    params::NodeParams,
    raw::{parse_dds_topic, policies_to_desc, ros_type_name, DdsName},
};

/// One remote DDS reader or writer.
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoint {
    pub guid: GUID,
    /// `pkg/msg/Type` (or the DDS type name if it is not a ROS one).
    pub type_name: String,
    pub dds_type_name: String,
    pub qos: QosProfileDesc,
    /// `RIHS01_…` if the endpoint announced one in USER_DATA (`typehash=…;`, rmw ≥ Iron).
    pub type_hash: Option<String>,
}

impl Endpoint {
    /// The GUID as 32 hex digits (what `ros2 topic info -v` prints, without dots).
    pub fn guid_hex(&self) -> String {
        self.guid.to_bytes().iter().map(|b| format!("{b:02x}")).collect()
    }
    /// The participant's GUID prefix (first 12 bytes) as hex: endpoints with the same prefix
    /// live in the same process.
    pub fn participant_hex(&self) -> String {
        self.guid.to_bytes()[..12].iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// A ROS topic (`rt/…`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TopicEntry {
    /// ROS name, `/…`.
    pub name: String,
    /// Distinct `pkg/msg/Type` names seen on it (more than one is a type conflict).
    pub type_names: Vec<String>,
    pub publishers: Vec<Endpoint>,
    pub subscribers: Vec<Endpoint>,
}

impl TopicEntry {
    pub fn publisher_count(&self) -> usize {
        self.publishers.len()
    }
    pub fn subscription_count(&self) -> usize {
        self.subscribers.len()
    }
    /// The first type name (the usual single one).
    pub fn type_name(&self) -> &str {
        self.type_names.first().map_or("", String::as_str)
    }
    /// Offered QoS of every writer.
    pub fn offered_qos(&self) -> Vec<QosProfileDesc> {
        self.publishers.iter().map(|p| p.qos).collect()
    }
}

/// A ROS service (`rq/<name>Request` + `rr/<name>Reply`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ServiceEntry {
    pub name: String,
    /// `pkg/srv/Type` (from the request type `pkg/srv/Type_Request`).
    pub type_names: Vec<String>,
    /// Request readers: servers.
    pub servers: Vec<Endpoint>,
    /// Request writers: clients.
    pub clients: Vec<Endpoint>,
}

/// A snapshot of the discovered graph.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Graph {
    /// Sorted by name.
    pub topics: Vec<TopicEntry>,
    /// Sorted by name.
    pub services: Vec<ServiceEntry>,
}

impl Graph {
    pub fn topic(&self, name: &str) -> Option<&TopicEntry> {
        self.topics.iter().find(|t| t.name == name)
    }
    pub fn service(&self, name: &str) -> Option<&ServiceEntry> {
        self.services.iter().find(|s| s.name == name)
    }
    /// Topics with at least one writer.
    pub fn published_topics(&self) -> impl Iterator<Item = &TopicEntry> {
        self.topics.iter().filter(|t| !t.publishers.is_empty())
    }
}

fn type_hash_of(user_data: &[u8]) -> Option<String> {
    let s = std::str::from_utf8(user_data).ok()?;
    s.split(';').find_map(|kv| kv.trim().strip_prefix("typehash=")).map(|h| h.trim_end_matches('\0').to_string()).filter(|h| !h.is_empty())
}

fn endpoint(guid: GUID, dds_type: &str, qos: &rustdds::QosPolicies, user_data: &[u8]) -> Endpoint {
    Endpoint {
        guid,
        type_name: ros_type_name(dds_type).unwrap_or_else(|| dds_type.to_string()),
        dds_type_name: dds_type.to_string(),
        qos: policies_to_desc(qos),
        type_hash: type_hash_of(user_data),
    }
}

fn push_type(v: &mut Vec<String>, t: &str) {
    if !v.iter().any(|x| x == t) {
        v.push(t.to_string());
    }
}

/// `pkg/srv/Type_Request` / `_Response` → `pkg/srv/Type`.
fn service_type(t: &str) -> String {
    t.strip_suffix("_Request").or_else(|| t.strip_suffix("_Response")).unwrap_or(t).to_string()
}

/// The graph as `dp`'s discovery sees it now.
pub fn graph(dp: &DomainParticipant) -> Graph {
    let mut topics: BTreeMap<String, TopicEntry> = BTreeMap::new();
    let mut services: BTreeMap<String, ServiceEntry> = BTreeMap::new();
    for w in dp.discovered_writers() {
        let d = &w.publication_topic_data;
        let ep = endpoint(d.key, &d.type_name, &d.qos(), &w.user_data);
        match parse_dds_topic(&d.topic_name) {
            DdsName::Topic(name) => {
                let t = topics.entry(name.clone()).or_insert_with(|| TopicEntry { name, ..Default::default() });
                push_type(&mut t.type_names, &ep.type_name);
                t.publishers.push(ep);
            }
            DdsName::Request(name) => {
                let s = services.entry(name.clone()).or_insert_with(|| ServiceEntry { name, ..Default::default() });
                push_type(&mut s.type_names, &service_type(&ep.type_name));
                s.clients.push(ep);
            }
            DdsName::Reply(name) => {
                let s = services.entry(name.clone()).or_insert_with(|| ServiceEntry { name, ..Default::default() });
                push_type(&mut s.type_names, &service_type(&ep.type_name));
            }
            DdsName::Other(_) => {}
        }
    }
    for r in dp.discovered_readers() {
        let d = &r.subscription_topic_data;
        let ep = endpoint(d.key(), d.type_name(), &d.qos(), &r.user_data);
        match parse_dds_topic(d.topic_name()) {
            DdsName::Topic(name) => {
                let t = topics.entry(name.clone()).or_insert_with(|| TopicEntry { name, ..Default::default() });
                push_type(&mut t.type_names, &ep.type_name);
                t.subscribers.push(ep);
            }
            DdsName::Request(name) => {
                let s = services.entry(name.clone()).or_insert_with(|| ServiceEntry { name, ..Default::default() });
                push_type(&mut s.type_names, &service_type(&ep.type_name));
                s.servers.push(ep);
            }
            DdsName::Reply(name) => {
                let s = services.entry(name.clone()).or_insert_with(|| ServiceEntry { name, ..Default::default() });
                push_type(&mut s.type_names, &service_type(&ep.type_name));
            }
            DdsName::Other(_) => {}
        }
    }
    Graph { topics: topics.into_values().collect(), services: services.into_values().collect() }
}

/// The graph as this node's participant sees it now.
pub fn graph_of<P: NodeParams>(rt: &Runtime<P>) -> Graph {
    graph(&rt.context().domain_participant())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_hash_is_read_from_user_data() {
        assert_eq!(type_hash_of(b"typehash=RIHS01_abc;").as_deref(), Some("RIHS01_abc"));
        assert_eq!(type_hash_of(b""), None);
        assert_eq!(service_type("std_srvs/srv/Trigger_Request"), "std_srvs/srv/Trigger");
    }
}
