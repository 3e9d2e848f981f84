//! Candidate effects per bench: vocabulary name, where it acts, fitted parameters with bounds
//! scaled to the record (force levels from the drive, lengths from the measured motion), starts.
//! Effects sharing a `slot` exclude each other (one friction law per coordinate).

use sim_plant::amasc::PulleyGeometry;
use sim_plant::effects::EffectSpec;

use crate::fit::ParamDef;
use crate::model::{ModelFile, PlantSpec};
use crate::record::Record;

/// One candidate augmentation.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Vocabulary name.
    pub effect: &'static str,
    /// Coordinate or signal.
    pub acts_on: String,
    /// Exclusive slot (e.g. `friction:x1`).
    pub slot: String,
    /// Fitted parameters.
    pub defs: Vec<ParamDef>,
    /// Start points (physical values).
    pub starts: Vec<Vec<f64>>,
}

impl Candidate {
    fn new(effect: &'static str, acts_on: &str, slot: &str, defs: Vec<ParamDef>, starts: Vec<Vec<f64>>) -> Self {
        Candidate { effect, acts_on: acts_on.to_string(), slot: slot.to_string(), defs, starts }
    }

    /// The effect with parameters `p` (stiction keeps static ≥ Coulomb).
    pub fn spec(&self, p: &[f64]) -> EffectSpec {
        let mut pairs: Vec<(&str, f64)> = self.defs.iter().map(|d| d.name).zip(p.iter().copied()).collect();
        if self.effect == "stiction" {
            let fc = pairs.iter().find(|(n, _)| *n == "coulomb_n").map_or(0.0, |x| x.1);
            for (n, v) in pairs.iter_mut() {
                if *n == "static_n" && *v < fc {
                    *v = fc;
                }
            }
        }
        EffectSpec::new(self.effect, &self.acts_on, &pairs)
    }
}

/// Slot of an existing effect (so a model that already has friction gets no second law).
pub fn slot_of(e: &EffectSpec) -> String {
    match e.effect.as_str() {
        "coulomb_friction" | "stiction" | "pretension_friction" => {
            format!("friction:{}", e.acts_on)
        }
        "sensor_offset" => format!("offset:{}", e.acts_on),
        other => other.to_string(),
    }
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |a, v| a.max(v.abs()))
}

