//! The hopper plant node (issue 6; seed 001 §2, §4.3): `sim_plant::hopper::HopperPlant` — a 30 kg
//! planar one-legged hopper, 1 m leg, knee = the AMASC with running springs or an ideal spring — as a
//! message ↔ physics adapter.
//!
//! Publishes `state` (`tendon_msgs/msg/HopperState`) and, with the AMASC knee, `knee/state`
//! (`tendon_msgs/msg/AmascState`: the knee seen as the AMASC bench, `x2 = e`, for `amasc_setpoint_node`).
//! Reads `command` (`tendon_msgs/msg/HopperCommand`: hip torque, ideal knee `k`, `s`; from
//! `raibert_node`) and, with the AMASC knee, `knee/command` (`tendon_msgs/msg/AmascCommand`: τ1, x3*).
//!
//! Ground: `terrain.*` arrays, one entry per segment (`x_start_m[0]` is ignored: the first segment
//! extends to −∞). A command with a non-finite field, a negative ideal stiffness or a pretension
//! outside the AMASC range is refused (logged, counted) and the safe command applies (`hold_last`;
//! `zero` = no hip torque, no motor torque, x3 held). The run ends early (exit 0, `finished` in the
//! summary) when the robot falls: the plant refuses a step (leg collapsed), |pitch| > `fall_pitch_rad`
//! or the body below `fall_height_m`.
//!
//! Summary: hops, distance, mean speed, actuator work and the mechanical cost of transport
//! `COT = W⁺ / (M g d)` (positive actuator work over weight × distance; issue 6 point 5), also the net
//! version `W / (M g d)`.

use serde::{Deserialize, Serialize};
use sim_plant::amasc::{AmascParams, CableSpring};
use sim_plant::hopper::{HopperInput, HopperParams, HopperPlant, HopperState as PlantState, KneeModel, Terrain, TerrainSegment};
use tendon_contract::plant::{
    Backend, Binder, LockstepParams, LoopParams, Mode, Out, Outbox, Plant, PlantParams, PlantTick, RealtimeLoopParams, SafeCommand,
};
use tendon_msgs::msg::{AmascCommand, AmascState, HopperCommand, HopperState};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Knee {
    /// AMASC rotational model, §4.3 running springs (a1 = 30 000 N/m).
    Amasc,
    /// Ideal spring, stiffness and set-point applied instantly.
    Ideal,
}

/// Ground segments as parallel arrays (ROS 2 parameters cannot hold a list of structs).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainArrays {
    /// Start of each segment, m (entry 0 ignored: the first segment extends to −∞); increasing.
    #[schemars(extend("x-constraints" = "increasing, same length as the other terrain arrays"))]
    pub x_start_m: Vec<f64>,
    /// `k_g`, N/m (> 0; rigid ≥ 1e6, soft ≈ 3e4).
    #[schemars(extend("x-constraints" = "each > 0, same length as x_start_m"))]
    pub stiffness_n_per_m: Vec<f64>,
    /// `b_g`, N s/m (≥ 0).
    #[schemars(inner(range(min = 0.0)), extend("x-constraints" = "same length as x_start_m"))]
    pub damping_n_s_per_m: Vec<f64>,
    /// Coulomb `μ` (≥ 0).
    #[schemars(inner(range(min = 0.0)), extend("x-constraints" = "same length as x_start_m"))]
    pub friction: Vec<f64>,
}

impl Default for TerrainArrays {
    fn default() -> Self {
        let r = TerrainSegment::RIGID;
        TerrainArrays {
            x_start_m: vec![0.0],
            stiffness_n_per_m: vec![r.stiffness_n_per_m],
            damping_n_s_per_m: vec![r.damping_n_s_per_m],
            friction: vec![r.friction],
        }
    }
}

