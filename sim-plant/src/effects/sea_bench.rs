//! SEA bench of `sim-plant/models/sea_bench.yaml`: seed 003 eq. (1) with the output clamped
//! (x3 = 0), `M x1'' = k_m u − d x1' − c_tot x1`, `f_a = c_tot x1`, integrated by
//! [`SeaPlant`] (RK4), plus the gap vocabulary:
//!
//! | effect | acts_on | how |
//! |---|---|---|
//! | `coulomb_friction {force_n}` | `x1` | `SeaEffects::coulomb_friction_n` (tanh-regularised, v_ε of the bench or the optional `smoothing_velocity_m_per_s`) |
//! | `stiction {static_n, coulomb_n, stribeck_velocity_m_per_s}` | `x1` | `SeaEffects` Stribeck law |
//! | `viscous_damping {damping_n_s_per_m}` | `x1` | added to `d` |
//! | `backlash {width_m}` | `x1` | spring sees dead-zone(x1 − x3, width/2): force correction via u |
//! | `saturation {force_limit_n}` | `motor_force` | `SeaParams::motor_force_limit_n` |
//! | `time_delay {delay_s}` | `u` | u(t − delay), mean over each sub-step |
//! | `series_compliance {stiffness_n_per_m[, mass_kg]}` | `x3` | massless: in series with c_b; with mass: `SeaLoad::SecondOrder` |
//! | `spring_nonlinearity {cubic_n_per_m3}` | `spring` | F = c_tot δ + c3 δ³: force correction via u |
//! | `sensor_offset {offset}` | `x1` or `f_a` | added to the output |
//!
//! A force correction ΔF(state) is evaluated at each sub-step start and held over it (enters as
//! `ΔF/k_m` on `u`, before the force limit). With a series mass the load sees the nominal spring.

use serde::{Deserialize, Serialize};

use super::{no_duplicates, positive, smooth_deadzone, EffectError, EffectSpec, InputSignal};
use crate::sea::{SeaLoad, SeaParams, SeaPlant, SeaPlantState, SpringStiffness};

/// Nominal parameters of the SEA bench (seed 003 §4.1, Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeaBenchParams {
    /// M, reflected motor mass, kg (14).
    pub mass_kg: f64,
    /// c_b, Bowden cable stiffness, N/m (80 000).
    pub cable_stiffness_n_per_m: f64,
    /// c_s, SE spring (two 35.3 kN/m springs in parallel), N/m (70 600).
    pub spring_stiffness_n_per_m: f64,
    /// d, motor-side viscous damping, N s/m (680).
    pub damping_n_s_per_m: f64,
    /// k_m, motor gain, N/V (60).
    pub motor_gain_n_per_v: f64,
    /// v_ε of the tanh friction regularisation used by friction effects, m/s (2 mm/s).
    pub friction_smoothing_velocity_m_per_s: f64,
    /// Largest integration sub-step, s (sample intervals are split to at most this).
    pub max_substep_s: f64,
}

impl Default for SeaBenchParams {
    fn default() -> Self {
        SeaBenchParams {
            mass_kg: 14.0,
            cable_stiffness_n_per_m: 80e3,
            spring_stiffness_n_per_m: 70.6e3,
            damping_n_s_per_m: 680.0,
            motor_gain_n_per_v: 60.0,
            friction_smoothing_velocity_m_per_s: 2e-3,
            max_substep_s: 1e-3,
        }
    }
}

/// Force limit standing for "no saturation" in the nominal model, N.
pub const NO_FORCE_LIMIT_N: f64 = 1e9;

/// The bench's signals.
pub const INPUTS: &[&str] = &["u"];
/// The bench's outputs, in the order of [`SeaBench::simulate`].
pub const OUTPUTS: &[&str] = &["x1", "f_a"];

/// SEA bench with effects, ready to simulate.
#[derive(Debug, Clone)]
pub struct SeaBench {
    /// What the plant integrates (friction, damping, limit, compliance already mapped).
    pub plant_params: SeaParams,
    /// Input delay, s.
    pub delay_s: f64,
    /// Backlash half-width, m.
    pub backlash_half_width_m: f64,
    /// Cubic spring term, N/m³.
    pub cubic_n_per_m3: f64,
    /// Offsets added to x1 (m) and f_a (N).
    pub offsets: [f64; 2],
    max_substep_s: f64,
}

