//! A measured record: sample times and the model's inputs and outputs on them, read from a CSV
//! (header, `time` first, SI units) or a Tendon MCAP bag (topics/fields from the model file).

use std::collections::BTreeMap;
use std::path::Path;

use sim_plant::effects::Hold;
use tendon_bag::dynamic::{MessageType, Value};
use tendon_bag::{Bag, MessageFilter};

use crate::model::ModelFile;
use crate::GapError;

/// Fewest samples a record must have to be split into fit and held-out parts.
pub const MIN_SAMPLES: usize = 600;

/// Samples on one time grid, in the model's input/output order.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Sample times, s, strictly increasing.
    pub time: Vec<f64>,
    /// One vector per model input (model order).
    pub inputs: Vec<Vec<f64>>,
    /// One vector per model output (model order).
    pub outputs: Vec<Vec<f64>>,
}

impl Record {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }
    /// Whether it has no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Check lengths, finiteness, monotonic time and length.
    pub fn validate(&self, model: &ModelFile, origin: &str) -> Result<(), GapError> {
        let n = self.time.len();
        if n < MIN_SAMPLES {
            return Err(GapError::TooShort { path: origin.to_string(), samples: n, needed: MIN_SAMPLES });
        }
        let names = model.inputs.iter().zip(&self.inputs).chain(model.outputs.iter().zip(&self.outputs));
        for (k, t) in self.time.iter().enumerate() {
            if !t.is_finite() {
                return Err(GapError::NonFinite { path: origin.to_string(), column: "time".into(), row: k, value: *t });
            }
            if k > 0 && *t <= self.time[k - 1] {
                return Err(GapError::NonMonotonicTime { path: origin.to_string(), row: k, previous_s: self.time[k - 1], time_s: *t });
            }
        }
        for (s, v) in names {
            if v.len() != n {
                return Err(GapError::ModelInvalid {
                    path: origin.to_string(),
                    reason: format!("signal `{}` has {} samples, time has {n}", s.name, v.len()),
                });
            }
            if let Some((k, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(GapError::NonFinite { path: origin.to_string(), column: s.column.clone(), row: k, value: *x });
            }
        }
        Ok(())
    }

    /// Read a CSV or a bag (a folder or an `.mcap` file), by what `path` is.
    pub fn load(model: &ModelFile, path: &Path) -> Result<Self, GapError> {
        let is_bag = path.is_dir() || path.extension().is_some_and(|e| e == "mcap");
        let rec = if is_bag {
            read_bag(model, path)?
        } else {
            let text =
                std::fs::read_to_string(path).map_err(|e| GapError::Io { path: path.display().to_string(), reason: e.to_string() })?;
            parse_csv(model, &text, &path.display().to_string())?
        };
        rec.validate(model, &path.display().to_string())?;
        Ok(rec)
    }

    /// CSV text with header `time,<columns>` for this model.
    pub fn to_csv(&self, model: &ModelFile) -> String {
        let mut s = String::from("time");
        for m in model.inputs.iter().chain(&model.outputs) {
            s.push(',');
            s.push_str(&m.column);
        }
        s.push('\n');
        for k in 0..self.len() {
            s.push_str(&format!("{:.9}", self.time[k]));
            for v in self.inputs.iter().chain(&self.outputs) {
                s.push_str(&format!(",{:e}", v[k]));
            }
            s.push('\n');
        }
        s
    }
}

/// Parse CSV text: header row, `time` first, then any columns (extra ones are ignored; every
/// mapped column must be present).
pub fn parse_csv(model: &ModelFile, text: &str, origin: &str) -> Result<Record, GapError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) =
        lines.next().ok_or_else(|| GapError::Csv { path: origin.to_string(), line: 1, reason: "empty file (no header)".into() })?;
    let cols: Vec<&str> = header.split(',').map(|c| c.trim()).collect();
    if cols.first() != Some(&"time") {
        return Err(GapError::Csv {
            path: origin.to_string(),
            line: 1,
            reason: format!("first column must be `time` (s), header is `{}`", header.trim()),
        });
    }
    let find = |name: &str| -> Result<usize, GapError> {
        cols.iter().position(|c| *c == name).ok_or_else(|| GapError::MissingColumn {
            path: origin.to_string(),
            column: name.to_string(),
            present: cols.join(", "),
        })
    };
    let in_idx: Vec<usize> = model.inputs.iter().map(|s| find(&s.column)).collect::<Result<_, _>>()?;
    let out_idx: Vec<usize> = model.outputs.iter().map(|s| find(&s.column)).collect::<Result<_, _>>()?;
    let mut time = Vec::new();
    let mut inputs = vec![Vec::new(); in_idx.len()];
    let mut outputs = vec![Vec::new(); out_idx.len()];
    for (ln, line) in lines {
        let fields: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
        if fields.len() != cols.len() {
            return Err(GapError::Csv {
                path: origin.to_string(),
                line: ln + 1,
                reason: format!("{} fields, header has {}", fields.len(), cols.len()),
            });
        }
        let num = |i: usize| -> Result<f64, GapError> {
            fields[i].parse::<f64>().map_err(|_| GapError::Csv {
                path: origin.to_string(),
                line: ln + 1,
                reason: format!("column `{}`: `{}` is not a number", cols[i], fields[i]),
            })
        };
        time.push(num(0)?);
        for (v, &i) in inputs.iter_mut().zip(&in_idx) {
            v.push(num(i)?);
        }
        for (v, &i) in outputs.iter_mut().zip(&out_idx) {
            v.push(num(i)?);
        }
    }
    Ok(Record { time, inputs, outputs })
}

