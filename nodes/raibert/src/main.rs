//! `raibert_node`: [`raibert_node::hopper`] on the controller runtime.
fn main() {
    tendon_runtime::controller::main::<raibert_node::hopper::RaibertNode>("raibert_node");
}
