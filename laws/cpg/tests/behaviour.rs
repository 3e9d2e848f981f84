//! Behaviour of the seed 002 CPG with numbers: convergence, gait switches, continuity,
//! eq. (6) smoothing, snapshot/restore, gait diagram. Run with `-- --nocapture` for the numbers.

mod common;
use common::{phase_error, settle_time_s};
use cpg::convergence;
use cpg::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

const TOL_RAD: f64 = 0.05;

fn new_cpg(p: &CpgParams, gait: Gait) -> Cpg {
    match Cpg::new(p, &GaitCommand { gait }) {
        Ok(c) => c,
        Err(e) => panic!("valid params refused: {e}"),
    }
}

#[test]
fn phase_differences_converge_to_psi_from_random_phases_for_every_gait() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let seeds = 100;
    for gait in Gait::ALL {
        for f in [1.0, 2.0, 3.0, 4.0] {
            let p = CpgParams { frequency_hz: f, ..CpgParams::default() };
            let mut times = Vec::with_capacity(seeds);
            for _ in 0..seeds {
                let phases = [0; 4].map(|_| rng.gen_range(0.0..TAU));
                let Ok(mut c) = Cpg::with_phases(&p, &GaitCommand { gait }, phases) else { panic!("valid start refused") };
                times.push(settle_time_s(&mut c, &p, gait, TOL_RAD, 10.0).unwrap_or(f64::INFINITY));
            }
            times.sort_by(f64::total_cmp);
            let (median, worst) = (times[seeds / 2], times[seeds - 1]);
            println!(
                "{gait:?} f = {f} Hz: settle to {TOL_RAD} rad median {median:.2} s, worst {worst:.2} s = {:.2} cycles ({seeds} seeds)",
                worst * f
            );
            // Phase differences do not depend on f (2πf is common to all legs), so the time
            // is set by α_φ alone; 5 cycles holds at the paper's 1 Hz only.
            assert!(worst <= 4.0, "{gait:?} at {f} Hz took {worst} s");
            if f == 1.0 {
                assert!(worst * f <= 5.0, "{gait:?} at 1 Hz took {} cycles", worst * f);
            }
        }
    }
}

#[test]
fn gait_switch_settles_and_reports_time_per_pair() {
    let mut worst_paper: f64 = 0.0;
    let mut worst_fast: f64 = 0.0;
    for from in Gait::ALL {
        for to in Gait::ALL {
            if from == to {
                continue;
            }
            let p = CpgParams::default();
            let t = settle_time_s(&mut new_cpg(&p, from), &p, to, TOL_RAD, 10.0).unwrap_or(f64::INFINITY);
            let fast = CpgParams { phase_coupling_gain_per_s: 3.0, ..p };
            let t3 = settle_time_s(&mut new_cpg(&fast, from), &fast, to, TOL_RAD, 10.0).unwrap_or(f64::INFINITY);
            println!("switch {from:?} -> {to:?}: settled in {t:.2} s with α_φ = 1, {t3:.2} s with α_φ = 3");
            worst_paper = worst_paper.max(t);
            worst_fast = worst_fast.max(t3);
        }
    }
    println!("worst switch: {worst_paper:.2} s (α_φ = 1), {worst_fast:.2} s (α_φ = 3)");
    // α_φ = 1: phase-difference modes relax at 4 α_φ = 4 /s, so even a linear π → 0.05 rad
    // decay needs ln(π/0.05)/4 = 1.03 s; the 1 s target is out of reach, measured ≤ 1.75 s.
    assert!(worst_paper > 1.0 && worst_paper <= 1.75, "{worst_paper}");
    assert!(worst_fast <= 1.0, "{worst_fast}");
}

