//! How fast eq. (1) locks: a linear prediction (pure, closed form) and measurements by stepping
//! the CPG (pure): a gait switch from one locked gait to another, convergence from random initial
//! phases, and the smallest α_φ that meets given limits.
//!
//! Why α_φ matters: with c_ij = 1 − δ_ij the phase differences of eq. (1) linearise to
//! δ̇ = −α_φ L δ with L the Laplacian of the complete graph on 4 nodes (eigenvalues 0, 4, 4, 4), so
//! they relax at 4 α_φ. A decay from π to 0.05 rad then needs at least ln(π/0.05)/(4 α_φ) s
//! (1.04 s at the paper's α_φ = 1), whatever the rate or integrator. With ψ held, the phase-difference
//! dynamics only scale with α_φ (2πf cancels in differences), so random-start times scale as 1/α_φ
//! and do not depend on f.
//!
//! Switch prediction ([`predicted_switch_settle_s`]): a switch moves ψ through eq. (6) (rate α_p)
//! and the phase differences follow ψ at 4 α_φ, so each pair's error is the step Δψ_ij times the
//! remainder of two cascaded first-order stages ([`cascade_step_remainder`]). sin x ≤ x makes the
//! real coupling weaker than its linearisation, so measured switches are slower (α_φ = 1: ×1.03–1.34).
//!
//! Targets (issue 14): with the paper's α_φ = 1 every switch settles within
//! [`SWITCH_PREDICTION_FACTOR`] × its prediction and a random start within [`RANDOM_START_LIMIT_S`]
//! (any f) and [`RANDOM_START_CYCLES_AT_1HZ`] cycles at 1 Hz; the preset
//! [`crate::CouplingPreset::FastSwitch`] meets issue 7's older [`FAST_SWITCH_LIMIT_S`] and
//! [`FAST_SWITCH_CYCLES_LIMIT`] (at 1–4 Hz).

use crate::cpg::{wrap_pi, Cpg, PAPER_DT_S};
use crate::gait::{Gait, GaitCommand, NUM_LEGS};
use crate::params::{CpgParams, MAX_PHASE_COUPLING_GAIN_PER_S};
use serde::Serialize;
use std::f64::consts::TAU;

/// Phase error at which a switch or start counts as settled, rad (issue 7).
pub const SETTLE_TOL_RAD: f64 = 0.05;
/// A measured switch settles within this factor of [`predicted_switch_settle_s`] (issue 14).
pub const SWITCH_PREDICTION_FACTOR: f64 = 1.5;
/// A random start settles within this time at any f, s (issue 14; f does not enter the
/// phase-difference dynamics, so one limit in s holds at every f).
pub const RANDOM_START_LIMIT_S: f64 = 4.0;
/// ... and within this many cycles at 1 Hz (issue 14).
pub const RANDOM_START_CYCLES_AT_1HZ: f64 = 5.0;
/// Issue 7's switch limit, s: met by the `fast_switch` preset, not by the paper's α_φ = 1.
pub const FAST_SWITCH_LIMIT_S: f64 = 1.0;
/// Issue 7's random-start limit in cycles at every f of the paper (1–4 Hz): `fast_switch` only.
pub const FAST_SWITCH_CYCLES_LIMIT: f64 = 5.0;

/// Fraction of a unit step still to go at `t_s` ≥ 0 at the output of two cascaded first-order
/// stages with rates `a` and `b` (1/s, > 0), started at rest:
/// (b e^{−a t} − a e^{−b t}) / (b − a), or (1 + a t) e^{−a t} when a = b. Falls from 1 to 0.
pub fn cascade_step_remainder(t_s: f64, rate_a_per_s: f64, rate_b_per_s: f64) -> f64 {
    let (a, b) = (rate_a_per_s, rate_b_per_s);
    // Below this relative gap the general form loses digits to cancellation; the a = b form is
    // then exact to O(gap · a t).
    if (a - b).abs() <= 1e-6 * a.max(b) {
        let m = 0.5 * (a + b);
        (1.0 + m * t_s) * (-m * t_s).exp()
    } else {
        (b * (-a * t_s).exp() - a * (-b * t_s).exp()) / (b - a)
    }
}

