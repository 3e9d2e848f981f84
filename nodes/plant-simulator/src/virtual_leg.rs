//! The virtual-leg plant node (seed 004): `sim_plant::virtual_leg::VirtualLegPlant` — a body on the
//! hip carried by massless legs with the knee VSEU and a position-servoed hydraulic actuator x_d — as
//! a message ↔ physics adapter. Publishes `state` (`tendon_msgs/msg/VirtualLegState`), reads
//! `command` (`tendon_msgs/msg/VirtualLegCommand`: the x_d* set point).
//!
//! `scenario`: `standing` (static equilibrium at `actuator_start_m`, §4.1) or `drop` (at rest with the
//! feet `drop_clearance_m` above the ground, §4.2; the feet leave no force in flight). A set point that is
//! not finite is refused (logged, counted) and the safe command applies (`hold_last`; `zero` = hold the
//! measured x_d). Set points outside the stroke are clamped by the plant (the servo's end stops).

use serde::{Deserialize, Serialize};
use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegPlant};
use tendon_contract::plant::{
    Backend, Binder, LockstepParams, LoopParams, Mode, Out, Outbox, Plant, PlantParams, PlantTick, RealtimeLoopParams, SafeCommand,
};
use tendon_msgs::msg::{VirtualLegCommand, VirtualLegState};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// Static equilibrium at `actuator_start_m`, feet on the ground (§4.1).
    Standing,
    /// At rest with the feet `drop_clearance_m` above the ground (§4.2).
    Drop,
}

/// The plant reads its parameters once, at start: every one is read-only.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct LegPlantParams {
    /// lockstep (reliable QoS: wait for every command stamped t_k) or realtime (best-effort, step on the wall clock). The QoS is fixed at start.
    pub mode: Mode,
    /// Integration rate, Hz (fixed step 1/plant_rate_hz).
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
    /// Leg name, stamped into every state (frame_id).
    pub leg_name: String,
    /// How the run starts.
    pub scenario: Scenario,
    /// x_d at t = 0, m (inside the stroke, 0–0.06 m).
    #[schemars(range(min = 0.0), extend("x-constraints" = "<= leg.geometry.actuator_stroke_m"))]
    pub actuator_start_m: f64,
    /// `drop`: foot height above the ground at t = 0, m.
    #[schemars(range(min = 0.0))]
    pub drop_clearance_m: f64,
    /// Body, legs, knee geometry, VSEU, servo (seed 004 Table 2; `sim_plant::virtual_leg`).
    pub leg: VirtualLegParams,
}

impl Default for LegPlantParams {
    fn default() -> Self {
        LegPlantParams {
            mode: Mode::Lockstep,
            plant_rate_hz: 5000.0,
            publish_rate_hz: 1000.0,
            command_rate_hz: 1000.0,
            clock_rate_hz: 100.0,
            sim_duration_s: 10.0,
            lockstep: LockstepParams::default(),
            realtime: RealtimeLoopParams::default(),
            leg_name: "left".into(),
            scenario: Scenario::Standing,
            actuator_start_m: 0.024,
            drop_clearance_m: 0.03,
            leg: VirtualLegParams::default(),
        }
    }
}

impl PlantParams for LegPlantParams {
    fn loop_params(&self) -> LoopParams {
        tendon_contract::loop_params!(self)
    }
    fn validate(&self) -> Result<(), String> {
        self.leg.validate().map_err(|e| e.to_string())?;
        let stroke = self.leg.geometry.actuator_stroke_m;
        if !(self.actuator_start_m.is_finite() && (0.0..=stroke).contains(&self.actuator_start_m)) {
            return Err(format!("actuator_start_m {} outside the stroke [0, {stroke}] m", self.actuator_start_m));
        }
        if !(self.drop_clearance_m.is_finite() && self.drop_clearance_m >= 0.0) {
            return Err(format!("drop_clearance_m must be finite and >= 0, got {}", self.drop_clearance_m));
        }
        Ok(())
    }
}

/// The virtual-leg plant node: the plant, the set point and the ground-force figures.
#[derive(Debug)]
pub struct VirtualLegPlantNode {
    plant: VirtualLegPlant,
    name: String,
    state: Out<VirtualLegState>,
    x_d_ref_m: f64,
    peak_grf_n: f64,
    max_grf_rate_n_per_s: f64,
    last_grf: Option<(i64, f64)>,
    said: String,
}

