//! `stiffness_scheduler_node`: one binary, one adapter per `profile` (see the library).
use stiffness_schedule::ProfileKind;
use stiffness_scheduler_node::{
    amasc::DirectScheduler, frequency::FrequencyScheduler, phase::PhaseScheduler, terrain::TerrainScheduler, NODE_NAME,
};
use tendon_runtime::controller::main as run;

const EXE: &str = "stiffness_scheduler_node";

fn main() {
    // The profile picks the node's type (its state and outputs), so it is read before the node exists.
    let profile = match tendon_runtime::node::param_override_from_env(NODE_NAME, "profile") {
        Ok(None) => ProfileKind::default(),
        Ok(Some(v)) => match serde_json::from_value(v) {
            Ok(p) => p,
            Err(e) => tendon_runtime::fatal(EXE, anyhow::anyhow!("parameter profile: {e}")),
        },
        Err(e) => tendon_runtime::fatal(EXE, e),
    };
    match profile {
        ProfileKind::Direct => run::<DirectScheduler>(EXE),
        ProfileKind::Phase => run::<PhaseScheduler>(EXE),
        ProfileKind::Terrain => run::<TerrainScheduler>(EXE),
        ProfileKind::Frequency => run::<FrequencyScheduler>(EXE),
    }
}