/// Time for a step of `step_rad` through the two stages (ψ smoothed at `smoothing_rate_per_s` =
/// α_p, phase differences following at 4 α_φ) to come within `tol_rad`, s. 0 if the step is
/// already within; None if a rate is not positive and finite, or an input is not finite.
pub fn predicted_settle_time_s(step_rad: f64, smoothing_rate_per_s: f64, phase_coupling_gain_per_s: f64, tol_rad: f64) -> Option<f64> {
    let (a, b) = (smoothing_rate_per_s, 4.0 * phase_coupling_gain_per_s);
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(a) && ok(b) && ok(tol_rad) && step_rad.is_finite()) {
        return None;
    }
    let step = step_rad.abs();
    if step <= tol_rad {
        return Some(0.0);
    }
    let outside = |t: f64| step * cascade_step_remainder(t, a, b) > tol_rad;
    // Bracket, then bisect: the remainder falls monotonically (its derivative is
    // −ab (e^{−at} − e^{−bt})/(b − a) < 0).
    let mut hi = 1.0 / a.min(b);
    while outside(hi) {
        hi *= 2.0;
        if hi > 1e9 {
            return None;
        }
    }
    let mut lo = 0.0;
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if outside(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// The interval a measured switch time must fall in, s: from the prediction less one sample
/// period `sample_s` (settling is read on a grid; sin x ≤ x makes the real switch no faster than
/// its linearisation) to [`SWITCH_PREDICTION_FACTOR`] × the prediction.
pub fn switch_target_band_s(predicted_s: f64, sample_s: f64) -> (f64, f64) {
    (predicted_s - sample_s, SWITCH_PREDICTION_FACTOR * predicted_s)
}

/// The largest pairwise ψ step of a switch, rad: max_{i<j} |Δθ_j − Δθ_i| with Δθ_i the move of
/// leg i's offset as [`Cpg::step`] smooths it (from the wrapped θ_from, the shortest way to θ_to).
/// It is unwrapped: the phases travel the whole of it (pronk → walk: 3π/2 for FR–RL).
pub fn switch_step_rad(from: Gait, to: Gait) -> f64 {
    let (t0, t1) = (from.phase_offsets_rad(), to.phase_offsets_rad());
    let d: [f64; NUM_LEGS] = std::array::from_fn(|i| wrap_pi(t1[i] - wrap_pi(t0[i])));
    let mut m: f64 = 0.0;
    for i in 0..NUM_LEGS {
        for j in (i + 1)..NUM_LEGS {
            m = m.max((d[j] - d[i]).abs());
        }
    }
    m
}

/// Predicted settling of a switch `from` → `to` with `params`' α_p and α_φ, s (None: α_φ = 0).
pub fn predicted_switch_settle_s(params: &CpgParams, from: Gait, to: Gait, tol_rad: f64) -> Option<f64> {
    predicted_settle_time_s(switch_step_rad(from, to), params.smoothing_rate_per_s, params.phase_coupling_gain_per_s, tol_rad)
}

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

/// One measured switch beside its prediction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwitchSettling {
    /// Locked gait before the switch.
    pub from: Gait,
    /// Commanded gait.
    pub to: Gait,
    /// Largest pairwise ψ step, rad ([`switch_step_rad`]).
    pub step_rad: f64,
    /// [`predicted_switch_settle_s`], s (∞ if none).
    pub predicted_s: f64,
    /// [`switch_settle_time_s`], s (∞ if it did not settle within the horizon).
    pub measured_s: f64,
}

impl SwitchSettling {
    /// measured / predicted (∞ if the prediction is 0 or missing and the switch took time).
    pub fn ratio(&self) -> f64 {
        if self.predicted_s > 0.0 {
            self.measured_s / self.predicted_s
        } else if self.measured_s == 0.0 {
            1.0
        } else {
            f64::INFINITY
        }
    }

    /// "pronk -> trot".
    pub fn label(&self) -> String {
        format!("{} -> {}", self.from.name(), self.to.name())
    }
}

/// What one α_φ achieves: switches against their prediction, random starts against time limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceReport {
    /// α_φ, rad/s.
    pub phase_coupling_gain_per_s: f64,
    /// Every ordered pair of distinct gaits, measured and predicted.
    pub switches: Vec<SwitchSettling>,
    /// Worst switch settling over every ordered pair of distinct gaits, s (∞ if one never settled).
    pub worst_switch_s: f64,
    /// The pair that was slowest, e.g. "pronk -> trot".
    pub worst_switch_pair: String,
    /// The paper's pronk → trot switch, s.
    pub pronk_to_trot_switch_s: f64,
    /// Largest measured / predicted over the switches.
    pub worst_switch_ratio: f64,
    /// Per f (Hz): worst random-start settling over every gait and start, s.
    pub worst_random_start_s: Vec<(f64, f64)>,
    /// Per f (Hz): the same in cycles (time × f).
    pub worst_random_start_cycles: Vec<(f64, f64)>,
    /// Median random-start settling over every gait, start and f, s.
    pub median_random_start_s: f64,
    /// Random starts per gait and f.
    pub random_starts: usize,
}