#[test]
fn unsmoothed_psi_step_from_pronk_to_trot_sits_on_the_antiphase_equilibrium() {
    // α_p = 1e6 makes ψ a step; pronk is then an equilibrium of the trot dynamics (all sin
    // terms are sin 0 or sin π), unstable but never left. Smoothing ψ is what makes it work.
    let p = CpgParams { smoothing_rate_per_s: 1e6, ..CpgParams::default() };
    let mut c = new_cpg(&p, Gait::Pronk);
    let cmd = GaitCommand { gait: Gait::Trot };
    for _ in 0..500 {
        c.step(&p, &cmd, PAPER_DT_S);
    }
    let e = phase_error(&c.phases_rad(), Gait::Trot);
    println!("step ψ pronk -> trot: phase error after 5 s = {e:.3} rad");
    assert!(e > 3.0, "{e}");
}

#[test]
fn gait_switch_never_jumps_phases() {
    let p = CpgParams::default();
    let bound = TAU * p.frequency_hz * PAPER_DT_S + 3.0 * p.phase_coupling_gain_per_s * PAPER_DT_S;
    let mut worst: f64 = 0.0;
    for from in Gait::ALL {
        for to in Gait::ALL {
            let mut c = new_cpg(&p, from);
            let mut prev = c.phases_rad();
            for _ in 0..200 {
                let out = c.step(&p, &GaitCommand { gait: to }, PAPER_DT_S);
                for (now, before) in out.phases_rad.iter().zip(prev) {
                    worst = worst.max(wrap_pi(now - before).abs());
                }
                prev = out.phases_rad;
            }
        }
    }
    println!("max |Δφ| per step over all switches: {worst:.4} rad, bound (2πf + 3α_φ)dt = {bound:.4} rad");
    assert!(worst <= bound + 1e-9);
}

#[test]
fn frequency_change_is_continuous() {
    let slow = CpgParams { frequency_hz: 1.0, ..CpgParams::default() };
    let fast = CpgParams { frequency_hz: 4.0, ..slow };
    let cmd = GaitCommand { gait: Gait::Trot };
    let mut c = new_cpg(&slow, Gait::Trot);
    let (mut prev_phi, mut prev_inc, mut prev_f, mut prev2_f) = (c.phases_rad(), None::<[f64; 4]>, 1.0, 1.0);
    let (mut max_inc, mut max_inc_change, mut max_inc_change_bound): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for k in 0..400 {
        let p = if k < 100 { &slow } else { &fast };
        let out = c.step(p, &cmd, PAPER_DT_S);
        let inc = [0, 1, 2, 3].map(|i| wrap_pi(out.phases_rad[i] - prev_phi[i]));
        let f_bound = TAU * out.frequency_hz.max(prev_f) * PAPER_DT_S + 3.0 * PAPER_DT_S;
        for i in 0..4 {
            assert!(inc[i].abs() <= f_bound + 1e-9, "step {k} leg {i}: {} > {f_bound}", inc[i]);
            max_inc = max_inc.max(inc[i].abs());
            if let Some(pi) = prev_inc {
                let change = (inc[i] - pi[i]).abs();
                // The step-mean f lies between the f at its ends, so two consecutive means differ
                // by at most |f_k − f_{k−2}|; slack for the (locked) coupling.
                let allowed = TAU * (out.frequency_hz - prev2_f).abs() * PAPER_DT_S + 1e-6;
                max_inc_change = max_inc_change.max(change);
                max_inc_change_bound = max_inc_change_bound.max(allowed);
                assert!(change <= allowed, "step {k} leg {i}: increment changed by {change} > {allowed}");
            }
        }
        prev_phi = out.phases_rad;
        prev_inc = Some(inc);
        prev2_f = prev_f;
        prev_f = out.frequency_hz;
    }
    println!(
        "f 1 -> 4 Hz: max |Δφ| per step {max_inc:.4} rad (2π·4·0.01 = {:.4}), max change of Δφ between steps {max_inc_change:.5} rad (≤ {max_inc_change_bound:.5})",
        TAU * 4.0 * PAPER_DT_S
    );
}

