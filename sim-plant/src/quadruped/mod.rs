//! Planar (sagittal) model of seed 002's 400 g quadruped with tunable compliant laminate legs.
//!
//! - Body 0.396 kg (paper) on four legs; hips one body length apart (0.118 m: the paper's
//!   0.52 m/s = 4.4 body lengths/s), pitch inertia of the hand-sized footprint.
//! - Each leg: hip servo (XL330-M077, 77.4:1) swinging the leg; knee servo (XL330-M288,
//!   288.4:1, "it supports most of the robot's weight") driving the knee input link through
//!   the cable transmission (ratio, friction); the series spring between input link and the
//!   four-bar's crank, the parallel spring between input link and the ground link (body); the
//!   four-bar turns 1.16 rad of crank into 6 cm of leg length along a straight foot path.
//! - Servos as §IV: inertia (armature) – spring (position gain) – damper (D gain, back-EMF),
//!   a torque limit (duty saturation, so the torque–speed line of a DC motor) and static friction.
//! - Ground: penalty contact, Coulomb friction μ = 0.39 (§V-D) with stick–slip anchors.
//! - Variants S1, S2, S3 ([`LegVariant`]) with the stiffness values documented there.
//!
//! Why planar: the robot has no abduction/adduction ("we initially plan to study the impact
//! of passive stiffness in only the sagittal plane", §II-B), every actuator and spring acts in
//! the sagittal plane, and the pronk and trot metrics (forward speed, body height, servo
//! power) are sagittal. Roll and yaw are not modelled: the left and right legs of a pair sit
//! at the same hip point of the plane but keep their own states and contacts, so a trot's
//! diagonal pairs load front and rear alternately and pitch is balanced.
//!
//! Pure: no DDS, no clock; time is `params.time_step_s` per [`QuadrupedPlant::step`].

mod metrics;
mod model;
mod params;

pub use metrics::{cost_of_transport, linear_fit, run_metrics, LinearFit, RunMetrics, RunSample};

pub use model::{
    energy, foot_positions_m, hip_offset_m, QuadrupedEnergy, QuadrupedError, QuadrupedInput, QuadrupedPlant, QuadrupedState, NUM_LEGS,
};
pub use params::{BodyParams, ContactParams, LegGeometry, LegSprings, LegVariant, QuadrupedParams, QuadrupedParamsError, ServoParams};