/// Candidates for `model` on `rec`.
pub fn candidates(model: &ModelFile, rec: &Record) -> Vec<Candidate> {
    let mut c = Vec::new();
    let offset = |c: &mut Vec<Candidate>, name: &str, y: &[f64]| {
        let m = 0.3 * max_abs(y).max(1e-12);
        c.push(Candidate::new("sensor_offset", name, &format!("offset:{name}"), vec![ParamDef::lin("offset", -m, m)], vec![vec![0.0]]));
    };
    match &model.plant {
        PlantSpec::Sea(p) => {
            let u = model.input_index("u").map(|i| rec.inputs[i].as_slice()).unwrap_or(&[]);
            let fmax = (p.motor_gain_n_per_v * max_abs(u)).max(1.0);
            let c_tot = p.cable_stiffness_n_per_m * p.spring_stiffness_n_per_m / (p.cable_stiffness_n_per_m + p.spring_stiffness_n_per_m);
            let xmax = match (model.output_index("x1"), model.output_index("f_a")) {
                (Some(i), _) => max_abs(&rec.outputs[i]),
                (None, Some(i)) => max_abs(&rec.outputs[i]) / c_tot,
                _ => fmax / c_tot,
            }
            .max(1e-9);
            let d = p.damping_n_s_per_m.max(10.0);
            let k3 = 0.6 * c_tot / (xmax * xmax);
            c.push(Candidate::new(
                "coulomb_friction",
                "x1",
                "friction:x1",
                vec![ParamDef::lin("force_n", 0.0, 0.3 * fmax)],
                vec![vec![0.02 * fmax], vec![0.08 * fmax]],
            ));
            c.push(Candidate::new(
                "stiction",
                "x1",
                "friction:x1",
                vec![
                    ParamDef::lin("static_n", 0.0, 0.4 * fmax),
                    ParamDef::lin("coulomb_n", 0.0, 0.3 * fmax),
                    ParamDef::inv("stribeck_velocity_m_per_s", 1e-3, 0.3),
                ],
                vec![vec![0.06 * fmax, 0.03 * fmax, 0.02], vec![0.12 * fmax, 0.06 * fmax, 0.05], vec![0.05 * fmax, 0.04 * fmax, 0.01]],
            ));
            c.push(Candidate::new(
                "viscous_damping",
                "x1",
                "viscous_damping:x1",
                vec![ParamDef::lin("damping_n_s_per_m", -0.8 * d, 4.0 * d)],
                vec![vec![-0.3 * d], vec![0.0], vec![0.5 * d]],
            ));
            c.push(Candidate::new(
                "backlash",
                "x1",
                "backlash:x1",
                vec![ParamDef::lin("width_m", 0.0, 0.6 * xmax)],
                vec![vec![0.04 * xmax], vec![0.15 * xmax], vec![0.35 * xmax]],
            ));
            c.push(Candidate::new(
                "saturation",
                "motor_force",
                "saturation:motor_force",
                vec![ParamDef::lin("force_limit_n", 0.1 * fmax, 1.05 * fmax)],
                vec![vec![0.35 * fmax], vec![0.6 * fmax], vec![0.85 * fmax]],
            ));
            c.push(Candidate::new(
                "time_delay",
                "u",
                "time_delay:u",
                vec![ParamDef::lin("delay_s", 0.0, 0.03)],
                vec![vec![0.002], vec![0.008], vec![0.02]],
            ));
            c.push(Candidate::new(
                "series_compliance",
                "x3",
                "series_compliance:x3",
                vec![ParamDef::inv("stiffness_n_per_m", 0.2 * c_tot, 200.0 * c_tot)],
                vec![vec![0.5 * c_tot], vec![2.0 * c_tot], vec![10.0 * c_tot]],
            ));
            c.push(Candidate::new(
                "spring_nonlinearity",
                "spring",
                "spring_nonlinearity:spring",
                vec![ParamDef::lin("cubic_n_per_m3", -k3, k3)],
                vec![vec![-0.15 * k3], vec![0.15 * k3]],
            ));
            for o in &model.outputs {
                if let Some(i) = model.output_index(&o.name) {
                    offset(&mut c, &o.name, &rec.outputs[i]);
                }
            }
        }
        PlantSpec::Amasc(p) => {
            let th1 = model.input_index("theta1").map(|i| rec.inputs[i].as_slice()).unwrap_or(&[]);
            let x3 = model.input_index("x3").map(|i| rec.inputs[i].as_slice()).unwrap_or(&[]);
            let th2 = model.output_index("theta2").map(|i| rec.outputs[i].as_slice()).unwrap_or(&[]);
            let dxmax = th1.iter().zip(th2).map(|(a, b)| (b * p.leg_radius_m - a * p.motor_radius_m).abs()).fold(0.0, f64::max).max(1e-4);
            let x3max = max_abs(x3).min(0.12);
            // Spring force scale: the linear K_eff at the largest pretension times the deflection.
            let g = PulleyGeometry::TABLE_2;
            let zmax = (x3max + dxmax).min(0.9 * g.max_cable_extension_m());
            let ymax = g.g_m(zmax).abs().max(1e-3);
            let fmax = (p.fiberglass_rate_n_per_m * ymax).max(1.0);
            let k3 = 0.6 * p.fiberglass_rate_n_per_m / (ymax * ymax);
            let b2 = p.leg_damping_n_m_s_per_rad.max(0.01);
            c.push(Candidate::new(
                "coulomb_friction",
                "deflection",
                "friction:deflection",
                vec![ParamDef::lin("force_n", 0.0, 0.3 * fmax)],
                vec![vec![0.01 * fmax], vec![0.05 * fmax]],
            ));
            c.push(Candidate::new(
                "stiction",
                "deflection",
                "friction:deflection",
                vec![
                    ParamDef::lin("static_n", 0.0, 0.4 * fmax),
                    ParamDef::lin("coulomb_n", 0.0, 0.3 * fmax),
                    ParamDef::inv("stribeck_velocity_m_per_s", 5e-4, 0.2),
                ],
                vec![vec![0.04 * fmax, 0.02 * fmax, 0.01], vec![0.08 * fmax, 0.04 * fmax, 0.03], vec![0.03 * fmax, 0.02 * fmax, 0.005]],
            ));
            let cmax = if x3max > 1e-3 { 0.3 * fmax / x3max } else { 1.0 };
            c.push(Candidate::new(
                "pretension_friction",
                "deflection",
                "friction:deflection",
                vec![ParamDef::lin("force_per_pretension_n_per_m", 0.0, cmax)],
                vec![vec![0.03 * cmax], vec![0.15 * cmax]],
            ));
            c.push(Candidate::new(
                "viscous_damping",
                "theta2",
                "viscous_damping:theta2",
                vec![ParamDef::lin("damping_n_m_s_per_rad", -0.8 * b2, 6.0 * b2)],
                vec![vec![-0.3 * b2], vec![0.0], vec![1.0 * b2]],
            ));
            c.push(Candidate::new(
                "spring_nonlinearity",
                "fiberglass_spring",
                "spring_nonlinearity:fiberglass_spring",
                vec![ParamDef::lin("cubic_n_per_m3", -k3, k3)],
                vec![vec![-0.15 * k3], vec![0.15 * k3]],
            ));
            c.push(Candidate::new(
                "backlash",
                "deflection",
                "backlash:deflection",
                vec![ParamDef::lin("width_m", 0.0, 0.6 * dxmax)],
                vec![vec![0.05 * dxmax], vec![0.15 * dxmax], vec![0.35 * dxmax]],
            ));
            c.push(Candidate::new(
                "time_delay",
                "theta1",
                "time_delay:theta1",
                vec![ParamDef::lin("delay_s", 0.0, 0.03)],
                vec![vec![0.002], vec![0.008], vec![0.02]],
            ));
            offset(&mut c, "theta2", th2);
        }
    }
    c
}
