//! Replay: the measured inputs drive the bench model (sim-plant's plant code) on the record's
//! own sample times; the initial state is taken from the first measured outputs.

use sim_plant::effects::InputSignal;

use crate::model::{Bench, ModelFile};
use crate::record::Record;
use crate::GapError;

/// Least-squares slope of the first few samples (initial velocity), per s.
fn initial_slope(t: &[f64], y: &[f64]) -> f64 {
    let m = t.len().min(8);
    if m < 2 {
        return 0.0;
    }
    let tm = t[..m].iter().sum::<f64>() / m as f64;
    let ym = y[..m].iter().sum::<f64>() / m as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..m {
        num += (t[k] - tm) * (y[k] - ym);
        den += (t[k] - tm) * (t[k] - tm);
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Simulated outputs (model output order) of `bench` driven by `rec`'s inputs.
pub fn simulate(model: &ModelFile, bench: &Bench, rec: &Record) -> Result<Vec<Vec<f64>>, GapError> {
    let t = &rec.time;
    let sig = |name: &str| -> Result<InputSignal<'_>, GapError> {
        let i = model
            .input_index(name)
            .ok_or_else(|| GapError::ModelInvalid { path: model.name.clone(), reason: format!("input `{name}` not mapped") })?;
        Ok(InputSignal { t, v: &rec.inputs[i], hold: model.inputs[i].interpolation.unwrap_or(sim_plant::effects::Hold::Linear) })
    };
    match bench {
        Bench::Sea(b) => {
            let (x1_0, v1_0) = if let Some(i) = model.output_index("x1") {
                let y = &rec.outputs[i];
                (y[0] - b.offsets[0], initial_slope(t, y))
            } else if let Some(i) = model.output_index("f_a") {
                let c = b.plant_params.c_tot();
                let y = &rec.outputs[i];
                ((y[0] - b.offsets[1]) / c, initial_slope(t, y) / c)
            } else {
                (0.0, 0.0)
            };
            let out = b.simulate(t, sig("u")?, x1_0, v1_0)?;
            Ok(model
                .outputs
                .iter()
                .map(|o| {
                    let j = if o.name == "x1" { 0 } else { 1 };
                    out.iter().map(|y| y[j]).collect()
                })
                .collect())
        }
        Bench::Amasc(b) => {
            let (th0, w0) = match model.output_index("theta2") {
                Some(i) => {
                    let y = &rec.outputs[i];
                    (y[0] - b.offset_rad, initial_slope(t, y))
                }
                None => (0.0, 0.0),
            };
            let out = b.simulate(t, sig("theta1")?, sig("x3")?, th0, w0)?;
            Ok(model.outputs.iter().map(|_| out.iter().map(|y| y[0]).collect()).collect())
        }
    }
}
