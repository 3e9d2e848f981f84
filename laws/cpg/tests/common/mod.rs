// Shared helpers for the behaviour tests (not a test target on its own).
#![allow(dead_code)]

use cpg::{wrap_pi, Cpg, CpgParams, Gait, GaitCommand, PAPER_DT_S};

/// max_{i<j} |wrap(φ_j − φ_i − ψ_ij)|, rad.
pub fn phase_error(phases: &[f64; 4], gait: Gait) -> f64 {
    let psi = gait.psi_matrix_rad();
    let mut e: f64 = 0.0;
    for i in 0..4 {
        for j in (i + 1)..4 {
            e = e.max(wrap_pi(phases[j] - phases[i] - psi[i][j]).abs());
        }
    }
    e
}

/// Steps `cpg` toward `gait` for `horizon_s` and returns the settling time: the end of the last
/// step whose phase error was ≥ `tol_rad` (0 if never), or None if still outside at the end.
pub fn settle_time_s(cpg: &mut Cpg, params: &CpgParams, gait: Gait, tol_rad: f64, horizon_s: f64) -> Option<f64> {
    let cmd = GaitCommand { gait };
    let n = (horizon_s / PAPER_DT_S).round() as usize;
    let mut last_out = if phase_error(&cpg.phases_rad(), gait) >= tol_rad { Some(0.0) } else { None };
    for k in 1..=n {
        let out = cpg.step(params, &cmd, PAPER_DT_S);
        if phase_error(&out.phases_rad, gait) >= tol_rad {
            last_out = Some(k as f64 * PAPER_DT_S);
        }
    }
    match last_out {
        None => Some(0.0),
        Some(t) if t >= horizon_s - 1e-9 => None,
        Some(t) => Some(t + PAPER_DT_S),
    }
}