impl TerrainArrays {
    /// The ground these arrays describe.
    pub fn terrain(&self) -> Result<Terrain, String> {
        let n = self.x_start_m.len();
        if n == 0 || self.stiffness_n_per_m.len() != n || self.damping_n_s_per_m.len() != n || self.friction.len() != n {
            return Err(format!(
                "terrain.* arrays need the same length >= 1 (x_start_m {}, stiffness_n_per_m {}, damping_n_s_per_m {}, friction {})",
                n,
                self.stiffness_n_per_m.len(),
                self.damping_n_s_per_m.len(),
                self.friction.len()
            ));
        }
        let segments = (0..n)
            .map(|i| TerrainSegment {
                x_start_m: if i == 0 { f64::NEG_INFINITY } else { self.x_start_m[i] },
                stiffness_n_per_m: self.stiffness_n_per_m[i],
                damping_n_s_per_m: self.damping_n_s_per_m[i],
                friction: self.friction[i],
            })
            .collect();
        let t = Terrain { segments };
        t.validate().map_err(|e| format!("terrain: {e}"))?;
        Ok(t)
    }
}

/// Body and leg (defaults: `sim_plant::hopper` module table — 29 kg body + 1 kg foot, 1 m leg).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Body {
    /// Body (torso) mass, kg. Hip at its centre of mass.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub body_mass_kg: f64,
    /// Body pitch inertia about its centre of mass, kg m².
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub body_pitch_inertia_kg_m2: f64,
    /// Unsprung foot point mass, kg (the leg itself is massless).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub foot_mass_kg: f64,
    /// Leg length at zero knee deflection l0, m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "> leg_min_length_m"))]
    pub leg_rest_length_m: f64,
    /// Smallest leg length before the step is refused, m.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "< leg_rest_length_m"))]
    pub leg_min_length_m: f64,
    /// `b2` along the leg, N s/m (Table 3: 38).
    #[schemars(range(min = 0.0))]
    pub leg_damping_n_s_per_m: f64,
}

impl Default for Body {
    fn default() -> Self {
        let h = HopperParams::default();
        Body {
            body_mass_kg: h.body_mass_kg,
            body_pitch_inertia_kg_m2: h.body_pitch_inertia_kg_m2,
            foot_mass_kg: h.foot_mass_kg,
            leg_rest_length_m: h.leg_rest_length_m,
            leg_min_length_m: h.leg_min_length_m,
            leg_damping_n_s_per_m: h.leg_damping_n_s_per_m,
        }
    }
}

/// State at t = 0: standing still in the air, leg vertical at rest length.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    /// Foot height above the ground, m (≥ 0).
    #[schemars(range(min = 0.0))]
    pub drop_height_m: f64,
    /// Forward speed of body and foot, m/s.
    pub forward_speed_m_per_s: f64,
    /// AMASC `x3(0)`, m (inside [0, 0.12]).
    #[schemars(extend("x-constraints" = "knee amasc: inside the AMASC pretension range [0, 0.12] m"))]
    pub pretension_m: f64,
    /// Ideal knee `k(0)`, N/m.
    #[schemars(range(min = 0.0))]
    pub ideal_stiffness_n_per_m: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Initial { drop_height_m: 0.1, forward_speed_m_per_s: 0.0, pretension_m: 0.08, ideal_stiffness_n_per_m: 1.0e4 }
    }
}

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct HopperPlantParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    pub mode: Mode,
    /// Integration rate, Hz (10 kHz: foot on rigid ground `sqrt(k_g/m_f)` = 1000 rad/s).
    #[schemars(
        range(max = tendon_contract::lockstep::MAX_RATE_HZ),
        extend("exclusiveMinimum" = 0.0, "x-constraints" = "a multiple of publish_rate_hz")
    )]
    pub plant_rate_hz: f64,
    /// State publication rate, Hz: a divisor of plant_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides plant_rate_hz (a whole number of plant steps per state)"))]
    pub publish_rate_hz: f64,
    /// Rate of the command input, Hz: a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    pub command_rate_hz: f64,
    /// /clock rate, Hz: a divisor of publish_rate_hz.
    #[schemars(extend("exclusiveMinimum" = 0.0, "x-constraints" = "divides publish_rate_hz"))]
    pub clock_rate_hz: f64,
    /// Stop (exit 0) after this much simulated time, s. 0 = run until stopped.
    #[schemars(range(min = 0.0))]
    pub sim_duration_s: f64,
    /// Lockstep: the command wait, the safe command and the start barrier.
    pub lockstep: LockstepParams,
    /// Real time: the command watchdog (maximum command age, what applies when a command is too old).
    pub realtime: RealtimeLoopParams,
    /// `amasc` | `ideal`.
    pub knee: Knee,
    /// Ground along x, as segments (parallel arrays).
    pub terrain: TerrainArrays,
    /// Body and leg.
    pub body: Body,
    /// State at t = 0.
    pub initial: Initial,
    /// The run ends when |pitch| exceeds this, rad.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub fall_pitch_rad: f64,
    /// The run ends when the body is below this height, m.
    pub fall_height_m: f64,
}

