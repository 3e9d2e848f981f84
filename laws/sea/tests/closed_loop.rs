//! Pure-library closed loop (seed 003 §4.3.2 / §5.2.2): medium spring, clamped output, plant at
//! 5 kHz (RK4), controller at 1 kHz with zero-order hold, default (model-tuned) gains.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use sea_control::*;
use sim_plant::{SeaParams, SeaPlant};

const DT: f64 = 1e-3;
const SUB: usize = 5;

fn run(g: &ForceLoopParams, profile: &ReferenceProfile, t_end: f64) -> Vec<LoopSample> {
    let mut plant = SeaPlant::new(SeaParams::default()).unwrap();
    simulate_closed_loop(&mut plant, &mut ForceLoop::default(), g, profile, t_end, DT, SUB).unwrap()
}

struct StepMetrics {
    rise_ms: f64,
    overshoot_pct: f64,
    steady_err_n: f64,
    saturated_ticks: usize,
}

fn step_metrics(g: &ForceLoopParams, force_n: f64) -> StepMetrics {
    let at = 0.5;
    let s = run(g, &ReferenceProfile::Step { force_n, at_s: at }, at + 1.0);
    let after: Vec<_> = s.iter().filter(|x| x.t_s >= at).collect();
    let cross = |frac: f64| after.iter().find(|x| x.force_n >= frac * force_n).map(|x| x.t_s).unwrap();
    let peak = after.iter().map(|x| x.force_n).fold(f64::MIN, f64::max);
    let steady = after.iter().filter(|x| x.t_s >= at + 0.5).map(|x| (x.force_n - force_n).abs()).fold(0.0, f64::max);
    StepMetrics {
        rise_ms: (cross(0.9) - cross(0.1)) * 1e3,
        overshoot_pct: (peak - force_n) / force_n * 100.0,
        steady_err_n: steady,
        saturated_ticks: after.iter().filter(|x| x.saturated).count(),
    }
}

/// (a) 100 N step at 0.5 s: steady error < 1 % of the step, overshoot ≤ 10 % (documented 7 %).
#[test]
fn step_100n_settles_within_1_percent_and_overshoots_at_most_10_percent() {
    let m = step_metrics(&default_gains_medium_spring(), 100.0);
    eprintln!(
        "100 N step: rise (10–90 %) {:.1} ms, overshoot {:.2} %, max |error| 0.5–1.0 s after the step {:.3e} N, {} saturated ticks",
        m.rise_ms, m.overshoot_pct, m.steady_err_n, m.saturated_ticks
    );
    assert!(m.steady_err_n < 1.0, "steady error {} N", m.steady_err_n);
    assert!(m.overshoot_pct <= 10.0, "overshoot {} %", m.overshoot_pct);
    assert!(m.rise_ms < 20.0, "rise {} ms", m.rise_ms);
}

/// (b) 2 Hz, 100 N sine: RMS tracking error after the first second < 10 % of the amplitude.
#[test]
fn sine_2hz_100n_tracks_with_rms_error_below_10_percent() {
    let g = default_gains_medium_spring();
    let prof = ReferenceProfile::Sine { amplitude_n: 100.0, frequency_hz: 2.0, offset_n: 0.0 };
    let s = run(&g, &prof, 3.0);
    let tail: Vec<_> = s.iter().filter(|x| x.t_s >= 1.0).collect();
    let rms = (tail.iter().map(|x| (x.force_n - x.force_ref_n).powi(2)).sum::<f64>() / tail.len() as f64).sqrt();
    let r = sine_response(&SeaParams::default(), &g, 2.0, 100.0, 0.0, 1.0, 4, DT, SUB).unwrap();
    let lag_ms = -r.phase_rad / (2.0 * std::f64::consts::PI * 2.0) * 1e3;
    eprintln!(
        "2 Hz 100 N sine: RMS error {rms:.2} N ({:.2} % of amplitude), gain {:.4}, phase {:.2}° ({lag_ms:.2} ms lag), saturated ticks {}",
        rms,
        r.gain,
        r.phase_rad.to_degrees(),
        tail.iter().filter(|x| x.saturated).count()
    );
    assert!(rms < 10.0, "RMS error {rms} N");
    assert!(r.phase_rad < 0.0 && r.phase_rad > -10f64.to_radians(), "phase {}°", r.phase_rad.to_degrees());
}

/// Gain sweep 1..=80 Hz (1 Hz steps): (−3 dB frequency by linear interpolation, peak gain).
fn sweep(g: &ForceLoopParams, amplitude_n: f64) -> (f64, f64, Vec<SineResponse>) {
    let p = SeaParams::default();
    let mut out = Vec::new();
    let mut f3 = f64::NAN;
    let lim = 0.5f64.sqrt();
    for k in 1..=80 {
        let r = sine_response(&p, g, k as f64, amplitude_n, 0.0, 0.3, 10, DT, SUB).unwrap();
        if f3.is_nan() && r.gain < lim {
            let prev: &SineResponse = out.last().unwrap();
            f3 = prev.frequency_hz + (prev.gain - lim) / (prev.gain - r.gain);
        }
        out.push(r);
    }
    let peak = out.iter().map(|r| r.gain).fold(0.0, f64::max);
    (f3, peak, out)
}