impl ConvergenceReport {
    /// Issue 7's targets: every switch ≤ `switch_limit_s` and every f's worst random start ≤
    /// `cycles_limit` cycles.
    pub fn meets(&self, switch_limit_s: f64, cycles_limit: f64) -> bool {
        self.worst_switch_s <= switch_limit_s && self.worst_random_start_cycles.iter().all(|&(_, c)| c <= cycles_limit)
    }

    /// Issue 14's targets: every switch within [`SWITCH_PREDICTION_FACTOR`] × its prediction,
    /// every random start within [`RANDOM_START_LIMIT_S`] at every f and within
    /// [`RANDOM_START_CYCLES_AT_1HZ`] cycles at 1 Hz (implied by the 4 s, checked anyway).
    pub fn meets_prediction_targets(&self) -> bool {
        self.worst_switch_ratio <= SWITCH_PREDICTION_FACTOR
            && self.worst_random_start_s.iter().all(|&(_, t)| t <= RANDOM_START_LIMIT_S)
            && self.worst_random_start_cycles.iter().filter(|&&(f, _)| f == 1.0).all(|&(_, c)| c <= RANDOM_START_CYCLES_AT_1HZ)
    }

    /// Worst random start at `f_hz` in cycles (NaN if `f_hz` was not evaluated).
    pub fn random_start_cycles_at(&self, f_hz: f64) -> f64 {
        lookup(&self.worst_random_start_cycles, f_hz)
    }

    /// Worst random start at `f_hz`, s (NaN if `f_hz` was not evaluated).
    pub fn random_start_s_at(&self, f_hz: f64) -> f64 {
        lookup(&self.worst_random_start_s, f_hz)
    }
}