#[test]
fn eq6_smoothing_reaches_99_percent_within_half_a_second() {
    // Step every parameter target at once: pronk 1 Hz -> Table I trot 4 Hz, and pronk -> bound.
    let from = CpgParams::table_i_pronk(1.0);
    let to = CpgParams { knee_retraction_timing_fraction: 0.6, ..CpgParams::default() };
    let mut c = new_cpg(&from, Gait::Pronk);
    let cmd = GaitCommand { gait: Gait::Bound };
    let vec_of = |s: &SmoothedParams| {
        let mut v = vec![s.frequency_hz, s.duty_factor, s.knee_retraction_timing_fraction];
        for a in [s.hip_amplitude_rad, s.hip_offset_rad, s.knee_amplitude_rad, s.knee_offset_rad] {
            v.extend(a.to_array());
        }
        v.extend(s.phase_offsets_rad);
        v
    };
    let start = vec_of(c.smoothed());
    let Ok(target_cpg) = Cpg::new(&to, &cmd) else { panic!("valid params refused") };
    let target = vec_of(target_cpg.smoothed());
    let mut t99 = None;
    for k in 1..=100 {
        c.step(&to, &cmd, PAPER_DT_S);
        let now = vec_of(c.smoothed());
        let done = (0..now.len()).all(|i| {
            let span = (target[i] - start[i]).abs();
            span == 0.0 || (target[i] - now[i]).abs() <= 0.01 * span
        });
        if done && t99.is_none() {
            t99 = Some(k as f64 * PAPER_DT_S);
        }
    }
    let expected = 100f64.ln() / 10.0;
    println!("eq. (6) α_p = 10: 99 % of a step in {t99:?} s (analytic ln(100)/α_p = {expected:.3} s)");
    assert!(matches!(t99, Some(t) if t <= 0.5 && (t - expected).abs() <= PAPER_DT_S));
}

#[test]
fn snapshot_json_restore_continues_bit_exactly() {
    let p = CpgParams::default();
    let pronk = CpgParams::table_i_pronk(3.0);
    let schedule = |k: usize| match (k / 150) % 3 {
        0 => (p, Gait::Trot),
        1 => (pronk, Gait::Pronk),
        _ => (CpgParams { frequency_hz: 2.0, ..p }, Gait::Walk),
    };
    let mut a = new_cpg(&p, Gait::Trot);
    let mut outs_a = Vec::new();
    let mut snap = None;
    for k in 0..900 {
        if k == 400 {
            snap = serde_json::to_string(&a.snapshot()).ok();
        }
        let (pp, g) = schedule(k);
        outs_a.push(a.step(&pp, &GaitCommand { gait: g }, PAPER_DT_S));
    }
    let Some(json) = snap else { panic!("snapshot did not serialise") };
    let Ok(state) = serde_json::from_str::<CpgState>(&json) else { panic!("snapshot did not parse") };
    let mut b = new_cpg(&pronk, Gait::Pace);
    assert_eq!(b.restore(state), Ok(()));
    for (k, out_a) in outs_a.iter().enumerate().skip(400) {
        let (pp, g) = schedule(k);
        let out_b = b.step(&pp, &GaitCommand { gait: g }, PAPER_DT_S);
        assert_eq!(out_b, *out_a, "step {k}");
    }
    println!("restore at step 400 of 900 (JSON, {} bytes): 500 outputs bit-equal", json.len());
    let mut bad = state;
    bad.phases_rad[2] = TAU;
    assert_eq!(b.restore(bad), Err(RestoreError::PhaseOutOfRange { leg: 2, phase_rad: TAU }));
}

