//! `std_srvs/srv/Trigger` servers (empty request; `bool success`, `string message` response), the
//! shape of the player's `~/pause`, `~/resume`, `~/toggle_paused`, `~/play_next`: callable with
//! `ros2 service call /bag_player/pause std_srvs/srv/Trigger` and by any Trigger client.
//! (rosbag2 itself serves `rosbag2_interfaces/srv/Pause` etc. with empty responses; Trigger is the
//! standard type closest to that, and it is installed everywhere ROS 2 is.)

use ros2_client::{Name, ServiceMapping, ServiceTypeName};
use serde::{Deserialize, Serialize};

use crate::{node::Runtime, params::NodeParams, qos, RuntimeError};

/// `std_srvs/srv/Trigger_Request`: an empty message has rosidl's one placeholder byte.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for TriggerRequest {}

/// `std_srvs/srv/Trigger_Response`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
impl ros2_client::Message for TriggerResponse {}

/// Identifies one received request, to answer it.
#[derive(Debug, Clone, Copy)]
pub struct TriggerCall(ros2_client::RmwRequestId);

/// A Trigger server registered on the node's poll loop.
pub struct TriggerServer {
    inner: ros2_client::Server<TriggerRequest, TriggerResponse>,
    name: String,
}

impl std::fmt::Debug for TriggerServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "TriggerServer({})", self.name)
    }
}

impl TriggerServer {
    /// Serves `service` (resolved against the node: `~/pause` → `/<node>/pause`).
    pub fn new<P: NodeParams>(rt: &mut Runtime<P>, service: &str) -> Result<Self, RuntimeError> {
        let resolved = rt.resolve(service)?;
        let name = Name::parse(&resolved).map_err(|e| RuntimeError::Dds(format!("service name {resolved}: {e:?}")))?;
        let mut inner = rt
            .ros_node()
            .create_server::<TriggerRequest, TriggerResponse>(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new("std_srvs", "Trigger"),
                qos::command(),
                qos::command(),
            )
            .map_err(|e| RuntimeError::Dds(format!("service {resolved}: {e:?}")))?;
        rt.register(&mut inner)?;
        Ok(Self { inner, name: resolved })
    }

    /// The next request, if any.
    pub fn take(&self) -> Option<TriggerCall> {
        match self.inner.receive_request() {
            Ok(Some((id, _))) => Some(TriggerCall(id)),
            Ok(None) => None,
            Err(e) => {
                eprintln!("[warn] {}: unreadable request: {e:?}", self.name);
                None
            }
        }
    }

    /// Answers `call`.
    pub fn reply(&self, call: TriggerCall, success: bool, message: &str) -> Result<(), RuntimeError> {
        self.inner
            .send_response(call.0, TriggerResponse { success, message: message.to_string() })
            .map_err(|e| RuntimeError::Dds(format!("{}: reply: {e:?}", self.name)))
    }

    pub fn name(&self) -> &str {
        &self.name
    }
}