fn lookup(v: &[(f64, f64)], f_hz: f64) -> f64 {
    v.iter().find(|x| x.0 == f_hz).map_or(f64::NAN, |x| x.1)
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
    let mut switches = Vec::new();
    for from in Gait::ALL {
        for to in Gait::ALL {
            if from == to {
                continue;
            }
            switches.push(SwitchSettling {
                from,
                to,
                step_rad: switch_step_rad(from, to),
                predicted_s: predicted_switch_settle_s(&p, from, to, tol_rad).unwrap_or(f64::INFINITY),
                measured_s: switch_settle_time_s(&p, from, to, tol_rad, horizon_s).unwrap_or(f64::INFINITY),
            });
        }
    }
    // The first of equally slow pairs, in `Gait::ALL` order.
    let worst = switches.iter().fold(None::<&SwitchSettling>, |w, s| match w {
        Some(w) if w.measured_s >= s.measured_s => Some(w),
        _ => Some(s),
    });
    let p2t = switches.iter().find(|s| s.from == Gait::Pronk && s.to == Gait::Trot).map_or(f64::INFINITY, |s| s.measured_s);
    let worst_ratio = switches.iter().map(SwitchSettling::ratio).fold(0.0, f64::max);
    let phases = random_phases(seed, starts);
    let (mut per_f_s, mut per_f_cycles) = (Vec::new(), Vec::new());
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
                w = w.max(t);
                all.push(t);
            }
        }
        per_f_s.push((f, w));
        per_f_cycles.push((f, w * f));
    }
    all.sort_by(f64::total_cmp);
    let median = all.get(all.len() / 2).copied().unwrap_or(f64::NAN);
    ConvergenceReport {
        phase_coupling_gain_per_s: alpha,
        worst_switch_s: worst.map_or(0.0, |s| s.measured_s),
        worst_switch_pair: worst.map(SwitchSettling::label).unwrap_or_default(),
        pronk_to_trot_switch_s: p2t,
        worst_switch_ratio: worst_ratio,
        switches,
        worst_random_start_s: per_f_s,
        worst_random_start_cycles: per_f_cycles,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// 1 − y(t) of ẋ = a(1 − x), ẏ = b(x − y), x = y = 0 at t = 0, by RK4 (independent of the
    /// closed form); also the first t with step · (1 − y) ≤ tol.
    fn integrate(a: f64, b: f64, step: f64, tol: f64, t_end: f64) -> (f64, Option<f64>) {
        let h = 1e-4;
        let f = |x: f64, y: f64| (a * (1.0 - x), b * (x - y));
        let (mut x, mut y, mut t, mut hit) = (0.0, 0.0, 0.0, None);
        while t < t_end - 0.5 * h {
            let (k1x, k1y) = f(x, y);
            let (k2x, k2y) = f(x + 0.5 * h * k1x, y + 0.5 * h * k1y);
            let (k3x, k3y) = f(x + 0.5 * h * k2x, y + 0.5 * h * k2y);
            let (k4x, k4y) = f(x + h * k3x, y + h * k3y);
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
            t += h;
            if hit.is_none() && step * (1.0 - y) <= tol {
                hit = Some(t);
            }
        }
        (1.0 - y, hit)
    }

    #[test]
    fn cascade_remainder_matches_numerical_integration() {
        for (a, b) in [(10.0, 4.0), (10.0, 10.2), (10.0, 10.0), (2.0, 40.0), (1e3, 4.0)] {
            assert_eq!(cascade_step_remainder(0.0, a, b), 1.0);
            for t in [0.05, 0.3, 1.0, 2.5] {
                let (num, _) = integrate(a, b, 1.0, 0.0, t);
                let closed = cascade_step_remainder(t, a, b);
                assert!((num - closed).abs() < 1e-9, "a {a} b {b} t {t}: {num} vs {closed}");
            }
        }
    }

    #[test]
    fn predicted_time_matches_integration_and_limits() {
        // The crossing of the integrated cascade, to its 1e-4 s step.
        for (a, b, step) in [(10.0, 4.0, PI), (10.0, 4.0, 1.5 * PI), (10.0, 10.2, PI), (10.0, 10.0, 0.5 * PI)] {
            let Some(t) = predicted_settle_time_s(step, a, b / 4.0, 0.05) else { panic!("no prediction for a {a} b {b}") };
            let (_, hit) = integrate(a, b, step, 0.05, 5.0);
            let Some(t_num) = hit else { panic!("integration never settled") };
            assert!((t - t_num).abs() <= 1e-4, "a {a} b {b} step {step}: {t} vs {t_num}");
        }
        // Paper, π step: the slow exponential dominates, t ≈ ln(π a/((a − b) tol))/b with
        // b = 4 α_φ = 4, a = α_p = 10 (the fast term is e^{−11.6} of it there).
        let approx = (PI * 10.0 / (6.0 * 0.05)).ln() / 4.0;
        let t = predicted_settle_time_s(PI, 10.0, 1.0, 0.05).unwrap_or(f64::NAN);
        assert!((t - approx).abs() < 1e-3 && (t - 1.163).abs() < 1e-3, "{t} vs {approx}");
        // A ψ step (α_p → ∞) leaves one stage: ln(step/tol)/(4 α_φ).
        let t = predicted_settle_time_s(PI, 1e9, 1.0, 0.05).unwrap_or(f64::NAN);
        assert!((t - (PI / 0.05).ln() / 4.0).abs() < 1e-6, "{t}");
        // Within the tolerance already, no coupling, bad input.
        assert_eq!(predicted_settle_time_s(0.04, 10.0, 1.0, 0.05), Some(0.0));
        assert_eq!(predicted_settle_time_s(PI, 10.0, 0.0, 0.05), None);
        assert_eq!(predicted_settle_time_s(f64::NAN, 10.0, 1.0, 0.05), None);
        assert_eq!(predicted_settle_time_s(PI, 10.0, 1.0, 0.0), None);
    }

    #[test]
    fn switch_steps_follow_the_smoothed_offsets() {
        use Gait::*;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        for (from, to, step) in [
            (Pronk, Trot, PI),
            (Trot, Pronk, PI),
            (Bound, Pace, PI),
            (Trot, Walk, 0.5 * PI),
            (Walk, Pace, 0.5 * PI),
            // FR moves by −π, RL by +π/2: the pair travels 3π/2.
            (Pronk, Walk, 1.5 * PI),
            (Walk, Pronk, 1.5 * PI),
            (Trot, Trot, 0.0),
        ] {
            let s = switch_step_rad(from, to);
            assert!(close(s, step), "{from:?} -> {to:?}: {s}");
        }
    }
}
