//! The planar hopper: state, RK4 with event location, energy ledger.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::terrain::{Terrain, TerrainError, TerrainSegment};
use crate::amasc::{AmascParams, AmascParamsError, CableSpring};

/// Which knee spring the leg has (seed 001 §4.3: ideal actuator first, then the AMASC).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum KneeModel {
    /// AMASC rotational model (Fig. 4a): motor `J1, B1, r1` drives the set-point `x1 = θ1 r1`,
    /// `F_eff(x3, e − x1)` from the cable pulleys; pretension `x3` rate-limited. Use
    /// [`AmascParams::running`] (§4.3: springs ten times stiffer than the bench).
    Amasc(AmascParams),
    /// Ideal spring `F = k (e − s)`: stiffness `k` and set-point `s` are inputs applied instantly.
    Ideal,
}

/// Hopper parameters (module doc has the table with sources).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HopperParams {
    /// Body (torso) mass, kg. Hip at its centre of mass.
    pub body_mass_kg: f64,
    /// Body pitch inertia about its centre of mass, kg m².
    pub body_pitch_inertia_kg_m2: f64,
    /// Unsprung foot point mass, kg (the leg itself is massless).
    pub foot_mass_kg: f64,
    /// Leg length at zero knee deflection `l0`, m (extension `e = l − l0`).
    pub leg_rest_length_m: f64,
    /// Smallest leg length before the step is refused, m.
    pub leg_min_length_m: f64,
    /// Gravity, m/s².
    pub gravity_m_per_s2: f64,
    /// Leg-side viscous damping along the leg `b2`, N s/m (Table 3: `B2/r2² = 38`).
    pub leg_damping_n_s_per_m: f64,
    /// Knee spring.
    pub knee: KneeModel,
    /// Ground along x.
    pub terrain: Terrain,
    /// `v_s` of the regularised Coulomb friction `F_t = −μ F_n tanh(v/v_s)`, m/s.
    pub friction_smoothing_velocity_m_per_s: f64,
    /// Touchdown / lift-off times are located by bisection to this tolerance, s.
    pub event_tolerance_s: f64,
}

impl Default for HopperParams {
    fn default() -> Self {
        Self {
            body_mass_kg: 29.0,
            body_pitch_inertia_kg_m2: 3.0,
            foot_mass_kg: 1.0,
            leg_rest_length_m: 1.0,
            leg_min_length_m: 0.5,
            gravity_m_per_s2: 9.81,
            leg_damping_n_s_per_m: 38.0,
            knee: KneeModel::Amasc(AmascParams::running()),
            terrain: Terrain::default(),
            friction_smoothing_velocity_m_per_s: 0.1,
            event_tolerance_s: 1.0e-9,
        }
    }
}

/// What is wrong with [`HopperParams`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HopperParamsError {
    /// A field must be finite and > 0 (or ≥ 0 for damping).
    #[error("{name} = {value} out of range")]
    OutOfRange {
        /// Field.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// The AMASC parameters are invalid.
    #[error("knee: {0}")]
    Knee(#[from] AmascParamsError),
    /// The terrain is invalid.
    #[error("terrain: {0}")]
    Terrain(#[from] TerrainError),
}

impl HopperParams {
    /// Body + foot, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.body_mass_kg + self.foot_mass_kg
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), HopperParamsError> {
        let positive = [
            ("body_mass_kg", self.body_mass_kg),
            ("body_pitch_inertia_kg_m2", self.body_pitch_inertia_kg_m2),
            ("foot_mass_kg", self.foot_mass_kg),
            ("leg_rest_length_m", self.leg_rest_length_m),
            ("leg_min_length_m", self.leg_min_length_m),
            ("friction_smoothing_velocity_m_per_s", self.friction_smoothing_velocity_m_per_s),
            ("event_tolerance_s", self.event_tolerance_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(HopperParamsError::OutOfRange { name, value });
            }
        }
        for (name, value) in [("gravity_m_per_s2", self.gravity_m_per_s2), ("leg_damping_n_s_per_m", self.leg_damping_n_s_per_m)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(HopperParamsError::OutOfRange { name, value });
            }
        }
        if self.leg_min_length_m >= self.leg_rest_length_m {
            return Err(HopperParamsError::OutOfRange { name: "leg_min_length_m", value: self.leg_min_length_m });
        }
        if let KneeModel::Amasc(a) = &self.knee {
            a.validate()?;
        }
        self.terrain.validate()?;
        Ok(())
    }
}

