//! The ROS 2 nodes as `ros2 node list` (rcl_get_node_names_and_namespaces) sees them.
//!
//! Nodes are not DDS entities: each participant publishes, reliable and transient-local, one
//! `ros_discovery_info` sample (rmw_dds_common `ParticipantEntitiesInfo`) naming the nodes it hosts
//! and their readers/writers. ros2-client keeps its own copy of that bookkeeping private, so this
//! module reads the topic with its own reader. Topics and types are in [`crate::discovery`].
//!
//! Only *remote* participants are listed: a tool sees the graph without itself in it.

use std::collections::{BTreeMap, BTreeSet};

use ros2_client::{builtin_topics::ros_discovery, entities_info::ParticipantEntitiesInfo, Context, Gid};
use rustdds::{no_key::DataReader, policy, CDRDeserializerAdapter, DomainParticipant, QosPolicyBuilder, ReadCondition, TopicKind, GUID};

use crate::RuntimeError;

/// A node as `rcl_get_node_names_and_namespaces` reports it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId {
    pub namespace: String,
    pub name: String,
}

impl NodeId {
    /// `/ns/name` (or `/name` in the root namespace).
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" || self.namespace.is_empty() {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace.trim_end_matches('/'), self.name)
        }
    }
    /// Hidden nodes (a name starting with `_`) are left out of `ros2 node list` without `-a`.
    pub fn is_hidden(&self) -> bool {
        self.name.starts_with('_')
    }
}

fn gid16(guid: GUID) -> [u8; 16] {
    Gid::from(guid).to_bytes16()
}

fn prefix(g: &[u8]) -> [u8; 12] {
    let mut p = [0u8; 12];
    p.copy_from_slice(&g[..12]);
    p
}

/// A live view of the graph's nodes.
pub struct NodeGraph {
    participant: DomainParticipant,
    reader: DataReader<ParticipantEntitiesInfo, CDRDeserializerAdapter<ParticipantEntitiesInfo>>,
    /// Latest nodes per participant GUID prefix.
    nodes: BTreeMap<[u8; 12], Vec<NodeId>>,
}

impl std::fmt::Debug for NodeGraph {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeGraph").field("participants", &self.nodes.len()).finish()
    }
}

impl NodeGraph {
    /// Starts watching the graph on `context`'s participant.
    pub fn new(context: &Context) -> Result<Self, RuntimeError> {
        let participant = context.domain_participant();
        let dds = |what: &str, e: &dyn std::fmt::Debug| RuntimeError::Dds(format!("graph {what}: {e:?}"));
        // rmw publishes ros_discovery_info reliable + transient-local, one sample per participant: a
        // transient-local reader gets every participant's current sample as soon as it matches. All
        // participants share one (keyless) instance, so keep all history, not the last 1.
        let qos = QosPolicyBuilder::new()
            .durability(policy::Durability::TransientLocal)
            .reliability(policy::Reliability::Reliable { max_blocking_time: rustdds::Duration::ZERO })
            .history(policy::History::KeepAll)
            .build();
        let topic = participant
            .create_topic(ros_discovery::TOPIC_NAME.to_string(), ros_discovery::TYPE_NAME.to_string(), &qos, TopicKind::NoKey)
            .map_err(|e| dds("topic", &e))?;
        let subscriber = participant.create_subscriber(&qos).map_err(|e| dds("subscriber", &e))?;
        let reader =
            subscriber.create_datareader_no_key_cdr::<ParticipantEntitiesInfo>(&topic, Some(qos)).map_err(|e| dds("reader", &e))?;
        Ok(NodeGraph { participant, reader, nodes: BTreeMap::new() })
    }

    /// Takes the `ros_discovery_info` samples received since the last call.
    pub fn refresh(&mut self) {
        loop {
            match self.reader.take(64, ReadCondition::any()) {
                Ok(samples) if samples.is_empty() => break,
                Ok(samples) => {
                    for s in samples {
                        let info = s.into_value();
                        let nodes = info
                            .nodes()
                            .iter()
                            .map(|n| NodeId { namespace: n.namespace().to_string(), name: n.name().to_string() })
                            .collect();
                        self.nodes.insert(prefix(info.gid().as_bytes()), nodes);
                    }
                }
                Err(e) => {
                    log::warn!("ros_discovery_info: {e:?}");
                    break;
                }
            }
        }
    }

    /// Participants (GUID prefixes) with at least one endpoint still discovered: a participant that
    /// left (lease expired) loses its endpoints, and its nodes must go with it.
    fn live_participants(&self) -> BTreeSet<[u8; 12]> {
        let mut live = BTreeSet::new();
        for w in self.participant.discovered_writers() {
            live.insert(prefix(&gid16(w.writer_proxy.remote_writer_guid)));
        }
        for r in self.participant.discovered_readers() {
            live.insert(prefix(&gid16(r.reader_proxy.remote_reader_guid)));
        }
        live
    }

    /// Participants whose endpoints are discovered but whose `ros_discovery_info` has not arrived
    /// yet. Fast DDS's first samples to a RustDDS reader arrive 1–1.4 s after matching (NOTES
    /// pitfall 3), so a tool waits for this to reach 0 (a plain DDS participant never sends one:
    /// bound the wait).
    pub fn pending_participants(&mut self) -> usize {
        self.refresh();
        self.live_participants().iter().filter(|p| !self.nodes.contains_key(*p)).count()
    }

    /// Every remote node, sorted (duplicates kept: two nodes with one name are a real problem to show).
    pub fn nodes(&mut self) -> Vec<NodeId> {
        self.refresh();
        let live = self.live_participants();
        let mut out: Vec<NodeId> = self.nodes.iter().filter(|(p, _)| live.contains(*p)).flat_map(|(_, n)| n.iter().cloned()).collect();
        out.sort();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fully_qualified_names_and_hidden_nodes() {
        let n = NodeId { namespace: "/sea".into(), name: "plant".into() };
        assert_eq!(n.fully_qualified_name(), "/sea/plant");
        assert!(!n.is_hidden());
        assert!(NodeId { namespace: "/".into(), name: "_cli".into() }.is_hidden());
    }
}
