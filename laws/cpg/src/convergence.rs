//! How fast eq. (1) locks, measured by stepping the CPG (pure): a gait switch from one locked gait
//! to another, convergence from random initial phases, and the smallest α_φ that meets issue 7's two
//! targets (a switch within 1 s; from random phases within 5 cycles at every f and gait).
//!
//! Why α_φ matters: with c_ij = 1 − δ_ij the phase differences of eq. (1) linearise to
//! δ̇ = −α_φ L δ with L the Laplacian of the complete graph on 4 nodes (eigenvalues 0, 4, 4, 4), so
//! they relax at 4 α_φ. A decay from π to 0.05 rad then needs at least ln(π/0.05)/(4 α_φ) s
//! (1.04 s at the paper's α_φ = 1), whatever the rate or integrator. With ψ held, the phase-difference
//! dynamics only scale with α_φ (2πf cancels in differences), so random-start times scale as 1/α_φ.

use crate::cpg::{wrap_pi, Cpg, PAPER_DT_S};
use crate::gait::{Gait, GaitCommand, NUM_LEGS};
use crate::params::{CpgParams, MAX_PHASE_COUPLING_GAIN_PER_S};
use serde::Serialize;
use std::f64::consts::TAU;

/// max over pairs |wrap(φ_j − φ_i − ψ_ij)|, rad, for `gait`'s ψ.
pub fn phase_error_rad(phases_rad: &[f64; NUM_LEGS], gait: Gait) -> f64 {
    let psi = gait.psi_matrix_rad();
    let mut e: f64 = 0.0;
    for i in 0..NUM_LEGS {
        for j in (i + 1)..NUM_LEGS {
            e = e.max(wrap_pi(phases_rad[j] - phases_rad[i] - psi[i][j]).abs());
        }
    }
    e
}

/// Steps `cpg` toward `gait` at the paper's 100 Hz for up to `horizon_s`; returns the end of the last
/// step whose error was ≥ `tol_rad` (0 if none), or None if still outside at the horizon.
pub fn settle_time_s(cpg: &mut Cpg, params: &CpgParams, gait: Gait, tol_rad: f64, horizon_s: f64) -> Option<f64> {
    let cmd = GaitCommand { gait };
    let n = (horizon_s / PAPER_DT_S).round() as usize;
    let mut last_out = (phase_error_rad(&cpg.phases_rad(), gait) >= tol_rad).then_some(0.0);
    for k in 1..=n {
        let out = cpg.step(params, &cmd, PAPER_DT_S);
        if phase_error_rad(&out.phases_rad, gait) >= tol_rad {
            last_out = Some(k as f64 * PAPER_DT_S);
        }
    }
    match last_out {
        None => Some(0.0),
        Some(t) if t >= horizon_s - 1e-9 => None,
        Some(t) => Some(t + PAPER_DT_S),
    }
}

/// Settling time after switching from `from` (locked, at the targets) to `to`; None past the horizon.
pub fn switch_settle_time_s(params: &CpgParams, from: Gait, to: Gait, tol_rad: f64, horizon_s: f64) -> Option<f64> {
    let mut c = Cpg::new(params, &GaitCommand { gait: from }).ok()?;
    settle_time_s(&mut c, params, to, tol_rad, horizon_s)
}

/// Deterministic uniform phases in [0, 2π) (SplitMix64), so the reported worst case is repeatable.
pub fn random_phases(seed: u64, count: usize) -> Vec<[f64; NUM_LEGS]> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * TAU
    };
    (0..count).map(|_| [next(), next(), next(), next()]).collect()
}

/// What one α_φ achieves against issue 7's targets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceReport {
    /// α_φ, rad/s.
    pub phase_coupling_gain_per_s: f64,
    /// Worst switch settling over every ordered pair of distinct gaits, s (∞ if one never settled).
    pub worst_switch_s: f64,
    /// The pair that was slowest, e.g. "pronk -> trot".
    pub worst_switch_pair: String,
    /// The paper's pronk → trot switch, s.
    pub pronk_to_trot_switch_s: f64,
    /// Per f (Hz): worst random-start settling over every gait and start, in cycles (time × f).
    pub worst_random_start_cycles: Vec<(f64, f64)>,
    /// Median random-start settling over every gait, start and f, s.
    pub median_random_start_s: f64,
    /// Random starts per gait and f.
    pub random_starts: usize,
}

impl ConvergenceReport {
    /// Switch ≤ `switch_limit_s` and every f's worst random start ≤ `cycles_limit`.
    pub fn meets(&self, switch_limit_s: f64, cycles_limit: f64) -> bool {
        self.worst_switch_s <= switch_limit_s && self.worst_random_start_cycles.iter().all(|&(_, c)| c <= cycles_limit)
    }
}