impl SeaBench {
    /// Build from nominal parameters and an effect list (vocabulary names, see the module table).
    pub fn new(p: &SeaBenchParams, effects: &[EffectSpec]) -> Result<Self, EffectError> {
        positive("mass_kg", p.mass_kg)?;
        positive("cable_stiffness_n_per_m", p.cable_stiffness_n_per_m)?;
        positive("spring_stiffness_n_per_m", p.spring_stiffness_n_per_m)?;
        positive("motor_gain_n_per_v", p.motor_gain_n_per_v)?;
        positive("friction_smoothing_velocity_m_per_s", p.friction_smoothing_velocity_m_per_s)?;
        positive("max_substep_s", p.max_substep_s)?;
        if !(p.damping_n_s_per_m.is_finite() && p.damping_n_s_per_m >= 0.0) {
            return Err(EffectError::BadBenchParam { name: "damping_n_s_per_m", value: p.damping_n_s_per_m });
        }
        let mut sp = SeaParams {
            mass_kg: p.mass_kg,
            cable_stiffness_n_per_m: p.cable_stiffness_n_per_m,
            spring_stiffness_n_per_m: SpringStiffness::NPerM(p.spring_stiffness_n_per_m),
            damping_n_s_per_m: p.damping_n_s_per_m,
            motor_gain_n_per_v: p.motor_gain_n_per_v,
            motor_force_limit_n: NO_FORCE_LIMIT_N,
            load: SeaLoad::Clamped,
            ..SeaParams::default()
        };
        sp.effects.coulomb_velocity_scale_m_per_s = p.friction_smoothing_velocity_m_per_s;
        Self::on_plant(sp, p.max_substep_s, effects)
    }

