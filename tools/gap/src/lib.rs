//! The gap workflow of issue 8: find where a bench model and a measurement disagree, name the
//! missing physical effect from a fixed vocabulary, fit it, and show the gap shrink.
//!
//! [`run`] = [`model::ModelFile::load`] → [`record::Record::load`] (CSV or bag) →
//! [`diagnose::diagnose`] → [`report::write`]. The plant physics is sim-plant's
//! (`sim_plant::effects` wraps `SeaPlant`/`AmascPlant` with the vocabulary's augmentations).

pub mod candidates;
pub mod diagnose;
pub mod fit;
pub mod metrics;
pub mod model;
pub mod record;
pub mod regimes;
pub mod replay;
pub mod report;

use std::path::Path;

use thiserror::Error;

pub use diagnose::{diagnose, Diagnosis, Options};
pub use model::ModelFile;
pub use record::Record;
pub use report::Report;

/// Why the workflow refused or failed; each variant names the file and the problem.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GapError {
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    #[error("model file {path} does not parse: {reason}")]
    ModelParse { path: String, reason: String },
    #[error("model file {path} is invalid: {reason}")]
    ModelInvalid { path: String, reason: String },
    #[error("{path}:{line}: {reason}")]
    Csv { path: String, line: usize, reason: String },
    #[error("{path}: column `{column}` missing (columns present: {present})")]
    MissingColumn { path: String, column: String, present: String },
    #[error("{path}: time is not strictly increasing at data row {row} ({previous_s} s then {time_s} s)")]
    NonMonotonicTime { path: String, row: usize, previous_s: f64, time_s: f64 },
    #[error("{path}: column `{column}` has a non-finite value ({value}) at data row {row}")]
    NonFinite { path: String, column: String, row: usize, value: f64 },
    #[error("{path}: record too short to fit: {samples} samples, at least {needed} needed")]
    TooShort { path: String, samples: usize, needed: usize },
    #[error("bag {path}: {reason}")]
    Bag { path: String, reason: String },
    #[error("model: {0}")]
    Effect(#[from] sim_plant::effects::EffectError),
    #[error("internal: {reason}")]
    Internal { reason: String },
}

/// Run the whole workflow and write `out`; returns the report.
pub fn run(model_path: &Path, measured_path: &Path, out: &Path, opts: &Options) -> Result<Report, GapError> {
    let model = ModelFile::load(model_path)?;
    let rec = Record::load(&model, measured_path)?;
    let d = diagnose(&model, &rec, opts)?;
    let rep = report::build(&model_path.display().to_string(), &measured_path.display().to_string(), &model, &rec, &d);
    report::write(out, &rep, &model, &rec, &d)?;
    Ok(rep)
}
