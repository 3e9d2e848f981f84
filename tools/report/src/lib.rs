//! Experiment results (`results.json`) and PNG charts.
//!
//! `results.json` is `{"experiment": name, "figures": [{"name", "value", "unit", "target", "holds"}], ...}`:
//! one entry per figure a paper (or an issue) states, with the target written out so a reader need not
//! look it up, and whether this run met it. Extra keys (`notes`, `data`) carry context; readers ignore them.

pub mod plot;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Failures writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("cannot encode results: {0}")]
    Encode(#[from] serde_json::Error),
    #[error("plot {path}: {reason}")]
    Plot { path: PathBuf, reason: String },
    #[error("no font for plot text: {0} (install fonts-dejavu-core or set TENDON_FONT)")]
    Font(String),
}

/// A target a figure is held to. `describe()` is what results.json shows; `holds()` decides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    AtLeast(f64),
    AtMost(f64),
    /// `lo ≤ v ≤ hi`
    Between(f64, f64),
    /// `|v − center| ≤ tol`
    Within {
        center: f64,
        tol: f64,
    },
    /// `|v − center| ≤ rel·|center|`
    WithinRel {
        center: f64,
        rel: f64,
    },
    /// A yes/no property (value 1 = true).
    True,
}

fn g(x: f64) -> String {
    // Short but exact enough to read: 4 significant digits.
    if x == 0.0 || (1e-3..1e5).contains(&x.abs()) {
        let s = format!("{x:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{x:.3e}")
    }
}

impl Target {
    pub fn holds(&self, v: f64) -> bool {
        if !v.is_finite() {
            return false;
        }
        match *self {
            Target::AtLeast(lo) => v >= lo,
            Target::AtMost(hi) => v <= hi,
            Target::Between(lo, hi) => (lo..=hi).contains(&v),
            Target::Within { center, tol } => (v - center).abs() <= tol,
            Target::WithinRel { center, rel } => (v - center).abs() <= rel * center.abs(),
            Target::True => v == 1.0,
        }
    }

    pub fn describe(&self, unit: &str) -> String {
        let u = if unit.is_empty() { String::new() } else { format!(" {unit}") };
        match *self {
            Target::AtLeast(lo) => format!(">= {}{u}", g(lo)),
            Target::AtMost(hi) => format!("<= {}{u}", g(hi)),
            Target::Between(lo, hi) => format!("in [{}, {}]{u}", g(lo), g(hi)),
            Target::Within { center, tol } => format!("{} ± {}{u}", g(center), g(tol)),
            Target::WithinRel { center, rel } => format!("{}{u} ± {}%", g(center), g(rel * 100.0)),
            Target::True => "true".to_string(),
        }
    }
}

/// One stated figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    pub name: String,
    /// NaN/inf are written as null (JSON has no NaN) and never hold.
    pub value: Option<f64>,
    pub unit: String,
    pub target: String,
    pub holds: bool,
}

/// The results of one experiment run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    pub experiment: String,
    pub figures: Vec<Figure>,
    /// Plots written, relative to the output folder.
    #[serde(default)]
    pub plots: Vec<String>,
    /// What the reader should know (choices, where a number comes from).
    #[serde(default)]
    pub notes: Vec<String>,
    /// Raw numbers behind the figures (tables, curves), free form.
    #[serde(default)]
    pub data: serde_json::Map<String, serde_json::Value>,
}

impl Results {
    pub fn new(experiment: &str) -> Self {
        Results { experiment: experiment.to_string(), figures: Vec::new(), plots: Vec::new(), notes: Vec::new(), data: Default::default() }
    }

    /// Records `value` held to `target`; returns whether it holds.
    pub fn check(&mut self, name: &str, value: f64, unit: &str, target: Target) -> bool {
        let holds = target.holds(value);
        self.figures.push(Figure {
            name: name.to_string(),
            value: value.is_finite().then_some(value),
            unit: unit.to_string(),
            target: target.describe(unit),
            holds,
        });
        holds
    }

    /// Records a figure whose target is not a number comparison (e.g. "stable", an ordering).
    pub fn figure(&mut self, name: &str, value: f64, unit: &str, target: &str, holds: bool) {
        self.figures.push(Figure {
            name: name.to_string(),
            value: value.is_finite().then_some(value),
            unit: unit.to_string(),
            target: target.to_string(),
            holds: holds && value.is_finite(),
        });
    }

    pub fn note(&mut self, s: impl Into<String>) {
        self.notes.push(s.into());
    }

    pub fn data(&mut self, key: &str, v: impl Serialize) {
        let v = serde_json::to_value(v).unwrap_or(serde_json::Value::Null);
        self.data.insert(key.to_string(), v);
    }

    pub fn all_hold(&self) -> bool {
        !self.figures.is_empty() && self.figures.iter().all(|f| f.holds)
    }

    pub fn failing(&self) -> Vec<&Figure> {
        self.figures.iter().filter(|f| !f.holds).collect()
    }

    /// Writes `dir/results.json` (creating `dir`).
    pub fn write(&self, dir: &Path) -> Result<PathBuf, ReportError> {
        std::fs::create_dir_all(dir).map_err(|source| ReportError::Write { path: dir.to_path_buf(), source })?;
        let path = dir.join("results.json");
        let text = serde_json::to_string_pretty(self)?;
        std::fs::write(&path, text + "\n").map_err(|source| ReportError::Write { path: path.clone(), source })?;
        Ok(path)
    }

    /// A plain-text table of the figures, for the terminal.
    pub fn table(&self) -> String {
        let mut s = format!("experiment {}\n", self.experiment);
        for f in &self.figures {
            let v = f.value.map(g).unwrap_or_else(|| "n/a".into());
            s.push_str(&format!("  [{}] {}: {} {} (target {})\n", if f.holds { "ok" } else { "FAIL" }, f.name, v, f.unit, f.target));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_decide_and_describe() {
        assert!(Target::AtLeast(20.0).holds(20.0) && !Target::AtLeast(20.0).holds(19.9));
        assert!(Target::WithinRel { center: 10.0, rel: 0.05 }.holds(10.5) && !Target::WithinRel { center: 10.0, rel: 0.05 }.holds(10.6));
        assert!(!Target::AtMost(1.0).holds(f64::NAN));
        assert_eq!(Target::Within { center: 1.0, tol: 0.03 }.describe(""), "1 ± 0.03");
        assert_eq!(Target::AtLeast(20.0).describe("Hz"), ">= 20 Hz");
    }

    #[test]
    fn results_json_has_the_schema() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let mut r = Results::new("x");
        assert!(r.check("bw", 32.4, "Hz", Target::AtLeast(20.0)));
        assert!(!r.check("nan", f64::NAN, "", Target::AtMost(1.0)));
        let p = r.write(dir.path()).unwrap_or_else(|e| panic!("{e}"));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_default()).unwrap_or_default();
        assert_eq!(v["experiment"], "x");
        assert_eq!(v["figures"][0]["name"], "bw");
        assert_eq!(v["figures"][0]["holds"], true);
        assert_eq!(v["figures"][0]["target"], ">= 20 Hz");
        assert!(v["figures"][1]["value"].is_null());
        assert!(!r.all_hold());
    }
}
