//! Experiments of the hopper system (filled in by its issue).

use super::Experiment;

pub const EXPERIMENTS: &[Experiment] = &[];