    /// The effect list on top of any SEA plant (e.g. a plant node's own `sea.*` parameters, with
    /// its spring set, force limit, load and §4.2 friction): the same mapping as [`Self::new`], so
    /// a launch config can turn effects on without a model file. A friction effect replaces the
    /// plant's own Coulomb/Stribeck values; `max_substep_s` bounds the integration sub-step, s.
    pub fn on_plant(sp: SeaParams, max_substep_s: f64, effects: &[EffectSpec]) -> Result<Self, EffectError> {
        positive("max_substep_s", max_substep_s)?;
        no_duplicates("sea", effects)?;
        let mut b =
            SeaBench { plant_params: sp, delay_s: 0.0, backlash_half_width_m: 0.0, cubic_n_per_m3: 0.0, offsets: [0.0; 2], max_substep_s };
        let mut friction_seen = false;
        for e in effects {
            match e.effect.as_str() {
                "coulomb_friction" | "stiction" => {
                    if friction_seen {
                        return Err(EffectError::Duplicate {
                            bench: "sea",
                            effect: "coulomb_friction/stiction".into(),
                            acts_on: e.acts_on.clone(),
                        });
                    }
                    friction_seen = true;
                    let fx = &mut b.plant_params.effects;
                    if let Some(v) = e.get_opt("smoothing_velocity_m_per_s")? {
                        fx.coulomb_velocity_scale_m_per_s = e.at_least("smoothing_velocity_m_per_s", v, 1e-5)?;
                    }
                    if e.effect == "coulomb_friction" {
                        e.check("sea", &["force_n", "smoothing_velocity_m_per_s"], &["x1"])?;
                        fx.coulomb_friction_n = e.at_least("force_n", e.get("force_n")?, 0.0)?;
                    } else {
                        e.check("sea", &["static_n", "coulomb_n", "stribeck_velocity_m_per_s", "smoothing_velocity_m_per_s"], &["x1"])?;
                        let fc = e.at_least("coulomb_n", e.get("coulomb_n")?, 0.0)?;
                        let fs = e.at_least("static_n", e.get("static_n")?, fc)?;
                        let vs = e.get("stribeck_velocity_m_per_s")?;
                        if vs <= 0.0 {
                            return Err(EffectError::BadParam {
                                effect: e.effect.clone(),
                                param: "stribeck_velocity_m_per_s".into(),
                                value: vs,
                                reason: "must be > 0",
                            });
                        }
                        // SeaEffects writes F_S = r_s F_C; a tiny F_C keeps r_s finite.
                        let fc = fc.max(1e-6);
                        fx.coulomb_friction_n = fc;
                        fx.static_friction_ratio = (fs / fc).max(1.0);
                        fx.stribeck_velocity_m_per_s = vs;
                    }
                }
                "viscous_damping" => {
                    e.check("sea", &["damping_n_s_per_m"], &["x1"])?;
                    let d = b.plant_params.damping_n_s_per_m + e.get("damping_n_s_per_m")?;
                    b.plant_params.damping_n_s_per_m = e.at_least("damping_n_s_per_m (total)", d, 0.0)?;
                }
                "backlash" => {
                    e.check("sea", &["width_m"], &["x1"])?;
                    b.backlash_half_width_m = 0.5 * e.at_least("width_m", e.get("width_m")?, 0.0)?;
                }
                "saturation" => {
                    e.check("sea", &["force_limit_n"], &["motor_force"])?;
                    let f = e.get("force_limit_n")?;
                    if f <= 0.0 {
                        return Err(EffectError::BadParam {
                            effect: e.effect.clone(),
                            param: "force_limit_n".into(),
                            value: f,
                            reason: "must be > 0",
                        });
                    }
                    b.plant_params.motor_force_limit_n = f;
                }
                "time_delay" => {
                    e.check("sea", &["delay_s"], &["u"])?;
                    b.delay_s = e.at_least("delay_s", e.get("delay_s")?, 0.0)?;
                }
                "series_compliance" => {
                    e.check("sea", &["stiffness_n_per_m", "mass_kg"], &["x3"])?;
                    let k = e.get("stiffness_n_per_m")?;
                    if k <= 0.0 {
                        return Err(EffectError::BadParam {
                            effect: e.effect.clone(),
                            param: "stiffness_n_per_m".into(),
                            value: k,
                            reason: "must be > 0",
                        });
                    }
                    match e.get_opt("mass_kg")? {
                        Some(m) if m > 0.0 => {
                            b.plant_params.load = SeaLoad::SecondOrder { mass_kg: m, damping_n_s_per_m: 0.0, stiffness_n_per_m: k };
                        }
                        Some(m) => {
                            return Err(EffectError::BadParam {
                                effect: e.effect.clone(),
                                param: "mass_kg".into(),
                                value: m,
                                reason: "must be > 0",
                            })
                        }
                        None => {
                            // A massless spring in series with cable and SE spring.
                            let cb = b.plant_params.cable_stiffness_n_per_m;
                            b.plant_params.cable_stiffness_n_per_m = 1.0 / (1.0 / cb + 1.0 / k);
                        }
                    }
                }
                "spring_nonlinearity" => {
                    e.check("sea", &["cubic_n_per_m3"], &["spring"])?;
                    b.cubic_n_per_m3 = e.get("cubic_n_per_m3")?;
                }
                "sensor_offset" => {
                    e.check("sea", &["offset"], OUTPUTS)?;
                    let i = if e.acts_on == "x1" { 0 } else { 1 };
                    b.offsets[i] = e.get("offset")?;
                }
                other => return Err(EffectError::NotApplicable { effect: other.to_string(), bench: "sea" }),
            }
        }
        b.plant_params.validate().map_err(|err| EffectError::Plant { t_s: 0.0, reason: err.to_string() })?;
        Ok(b)
    }

    /// Spring force for deflection δ = x1 − x3 with backlash and cubic term, N.
    #[inline]
    pub fn spring_force_n(&self, c_tot: f64, delta_m: f64) -> f64 {
        let d = smooth_deadzone(delta_m, self.backlash_half_width_m, 2e-6);
        c_tot * d + self.cubic_n_per_m3 * d * d * d
    }

    fn has_force_correction(&self) -> bool {
        self.backlash_half_width_m > 0.0 || self.cubic_n_per_m3 != 0.0
    }

    /// Outputs [x1, f_a] of a plant state.
    pub fn outputs(&self, c_tot: f64, s: &SeaPlantState) -> [f64; 2] {
        let fa = if self.has_force_correction() { self.spring_force_n(c_tot, s.x1_m - s.x3_m) } else { s.force_n };
        [s.x1_m + self.offsets[0], fa + self.offsets[1]]
    }

