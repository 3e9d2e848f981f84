//! Raibert hop control (Raibert, *Legged Robots That Balance*, 1986) with the seed 001 §4.3
//! energy modification, using the terrain-adaptation stiffness schedule (seed 001 §2) of
//! `stiffness_schedule::terrain`.
//! Pure: time is the `dt_s` argument; no DDS, clock or I/O.

pub mod controller;
/// The terrain schedule the controller runs (it lives with the other stiffness profiles).
pub use stiffness_schedule::terrain as schedule;

pub use controller::{
    HopCommand, HopMeasurement, HopOutput, KneeSpringMeasurement, Phase, RaibertController, RaibertError, RaibertParams,
    RaibertParamsError, RaibertState,
};
pub use schedule::{
    GroundEstimate, GroundStiffnessEstimator, LegStiffnessEstimator, ScheduleParams, ScheduleParamsError, StiffnessSchedule,
    StiffnessScheduleState,
};
