//! AMASC bench of `sim-plant/models/amasc_bench.yaml`: seed 001 rotational model with the motor
//! position imposed and the leg free, `J2 θ2'' = −r2 F_eff(x3, r2 θ2 − r1 θ1) − B2 θ2'`, F_eff of
//! eq. (1) through the Table 2 log-spiral pulleys with a linear plate `F_y = a1 y`, integrated by
//! [`AmascPlant`] in `Bench` mode (θ1 and x3 are measured inputs, linearly interpolated).
//!
//! | effect | acts_on | how |
//! |---|---|---|
//! | `coulomb_friction {force_n}` | `deflection` | `AmascEffects::stiction` with F_S = F_C |
//!
//! Friction effects take an optional `smoothing_velocity_m_per_s` (the tanh velocity, shared by
//! all friction laws of the plant), the shape parameter of a smooth friction curve.
//!
//! | effect | acts_on | how |
//! |---|---|---|
//! | `stiction {static_n, coulomb_n, stribeck_velocity_m_per_s}` | `deflection` | `AmascEffects::stiction` |
//! | `pretension_friction {force_per_pretension_n_per_m}` | `deflection` | `AmascEffects::pretension_friction` |
//! | `viscous_damping {damping_n_m_s_per_rad}` | `theta2` | added to B2 |
//! | `spring_nonlinearity {cubic_n_per_m3}` | `fiberglass_spring` | `AmascEffects::spring_nonlinearity` |
//! | `backlash {width_m}` | `deflection` | F_eff(x3, dead-zone(Δx)) via the external leg torque |
//! | `time_delay {delay_s}` | `theta1` | θ1(t − delay) |
//! | `sensor_offset {offset}` | `theta2` | added to the output (rad) |
//!
//! `saturation` and `series_compliance` do not apply (no force input; the cable springs are the
//! compliance).

use serde::{Deserialize, Serialize};

use super::{no_duplicates, positive, smooth_deadzone, EffectError, EffectSpec, InputSignal};
use crate::amasc::{AmascInput, AmascParams, AmascPlant, AmascState, PlantMode, SpringLaw};

/// Nominal parameters of the AMASC bench (seed 001 Table 3, our a1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmascBenchParams {
    /// J2, leg inertia, kg m² (0.085).
    pub leg_inertia_kg_m2: f64,
    /// B2, leg viscous damping, N m s/rad (0.38).
    pub leg_damping_n_m_s_per_rad: f64,
    /// r1, motor radius, m (0.00474).
    pub motor_radius_m: f64,
    /// r2, leg radius, m (0.1).
    pub leg_radius_m: f64,
    /// a1, fiberglass plate rate, N/m (3000).
    pub fiberglass_rate_n_per_m: f64,
    /// v_ε of the tanh friction regularisation, m/s (1 mm/s).
    pub friction_smoothing_velocity_m_per_s: f64,
    /// Largest integration sub-step, s.
    pub max_substep_s: f64,
}

impl Default for AmascBenchParams {
    fn default() -> Self {
        AmascBenchParams {
            leg_inertia_kg_m2: 0.085,
            leg_damping_n_m_s_per_rad: 0.38,
            motor_radius_m: 0.00474,
            leg_radius_m: 0.1,
            fiberglass_rate_n_per_m: 3000.0,
            friction_smoothing_velocity_m_per_s: 1e-3,
            max_substep_s: 1e-3,
        }
    }
}

/// The bench's inputs.
pub const INPUTS: &[&str] = &["theta1", "x3"];
/// The bench's outputs.
pub const OUTPUTS: &[&str] = &["theta2"];

/// AMASC bench with effects, ready to simulate.
#[derive(Debug, Clone)]
pub struct AmascBench {
    /// What the plant integrates.
    pub plant_params: AmascParams,
    /// θ1 delay, s.
    pub delay_s: f64,
    /// Backlash half-width on Δx, m.
    pub backlash_half_width_m: f64,
    /// θ2 offset, rad.
    pub offset_rad: f64,
    max_substep_s: f64,
}