fn field_f64(v: &Value, path: &str) -> Option<f64> {
    let mut cur = v;
    for part in path.split('.') {
        cur = cur.get(part)?;
    }
    match cur {
        Value::Float(f) => Some(*f),
        Value::Int(i) => Some(*i as f64),
        Value::UInt(u) => Some(*u as f64),
        _ => None,
    }
}

fn stamp_s(v: &Value) -> Option<f64> {
    let s = v.get("header")?.get("stamp")?;
    Some(field_f64(s, "sec")? + 1e-9 * field_f64(s, "nanosec")?)
}

/// Read the model's signals from a bag; the time grid is the stamps of the first output's
/// topic (header stamp if the message has one, else log time). Inputs are resampled on it by
/// their hold, outputs linearly.
pub fn read_bag(model: &ModelFile, path: &Path) -> Result<Record, GapError> {
    let origin = path.display().to_string();
    let bag = Bag::open(path).map_err(|e| GapError::Bag { path: origin.clone(), reason: e.to_string() })?;
    let mut topics: Vec<String> = Vec::new();
    let mut maps = Vec::new();
    for s in model.inputs.iter().chain(&model.outputs) {
        let b = s.bag.as_ref().ok_or_else(|| GapError::ModelInvalid {
            path: origin.clone(),
            reason: format!("signal `{}` has no `bag: {{topic, field}}` mapping", s.name),
        })?;
        if !topics.contains(&b.topic) {
            topics.push(b.topic.clone());
        }
        maps.push(b.clone());
    }
    let mut types = BTreeMap::new();
    for t in &topics {
        let present = || bag.info().topics.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", ");
        let info = bag.info().topics.iter().find(|x| x.name == *t).ok_or_else(|| GapError::Bag {
            path: origin.clone(),
            reason: format!("topic `{t}` is not in the bag (topics: {})", present()),
        })?;
        if info.schema.is_empty() {
            return Err(GapError::Bag {
                path: origin.clone(),
                reason: format!("topic `{t}` has no message definition (schema) in the bag"),
            });
        }
        let mt = MessageType::from_schema(&info.type_name, &info.schema)
            .map_err(|e| GapError::Bag { path: origin.clone(), reason: format!("schema of `{t}`: {e}") })?;
        types.insert(t.clone(), mt);
    }
    // Series per mapped signal: (t, v).
    let mut series: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); maps.len()];
    let filter = MessageFilter { topics: Some(topics.clone()), ..MessageFilter::default() };
    let msgs = bag.messages(&filter).map_err(|e| GapError::Bag { path: origin.clone(), reason: e.to_string() })?;
    for m in msgs {
        let m = m.map_err(|e| GapError::Bag { path: origin.clone(), reason: e.to_string() })?;
        let Some(mt) = types.get(&*m.topic) else {
            continue;
        };
        let v = mt.decode(&m.data).map_err(|e| GapError::Bag { path: origin.clone(), reason: format!("decoding `{}`: {e}", m.topic) })?;
        let t = stamp_s(&v).unwrap_or(m.log_time_ns as f64 * 1e-9);
        for (i, b) in maps.iter().enumerate() {
            if b.topic.as_str() != &*m.topic {
                continue;
            }
            let x = field_f64(&v, &b.field).ok_or_else(|| GapError::Bag {
                path: origin.clone(),
                reason: format!("topic `{}` has no numeric field `{}`", b.topic, b.field),
            })?;
            series[i].0.push(t);
            series[i].1.push(x);
        }
    }
    for (i, s) in series.iter_mut().enumerate() {
        // Sort by time and drop duplicate stamps (a re-sent message), keeping the last.
        let mut idx: Vec<usize> = (0..s.0.len()).collect();
        idx.sort_by(|&a, &b| s.0[a].total_cmp(&s.0[b]));
        let mut t = Vec::with_capacity(idx.len());
        let mut v: Vec<f64> = Vec::with_capacity(idx.len());
        for k in idx {
            if t.last() == Some(&s.0[k]) {
                if let Some(last) = v.last_mut() {
                    *last = s.1[k];
                }
            } else {
                t.push(s.0[k]);
                v.push(s.1[k]);
            }
        }
        if t.is_empty() {
            return Err(GapError::Bag { path: origin.clone(), reason: format!("no messages for `{}.{}`", maps[i].topic, maps[i].field) });
        }
        *s = (t, v);
    }
    let n_in = model.inputs.len();
    let grid = series[n_in].0.clone();
    let resample = |s: &(Vec<f64>, Vec<f64>), hold: Hold| -> Vec<f64> {
        let sig = sim_plant::effects::InputSignal { t: &s.0, v: &s.1, hold };
        grid.iter().map(|&t| sig.at(t)).collect()
    };
    let inputs = model.inputs.iter().enumerate().map(|(i, m)| resample(&series[i], m.interpolation.unwrap_or(Hold::Linear))).collect();
    let outputs = (0..model.outputs.len()).map(|j| resample(&series[n_in + j], Hold::Linear)).collect();
    Ok(Record { time: grid, inputs, outputs })
}