impl Default for HopperPlantParams {
    fn default() -> Self {
        HopperPlantParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 10_000.0,
            publish_rate_hz: 1000.0,
            command_rate_hz: 1000.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            lockstep: LockstepParams::default(),
            realtime: RealtimeLoopParams::default(),
            knee: Knee::Amasc,
            terrain: TerrainArrays::default(),
            body: Body::default(),
            initial: Initial::default(),
            fall_pitch_rad: 1.0,
            fall_height_m: 0.55,
        }
    }
}

impl HopperPlantParams {
    /// The physics parameters these node parameters select (validated).
    pub fn hopper(&self) -> Result<HopperParams, String> {
        let b = &self.body;
        let h = HopperParams {
            body_mass_kg: b.body_mass_kg,
            body_pitch_inertia_kg_m2: b.body_pitch_inertia_kg_m2,
            foot_mass_kg: b.foot_mass_kg,
            leg_rest_length_m: b.leg_rest_length_m,
            leg_min_length_m: b.leg_min_length_m,
            leg_damping_n_s_per_m: b.leg_damping_n_s_per_m,
            knee: match self.knee {
                Knee::Amasc => KneeModel::Amasc(AmascParams::running()),
                Knee::Ideal => KneeModel::Ideal,
            },
            terrain: self.terrain.terrain()?,
            ..HopperParams::default()
        };
        h.validate().map_err(|e| e.to_string())?;
        Ok(h)
    }
}

impl PlantParams for HopperPlantParams {
    fn loop_params(&self) -> LoopParams {
        tendon_contract::loop_params!(self)
    }
    fn validate(&self) -> Result<(), String> {
        let h = self.hopper()?;
        let i = &self.initial;
        if !(i.drop_height_m.is_finite() && i.drop_height_m >= 0.0 && i.forward_speed_m_per_s.is_finite()) {
            return Err(format!("initial.drop_height_m must be >= 0 and the speed finite: {i:?}"));
        }
        if !(i.ideal_stiffness_n_per_m.is_finite() && i.ideal_stiffness_n_per_m >= 0.0) {
            return Err(format!("initial.ideal_stiffness_n_per_m must be >= 0, got {}", i.ideal_stiffness_n_per_m));
        }
        if let KneeModel::Amasc(a) = &h.knee {
            let [lo, hi] = a.pretension_range_m;
            if !(lo..=hi).contains(&i.pretension_m) {
                return Err(format!("initial.pretension_m {} outside [{lo}, {hi}] m", i.pretension_m));
            }
        }
        if !(self.fall_pitch_rad.is_finite() && self.fall_pitch_rad > 0.0 && self.fall_height_m.is_finite()) {
            return Err(format!("fall_pitch_rad must be > 0 and fall_height_m finite: {} {}", self.fall_pitch_rad, self.fall_height_m));
        }
        Ok(())
    }
}

/// The hopper plant node: the plant, the applied input, fall detection and the work figures.
#[derive(Debug)]
pub struct HopperPlantNode {
    plant: HopperPlant,
    knee: Knee,
    amasc: Option<(AmascParams, CableSpring)>,
    input: HopperInput,
    state: Out<HopperState>,
    knee_state: Option<Out<AmascState>>,
    fall_pitch_rad: f64,
    fall_height_m: f64,
    fell: Option<String>,
    /// Positive part of the actuator work, summed per plant step and per actuator, J.
    positive_work_j: f64,
    x0_m: f64,
    max_abs_pitch_rad: f64,
    said: String,
}

