//! `amasc_setpoint_node`: [`amasc_setpoint_node::AmascSetpoint`] on the controller runtime.
fn main() {
    tendon_runtime::controller::main::<amasc_setpoint_node::AmascSetpoint>("amasc_setpoint_node");
}
