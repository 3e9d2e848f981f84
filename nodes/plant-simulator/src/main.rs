//! `plant_simulator`: the seed 003 Bowden-cable SEA plant node ([`plant_simulator::sea`]).

fn main() {
    tendon_runtime::plant::main::<plant_simulator::sea::SeaPlantNode>("plant_simulator")
}