fn gait_label(g: Gait) -> &'static str {
    match g {
        Gait::Pronk => "pronk",
        Gait::Trot => "trot",
        Gait::Bound => "bound",
        Gait::Pace => "pace",
        Gait::Walk => "walk",
    }
}

/// Measures switches (at `base`'s f) and `starts` random starts per gait at each of `frequencies_hz`
/// with α_φ = `alpha`, tolerance `tol_rad`, horizon `horizon_s` per run. Random starts use `seed`.
pub fn evaluate(
    base: &CpgParams,
    alpha: f64,
    frequencies_hz: &[f64],
    starts: usize,
    seed: u64,
    tol_rad: f64,
    horizon_s: f64,
) -> ConvergenceReport {
    let p = CpgParams { phase_coupling_gain_per_s: alpha, ..*base };
    let (mut worst, mut pair, mut p2t) = (0.0f64, String::new(), f64::INFINITY);
    for from in Gait::ALL {
        for to in Gait::ALL {
            if from == to {
                continue;
            }
            let t = switch_settle_time_s(&p, from, to, tol_rad, horizon_s).unwrap_or(f64::INFINITY);
            if from == Gait::Pronk && to == Gait::Trot {
                p2t = t;
            }
            if t > worst || pair.is_empty() {
                worst = t;
                pair = format!("{} -> {}", gait_label(from), gait_label(to));
            }
        }
    }
    let phases = random_phases(seed, starts);
    let mut per_f = Vec::new();
    let mut all = Vec::new();
    for &f in frequencies_hz {
        let pf = CpgParams { frequency_hz: f, ..p };
        let mut w = 0.0f64;
        for gait in Gait::ALL {
            for ph in &phases {
                let t = Cpg::with_phases(&pf, &GaitCommand { gait }, *ph)
                    .ok()
                    .and_then(|mut c| settle_time_s(&mut c, &pf, gait, tol_rad, horizon_s))
                    .unwrap_or(f64::INFINITY);
                w = w.max(t * f);
                all.push(t);
            }
        }
        per_f.push((f, w));
    }
    all.sort_by(f64::total_cmp);
    let median = all.get(all.len() / 2).copied().unwrap_or(f64::NAN);
    ConvergenceReport {
        phase_coupling_gain_per_s: alpha,
        worst_switch_s: worst,
        worst_switch_pair: pair,
        pronk_to_trot_switch_s: p2t,
        worst_random_start_cycles: per_f,
        median_random_start_s: median,
        random_starts: starts,
    }
}

/// The smallest α_φ in [`lo`, `MAX_PHASE_COUPLING_GAIN_PER_S`] (to `resolution`) whose
/// [`evaluate`] meets the limits, with its report; None if even the largest does not. Bisection:
/// settling times fall with α_φ (random starts exactly as 1/α_φ; switches measured monotone).
#[allow(clippy::too_many_arguments)]
pub fn smallest_alpha(
    base: &CpgParams,
    frequencies_hz: &[f64],
    starts: usize,
    seed: u64,
    tol_rad: f64,
    switch_limit_s: f64,
    cycles_limit: f64,
    lo: f64,
    resolution: f64,
) -> Option<ConvergenceReport> {
    // α_φ ≥ 1 settles every start within 3.2 s (measured); a longer one counts as failing.
    let horizon = 6.0;
    let eval = |a: f64| evaluate(base, a, frequencies_hz, starts, seed, tol_rad, horizon);
    let mut hi_r = eval(MAX_PHASE_COUPLING_GAIN_PER_S);
    if !hi_r.meets(switch_limit_s, cycles_limit) {
        return None;
    }
    let lo_r = eval(lo);
    if lo_r.meets(switch_limit_s, cycles_limit) {
        return Some(lo_r);
    }
    let (mut a_lo, mut a_hi) = (lo, MAX_PHASE_COUPLING_GAIN_PER_S);
    while a_hi - a_lo > resolution {
        let mid = 0.5 * (a_lo + a_hi);
        let r = eval(mid);
        if r.meets(switch_limit_s, cycles_limit) {
            (a_hi, hi_r) = (mid, r);
        } else {
            a_lo = mid;
        }
    }
    // Report a round value at or above the bisected bound.
    let rounded = (a_hi / resolution).ceil() * resolution;
    let r = eval(rounded);
    Some(if r.meets(switch_limit_s, cycles_limit) { r } else { hi_r })
}
