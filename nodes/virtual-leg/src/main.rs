//! `virtual_leg_node`: [`virtual_leg_node::leg`] on the controller runtime.
fn main() {
    tendon_runtime::controller::main::<virtual_leg_node::leg::VirtualLegNode>("virtual_leg_node");
}
