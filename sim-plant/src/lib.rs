//! Pure plant physics for Tendon: integrators and physical models of spring-driven actuators.
//! No DDS, no clocks, no I/O: time and inputs are arguments.

pub mod amasc;
pub mod effects;
pub mod hopper;
pub mod ident;
pub mod integrate;
pub mod optimize;
pub mod quadruped;
pub mod sea;
pub mod virtual_leg;

pub use integrate::{rk4_integrate, rk4_step};
pub use sea::{CableCourse, SeaEffects, SeaError, SeaLoad, SeaParams, SeaParamsError, SeaPlant, SeaPlantState, SpringSet, SpringStiffness};