    /// A plant at x1 = `x1_m`, x1' = `v1_m_per_s` (the rest at zero).
    pub fn plant(&self, x1_m: f64, v1_m_per_s: f64) -> Result<SeaPlant, EffectError> {
        let mut plant = SeaPlant::new(self.plant_params).map_err(|e| EffectError::Plant { t_s: 0.0, reason: e.to_string() })?;
        plant.set_state(SeaPlantState { x1_m, v1_m_per_s, ..SeaPlantState::default() });
        Ok(plant)
    }

    /// Advance `plant` from t to t + dt with the input `u_mean` (already delayed; mean over
    /// the interval) held, in sub-steps of at most the bench's and the friction's stable step.
    pub fn advance(&self, plant: &mut SeaPlant, t_s: f64, dt_s: f64, u: &dyn Fn(f64, f64) -> f64) -> Result<(), EffectError> {
        let c_tot = plant.params().c_tot();
        let fa = plant.state().force_n;
        let hmax = self.max_substep_s.min(0.8 * plant.params().max_friction_step_at_force_s(fa.abs() + 50.0));
        let m = ((dt_s / hmax).ceil() as usize).max(1);
        let h = dt_s / m as f64;
        let km = self.plant_params.motor_gain_n_per_v;
        for j in 0..m {
            let ta = t_s + j as f64 * h;
            let mut uv = u(ta, ta + h);
            if self.has_force_correction() {
                let s = plant.state();
                let delta = s.x1_m - s.x3_m;
                uv += (c_tot * delta - self.spring_force_n(c_tot, delta)) / km;
            }
            plant.step(uv, None, h).map_err(|e| EffectError::Plant { t_s: ta, reason: e.to_string() })?;
        }
        Ok(())
    }

    /// Replay: outputs [x1, f_a] at every `t[k]` for input `u`, starting from x1(t0) = `x1_0`,
    /// x1'(t0) = `v1_0` (in the plant's coordinates, i.e. without sensor offsets).
    pub fn simulate(&self, t: &[f64], u: InputSignal, x1_0: f64, v1_0: f64) -> Result<Vec<[f64; 2]>, EffectError> {
        let mut plant = self.plant(x1_0, v1_0)?;
        let c_tot = plant.params().c_tot();
        let mut out = Vec::with_capacity(t.len());
        if t.is_empty() {
            return Ok(out);
        }
        out.push(self.outputs(c_tot, &plant.state()));
        let d = self.delay_s;
        let uf = |a: f64, b: f64| u.mean(a - d, b - d);
        for k in 0..t.len() - 1 {
            self.advance(&mut plant, t[k], t[k + 1] - t[k], &uf)?;
            out.push(self.outputs(c_tot, &plant.state()));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::Hold;

    #[test]
    fn nominal_static_gain_is_k_m_over_c_tot() {
        let b = SeaBench::new(&SeaBenchParams::default(), &[]).unwrap_or_else(|e| panic!("{e}"));
        let t: Vec<f64> = (0..3000).map(|k| k as f64 * 1e-3).collect();
        let u = vec![1.0; t.len()];
        let y = b.simulate(&t, InputSignal { t: &t, v: &u, hold: Hold::Zoh }, 0.0, 0.0).unwrap_or_else(|e| panic!("{e}"));
        let c_tot = 80e3 * 70.6e3 / 150.6e3;
        let last = y[y.len() - 1];
        assert!((last[0] - 60.0 / c_tot).abs() < 1e-7, "{last:?}");
        assert!((last[1] - 60.0).abs() < 1e-3, "{last:?}");
    }

    #[test]
    fn unknown_and_inapplicable_effects_are_named() {
        let p = SeaBenchParams::default();
        let e = SeaBench::new(&p, &[EffectSpec::new("magic", "x1", &[])]);
        assert!(matches!(e, Err(EffectError::UnknownEffect { .. })));
        let e = SeaBench::new(&p, &[EffectSpec::new("pretension_friction", "x1", &[("force_per_pretension_n_per_m", 1.0)])]);
        assert!(matches!(e, Err(EffectError::NotApplicable { .. })));
        let e = SeaBench::new(&p, &[EffectSpec::new("coulomb_friction", "x1", &[("force_nm", 1.0)])]);
        assert!(matches!(e, Err(EffectError::UnknownParam { .. })));
    }
}
