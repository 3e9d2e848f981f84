//! `quadruped_plant`: the seed 002 planar quadruped plant node ([`plant_simulator::quadruped`]).

fn main() {
    tendon_runtime::plant::main::<plant_simulator::quadruped::QuadrupedPlantNode>("quadruped_plant")
}
