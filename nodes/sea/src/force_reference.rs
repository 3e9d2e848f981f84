//! Force reference: the upstream link of a chained lockstep graph (reference → SEA controller →
//! plant). Answers each state with a `ForceCommand` stamped with the same t_k, the force taken from a
//! [`ReferenceProfile`] at the time since the first state. The SEA controller
//! (`reference_source: upstream`) waits for it before answering the plant, so the chain stays
//! deterministic.

use sea_control::{force_reference_n, ReferenceProfile};
use serde::{Deserialize, Serialize};
use tendon_contract::{Backend, Binder, Controller, Io, Out, OutputSpec, RunParams, Tick};
use tendon_msgs::msg::{ForceCommand, SeaState};

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RefParams {
    /// Joint name copied into each command.
    pub joint: String,
    /// F_ref(t), N (sea_control::ReferenceProfile: constant, step, sine or a sequence of them, t counted from the first state).
    pub reference: ReferenceProfile,
}

impl Default for RefParams {
    fn default() -> Self {
        RefParams { joint: "knee".into(), reference: ReferenceProfile::default_run() }
    }
}

#[derive(Debug)]
pub struct ForceReference {
    p: RefParams,
    out: Out<ForceCommand>,
    sent: u64,
}

impl ForceReference {
    fn answer(&mut self, tick: &Tick, force_n: f64, io: &mut Io<'_>) {
        io.publish(&self.out, ForceCommand { header: tick.header.clone(), joint: self.p.joint.clone(), force_n });
        self.sent += 1;
    }
}

impl Controller for ForceReference {
    const NAME: &'static str = "force_reference";
    type Params = RefParams;
    type State = SeaState;

    fn run_defaults() -> RunParams {
        RunParams::at(1000.0)
    }
    fn validate(_: &RefParams, _: &RunParams) -> Result<(), String> {
        Ok(())
    }
    fn new<B: Backend>(p: &RefParams, _: &RunParams, b: &mut Binder<'_, B>) -> Result<Self, String> {
        Ok(ForceReference { p: p.clone(), out: b.output(OutputSpec::answer("force_command"))?, sent: 0 })
    }
    fn update(&mut self, tick: &Tick, _: &SeaState, io: &mut Io<'_>) -> Result<(), String> {
        // dt is not used: the reference is a function of time.
        let f = force_reference_n(&self.p.reference, tick.elapsed_s);
        self.answer(tick, f, io);
        Ok(())
    }
    fn safe_output(&mut self, tick: &Tick, _: Option<&SeaState>, io: &mut Io<'_>) {
        // The reference does not depend on the state: a bad state still gets the scheduled reference.
        let f = force_reference_n(&self.p.reference, tick.elapsed_s);
        self.answer(tick, f, io);
    }
    fn params_changed(&mut self, p: &RefParams, _: &RunParams) -> Result<Option<String>, String> {
        self.p = p.clone();
        Ok(None)
    }
    fn summary(&self) -> serde_json::Value {
        serde_json::json!({ "references_sent": self.sent })
    }
}
