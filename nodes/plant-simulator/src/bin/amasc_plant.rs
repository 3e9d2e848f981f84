//! `amasc_plant`: the seed 001 AMASC plant node ([`plant_simulator::amasc`]).

fn main() {
    tendon_runtime::plant::main::<plant_simulator::amasc::AmascPlantNode>("amasc_plant")
}