impl VirtualLegPlantNode {
    fn apply(&mut self, c: &VirtualLegCommand) -> Result<(), String> {
        if !c.actuator_setpoint_m.is_finite() {
            return Err(format!("actuator_setpoint_m {} is not finite", c.actuator_setpoint_m));
        }
        self.x_d_ref_m = c.actuator_setpoint_m;
        Ok(())
    }

    fn safe(&mut self, safe: SafeCommand) {
        if safe == SafeCommand::Zero {
            if let Ok(s) = self.plant.state() {
                self.x_d_ref_m = s.actuator_m;
            }
        }
    }
}

impl Plant for VirtualLegPlantNode {
    type Params = LegPlantParams;

    fn new<B: Backend>(p: &LegPlantParams, b: &mut Binder<'_, Self, B>) -> Result<Self, String> {
        let plant = match p.scenario {
            Scenario::Standing => VirtualLegPlant::new_at_rest(p.leg, p.actuator_start_m),
            Scenario::Drop => VirtualLegPlant::new_dropped(p.leg, p.actuator_start_m, p.drop_clearance_m),
        }
        .map_err(|e| format!("virtual leg initial state: {e}"))?;
        let s = plant.state().map_err(|e| format!("virtual leg state: {e}"))?;
        let said = format!(
            "virtual leg plant: {:?}, {} kg on {} legs, x_d(0) = {} m, hip {:.4} m, l_0 {:.4} m, {} Hz integration",
            p.scenario,
            p.leg.body_mass_kg,
            p.leg.legs,
            p.actuator_start_m,
            s.hip_height_m,
            p.leg.geometry.rest_leg_length_m(),
            p.plant_rate_hz
        );
        let state = b.output::<VirtualLegState>("state")?;
        b.command::<VirtualLegCommand>("command", Self::apply, Self::safe)?;
        Ok(VirtualLegPlantNode {
            plant,
            name: p.leg_name.clone(),
            state,
            x_d_ref_m: p.actuator_start_m,
            peak_grf_n: 0.0,
            max_grf_rate_n_per_s: 0.0,
            last_grf: None,
            said,
        })
    }

    fn publish(&mut self, tick: &PlantTick, out: &mut Outbox) -> Result<(), String> {
        let s = self.plant.state().map_err(|e| e.to_string())?;
        self.peak_grf_n = self.peak_grf_n.max(s.ground_force_n);
        if let Some((t0, f0)) = self.last_grf {
            if tick.t_ns > t0 {
                self.max_grf_rate_n_per_s = self.max_grf_rate_n_per_s.max((s.ground_force_n - f0) / ((tick.t_ns - t0) as f64 * 1e-9));
            }
        }
        self.last_grf = Some((tick.t_ns, s.ground_force_n));
        out.publish(
            &self.state,
            VirtualLegState {
                header: tick.header(&self.name),
                leg: self.name.clone(),
                hip_height_m: s.hip_height_m,
                hip_velocity_m_per_s: s.hip_velocity_m_per_s,
                actuator_m: s.actuator_m,
                actuator_command_m: self.x_d_ref_m,
                knee_angle_rad: s.knee_angle_rad,
                vseu_length_m: s.vseu_length_m,
                vseu_force_n: s.vseu_force_n,
                foot_force_n: s.foot_force_n,
                ground_force_n: s.ground_force_n,
                k_virtual_n_per_m: s.k_virtual_n_per_m,
                in_contact: s.in_contact,
            },
        );
        Ok(())
    }

    fn step(&mut self, dt_s: f64) -> Result<(), String> {
        self.plant.step(self.x_d_ref_m, dt_s).map_err(|e| e.to_string())
    }

    fn describe(&self) -> String {
        self.said.clone()
    }

