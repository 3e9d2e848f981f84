//! `force_reference_node`: [`sea_nodes::force_reference`] on the controller runtime.
fn main() {
    tendon_runtime::controller::main::<sea_nodes::force_reference::ForceReference>("force_reference_node");
}
