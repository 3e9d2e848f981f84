//! The QoS profiles Tendon uses, set explicitly everywhere: ros2-client's defaults (publishers keep-last 1,
//! subscriptions best-effort) differ from rclpy's (reliable, volatile, keep-last 10), see NOTES.

use std::time::Duration;

use ros2_client::qos::{Durability, History, Liveliness, Reliability, WhenFull};
/// Re-exported so node crates name QoS without depending on ros2-client.
pub use ros2_client::QosProfile;

fn base(reliability: Reliability, durability: Durability, depth: usize) -> QosProfile {
    QosProfile {
        reliability,
        durability,
        history: History::KeepLast { depth },
        deadline: None,
        lifespan: None,
        liveliness: Liveliness::Automatic,
        liveliness_lease: None,
    }
}

fn reliable() -> Reliability {
    Reliability::Reliable { when_full: WhenFull::Wait(Duration::from_millis(100)) }
}

/// Commands (set-points, stiffness, gains): reliable, volatile, keep-last 10 — rclpy's default, so an
/// rclpy publisher with default QoS matches.
pub fn command() -> QosProfile {
    base(reliable(), Durability::Volatile, 10)
}

/// High-rate state in real-time mode: best-effort keep-last 1 (ROS 2 "sensor data"); a late sample is worthless.
pub fn sensor_data() -> QosProfile {
    base(Reliability::BestEffort, Durability::Volatile, 1)
}

/// Lockstep traffic (state, commands, `/clock` under lockstep): reliable so no tick is ever lost, and
/// transient-local so a reader matched a moment after the first publish still gets it.
pub fn lockstep() -> QosProfile {
    base(reliable(), Durability::TransientLocal, 10)
}

/// `/clock`: rclpy subscribes best-effort depth 1; a reliable writer serves both kinds of reader.
pub fn clock() -> QosProfile {
    base(reliable(), Durability::Volatile, 1)
}

/// `/diagnostics`: reliable, keep-last 10.
pub fn diagnostics() -> QosProfile {
    base(reliable(), Durability::Volatile, 10)
}

/// `/tendon/ready`: reliable, transient-local, one sample per writer (each node's latest announcement).
pub fn ready() -> QosProfile {
    base(reliable(), Durability::TransientLocal, 1)
}

/// A recorder's or test probe's reader of lockstep traffic: like [`lockstep`] but a deep history, so a reader
/// that takes in bursts never has an untaken sample overwritten (a keep-last-10 reader lost 4–23 % of the
/// states of a plant running 12× real time).
pub fn capture() -> QosProfile {
    base(reliable(), Durability::TransientLocal, 100_000)
}

/// Like [`capture`] but volatile, so it also matches volatile writers (rclpy's default, `tendon topic pub`).
pub fn capture_volatile() -> QosProfile {
    base(reliable(), Durability::Volatile, 100_000)
}
