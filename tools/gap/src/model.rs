//! Model files (`sim-plant/models/*.yaml`): which bench plant, its nominal parameters, how CSV
//! columns / bag fields map to the plant's inputs and outputs (ZOH or linear per input), and the
//! effects already in the model.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sim_plant::effects::{amasc_bench, sea_bench, AmascBench, AmascBenchParams, EffectSpec, Hold, SeaBench, SeaBenchParams};

use crate::GapError;

/// The bench plant and its nominal parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PlantSpec {
    /// Seed 003 eq. (1), output clamped.
    Sea(SeaBenchParams),
    /// Seed 001, motor position imposed, leg free.
    Amasc(AmascBenchParams),
}

impl PlantSpec {
    /// `sea` or `amasc`.
    pub fn kind(&self) -> &'static str {
        match self {
            PlantSpec::Sea(_) => "sea",
            PlantSpec::Amasc(_) => "amasc",
        }
    }
    /// Plant input names.
    pub fn inputs(&self) -> &'static [&'static str] {
        match self {
            PlantSpec::Sea(_) => sea_bench::INPUTS,
            PlantSpec::Amasc(_) => amasc_bench::INPUTS,
        }
    }
    /// Plant output names.
    pub fn outputs(&self) -> &'static [&'static str] {
        match self {
            PlantSpec::Sea(_) => sea_bench::OUTPUTS,
            PlantSpec::Amasc(_) => amasc_bench::OUTPUTS,
        }
    }
}

/// Where a signal lives in a bag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BagField {
    /// Topic, e.g. `/sea/state`.
    pub topic: String,
    /// Field path in the message, dots for nesting, e.g. `motor_position_m`.
    pub field: String,
}

/// One mapped signal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalMap {
    /// Plant signal name (`u`, `x1`, `f_a`, `theta1`, `x3`, `theta2`).
    pub name: String,
    /// CSV column.
    pub column: String,
    /// SI unit (documentation; data must already be in it).
    pub unit: String,
    /// Inputs only: `zoh` (commanded) or `linear` (measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interpolation: Option<Hold>,
    /// Where the signal is in a Tendon bag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bag: Option<BagField>,
}

/// A model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Model name.
    pub name: String,
    /// Source and equations.
    #[serde(default)]
    pub description: String,
    /// Bench plant and nominal parameters (`plant: {sea: {...}}`).
    #[serde(with = "serde_yaml_ng::with::singleton_map")]
    pub plant: PlantSpec,
    /// Input mapping (every plant input exactly once).
    pub inputs: Vec<SignalMap>,
    /// Output mapping (one or more plant outputs).
    pub outputs: Vec<SignalMap>,
    /// Effects in the model (empty for a nominal model).
    #[serde(default)]
    pub effects: Vec<EffectSpec>,
}

/// A model built for simulation.
#[derive(Debug, Clone)]
pub enum Bench {
    /// SEA bench.
    Sea(SeaBench),
    /// AMASC bench.
    Amasc(AmascBench),
}

impl ModelFile {
    /// Parse and validate YAML text; `origin` names it in errors.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self, GapError> {
        let m: ModelFile =
            serde_yaml_ng::from_str(text).map_err(|e| GapError::ModelParse { path: origin.to_string(), reason: e.to_string() })?;
        m.validate(origin)?;
        Ok(m)
    }

    /// Read, parse and validate a model file.
    pub fn load(path: &Path) -> Result<Self, GapError> {
        let text = std::fs::read_to_string(path).map_err(|e| GapError::Io { path: path.display().to_string(), reason: e.to_string() })?;
        Self::from_yaml(&text, &path.display().to_string())
    }

    /// The YAML text of this model.
    pub fn to_yaml(&self) -> Result<String, GapError> {
        serde_yaml_ng::to_string(self).map_err(|e| GapError::ModelParse { path: self.name.clone(), reason: e.to_string() })
    }

    fn validate(&self, origin: &str) -> Result<(), GapError> {
        let bad = |reason: String| GapError::ModelInvalid { path: origin.to_string(), reason };
        let ins = self.plant.inputs();
        for want in ins {
            let n = self.inputs.iter().filter(|s| s.name == *want).count();
            if n != 1 {
                return Err(bad(format!("plant input `{want}` must be mapped exactly once (found {n})")));
            }
        }
        for s in &self.inputs {
            if !ins.contains(&s.name.as_str()) {
                return Err(bad(format!("`{}` is not an input of the {} bench (inputs: {})", s.name, self.plant.kind(), ins.join(", "))));
            }
            if s.interpolation.is_none() {
                return Err(bad(format!("input `{}` needs `interpolation: zoh` (commanded) or `linear` (measured)", s.name)));
            }
        }
        if self.outputs.is_empty() {
            return Err(bad("no outputs mapped".into()));
        }
        let outs = self.plant.outputs();
        for (i, s) in self.outputs.iter().enumerate() {
            if !outs.contains(&s.name.as_str()) {
                return Err(bad(format!(
                    "`{}` is not an output of the {} bench (outputs: {})",
                    s.name,
                    self.plant.kind(),
                    outs.join(", ")
                )));
            }
            if self.outputs[..i].iter().any(|o| o.name == s.name) {
                return Err(bad(format!("output `{}` mapped twice", s.name)));
            }
        }
        let mut cols: Vec<&str> = self.inputs.iter().chain(&self.outputs).map(|s| s.column.as_str()).collect();
        cols.sort_unstable();
        if cols.windows(2).any(|w| w[0] == w[1]) || cols.contains(&"time") {
            return Err(bad("column names must be distinct and not `time`".into()));
        }
        self.bench(&self.effects).map_err(|e| bad(format!("effects: {e}")))?;
        Ok(())
    }

    /// The plant with `effects` (instead of the file's own list).
    pub fn bench(&self, effects: &[EffectSpec]) -> Result<Bench, GapError> {
        Ok(match &self.plant {
            PlantSpec::Sea(p) => Bench::Sea(SeaBench::new(p, effects)?),
            PlantSpec::Amasc(p) => Bench::Amasc(AmascBench::new(p, effects)?),
        })
    }

    /// Index of plant output `name` in [`Self::outputs`].
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|s| s.name == name)
    }

    /// Index of plant input `name` in [`Self::inputs`].
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|s| s.name == name)
    }
}