/// Inputs, held over one step. Fields a knee model does not use are ignored.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HopperInput {
    /// Hip torque on the leg (reaction on the body), positive swings the foot forward (+x), N m.
    pub hip_torque_n_m: f64,
    /// AMASC motor torque `τ1`, N m.
    pub motor_torque_n_m: f64,
    /// AMASC pretension command `x3*`, m (reached at the rate limit).
    pub pretension_command_m: f64,
    /// Ideal knee stiffness `k`, N/m (applied instantly).
    pub ideal_stiffness_n_per_m: f64,
    /// Ideal knee set-point `s` (rest extension), m (applied instantly).
    pub ideal_setpoint_m: f64,
}

/// Energy ledger, J. `mechanical(now) − mechanical(0) = work_total − dissipated_total`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyLedger {
    /// `∫ τ_hip (φ̇ − θ̇_b) dt`.
    pub hip_work_j: f64,
    /// `∫ τ1 θ̇1 dt` (AMASC motor).
    pub motor_work_j: f64,
    /// `∫ ∂U/∂x3 ẋ3 dt` (AMASC pretension drive).
    pub pretension_work_j: f64,
    /// Spring-energy jumps from instant changes of the ideal knee's `k` or `s`.
    pub ideal_knee_work_j: f64,
    /// `∫ b2 ė² + B1 θ̇1² dt`.
    pub knee_damping_dissipated_j: f64,
    /// Ground damper and friction, plus the ground's relaxation after lift-off.
    pub contact_dissipated_j: f64,
}

impl EnergyLedger {
    /// All actuator work, J.
    pub fn work_total_j(&self) -> f64 {
        self.hip_work_j + self.motor_work_j + self.pretension_work_j + self.ideal_knee_work_j
    }
    /// All dissipation, J.
    pub fn dissipated_total_j(&self) -> f64 {
        self.knee_damping_dissipated_j + self.contact_dissipated_j
    }
}

/// Energy split, J.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EnergySplit {
    /// Body (translation + pitch), foot and AMASC motor kinetic energy.
    pub kinetic_j: f64,
    /// `g (m_b z_b + m_f z_f)`.
    pub potential_j: f64,
    /// Knee spring energy (AMASC pair `U(x3+Δx)+U(x3−Δx)` or `½ k (e−s)²`).
    pub knee_spring_j: f64,
    /// Ground spring `½ k_g d²`.
    pub ground_spring_j: f64,
}

impl EnergySplit {
    /// Sum, J.
    pub fn total_j(&self) -> f64 {
        self.kinetic_j + self.potential_j + self.knee_spring_j + self.ground_spring_j
    }
}

/// Full snapshot of the plant (set_state restores it exactly).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HopperState {
    /// Simulated time, s.
    pub time_s: f64,
    /// Body (hip) position `[x, z]`, m.
    pub body_position_m: [f64; 2],
    /// Body velocity, m/s.
    pub body_velocity_m_per_s: [f64; 2],
    /// Body pitch (counter-clockwise, nose-up for +x travel), rad.
    pub body_pitch_rad: f64,
    /// Pitch rate, rad/s.
    pub body_pitch_rate_rad_per_s: f64,
    /// Foot position, m.
    pub foot_position_m: [f64; 2],
    /// Foot velocity, m/s.
    pub foot_velocity_m_per_s: [f64; 2],
    /// AMASC motor angle `θ1`, rad (`x1 = θ1 r1`; 0 for the ideal knee).
    pub motor_angle_rad: f64,
    /// `θ̇1`, rad/s.
    pub motor_velocity_rad_per_s: f64,
    /// AMASC pretension `x3`, m.
    pub pretension_m: f64,
    /// `ẋ3` over the last step, m/s.
    pub pretension_velocity_m_per_s: f64,
    /// Ideal knee stiffness in force, N/m.
    pub ideal_stiffness_n_per_m: f64,
    /// Ideal knee set-point in force, m.
    pub ideal_setpoint_m: f64,
    /// Ground segment the foot is on (fixed at touchdown for the whole stance); `None` in flight.
    pub contact: Option<TerrainSegment>,
    /// Ground depression left after lift-off (relaxes at `k_g/b_g`), m.
    pub ground_depression_m: f64,
    /// Segment the depression belongs to.
    pub last_segment: TerrainSegment,
    /// Touchdowns so far.
    pub touchdowns: u64,
    /// Lift-offs so far.
    pub liftoffs: u64,
    /// Energy ledger.
    pub ledger: EnergyLedger,
}

