//! `cpg_node`: [`cpg_node::gait`] on the controller runtime.
fn main() {
    tendon_runtime::controller::main::<cpg_node::gait::CpgNode>("cpg_node");
}