#[test]
fn gait_diagram_of_steady_trot_has_duty_factor_and_diagonal_pairs() {
    let p = CpgParams { frequency_hz: 1.0, ..CpgParams::default() };
    let mut c = new_cpg(&p, Gait::Trot);
    let cmd = GaitCommand { gait: Gait::Trot };
    let mut samples = vec![GaitSample::from_output(0.0, &c.output())];
    for k in 1..=400 {
        let out = c.step(&p, &cmd, PAPER_DT_S);
        samples.push(GaitSample::from_output(k as f64 * PAPER_DT_S, &out));
    }
    let Ok(d) = gait_diagram(&samples) else { panic!("valid samples refused") };
    let fractions = [0, 1, 2, 3].map(|l| d.stance_fraction(l));
    println!("trot 1 Hz d = 0.6, 4 s: stance fraction per leg {fractions:?}");
    for f in fractions {
        assert!((f - 0.6).abs() <= 0.02, "{f}");
    }
    let stance_starts =
        |leg: usize| -> Vec<f64> { d.legs[leg].iter().filter(|iv| iv.kind == ContactKind::Stance).map(|iv| iv.start_s).collect() };
    // FL with RR, FR with RL; the pairs half a cycle (0.5 s) apart.
    assert_eq!(stance_starts(0), stance_starts(3));
    assert_eq!(stance_starts(1), stance_starts(2));
    let (fl, fr) = (stance_starts(0), stance_starts(1));
    let fl_second = fl.iter().copied().find(|&t| t > 0.1).unwrap_or(f64::NAN);
    let fr_first = fr.iter().copied().find(|&t| t > 0.1).unwrap_or(f64::NAN);
    println!("FL touchdown at {fl_second:.2} s, FR at {fr_first:.2} s");
    assert!(((fl_second - fr_first).abs() - 0.5).abs() <= 0.011);
}

#[test]
fn smallest_alpha_phi_meeting_issue_7_targets() {
    // Issue 7: a gait switch settles within 1 s; from random phases within 5 cycles at every
    // f ∈ {1, 2, 3, 4} Hz and gait. The paper's α_φ = 1 meets neither at 4 Hz; report both.
    let base = CpgParams::default();
    let freqs = [1.0, 2.0, 3.0, 4.0];
    let (starts, seed) = (100, 2);
    let paper = convergence::evaluate(&base, 1.0, &freqs, starts, seed, TOL_RAD, 10.0);
    println!("α_φ = 1 (paper): {paper:?}");
    assert!(paper.pronk_to_trot_switch_s > 1.0 && paper.pronk_to_trot_switch_s <= 1.45);
    assert!(paper.worst_switch_s > 1.0 && paper.worst_switch_s <= 1.75);
    assert!(!paper.meets(1.0, 5.0));
    assert!(paper.worst_random_start_cycles[0].1 <= 5.0, "1 Hz: {:?}", paper.worst_random_start_cycles);
    assert!(paper.worst_random_start_cycles[3].1 > 5.0, "4 Hz: {:?}", paper.worst_random_start_cycles);
    let Some(min) = convergence::smallest_alpha(&base, &freqs, starts, seed, TOL_RAD, 1.0, 5.0, 1.0, 0.05) else {
        panic!("no α_φ ≤ 10 meets the targets")
    };
    println!("smallest α_φ meeting both (to 0.05): {min:?}");
    assert!(min.meets(1.0, 5.0));
    let below = convergence::evaluate(&base, min.phase_coupling_gain_per_s - 0.05, &freqs, starts, seed, TOL_RAD, 10.0);
    println!("α_φ − 0.05 = {}: meets {}", below.phase_coupling_gain_per_s, below.meets(1.0, 5.0));
    assert!(!below.meets(1.0, 5.0));
    // Random-start times scale as 1/α_φ: the 4 Hz worst sets the bound, α ≈ cycles(α=1) / 5.
    let predicted = paper.worst_random_start_cycles[3].1 / 5.0;
    assert!((min.phase_coupling_gain_per_s - predicted).abs() <= 0.15, "{} vs {predicted}", min.phase_coupling_gain_per_s);
}