    fn summary(&self) -> serde_json::Value {
        let s = self.plant.state().ok();
        serde_json::json!({
            "peak_ground_force_n": self.peak_grf_n,
            "max_ground_force_rate_n_per_s": self.max_grf_rate_n_per_s,
            "final_k_virtual_n_per_m": s.map(|s| s.k_virtual_n_per_m),
            "final_hip_height_m": s.map(|s| s.hip_height_m),
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)] // a test fails by panicking
mod tests {
    use super::*;
    use crate::testing::{run_ticks, Rig};
    use sim_plant::virtual_leg::GRAVITY_M_PER_S2 as G;

    fn set(x_m: f64) -> VirtualLegCommand {
        VirtualLegCommand { actuator_setpoint_m: x_m, ..VirtualLegCommand::default() }
    }
    fn drop() -> LegPlantParams {
        LegPlantParams { scenario: Scenario::Drop, ..LegPlantParams::default() }
    }

    /// Standing at the equilibrium of x_d(0): nothing moves and the two feet carry the body's weight.
    #[test]
    fn standing_the_ground_carries_the_weight() {
        let p = LegPlantParams::default();
        let mut r = Rig::<VirtualLegPlantNode>::new(&p);
        let states: Vec<VirtualLegState> = run_ticks(&mut r, 20, |_| Some(set(p.actuator_start_m)));
        for s in &states {
            assert!(s.in_contact);
            assert!((s.ground_force_n - p.leg.body_mass_kg * G).abs() < 1e-6 * p.leg.body_mass_kg * G, "{}", s.ground_force_n);
            assert!((s.foot_force_n * 2.0 - s.ground_force_n).abs() < 1e-9);
            assert!((s.hip_height_m - states[0].hip_height_m).abs() < 1e-9);
        }
        assert_eq!(states[0].leg, "left");
    }

    /// Dropped: in flight the body falls freely, h(t) = h(0) − g t²/2, and the servo follows its
    /// first-order law x_d(t) = x* + (x_d(0) − x*) e^(−t/τ).
    #[test]
    fn in_flight_the_body_falls_freely_and_the_servo_is_first_order() {
        let p = drop();
        let mut r = Rig::<VirtualLegPlantNode>::new(&p);
        let states: Vec<VirtualLegState> = run_ticks(&mut r, 21, |_| Some(set(p.actuator_start_m)));
        let (h0, s) = (states[0].hip_height_m, &states[20]);
        let t = 0.02;
        assert!(!s.in_contact && s.ground_force_n == 0.0);
        assert!((s.hip_height_m - (h0 - 0.5 * G * t * t)).abs() < 1e-12, "{} vs {}", s.hip_height_m, h0 - 0.5 * G * t * t);
        assert!((s.hip_velocity_m_per_s + G * t).abs() < 1e-12);

        let mut r = Rig::<VirtualLegPlantNode>::new(&p);
        let x_star = p.actuator_start_m + 0.01;
        let states: Vec<VirtualLegState> = run_ticks(&mut r, 21, |_| Some(set(x_star)));
        let tau = p.leg.servo_time_constant_s;
        let want = x_star + (p.actuator_start_m - x_star) * (-t / tau).exp();
        assert!((states[20].actuator_m - want).abs() < 1e-9, "x_d {} vs {want}", states[20].actuator_m);
        assert_eq!(states[20].actuator_command_m, x_star);
    }

    #[test]
    fn a_nan_set_point_is_refused_and_zero_holds_the_measured_x_d() {
        let p = LegPlantParams { lockstep: LockstepParams { safe_command: SafeCommand::Zero, ..LockstepParams::default() }, ..drop() };
        let mut r = Rig::<VirtualLegPlantNode>::new(&p);
        for _ in 0..5 {
            r.tick(Some(set(0.04)));
        }
        let logs = r.tick(Some(set(f64::NAN)));
        assert!(format!("{logs:?}").contains("actuator_setpoint_m NaN is not finite"));
        let n = r.engine.plant();
        // The safe command is applied before the tick's step: x_d* = x_d(t_5).
        assert!(n.x_d_ref_m > p.actuator_start_m && n.x_d_ref_m < 0.04, "{}", n.x_d_ref_m);
        assert_eq!(r.engine.counters().rejected, 1);
    }

    #[test]
    fn the_summary_has_the_peak_ground_force_and_its_fastest_rise() {
        let p = drop();
        let mut r = Rig::<VirtualLegPlantNode>::new(&p);
        let states: Vec<VirtualLegState> = run_ticks(&mut r, 150, |_| Some(set(p.actuator_start_m)));
        assert!(states.iter().any(|s| s.in_contact), "the leg landed within 150 ms");
        let peak = states.iter().map(|s| s.ground_force_n).fold(0.0, f64::max);
        let rate = states.windows(2).map(|w| (w[1].ground_force_n - w[0].ground_force_n) / 1e-3).fold(0.0, f64::max);
        let s = r.engine.summary(serde_json::Map::new());
        assert_eq!(s["peak_ground_force_n"], peak);
        assert!((s["max_ground_force_rate_n_per_s"].as_f64().unwrap_or(0.0) - rate).abs() < 1e-9 * rate);
    }
}