/// (c) Small-signal (5 N) closed-loop bandwidth ≥ 20 Hz (the paper's Fig. 14 figure), with a
/// resonance peak below 1.3 (documented 1.09).
#[test]
fn small_signal_bandwidth_is_at_least_20_hz() {
    let (f3, peak, resp) = sweep(&default_gains_medium_spring(), 5.0);
    let at = |f: usize| resp[f - 1];
    eprintln!(
        "small-signal (5 N) sweep: −3 dB at {f3:.1} Hz, peak |H| {peak:.3} ({:.2} dB); |H|/phase at 4 Hz {:.3}/{:.1}°, 12 Hz {:.3}/{:.1}°, 20 Hz {:.3}/{:.1}°",
        20.0 * peak.log10(),
        at(4).gain, at(4).phase_rad.to_degrees(), at(12).gain, at(12).phase_rad.to_degrees(), at(20).gain, at(20).phase_rad.to_degrees()
    );
    assert!(f3 >= 20.0, "−3 dB at {f3} Hz");
    assert!(peak < 1.3, "peak {peak}");
}

/// Large-signal bandwidth: with 300 N amplitude the motor saturates and the loop falls back
/// towards the uncontrolled eigenfrequency (§4.2: large-force bandwidth ≈ sqrt(c_tot/M)).
#[test]
fn large_signal_bandwidth_is_lower_than_small_signal() {
    let (f3_small, _, _) = sweep(&default_gains_medium_spring(), 5.0);
    let (f3_large, _, _) = sweep(&default_gains_medium_spring(), 300.0);
    eprintln!(
        "−3 dB: 5 N {f3_small:.1} Hz, 300 N {f3_large:.1} Hz; model ω_e/2π = {:.2} Hz",
        SeaParams::default().eigenfrequency_rad_per_s() / (2.0 * std::f64::consts::PI)
    );
    assert!(f3_large < 0.8 * f3_small, "{f3_large} vs {f3_small}");
}

/// Why the default is not classic ZN: classic ZN on the model rings (documented 30 % / 3.9).
#[test]
fn classic_ziegler_nichols_rings_which_is_why_the_default_differs() {
    let p = SeaParams::default();
    let uc = MEDIUM_SPRING_ULTIMATE_CYCLE;
    let classic = ForceLoopParams::ziegler_nichols(uc.ku_v_per_m, uc.tu_s, p.c_s(), p.cable_stiffness_n_per_m, DEFAULT_COMMAND_LIMIT_V);
    let m = step_metrics(&classic, 100.0);
    let (f3, peak, _) = sweep(&classic, 5.0);
    eprintln!("classic ZN {classic:?}: overshoot {:.1} %, peak |H| {peak:.2}, −3 dB {f3:.1} Hz", m.overshoot_pct);
    assert!(m.overshoot_pct > 20.0 && peak > 3.0, "classic ZN unexpectedly tame: {} %, {peak}", m.overshoot_pct);
}

/// The launch profile (100 N step at 0.5 s, 2 Hz 100 N sine 5–10 s) runs clean for 11 s.
#[test]
fn default_run_profile_tracks_both_phases() {
    let s = run(&default_gains_medium_spring(), &ReferenceProfile::default_run(), 11.0);
    assert_eq!(s.len(), 11_000);
    let rms = |a: f64, b: f64| {
        let w: Vec<_> = s.iter().filter(|x| x.t_s >= a && x.t_s < b).collect();
        (w.iter().map(|x| (x.force_n - x.force_ref_n).powi(2)).sum::<f64>() / w.len() as f64).sqrt()
    };
    let (e_hold, e_sine, e_after) = (rms(1.0, 5.0), rms(6.0, 10.0), rms(10.5, 11.0));
    eprintln!("default run: RMS error hold {e_hold:.2e} N, sine {e_sine:.2} N, after {e_after:.2e} N");
    assert!(e_hold < 0.1 && e_sine < 10.0 && e_after < 1.0);
}

/// The harness is exactly the documented contract: a hand-written loop gives bit-equal output.
#[test]
fn harness_follows_the_documented_tick_contract_bit_for_bit() {
    let g = default_gains_medium_spring();
    let prof = ReferenceProfile::default_run();
    let a = run(&g, &prof, 1.0);
    let mut plant = SeaPlant::new(SeaParams::default()).unwrap();
    let mut ctrl = ForceLoop::default();
    for (k, sample) in a.iter().enumerate() {
        let t = k as f64 * DT;
        let st = plant.state();
        let o = ctrl.step(&SeaMeasurement::from_plant_state(&st), force_reference_n(&prof, t), &g, DT).unwrap();
        for _ in 0..SUB {
            plant.step(o.motor_command_v, None, DT / SUB as f64).unwrap();
        }
        assert_eq!(sample.t_s.to_bits(), t.to_bits());
        assert_eq!(sample.force_n.to_bits(), st.force_n.to_bits(), "tick {k}");
        assert_eq!(sample.motor_command_v.to_bits(), o.motor_command_v.to_bits(), "tick {k}");
    }
    // Same inputs, same bits (determinism).
    let b = run(&g, &prof, 1.0);
    assert!(a.iter().zip(&b).all(|(x, y)| x.force_n.to_bits() == y.force_n.to_bits()));
}

