//! Where the nodes' spring models come from (seed 001 §4.1), selectable by parameter.
//!
//! * `bench_fit`: `ThreeTermFit::BENCH`, fitted over `Δx = ±0.06 m`. It is 9–15% above the
//!   small-signal stiffness at `x3` = 0.06–0.12 m, so a law "tuned" with it mistunes by ~13%
//!   (crate README).
//! * `small_deflection` (default): a 3-term fit of a simulated load-cell run on small deflections
//!   (`x3` = 0.04–0.12 m, `Δx` = ±0.01 m, noise σ = 0.5 N, seed 7): −1.5…+3.3% from the
//!   small-signal stiffness.
//! * `params`: the fits given in the node's parameters, unchanged.
//!
//! For the first two the eq. (11) fit is the exact linear plate `F_y = a1 y` with the plant's `a1`.

use serde::{Deserialize, Serialize};
use sim_plant::amasc::{AmascParams, FitError, LoadCellExperiment, PulleyFit, PulleyGeometry, SpringLaw, ThreeTermFit};

/// Which fits the node uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Calibration {
    /// `ThreeTermFit::BENCH` (large-deflection fit; mistunes small-signal work by ~13%).
    BenchFit,
    /// Small-deflection 3-term calibration on the simulated load cell.
    #[default]
    SmallDeflection,
    /// Keep the parameters' fits.
    Params,
}

/// Eq. (11) with the exact linear plate of rate `a1`, N/m.
pub fn linear_plate_fit(fiberglass_rate_n_per_m: f64) -> PulleyFit {
    PulleyFit { pulley: PulleyGeometry::TABLE_2, coefficients: vec![0.0, fiberglass_rate_n_per_m] }
}

/// Small-deflection 3-term fit of the simulated load cell for plate rate `a1` over `range_m`.
pub fn small_deflection_fit(fiberglass_rate_n_per_m: f64, range_m: [f64; 2]) -> Result<ThreeTermFit, FitError> {
    let mut params = AmascParams::default();
    if let SpringLaw::Pulley { fiberglass_rate_n_per_m: a1, .. } = &mut params.spring {
        *a1 = fiberglass_rate_n_per_m;
    }
    let data = LoadCellExperiment {
        pretension_min_m: range_m[0],
        pretension_max_m: range_m[1],
        pretension_steps: 9,
        deflection_max_m: 0.01,
        deflection_step_m: 0.001,
        noise_std_n: 0.5 * fiberglass_rate_n_per_m / 3000.0,
        seed: 7,
        ..LoadCellExperiment::default()
    }
    .run(&params.cable_spring())?;
    ThreeTermFit::fit(&data)
}

/// `(3-term fit, eq. (11) fit)` for a calibration; `None` for `params` (keep the given ones).
pub fn fits(
    calibration: Calibration,
    fiberglass_rate_n_per_m: f64,
    range_m: [f64; 2],
) -> Result<Option<(ThreeTermFit, PulleyFit)>, FitError> {
    let plate = linear_plate_fit(fiberglass_rate_n_per_m);
    match calibration {
        Calibration::Params => Ok(None),
        Calibration::BenchFit => Ok(Some((ThreeTermFit::BENCH, plate))),
        Calibration::SmallDeflection => Ok(Some((small_deflection_fit(fiberglass_rate_n_per_m, range_m)?, plate))),
    }
}