impl HopperState {
    /// Standing still with the foot `height_m` above the ground, leg vertical, at rest extension 0.
    pub fn dropped(params: &HopperParams, height_m: f64, pretension_m: f64) -> Self {
        let l0 = params.leg_rest_length_m;
        Self {
            time_s: 0.0,
            body_position_m: [0.0, height_m + l0],
            body_velocity_m_per_s: [0.0, 0.0],
            body_pitch_rad: 0.0,
            body_pitch_rate_rad_per_s: 0.0,
            foot_position_m: [0.0, height_m],
            foot_velocity_m_per_s: [0.0, 0.0],
            motor_angle_rad: 0.0,
            motor_velocity_rad_per_s: 0.0,
            pretension_m,
            pretension_velocity_m_per_s: 0.0,
            ideal_stiffness_n_per_m: 0.0,
            ideal_setpoint_m: 0.0,
            contact: None,
            ground_depression_m: 0.0,
            last_segment: params.terrain.at(0.0),
            touchdowns: 0,
            liftoffs: 0,
            ledger: EnergyLedger::default(),
        }
    }
}

/// Kinematics and forces the controller or a logger reads.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct HopperObservation {
    /// Leg length `l`, m.
    pub leg_length_m: f64,
    /// `e = l − l0`, m (the AMASC `x2`).
    pub leg_extension_m: f64,
    /// `ė`, m/s.
    pub leg_extension_rate_m_per_s: f64,
    /// Absolute leg angle from the downward vertical, positive = foot ahead (+x), rad.
    pub leg_angle_rad: f64,
    /// `φ̇`, rad/s.
    pub leg_angle_rate_rad_per_s: f64,
    /// Knee force along the leg pushing the foot out (spring + leg damping), N.
    pub leg_axial_force_n: f64,
    /// Ground normal force, N (0 in flight).
    pub ground_normal_force_n: f64,
    /// Ground tangential force, N.
    pub ground_tangential_force_n: f64,
    /// Foot penetration below z = 0, m (0 in flight).
    pub penetration_m: f64,
    /// AMASC `Δx = e − x1`, m (`e − s` for the ideal knee).
    pub knee_deflection_m: f64,
    /// Centre of mass position, m.
    pub com_position_m: [f64; 2],
    /// Centre of mass velocity, m/s.
    pub com_velocity_m_per_s: [f64; 2],
    /// Foot on the ground.
    pub in_contact: bool,
}