impl AmascBench {
    /// Build from nominal parameters and effects (see the module table).
    pub fn new(p: &AmascBenchParams, effects: &[EffectSpec]) -> Result<Self, EffectError> {
        positive("leg_inertia_kg_m2", p.leg_inertia_kg_m2)?;
        positive("motor_radius_m", p.motor_radius_m)?;
        positive("leg_radius_m", p.leg_radius_m)?;
        positive("fiberglass_rate_n_per_m", p.fiberglass_rate_n_per_m)?;
        positive("friction_smoothing_velocity_m_per_s", p.friction_smoothing_velocity_m_per_s)?;
        positive("max_substep_s", p.max_substep_s)?;
        no_duplicates("amasc", effects)?;
        let mut ap = AmascParams {
            leg_inertia_kg_m2: p.leg_inertia_kg_m2,
            leg_damping_n_m_s_per_rad: p.leg_damping_n_m_s_per_rad,
            motor_radius_m: p.motor_radius_m,
            leg_radius_m: p.leg_radius_m,
            mode: PlantMode::Bench,
            pretension_rate_limit_m_per_s: 1e3,
            ..AmascParams::default()
        };
        if let SpringLaw::Pulley { fiberglass_rate_n_per_m, .. } = &mut ap.spring {
            *fiberglass_rate_n_per_m = p.fiberglass_rate_n_per_m;
        }
        ap.effects.smoothing_velocity_m_per_s = p.friction_smoothing_velocity_m_per_s;
        let mut b =
            AmascBench { plant_params: ap, delay_s: 0.0, backlash_half_width_m: 0.0, offset_rad: 0.0, max_substep_s: p.max_substep_s };
        let mut friction_seen = false;
        for e in effects {
            let fx = &mut b.plant_params.effects;
            match e.effect.as_str() {
                "coulomb_friction" | "stiction" => {
                    if friction_seen {
                        return Err(EffectError::Duplicate {
                            bench: "amasc",
                            effect: "coulomb_friction/stiction".into(),
                            acts_on: e.acts_on.clone(),
                        });
                    }
                    friction_seen = true;
                    fx.stiction.enabled = true;
                    if let Some(v) = e.get_opt("smoothing_velocity_m_per_s")? {
                        fx.smoothing_velocity_m_per_s = e.at_least("smoothing_velocity_m_per_s", v, 1e-5)?;
                    }
                    if e.effect == "coulomb_friction" {
                        e.check("amasc", &["force_n", "smoothing_velocity_m_per_s"], &["deflection"])?;
                        let f = e.at_least("force_n", e.get("force_n")?, 0.0)?;
                        fx.stiction.static_n = f;
                        fx.stiction.coulomb_n = f;
                        fx.stiction.stribeck_velocity_m_per_s = 1.0;
                    } else {
                        e.check(
                            "amasc",
                            &["static_n", "coulomb_n", "stribeck_velocity_m_per_s", "smoothing_velocity_m_per_s"],
                            &["deflection"],
                        )?;
                        let fc = e.at_least("coulomb_n", e.get("coulomb_n")?, 0.0)?;
                        fx.stiction.coulomb_n = fc;
                        fx.stiction.static_n = e.at_least("static_n", e.get("static_n")?, fc)?;
                        let vs = e.get("stribeck_velocity_m_per_s")?;
                        fx.stiction.stribeck_velocity_m_per_s = e.at_least("stribeck_velocity_m_per_s", vs, 1e-9)?;
                    }
                }
                "pretension_friction" => {
                    e.check("amasc", &["force_per_pretension_n_per_m", "smoothing_velocity_m_per_s"], &["deflection"])?;
                    fx.pretension_friction.enabled = true;
                    if let Some(v) = e.get_opt("smoothing_velocity_m_per_s")? {
                        fx.smoothing_velocity_m_per_s = e.at_least("smoothing_velocity_m_per_s", v, 1e-5)?;
                    }
                    let c = e.get("force_per_pretension_n_per_m")?;
                    fx.pretension_friction.force_per_pretension_n_per_m = e.at_least("force_per_pretension_n_per_m", c, 0.0)?;
                }
                "viscous_damping" => {
                    e.check("amasc", &["damping_n_m_s_per_rad"], &["theta2"])?;
                    let d = b.plant_params.leg_damping_n_m_s_per_rad + e.get("damping_n_m_s_per_rad")?;
                    b.plant_params.leg_damping_n_m_s_per_rad = e.at_least("damping_n_m_s_per_rad (total)", d, 0.0)?;
                }
                "spring_nonlinearity" => {
                    e.check("amasc", &["cubic_n_per_m3"], &["fiberglass_spring"])?;
                    fx.spring_nonlinearity.enabled = true;
                    fx.spring_nonlinearity.cubic_n_per_m3 = e.get("cubic_n_per_m3")?;
                }
                "backlash" => {
                    e.check("amasc", &["width_m"], &["deflection"])?;
                    b.backlash_half_width_m = 0.5 * e.at_least("width_m", e.get("width_m")?, 0.0)?;
                }
                "time_delay" => {
                    e.check("amasc", &["delay_s"], &["theta1"])?;
                    b.delay_s = e.at_least("delay_s", e.get("delay_s")?, 0.0)?;
                }
                "sensor_offset" => {
                    e.check("amasc", &["offset"], OUTPUTS)?;
                    b.offset_rad = e.get("offset")?;
                }
                other => return Err(EffectError::NotApplicable { effect: other.to_string(), bench: "amasc" }),
            }
        }
        b.plant_params.validate().map_err(|err| EffectError::Plant { t_s: 0.0, reason: err.to_string() })?;
        Ok(b)
    }