fn work_parts(s: &PlantState) -> [f64; 4] {
    let l = &s.ledger;
    [l.hip_work_j, l.motor_work_j, l.pretension_work_j, l.ideal_knee_work_j]
}

impl HopperPlantNode {
    fn apply(&mut self, c: &HopperCommand) -> Result<(), String> {
        for (name, v) in [
            ("hip_torque_n_m", c.hip_torque_n_m),
            ("ideal_stiffness_n_per_m", c.ideal_stiffness_n_per_m),
            ("ideal_setpoint_m", c.ideal_setpoint_m),
        ] {
            if !v.is_finite() {
                return Err(format!("{name} {v} is not finite"));
            }
        }
        if c.ideal_stiffness_n_per_m < 0.0 {
            return Err(format!("ideal_stiffness_n_per_m {} < 0", c.ideal_stiffness_n_per_m));
        }
        self.input.hip_torque_n_m = c.hip_torque_n_m;
        self.input.ideal_stiffness_n_per_m = c.ideal_stiffness_n_per_m;
        self.input.ideal_setpoint_m = c.ideal_setpoint_m;
        Ok(())
    }

    fn safe(&mut self, safe: SafeCommand) {
        if safe == SafeCommand::Zero {
            self.input.hip_torque_n_m = 0.0;
        }
    }

    fn apply_knee(&mut self, c: &AmascCommand) -> Result<(), String> {
        let Some((a, _)) = &self.amasc else { return Err("no AMASC knee on this hopper".into()) };
        let [lo, hi] = a.pretension_range_m;
        if !c.motor_torque_n_m.is_finite() {
            return Err(format!("motor_torque_n_m {} is not finite", c.motor_torque_n_m));
        }
        if !(c.pretension_command_m.is_finite() && (lo..=hi).contains(&c.pretension_command_m)) {
            return Err(format!("pretension_command_m {} outside [{lo}, {hi}] m", c.pretension_command_m));
        }
        self.input.motor_torque_n_m = c.motor_torque_n_m;
        self.input.pretension_command_m = c.pretension_command_m;
        Ok(())
    }

    fn safe_knee(&mut self, safe: SafeCommand) {
        if safe == SafeCommand::Zero {
            self.input.motor_torque_n_m = 0.0;
            self.input.pretension_command_m = self.plant.state().pretension_m;
        }
    }

    fn state_msg(&self, tick: &PlantTick) -> HopperState {
        let s = self.plant.state();
        let o = self.plant.observe();
        let (setpoint, stiffness) = match &self.amasc {
            Some((a, sp)) => (s.motor_angle_rad * a.motor_radius_m, sp.k_eff_n_per_m(s.pretension_m, 0.0)),
            None => (s.ideal_setpoint_m, s.ideal_stiffness_n_per_m),
        };
        let dx = o.knee_deflection_m;
        let (spring_force, tangent, spring_energy) = match &self.amasc {
            Some((_, sp)) => (
                -sp.f_eff_n(s.pretension_m, dx),
                sp.k_eff_n_per_m(s.pretension_m, dx),
                sp.pair_energy_j(s.pretension_m, dx) - sp.pair_energy_j(s.pretension_m, 0.0),
            ),
            None => (-s.ideal_stiffness_n_per_m * dx, s.ideal_stiffness_n_per_m, 0.5 * s.ideal_stiffness_n_per_m * dx * dx),
        };
        let ground = s.contact.unwrap_or_else(|| self.plant.params().terrain.at(s.foot_position_m[0]));
        HopperState {
            header: tick.header("world"),
            knee: match self.knee {
                Knee::Amasc => "amasc".into(),
                Knee::Ideal => "ideal".into(),
            },
            body_x_m: s.body_position_m[0],
            body_z_m: s.body_position_m[1],
            body_vx_m_per_s: s.body_velocity_m_per_s[0],
            body_vz_m_per_s: s.body_velocity_m_per_s[1],
            body_pitch_rad: s.body_pitch_rad,
            body_pitch_rate_rad_per_s: s.body_pitch_rate_rad_per_s,
            foot_x_m: s.foot_position_m[0],
            foot_z_m: s.foot_position_m[1],
            foot_vx_m_per_s: s.foot_velocity_m_per_s[0],
            foot_vz_m_per_s: s.foot_velocity_m_per_s[1],
            com_x_m: o.com_position_m[0],
            com_z_m: o.com_position_m[1],
            com_vx_m_per_s: o.com_velocity_m_per_s[0],
            com_vz_m_per_s: o.com_velocity_m_per_s[1],
            leg_length_m: o.leg_length_m,
            leg_extension_m: o.leg_extension_m,
            leg_extension_rate_m_per_s: o.leg_extension_rate_m_per_s,
            leg_angle_rad: o.leg_angle_rad,
            leg_angle_rate_rad_per_s: o.leg_angle_rate_rad_per_s,
            leg_axial_force_n: o.leg_axial_force_n,
            knee_deflection_m: o.knee_deflection_m,
            knee_setpoint_m: setpoint,
            knee_stiffness_n_per_m: stiffness,
            knee_spring_force_n: spring_force,
            knee_tangent_stiffness_n_per_m: tangent,
            knee_spring_energy_j: spring_energy,
            motor_angle_rad: s.motor_angle_rad,
            motor_velocity_rad_per_s: s.motor_velocity_rad_per_s,
            pretension_m: s.pretension_m,
            pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
            in_contact: o.in_contact,
            foot_normal_force_n: o.ground_normal_force_n,
            foot_tangential_force_n: o.ground_tangential_force_n,
            foot_penetration_m: o.penetration_m,
            foot_penetration_rate_m_per_s: if o.in_contact { -s.foot_velocity_m_per_s[1] } else { 0.0 },
            ground_stiffness_n_per_m: ground.stiffness_n_per_m,
            touchdowns: s.touchdowns,
            liftoffs: s.liftoffs,
            mechanical_energy_j: self.plant.energy().total_j(),
            actuator_work_j: s.ledger.work_total_j(),
            actuator_positive_work_j: self.positive_work_j,
        }
    }