/// Why a step was refused (the state is untouched).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum HopperError {
    /// Bad parameters.
    #[error("params: {0}")]
    Params(#[from] HopperParamsError),
    /// `dt_s` not finite and > 0.
    #[error("time step must be finite and > 0, got {dt_s} s")]
    BadTimeStep {
        /// s.
        dt_s: f64,
    },
    /// An input is NaN/inf.
    #[error("input {field} is not finite: {value}")]
    NonFiniteInput {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// Ideal stiffness must be ≥ 0.
    #[error("ideal stiffness {value} N/m must be >= 0")]
    NegativeStiffness {
        /// N/m.
        value: f64,
    },
    /// Pretension command outside the AMASC range.
    #[error("pretension {requested_m} m outside [{min_m}, {max_m}] m")]
    PretensionOutOfRange {
        /// m.
        requested_m: f64,
        /// m.
        min_m: f64,
        /// m.
        max_m: f64,
    },
    /// A cable would leave the pulley's domain (`x3 + |Δx|` too large).
    #[error("cable extension {z_m} m beyond the pulley limit {max_m} m")]
    CableOverTravel {
        /// m.
        z_m: f64,
        /// m.
        max_m: f64,
    },
    /// The leg collapsed below `leg_min_length_m` (the robot fell).
    #[error("leg length {length_m} m below {min_m} m")]
    LegCollapsed {
        /// m.
        length_m: f64,
        /// m.
        min_m: f64,
    },
    /// The state became non-finite.
    #[error("state diverged")]
    Diverged,
}

const N: usize = 19;
type Y = [f64; N];
// Indices into Y.
const XB: usize = 0;
const ZB: usize = 1;
const TB: usize = 2;
const VXB: usize = 3;
const VZB: usize = 4;
const WB: usize = 5;
const XF: usize = 6;
const ZF: usize = 7;
const VXF: usize = 8;
const VZF: usize = 9;
const TH1: usize = 10;
const W1: usize = 11;
const X3: usize = 12;
const DG: usize = 13;
const E_HIP: usize = 14;
const E_MOTOR: usize = 15;
const E_PRE: usize = 16;
const E_KNEE: usize = 17;
const E_CONTACT: usize = 18;

#[derive(Debug, Clone, Copy)]
struct Drive {
    hip_n_m: f64,
    motor_n_m: f64,
    x3_rate: f64,
    k_ideal: f64,
    s_ideal: f64,
    contact: Option<TerrainSegment>,
    relax: TerrainSegment,
}

#[derive(Debug, Clone, Copy, Default)]
struct Forces {
    l: f64,
    u: [f64; 2],
    n: [f64; 2],
    e: f64,
    e_dot: f64,
    phi_dot: f64,
    dx: f64,
    f_eff: f64,
    axial: f64,
    fn_: f64,
    ft: f64,
}

/// The planar one-legged hopper (module doc).
#[derive(Debug, Clone)]
pub struct HopperPlant {
    params: HopperParams,
    spring: Option<CableSpring>,
    state: HopperState,
}

impl HopperPlant {
    /// Validates `params`; starts 0.1 m above the ground at pretension 0.08 m (or the range's mid).
    pub fn new(params: HopperParams) -> Result<Self, HopperError> {
        params.validate()?;
        let spring = match &params.knee {
            KneeModel::Amasc(a) => Some(a.cable_spring()),
            KneeModel::Ideal => None,
        };
        let x3 = match &params.knee {
            KneeModel::Amasc(a) => 0.08_f64.clamp(a.pretension_range_m[0], a.pretension_range_m[1]),
            KneeModel::Ideal => 0.0,
        };
        let state = HopperState::dropped(&params, 0.1, x3);
        Ok(Self { params, spring, state })
    }

    /// Parameters.
    pub fn params(&self) -> &HopperParams {
        &self.params
    }

    /// Snapshot.
    pub fn state(&self) -> &HopperState {
        &self.state
    }

    /// Restore a snapshot (checked finite).
    pub fn set_state(&mut self, state: HopperState) -> Result<(), HopperError> {
        let y = pack(&state);
        if y.iter().any(|v| !v.is_finite()) {
            return Err(HopperError::Diverged);
        }
        self.state = state;
        Ok(())
    }

    fn motor_radius(&self) -> f64 {
        match &self.params.knee {
            KneeModel::Amasc(a) => a.motor_radius_m,
            KneeModel::Ideal => 0.0,
        }
    }

    #[inline]
    fn forces(&self, y: &Y, d: &Drive) -> Forces {
        let p = &self.params;
        let dxv = y[XF] - y[XB];
        let dzv = y[ZF] - y[ZB];
        let l = (dxv * dxv + dzv * dzv).sqrt().max(1e-9);
        let u = [dxv / l, dzv / l];
        let n = [-u[1], u[0]];
        let rv = [y[VXF] - y[VXB], y[VZF] - y[VZB]];
        let e = l - p.leg_rest_length_m;
        let e_dot = u[0] * rv[0] + u[1] * rv[1];
        let phi_dot = (n[0] * rv[0] + n[1] * rv[1]) / l;
        let (dx, f_eff) = match (&self.spring, &p.knee) {
            (Some(sp), KneeModel::Amasc(a)) => {
                let dx = e - y[TH1] * a.motor_radius_m;
                (dx, sp.f_eff_n(y[X3], dx))
            }
            _ => {
                let dx = e - d.s_ideal;
                (dx, d.k_ideal * dx)
            }
        };
        let axial = -f_eff - p.leg_damping_n_s_per_m * e_dot;
        let (fn_, ft) = match d.contact {
            Some(seg) => {
                let f = seg.stiffness_n_per_m * (-y[ZF]) - seg.damping_n_s_per_m * y[VZF];
                let ft = -seg.friction * f * (y[VXF] / p.friction_smoothing_velocity_m_per_s).tanh();
                (f, ft)
            }
            None => (0.0, 0.0),
        };
        Forces { l, u, n, e, e_dot, phi_dot, dx, f_eff, axial, fn_, ft }
    }

    #[inline]
    fn deriv(&self, y: &Y, d: &Drive) -> Y {
        let p = &self.params;
        let f = self.forces(y, d);
        let perp = d.hip_n_m / f.l;
        let leg = [f.axial * f.u[0] + perp * f.n[0], f.axial * f.u[1] + perp * f.n[1]];
        let g = p.gravity_m_per_s2;
        let mut dy = [0.0; N];
        dy[XB] = y[VXB];
        dy[ZB] = y[VZB];
        dy[TB] = y[WB];
        dy[VXB] = -leg[0] / p.body_mass_kg;
        dy[VZB] = -leg[1] / p.body_mass_kg - g;
        dy[WB] = -d.hip_n_m / p.body_pitch_inertia_kg_m2;
        dy[XF] = y[VXF];
        dy[ZF] = y[VZF];
        dy[VXF] = (leg[0] + f.ft) / p.foot_mass_kg;
        dy[VZF] = (leg[1] + f.fn_) / p.foot_mass_kg - g;
        let mut knee_loss = p.leg_damping_n_s_per_m * f.e_dot * f.e_dot;
        if let (Some(sp), KneeModel::Amasc(a)) = (&self.spring, &p.knee) {
            dy[TH1] = y[W1];
            dy[W1] = (d.motor_n_m - a.motor_damping_n_m_s_per_rad * y[W1] + a.motor_radius_m * f.f_eff) / a.motor_inertia_kg_m2;
            dy[X3] = d.x3_rate;
            dy[E_MOTOR] = d.motor_n_m * y[W1];
            dy[E_PRE] = sp.holding_force_n(y[X3], f.dx) * d.x3_rate;
            knee_loss += a.motor_damping_n_m_s_per_rad * y[W1] * y[W1];
        }
        dy[E_HIP] = d.hip_n_m * (f.phi_dot - y[WB]);
        dy[E_KNEE] = knee_loss;
        match d.contact {
            Some(seg) => {
                dy[E_CONTACT] = seg.damping_n_s_per_m * y[VZF] * y[VZF] - f.ft * y[VXF];
            }
            None => {
                let seg = d.relax;
                if seg.damping_n_s_per_m > 0.0 {
                    let rate = seg.stiffness_n_per_m / seg.damping_n_s_per_m;
                    dy[DG] = -rate * y[DG];
                    dy[E_CONTACT] = seg.stiffness_n_per_m * rate * y[DG] * y[DG];
                }
            }
        }
        dy
    }

    fn rk4(&self, y0: &Y, d: &Drive, h: f64) -> Y {
        let k1 = self.deriv(y0, d);
        let k2 = self.deriv(&axpy(y0, 0.5 * h, &k1), d);
        let k3 = self.deriv(&axpy(y0, 0.5 * h, &k2), d);
        let k4 = self.deriv(&axpy(y0, h, &k3), d);
        let mut y = *y0;
        for i in 0..N {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        y
    }

    /// Event function: ≥ 0 while the current mode holds.
    #[inline]
    fn guard(&self, y: &Y, d: &Drive) -> f64 {
        match d.contact {
            None => y[ZF] + y[DG],
            Some(_) => self.forces(y, d).fn_,
        }
    }

    /// Advance by `dt_s`: RK4 in the current contact mode; a touchdown or lift-off inside the step
    /// is located by bisection on the step fraction (to `event_tolerance_s`), the mode switched and
    /// the rest of the step integrated. On error the state is untouched.
    pub fn step(&mut self, input: &HopperInput, dt_s: f64) -> Result<(), HopperError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(HopperError::BadTimeStep { dt_s });
        }
        for (field, value) in [
            ("hip_torque_n_m", input.hip_torque_n_m),
            ("motor_torque_n_m", input.motor_torque_n_m),
            ("pretension_command_m", input.pretension_command_m),
            ("ideal_stiffness_n_per_m", input.ideal_stiffness_n_per_m),
            ("ideal_setpoint_m", input.ideal_setpoint_m),
        ] {
            if !value.is_finite() {
                return Err(HopperError::NonFiniteInput { field, value });
            }
        }
        let mut st = self.state;
        let mut y = pack(&st);
        let mut x3_rate = 0.0;
        let mut x3_end = st.pretension_m;
        match &self.params.knee {
            KneeModel::Amasc(a) => {
                let [lo, hi] = a.pretension_range_m;
                if input.pretension_command_m < lo || input.pretension_command_m > hi {
                    return Err(HopperError::PretensionOutOfRange { requested_m: input.pretension_command_m, min_m: lo, max_m: hi });
                }
                let max_move = a.pretension_rate_limit_m_per_s * dt_s;
                let mv = (input.pretension_command_m - st.pretension_m).clamp(-max_move, max_move);
                x3_rate = mv / dt_s;
                x3_end = st.pretension_m + mv;
            }
            KneeModel::Ideal => {
                if input.ideal_stiffness_n_per_m < 0.0 {
                    return Err(HopperError::NegativeStiffness { value: input.ideal_stiffness_n_per_m });
                }
                // Instant change: the spring-energy jump is actuator work.
                let e = leg_length(&y) - self.params.leg_rest_length_m;
                let before = 0.5 * st.ideal_stiffness_n_per_m * (e - st.ideal_setpoint_m).powi(2);
                let after = 0.5 * input.ideal_stiffness_n_per_m * (e - input.ideal_setpoint_m).powi(2);
                st.ledger.ideal_knee_work_j += after - before;
                st.ideal_stiffness_n_per_m = input.ideal_stiffness_n_per_m;
                st.ideal_setpoint_m = input.ideal_setpoint_m;
            }
        }
        let mut drive = Drive {
            hip_n_m: input.hip_torque_n_m,
            motor_n_m: input.motor_torque_n_m,
            x3_rate,
            k_ideal: st.ideal_stiffness_n_per_m,
            s_ideal: st.ideal_setpoint_m,
            contact: st.contact,
            relax: st.last_segment,
        };
        self.check(&y)?;

        let tol = self.params.event_tolerance_s;
        let mut remaining = dt_s;
        let mut events = 0;
        // A foot placed below the surface in flight touches down at once.
        if drive.contact.is_none() && self.guard(&y, &drive) < 0.0 {
            self.touchdown(&mut st, &mut y, &mut drive);
        }
        while remaining > 0.0 {
            let y1 = self.rk4(&y, &drive, remaining);
            if events >= 4 || self.guard(&y1, &drive) >= 0.0 {
                y = y1;
                break;
            }
            // Bisection on the step fraction: lo keeps the mode, hi has crossed.
            let (mut lo, mut hi) = (0.0, remaining);
            let mut y_hi = y1;
            while hi - lo > tol {
                let mid = 0.5 * (lo + hi);
                let ym = self.rk4(&y, &drive, mid);
                if self.guard(&ym, &drive) >= 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                    y_hi = ym;
                }
            }
            y = y_hi;
            remaining -= hi;
            events += 1;
            match drive.contact {
                None => self.touchdown(&mut st, &mut y, &mut drive),
                Some(seg) => {
                    st.contact = None;
                    st.liftoffs += 1;
                    st.last_segment = seg;
                    let pen = (-y[ZF]).max(0.0);
                    if seg.damping_n_s_per_m > 0.0 {
                        y[DG] = pen;
                    } else {
                        // No damper: the surface springs back at once; its energy is lost.
                        y[E_CONTACT] += 0.5 * seg.stiffness_n_per_m * pen * pen;
                        y[DG] = 0.0;
                    }
                    drive.contact = None;
                    drive.relax = seg;
                }
            }
            if remaining <= tol {
                break;
            }
        }
        y[X3] = x3_end;
        if y.iter().any(|v| !v.is_finite()) {
            return Err(HopperError::Diverged);
        }
        self.check(&y)?;
        unpack(&y, &mut st);
        st.pretension_velocity_m_per_s = x3_rate;
        st.time_s += dt_s;
        self.state = st;
        Ok(())
    }

    fn touchdown(&self, st: &mut HopperState, y: &mut Y, drive: &mut Drive) {
        let seg = self.params.terrain.at(y[XF]);
        // Ground energy before (relaxing depression) and after (½ k z_f² of the new stance) may
        // differ (segment change); the difference is booked as contact loss so the ledger stays exact.
        let old = st.last_segment;
        y[E_CONTACT] += 0.5 * old.stiffness_n_per_m * y[DG] * y[DG] - 0.5 * seg.stiffness_n_per_m * y[ZF] * y[ZF];
        y[DG] = 0.0;
        st.contact = Some(seg);
        st.touchdowns += 1;
        drive.contact = Some(seg);
    }

    fn check(&self, y: &Y) -> Result<(), HopperError> {
        let l = leg_length(y);
        if l < self.params.leg_min_length_m {
            return Err(HopperError::LegCollapsed { length_m: l, min_m: self.params.leg_min_length_m });
        }
        if let Some(sp) = &self.spring {
            let dx = l - self.params.leg_rest_length_m - y[TH1] * self.motor_radius();
            let z = y[X3] + dx.abs();
            let max = sp.max_cable_extension_m();
            if z > max {
                return Err(HopperError::CableOverTravel { z_m: z, max_m: max });
            }
        }
        Ok(())
    }

    fn drive_now(&self) -> Drive {
        Drive {
            hip_n_m: 0.0,
            motor_n_m: 0.0,
            x3_rate: 0.0,
            k_ideal: self.state.ideal_stiffness_n_per_m,
            s_ideal: self.state.ideal_setpoint_m,
            contact: self.state.contact,
            relax: self.state.last_segment,
        }
    }

    /// Kinematics and contact forces now.
    pub fn observe(&self) -> HopperObservation {
        let p = &self.params;
        let y = pack(&self.state);
        let d = self.drive_now();
        let f = self.forces(&y, &d);
        let m = p.total_mass_kg();
        let com = |b: f64, ft: f64| (p.body_mass_kg * b + p.foot_mass_kg * ft) / m;
        HopperObservation {
            leg_length_m: f.l,
            leg_extension_m: f.e,
            leg_extension_rate_m_per_s: f.e_dot,
            leg_angle_rad: f.u[0].atan2(-f.u[1]),
            leg_angle_rate_rad_per_s: f.phi_dot,
            leg_axial_force_n: f.axial,
            ground_normal_force_n: f.fn_.max(0.0),
            ground_tangential_force_n: f.ft,
            penetration_m: if d.contact.is_some() { (-y[ZF]).max(0.0) } else { 0.0 },
            knee_deflection_m: f.dx,
            com_position_m: [com(y[XB], y[XF]), com(y[ZB], y[ZF])],
            com_velocity_m_per_s: [com(y[VXB], y[VXF]), com(y[VZB], y[VZF])],
            in_contact: d.contact.is_some(),
        }
    }

    /// Mechanical energy split now, J.
    pub fn energy(&self) -> EnergySplit {
        let p = &self.params;
        let s = &self.state;
        let y = pack(s);
        let d = self.drive_now();
        let f = self.forces(&y, &d);
        let sq = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
        let mut kinetic = 0.5 * p.body_mass_kg * sq(s.body_velocity_m_per_s)
            + 0.5 * p.body_pitch_inertia_kg_m2 * s.body_pitch_rate_rad_per_s.powi(2)
            + 0.5 * p.foot_mass_kg * sq(s.foot_velocity_m_per_s);
        let knee_spring = match (&self.spring, &p.knee) {
            (Some(sp), KneeModel::Amasc(a)) => {
                kinetic += 0.5 * a.motor_inertia_kg_m2 * s.motor_velocity_rad_per_s.powi(2);
                sp.pair_energy_j(s.pretension_m, f.dx)
            }
            _ => 0.5 * s.ideal_stiffness_n_per_m * f.dx * f.dx,
        };
        let ground_spring = match s.contact {
            Some(seg) => 0.5 * seg.stiffness_n_per_m * s.foot_position_m[1].powi(2),
            None => 0.5 * s.last_segment.stiffness_n_per_m * s.ground_depression_m.powi(2),
        };
        EnergySplit {
            kinetic_j: kinetic,
            potential_j: p.gravity_m_per_s2 * (p.body_mass_kg * s.body_position_m[1] + p.foot_mass_kg * s.foot_position_m[1]),
            knee_spring_j: knee_spring,
            ground_spring_j: ground_spring,
        }
    }
}

