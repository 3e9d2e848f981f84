//! Force reference node: the upstream link of a chained lockstep graph (reference → SEA controller →
//! plant). Answers each state on its tick grid with a `ForceCommand` stamped with the same t_k, the
//! force taken from a [`ReferenceProfile`]. The SEA controller (`reference_source: upstream`) waits for
//! it before answering the plant, so the chain stays deterministic.

use std::time::Duration;

use sea_control::{force_reference_n, ReferenceProfile};
use serde::{Deserialize, Serialize};
use tendon_msgs::{
    msg::{ForceCommand, SeaState},
    std_msgs::msg::Header,
};
use tendon_runtime::{
    lockstep::{period_ns, Stamped, TickGrid},
    qos, NodeParams, Runtime,
};

/// The node reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
struct RefParams {
    /// Tick rate, Hz: one force_command per period, counted from the first state.
    #[schemars(range(max = tendon_runtime::lockstep::MAX_RATE_HZ), extend("exclusiveMinimum" = 0.0))]
    rate_hz: f64,
    /// Joint name written into each force_command.
    joint: String,
    /// Wait this long (wall) for the plant and a reader of force_command before giving up, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    startup_timeout_s: f64,
    /// F_ref(t), N (sea_control::ReferenceProfile: constant, step, sine or a sequence of them, t counted from the first state).
    reference: ReferenceProfile,
}

impl Default for RefParams {
    fn default() -> Self {
        RefParams { rate_hz: 1000.0, joint: "knee".into(), startup_timeout_s: 30.0, reference: ReferenceProfile::default_run() }
    }
}

impl NodeParams for RefParams {
    fn validate(&self) -> Result<(), String> {
        period_ns(self.rate_hz).map(|_| ()).ok_or(format!("rate_hz must be finite and > 0, got {}", self.rate_hz))
    }
}

fn main() {
    tendon_runtime::run_main("force_reference_node", run);
}

fn run() -> anyhow::Result<()> {
    let mut rt = Runtime::<RefParams>::from_env("force_reference")?;
    let p = rt.params().get();
    let state_sub = rt.subscription::<SeaState>("state", qos::lockstep())?;
    let out = rt.publisher::<ForceCommand>("force_command", qos::lockstep())?;
    let started = rt.start_when(
        Duration::from_secs_f64(p.startup_timeout_s),
        |rt| state_sub.publisher_count(rt) >= 1 && out.subscription_count(rt) >= 1,
        || format!("no plant on {} or no reader of {}", state_sub.topic(), out.topic()),
    )?;
    if !started {
        return Ok(());
    }
    // dt is not used: the reference is a function of time.
    let mut grid = TickGrid::new(period_ns(p.rate_hz).unwrap_or(1_000_000), true);
    let mut sent = 0u64;
    while !rt.shutdown_requested() {
        rt.spin_once(Duration::from_millis(50));
        while let Some(s) = state_sub.take() {
            let t = s.stamp_ns();
            if grid.accept(t).is_none() {
                continue;
            }
            out.publish(ForceCommand {
                header: Header { stamp: s.header.stamp.clone(), frame_id: s.header.frame_id.clone() },
                joint: p.joint.clone(),
                force_n: force_reference_n(&p.reference, grid.elapsed_s(t)),
            })?;
            sent += 1;
        }
    }
    rt.summary(&serde_json::json!({ "references_sent": sent }));
    Ok(())
}