    /// The knee as the AMASC bench sees it (`x2 = e`), for the set-point law.
    fn knee_msg(&self, tick: &PlantTick) -> Option<AmascState> {
        let (a, sp) = self.amasc.as_ref()?;
        let s = self.plant.state();
        let o = self.plant.observe();
        let x1 = s.motor_angle_rad * a.motor_radius_m;
        Some(AmascState {
            header: tick.header("knee"),
            joint: "knee".into(),
            motor_angle_rad: s.motor_angle_rad,
            motor_velocity_rad_per_s: s.motor_velocity_rad_per_s,
            leg_angle_rad: o.leg_extension_m / a.leg_radius_m,
            leg_velocity_rad_per_s: o.leg_extension_rate_m_per_s / a.leg_radius_m,
            motor_position_m: x1,
            motor_velocity_m_per_s: s.motor_velocity_rad_per_s * a.motor_radius_m,
            leg_position_m: o.leg_extension_m,
            leg_velocity_m_per_s: o.leg_extension_rate_m_per_s,
            pretension_m: s.pretension_m,
            pretension_velocity_m_per_s: s.pretension_velocity_m_per_s,
            deflection_m: o.knee_deflection_m,
            spring_force_n: sp.f_eff_n(s.pretension_m, o.knee_deflection_m),
            spring_stiffness_n_per_m: sp.k_eff_n_per_m(s.pretension_m, o.knee_deflection_m),
            small_signal_stiffness_n_per_m: sp.k_eff_n_per_m(s.pretension_m, 0.0),
            pretension_holding_force_n: sp.holding_force_n(s.pretension_m, o.knee_deflection_m),
            motor_torque_n_m: self.input.motor_torque_n_m,
            external_torque_n_m: 0.0,
            pretension_command_m: self.input.pretension_command_m,
        })
    }
}

impl Plant for HopperPlantNode {
    type Params = HopperPlantParams;