fn leg_length(y: &Y) -> f64 {
    let dx = y[XF] - y[XB];
    let dz = y[ZF] - y[ZB];
    (dx * dx + dz * dz).sqrt()
}

#[inline]
fn axpy(y: &Y, h: f64, k: &Y) -> Y {
    let mut out = *y;
    for i in 0..N {
        out[i] += h * k[i];
    }
    out
}

fn pack(s: &HopperState) -> Y {
    let mut y = [0.0; N];
    y[XB] = s.body_position_m[0];
    y[ZB] = s.body_position_m[1];
    y[TB] = s.body_pitch_rad;
    y[VXB] = s.body_velocity_m_per_s[0];
    y[VZB] = s.body_velocity_m_per_s[1];
    y[WB] = s.body_pitch_rate_rad_per_s;
    y[XF] = s.foot_position_m[0];
    y[ZF] = s.foot_position_m[1];
    y[VXF] = s.foot_velocity_m_per_s[0];
    y[VZF] = s.foot_velocity_m_per_s[1];
    y[TH1] = s.motor_angle_rad;
    y[W1] = s.motor_velocity_rad_per_s;
    y[X3] = s.pretension_m;
    y[DG] = s.ground_depression_m;
    y[E_HIP] = s.ledger.hip_work_j;
    y[E_MOTOR] = s.ledger.motor_work_j;
    y[E_PRE] = s.ledger.pretension_work_j;
    y[E_KNEE] = s.ledger.knee_damping_dissipated_j;
    y[E_CONTACT] = s.ledger.contact_dissipated_j;
    y
}

fn unpack(y: &Y, s: &mut HopperState) {
    s.body_position_m = [y[XB], y[ZB]];
    s.body_pitch_rad = y[TB];
    s.body_velocity_m_per_s = [y[VXB], y[VZB]];
    s.body_pitch_rate_rad_per_s = y[WB];
    s.foot_position_m = [y[XF], y[ZF]];
    s.foot_velocity_m_per_s = [y[VXF], y[VZF]];
    s.motor_angle_rad = y[TH1];
    s.motor_velocity_rad_per_s = y[W1];
    s.pretension_m = y[X3];
    s.ground_depression_m = y[DG];
    s.ledger.hip_work_j = y[E_HIP];
    s.ledger.motor_work_j = y[E_MOTOR];
    s.ledger.pretension_work_j = y[E_PRE];
    s.ledger.knee_damping_dissipated_j = y[E_KNEE];
    s.ledger.contact_dissipated_j = y[E_CONTACT];
}
