//! `virtual_leg_plant`: the seed 004 virtual-leg plant node ([`plant_simulator::virtual_leg`]).

fn main() {
    tendon_runtime::plant::main::<plant_simulator::virtual_leg::VirtualLegPlantNode>("virtual_leg_plant")
}