    fn new<B: Backend>(p: &HopperPlantParams, b: &mut Binder<'_, Self, B>) -> Result<Self, String> {
        let params = p.hopper().map_err(|e| format!("hopper parameters: {e}"))?;
        let amasc = match &params.knee {
            KneeModel::Amasc(a) => Some((*a, a.cable_spring())),
            KneeModel::Ideal => None,
        };
        let mut plant = HopperPlant::new(params.clone()).map_err(|e| format!("hopper plant: {e}"))?;
        let mut start = PlantState::dropped(&params, p.initial.drop_height_m, if amasc.is_some() { p.initial.pretension_m } else { 0.0 });
        start.body_velocity_m_per_s[0] = p.initial.forward_speed_m_per_s;
        start.foot_velocity_m_per_s[0] = p.initial.forward_speed_m_per_s;
        start.ideal_stiffness_n_per_m = p.initial.ideal_stiffness_n_per_m;
        plant.set_state(start).map_err(|e| format!("initial state: {e}"))?;
        let state = b.output::<HopperState>("state")?;
        let knee_state = if amasc.is_some() { Some(b.output::<AmascState>("knee/state")?) } else { None };
        let said = format!(
            "hopper plant: knee {:?}, {} kg, leg {} m, {} terrain segment(s) (k_g {:?} N/m from x {:?} m), drop {} m at {} m/s, {} Hz integration",
            p.knee,
            params.total_mass_kg(),
            params.leg_rest_length_m,
            params.terrain.segments.len(),
            p.terrain.stiffness_n_per_m,
            p.terrain.x_start_m,
            p.initial.drop_height_m,
            p.initial.forward_speed_m_per_s,
            p.plant_rate_hz
        );
        b.command::<HopperCommand>("command", Self::apply, Self::safe)?;
        if amasc.is_some() {
            b.command::<AmascCommand>("knee/command", Self::apply_knee, Self::safe_knee)?;
        }
        let x3_0 = plant.state().pretension_m;
        Ok(HopperPlantNode {
            plant,
            knee: p.knee,
            amasc,
            input: HopperInput {
                pretension_command_m: x3_0,
                ideal_stiffness_n_per_m: p.initial.ideal_stiffness_n_per_m,
                ..HopperInput::default()
            },
            state,
            knee_state,
            fall_pitch_rad: p.fall_pitch_rad,
            fall_height_m: p.fall_height_m,
            fell: None,
            positive_work_j: 0.0,
            x0_m: 0.0,
            max_abs_pitch_rad: 0.0,
            said,
        })
    }

    fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String> {
        out.publish(&self.state, self.state_msg(tick));
        if let (Some(h), Some(m)) = (&self.knee_state, self.knee_msg(tick)) {
            out.publish(h, m);
        }
        Ok(())
    }

    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        if self.fell.is_some() {
            return Ok(());
        }
        let before = work_parts(self.plant.state());
        if let Err(e) = self.plant.step(&self.input, dt_s) {
            // A refused step is the robot falling (leg collapsed) or diverging: end the run, keep the state.
            self.fell = Some(format!("plant refused a step at t = {:.4} s: {e}", self.plant.state().time_s));
            return Ok(());
        }
        let s = self.plant.state();
        let after = work_parts(s);
        self.positive_work_j += before.iter().zip(after.iter()).map(|(b, a)| (a - b).max(0.0)).sum::<f64>();
        self.max_abs_pitch_rad = self.max_abs_pitch_rad.max(s.body_pitch_rad.abs());
        if s.body_pitch_rad.abs() > self.fall_pitch_rad {
            self.fell =
                Some(format!("fell: |pitch| {:.3} rad > {} rad at t = {:.4} s", s.body_pitch_rad.abs(), self.fall_pitch_rad, s.time_s));
        } else if s.body_position_m[1] < self.fall_height_m {
            self.fell = Some(format!("fell: body at {:.3} m < {} m at t = {:.4} s", s.body_position_m[1], self.fall_height_m, s.time_s));
        }
        Ok(())
    }

    fn finished(&self) -> Option<String> {
        self.fell.clone()
    }

    fn describe(&self) -> String {
        self.said.clone()
    }

    fn summary(&self) -> serde_json::Value {
        let s = self.plant.state();
        let p = self.plant.params();
        let d = (s.body_position_m[0] - self.x0_m).abs();
        let weight_distance = p.total_mass_kg() * p.gravity_m_per_s2 * d;
        let cot = |w: f64| if d > 0.05 { w / weight_distance } else { f64::NAN };
        serde_json::json!({
            "knee": self.knee,
            "fell": self.fell,
            "hops": s.liftoffs,
            "distance_m": s.body_position_m[0] - self.x0_m,
            "mean_speed_m_per_s": (s.body_position_m[0] - self.x0_m) / s.time_s.max(1e-9),
            "max_abs_pitch_deg": self.max_abs_pitch_rad.to_degrees(),
            "actuator_work_j": s.ledger.work_total_j(),
            "actuator_positive_work_j": self.positive_work_j,
            "dissipated_j": s.ledger.dissipated_total_j(),
            "cost_of_transport": cot(self.positive_work_j),
            "cost_of_transport_net": cot(s.ledger.work_total_j()),
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking
mod tests {
    use super::*;
    use crate::testing::{stamped, Rig};
    use std::any::Any;
    use tendon_contract::plant::{End, Recorded};

    type Make = Box<dyn FnOnce(i64) -> Box<dyn Any + Send>>;

    fn hip(c: HopperCommand) -> (usize, Make) {
        (0, Box::new(move |t| Box::new(stamped(c, t)) as Box<dyn Any + Send>))
    }
    fn knee(c: AmascCommand) -> (usize, Make) {
        (1, Box::new(move |t| Box::new(stamped(c, t)) as Box<dyn Any + Send>))
    }
    fn idle(x3: f64) -> Vec<(usize, Make)> {
        vec![hip(HopperCommand::default()), knee(AmascCommand { pretension_command_m: x3, ..AmascCommand::default() })]
    }

    #[test]
    fn the_knee_topics_exist_only_with_the_amasc_knee() {
        let mut rec = Recorded::default();
        tendon_contract::plant::PlantEngine::<HopperPlantNode>::new(&HopperPlantParams::default(), &mut rec).expect("engine");
        assert_eq!(
            (rec.outputs.as_slice(), rec.inputs.as_slice()),
            (&["state".to_string(), "knee/state".into()][..], &["command".to_string(), "knee/command".into()][..])
        );
        let mut rec = Recorded::default();
        let p = HopperPlantParams { knee: Knee::Ideal, ..HopperPlantParams::default() };
        tendon_contract::plant::PlantEngine::<HopperPlantNode>::new(&p, &mut rec).expect("engine");
        assert_eq!((rec.outputs, rec.inputs), (vec!["state".to_string()], vec!["command".to_string()]));
    }

    /// Dropped from 0.1 m at 2 m/s with no torques: until touchdown (≈ 0.14 s) only gravity acts on
    /// the robot, so the centre of mass follows z(t) = z(0) − g t²/2 and x(t) = v t (internal spring
    /// forces cancel).
    #[test]
    fn in_flight_the_centre_of_mass_is_ballistic() {
        let mut p = HopperPlantParams::default();
        p.initial.forward_speed_m_per_s = 2.0;
        let mut r = Rig::<HopperPlantNode>::new(&p);
        let s0 = r.peek::<HopperState>(0).remove(0);
        for _ in 0..50 {
            r.tick_inputs(idle(0.08));
        }
        let s = r.peek::<HopperState>(0).remove(0);
        let t = 0.05;
        assert!(!s.in_contact && s.touchdowns == 0);
        assert!((s.com_z_m - (s0.com_z_m - 0.5 * 9.81 * t * t)).abs() < 1e-9, "z {} vs {}", s.com_z_m, s0.com_z_m - 0.5 * 9.81 * t * t);
        assert!((s.com_vz_m_per_s + 9.81 * t).abs() < 1e-9);
        assert!((s.com_x_m - (s0.com_x_m + 2.0 * t)).abs() < 1e-9);
        let sum = r.engine.summary(serde_json::Map::new());
        assert!((sum["distance_m"].as_f64().unwrap_or(0.0) - 2.0 * t).abs() < 1e-9);
        assert_eq!(sum["hops"], 0);
        assert_eq!(sum["cost_of_transport"], 0.0, "d = 0.1 m > 0.05 m and no actuator work: COT 0");
    }

    #[test]
    fn the_state_messages_are_the_physics_state() {
        let mut r = Rig::<HopperPlantNode>::new(&HopperPlantParams::default());
        for _ in 0..3 {
            r.tick_inputs(vec![
                hip(HopperCommand { hip_torque_n_m: 1.0, ..HopperCommand::default() }),
                knee(AmascCommand { motor_torque_n_m: 0.5, pretension_command_m: 0.09, ..AmascCommand::default() }),
            ]);
        }
        let (s, k) = (r.peek::<HopperState>(0).remove(0), r.outputs::<AmascState>(1).remove(0));
        let n = r.engine.plant();
        let ps = n.plant.state();
        assert_eq!(
            [s.body_x_m, s.body_z_m, s.body_pitch_rad, s.foot_x_m, s.foot_z_m],
            [ps.body_position_m[0], ps.body_position_m[1], ps.body_pitch_rad, ps.foot_position_m[0], ps.foot_position_m[1]]
        );
        assert_eq!(s.knee, "amasc");
        assert_eq!(s.pretension_m, ps.pretension_m);
        assert_eq!(k.motor_angle_rad, ps.motor_angle_rad);
        assert_eq!(k.leg_position_m, n.plant.observe().leg_extension_m);
        assert_eq!((k.motor_torque_n_m, k.pretension_command_m), (0.5, 0.09));
        assert_eq!(n.input.hip_torque_n_m, 1.0);
        assert_eq!(tendon_msgs::time_to_ns(&k.header.stamp), 3_000_000);
    }

    #[test]
    fn bad_commands_are_refused_and_zero_stops_hip_and_motor() {
        let p = HopperPlantParams {
            lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() },
            ..HopperPlantParams::default()
        };
        let mut r = Rig::<HopperPlantNode>::new(&p);
        r.tick_inputs(vec![
            hip(HopperCommand { hip_torque_n_m: 2.0, ..HopperCommand::default() }),
            knee(AmascCommand { motor_torque_n_m: 0.5, pretension_command_m: 0.1, ..AmascCommand::default() }),
        ]);
        let logs = r.tick_inputs(vec![
            hip(HopperCommand { hip_torque_n_m: f64::NAN, ..HopperCommand::default() }),
            knee(AmascCommand { motor_torque_n_m: 0.5, pretension_command_m: 0.2, ..AmascCommand::default() }),
        ]);
        let logs = format!("{logs:?}");
        assert!(
            logs.contains("hip_torque_n_m NaN is not finite") && logs.contains("pretension_command_m 0.2 outside [0, 0.12] m"),
            "{logs}"
        );
        let n = r.engine.plant();
        assert_eq!((n.input.hip_torque_n_m, n.input.motor_torque_n_m), (0.0, 0.0));
        assert_eq!(n.input.pretension_command_m, n.plant.state().pretension_m);
        let p = HopperPlantParams { knee: Knee::Ideal, ..HopperPlantParams::default() };
        let mut r = Rig::<HopperPlantNode>::new(&p);
        let logs = r.tick(Some(HopperCommand { ideal_stiffness_n_per_m: -1.0, ..HopperCommand::default() }));
        assert!(format!("{logs:?}").contains("ideal_stiffness_n_per_m -1 < 0"), "{logs:?}");
        assert_eq!(r.engine.plant().input.ideal_stiffness_n_per_m, 1.0e4, "hold_last: k(0) stays");
    }

    #[test]
    fn the_run_ends_when_the_body_drops_below_the_fall_height() {
        // Body starts at 1.1 m: a fall height of 1.09 m is crossed after √(2 · 0.01 / g) ≈ 45 ms.
        let p = HopperPlantParams { fall_height_m: 1.09, ..HopperPlantParams::default() };
        let mut r = Rig::<HopperPlantNode>::new(&p);
        let mut k = 0;
        let why = loop {
            if let Some(End::Finished(why)) = r.engine.end() {
                break why;
            }
            r.tick_inputs(idle(0.08));
            k += 1;
            assert!(k < 100, "never fell");
        };
        assert_eq!(k, 46, "{why}");
        assert!(why.starts_with("fell: body at 1.090 m < 1.09 m at t = 0.045"), "{why}");
        assert_eq!(r.engine.summary(serde_json::Map::new())["finished"], serde_json::json!(why));
    }
}
