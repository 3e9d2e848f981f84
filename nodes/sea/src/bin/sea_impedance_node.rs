//! `sea_impedance_node`: [`sea_nodes::impedance`] on the controller runtime.
fn main() {
    tendon_runtime::controller::main::<sea_nodes::impedance::SeaImpedance>("sea_impedance_node");
}
