//! AMASC control laws (seed 001 §3.2, §4.1): the set-point law of eqs. (6)–(9) with the
//! pretension feed-forward ([`setpoint`]) and the stiffness scheduler's AMASC part ([`scheduler`]).
//! Pure: no DDS, no clock, no I/O; time is the `dt_s` argument.

pub mod calibration;
pub mod scheduler;
pub mod setpoint;
pub mod spring;

pub use scheduler::{
    InversionMethod, RequestError, ScheduleStatus, ScheduledImpedance, SchedulerError, SchedulerParams, SchedulerParamsError,
    SchedulerState, StiffnessRequest, StiffnessScheduler,
};
pub use setpoint::{
    AcceptedCommand, AmascMeasurement, Correction, CorrectionReason, Corrections, ImpedanceCommand, PretensionGains, PretensionOutput,
    SetpointController, SetpointError, SetpointOutput, SetpointParams, SetpointParamsError, SetpointState, SetpointStatus,
};
pub use spring::{KEffModel, ModelError};
