//! Pure plant physics for Tendon: integrators and physical models of spring-driven actuators.
//! No DDS, no clocks, no I/O: time and inputs are arguments.

pub mod amasc;
pub mod integrate;
pub mod sea;

pub use integrate::{rk4_integrate, rk4_step};
pub use sea::{
    SeaEffects, SeaError, SeaLoad, SeaParams, SeaParamsError, SeaPlant, SeaPlantState, SpringSet,
    SpringStiffness,
};