/// Mid-run restart from snapshots (controller + plant state) reproduces the tail bit for bit.
#[test]
fn snapshot_restore_mid_run_reproduces_the_tail() {
    let g = default_gains_medium_spring();
    let prof = ReferenceProfile::default_run();
    let mut plant = SeaPlant::new(SeaParams::default()).unwrap();
    let mut ctrl = ForceLoop::default();
    let head = simulate_closed_loop(&mut plant, &mut ctrl, &g, &prof, 0.6, DT, SUB).unwrap();
    let (snap, pst) = (ctrl.snapshot(), plant.state());
    // Continue directly…
    let mut direct = Vec::new();
    for k in head.len()..head.len() + 200 {
        let o = ctrl.step(&SeaMeasurement::from_plant_state(&plant.state()), force_reference_n(&prof, k as f64 * DT), &g, DT).unwrap();
        for _ in 0..SUB {
            plant.step(o.motor_command_v, None, DT / SUB as f64).unwrap();
        }
        direct.push(o.motor_command_v);
    }
    // …and from restored copies.
    let mut plant2 = SeaPlant::new(SeaParams::default()).unwrap();
    plant2.set_state(pst);
    let mut ctrl2 = ForceLoop::default();
    ctrl2.restore(snap);
    for (i, k) in (head.len()..head.len() + 200).enumerate() {
        let o = ctrl2.step(&SeaMeasurement::from_plant_state(&plant2.state()), force_reference_n(&prof, k as f64 * DT), &g, DT).unwrap();
        for _ in 0..SUB {
            plant2.step(o.motor_command_v, None, DT / SUB as f64).unwrap();
        }
        assert_eq!(o.motor_command_v.to_bits(), direct[i].to_bits(), "tick {k}");
    }
}

fn gains_strategy() -> impl Strategy<Value = ForceLoopParams> {
    (0.0f64..1e5, 0.0f64..1e7, 0.0f64..500.0, 1e3f64..5e5, 1e3f64..1e6, 0.1f64..50.0, 0.1f64..50.0).prop_map(
        |(kp, ki, kd, cs, cb, ul, il)| ForceLoopParams {
            kp_v_per_m: kp,
            ki_v_per_m_s: ki,
            kd_v_s_per_m: kd,
            spring_stiffness_n_per_m: cs,
            cable_stiffness_n_per_m: cb,
            command_limit_v: ul,
            integrator_limit_v: il,
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::WithSource("regressions"))), ..ProptestConfig::default() })]

    /// (d) Motor command never exceeds command_limit_v and is never NaN, for finite inputs.
    #[test]
    fn motor_command_never_exceeds_command_limit_and_is_never_nan(
        g in gains_strategy(),
        inputs in proptest::collection::vec((-1e4f64..1e4, -1.0f64..1.0, -10.0f64..10.0), 1..200),
        dt in 1e-5f64..1e-2,
    ) {
        let mut c = ForceLoop::default();
        for (f_ref, l, v) in inputs {
            let o = c.step(&SeaMeasurement { spring_deflection_m: l, motor_velocity_m_per_s: v }, f_ref, &g, dt).unwrap();
            prop_assert!(o.motor_command_v.is_finite());
            prop_assert!(o.motor_command_v.abs() <= g.command_limit_v, "{} > {}", o.motor_command_v, g.command_limit_v);
            prop_assert!(c.snapshot().integrator_v.abs() <= g.integrator_limit_v);
        }
    }

    /// Total: the closed loop with default gains never produces NaN for any bounded profile.
    #[test]
    fn closed_loop_never_nan_for_bounded_profiles(
        amp in 0.0f64..2000.0, freq in 0.1f64..100.0, offset in -500.0f64..500.0, step in -2000.0f64..2000.0,
    ) {
        let prof = ReferenceProfile::Sequence { segments: vec![
            Segment { until_s: 0.1, profile: ReferenceProfile::Step { force_n: step, at_s: 0.02 } },
            Segment { until_s: 0.2, profile: ReferenceProfile::Sine { amplitude_n: amp, frequency_hz: freq, offset_n: offset } },
        ] };
        let g = default_gains_medium_spring();
        let s = run(&g, &prof, 0.25);
        for x in &s {
            prop_assert!(x.force_n.is_finite() && x.motor_command_v.is_finite());
            prop_assert!(x.motor_command_v.abs() <= g.command_limit_v);
        }
    }
}