    /// Stable sub-step for the friction regularisation: RK4 real-axis limit 2.785 on
    /// λ = r2² F_S,max / (v_ε J2).
    fn friction_step_s(&self) -> f64 {
        let p = &self.plant_params;
        let fx = &p.effects;
        let mut fs = 0.0;
        if fx.stiction.enabled {
            fs += fx.stiction.static_n.max(fx.stiction.coulomb_n);
        }
        if fx.pretension_friction.enabled {
            fs += fx.pretension_friction.force_per_pretension_n_per_m * p.pretension_range_m[1];
        }
        if fs <= 0.0 {
            return f64::INFINITY;
        }
        let lambda = p.leg_radius_m * p.leg_radius_m * fs / (fx.smoothing_velocity_m_per_s * p.leg_inertia_kg_m2);
        2.0 / lambda
    }

    /// Replay: θ2 at every `t[k]` for the measured θ1(t) and x3(t), starting from θ2(t0) =
    /// `theta2_0`, θ2'(t0) = `w2_0` (without the sensor offset).
    pub fn simulate(
        &self,
        t: &[f64],
        theta1: InputSignal,
        x3: InputSignal,
        theta2_0: f64,
        w2_0: f64,
    ) -> Result<Vec<[f64; 1]>, EffectError> {
        let p = &self.plant_params;
        let [lo, hi] = p.pretension_range_m;
        let mut plant = AmascPlant::new(*p).map_err(|e| EffectError::Plant { t_s: 0.0, reason: e.to_string() })?;
        let mut out = Vec::with_capacity(t.len());
        if t.is_empty() {
            return Ok(out);
        }
        let d = self.delay_s;
        let t0 = t[0];
        plant
            .set_state(AmascState {
                motor_angle_rad: theta1.at(t0 - d),
                motor_velocity_rad_per_s: theta1.slope(t0 - d),
                leg_angle_rad: theta2_0,
                leg_velocity_rad_per_s: w2_0,
                pretension_m: x3.at(t0).clamp(lo, hi),
                pretension_velocity_m_per_s: 0.0,
            })
            .map_err(|e| EffectError::Plant { t_s: t0, reason: e.to_string() })?;
        out.push([plant.state().leg_angle_rad + self.offset_rad]);
        let hmax = self.max_substep_s.min(self.friction_step_s());
        let (r1, r2) = (p.motor_radius_m, p.leg_radius_m);
        for k in 0..t.len() - 1 {
            let dt = t[k + 1] - t[k];
            let m = ((dt / hmax).ceil() as usize).max(1);
            let h = dt / m as f64;
            for j in 0..m {
                let ta = t[k] + j as f64 * h;
                let th1 = theta1.at(ta - d);
                // Slope over the sub-step so θ1 at its end is the interpolated value.
                let w1 = (theta1.at(ta + h - d) - th1) / h;
                let mut ext = 0.0;
                if self.backlash_half_width_m > 0.0 {
                    let s = plant.state();
                    let dx = s.leg_angle_rad * r2 - th1 * r1;
                    let spring = plant.cable_spring();
                    let x3m = s.pretension_m;
                    let dz = smooth_deadzone(dx, self.backlash_half_width_m, 2e-6);
                    ext = -r2 * (spring.f_eff_n(x3m, dz) - spring.f_eff_n(x3m, dx));
                }
                let input = AmascInput {
                    motor_angle_rad: th1,
                    motor_velocity_rad_per_s: w1,
                    pretension_command_m: x3.at(ta + h).clamp(lo, hi),
                    external_torque_n_m: ext,
                    ..AmascInput::default()
                };
                plant.step(&input, h).map_err(|e| EffectError::Plant { t_s: ta, reason: e.to_string() })?;
            }
            out.push([plant.state().leg_angle_rad + self.offset_rad]);
        }
        Ok(out)
    }
}
