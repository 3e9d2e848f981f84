//! `hopper_plant`: the issue 6 planar hopper plant node ([`plant_simulator::hopper`]).

fn main() {
    tendon_runtime::plant::main::<plant_simulator::hopper::HopperPlantNode>("hopper_plant")
}
