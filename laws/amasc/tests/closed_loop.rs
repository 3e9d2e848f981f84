//! Closed-loop tests of the AMASC set-point law and scheduler on `sim_plant::amasc::AmascPlant`
//! (Full mode, 5 kHz RK4) with the law at 1 kHz. Every test prints its numbers (`--nocapture`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use amasc_control::{ImpedanceCommand, InversionMethod, KEffModel, SchedulerParams, SetpointStatus, StiffnessRequest, StiffnessScheduler};
use common::*;

const X3_M: f64 = 0.08;
const AMP_M: f64 = 0.005;

/// Fig. 13(a): step on x2* with K* = K_eff, b* = b2 → x1* = x2* at every tick (remark after eq. 8);
/// the motor moves to x2* as a PD-controlled free mass and the leg rings at its natural frequency.
#[test]
fn setpoint_step_tuned_motor_tracks_setpoint() {
    let sp = params(KEffModel::ThreeTerm);
    let mut rig = Rig::new(sp.clone(), X3_M, Leg::Free);
    let k_eff = sp.k_eff_n_per_m(X3_M);
    let step_m = 0.02;
    let (mut max_x1_err, mut max_v1_star) = (0.0f64, 0.0f64);
    let (mut leg_peak, mut t_rise) = (f64::MIN, None);
    let mut crossings = Vec::new();
    let mut prev_e = -step_m;
    let r1 = rig.plant.params().motor_radius_m;
    let r2 = rig.plant.params().leg_radius_m;
    for k in 0..4000 {
        let x2_star = if k >= 100 { step_m } else { 0.0 };
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: k_eff,
            damping_n_s_per_m: sp.leg_damping_n_s_per_m(),
            setpoint_m: x2_star,
            setpoint_velocity_m_per_s: 0.0,
            pretension_target_m: X3_M,
        };
        let out = rig.tick(&cmd, Leg::Free, |_, _, _| {});
        assert_eq!(out.status, SetpointStatus::Tuned);
        max_x1_err = max_x1_err.max((out.motor_position_target_m - x2_star).abs());
        max_v1_star = max_v1_star.max(out.motor_velocity_target_m_per_s.abs());
        let s = rig.plant.state();
        let (x1, x2) = (s.motor_angle_rad * r1, s.leg_angle_rad * r2);
        if k >= 100 {
            if t_rise.is_none() && x1 >= 0.9 * step_m {
                t_rise = Some(rig.t_s - 0.1);
            }
            leg_peak = leg_peak.max(x2);
            let e = x2 - step_m;
            if prev_e < 0.0 && e >= 0.0 {
                crossings.push(rig.t_s);
            }
            prev_e = e;
        }
    }
    let s = rig.plant.state();
    let (x1, x2) = (s.motor_angle_rad * r1, s.leg_angle_rad * r2);
    let f_meas = (crossings.len() - 1) as f64 / (crossings[crossings.len() - 1] - crossings[0]);
    let m2 = rig.plant.params().leg_mass_kg();
    let b2 = sp.leg_damping_n_s_per_m();
    let wn = (physical_k(X3_M) / m2).sqrt();
    let zeta = b2 / (2.0 * (physical_k(X3_M) * m2).sqrt());
    let f_pred = wn * (1.0 - zeta * zeta).sqrt() / std::f64::consts::TAU;
    println!(
        "step 20 mm, x3 = {X3_M} m, K* = K_eff = {k_eff:.1} N/m: max|x1* − x2*| = {max_x1_err:.2e} m, \
         max|ẋ1*| = {max_v1_star:.2e} m/s; motor 90% rise {:.1} ms; leg peak {:.2} mm (overshoot {:.0}%), \
         ringing {f_meas:.3} Hz (damped linear prediction {f_pred:.3} Hz); final x1 {:.4} mm, x2 {:.4} mm",
        t_rise.unwrap_or(f64::NAN) * 1e3,
        leg_peak * 1e3,
        100.0 * (leg_peak / step_m - 1.0),
        x1 * 1e3,
        x2 * 1e3
    );
    assert!(max_x1_err < 1e-12, "x1* must equal x2*");
    assert!(max_v1_star < 1e-12, "ẋ1* must vanish");
    assert!((x1 - step_m).abs() < 1e-4, "motor at x2*: {x1}");
    assert!((x2 - step_m).abs() < 2e-4, "leg at x2*: {x2}");
    assert!(t_rise.unwrap() < 0.15, "motor rise");
    assert!((f_meas / f_pred - 1.0).abs() < 0.03, "leg rings at its natural frequency");
}

/// Fig. 14 / seed 000 Fig. 10: actual over desired impedance, leg position imposed (sine,
/// 0.5–50 Hz, 14 log-spaced points), K* = K_eff, 2 K_eff, 0.5 K_eff at x3 = 0.08 m.
#[test]
fn impedance_ratio_tuned_flat_mistuned_tends_to_k_eff_over_k_star() {
    let freqs = log_freqs(0.5, 50.0, 14);
    for model in [KEffModel::ThreeTerm, KEffModel::PulleySmallSignal] {
        let sp = params(model);
        let k_eff = sp.k_eff_n_per_m(X3_M);
        let k_phys = physical_k(X3_M);
        println!("model {model:?}: K_eff(x3 = {X3_M}) = {k_eff:.1} N/m (physical small-signal {k_phys:.1})");
        for factor in [1.0, 2.0, 0.5] {
            let k_star = factor * k_eff;
            let mut rows = Vec::new();
            for &f in &freqs {
                let (mag, ph, _, _) = impedance_point(&sp, X3_M, k_star, f, AMP_M);
                rows.push((f, mag, ph));
            }
            println!("  K* = {factor} K_eff = {k_star:.1} N/m   (K_phys/K* = {:.4})", k_phys / k_star);
            for (f, mag, ph) in &rows {
                println!("    {f:7.3} Hz  |Z/Z*| = {mag:.4}  phase = {ph:+7.2} deg");
            }
            if factor == 1.0 {
                for (f, mag, ph) in &rows {
                    assert!((mag - 1.0).abs() < 0.03, "tuned |Z/Z*| at {f} Hz: {mag}");
                    assert!(ph.abs() < 3.0, "tuned phase at {f} Hz: {ph}");
                }
            } else {
                let (_, m_lo, _) = rows[0];
                let (_, m_hi, _) = rows[rows.len() - 1];
                assert!((m_lo - 1.0).abs() < 0.05, "mistuned {factor}: 0.5 Hz {m_lo}");
                let hf = k_phys / k_star;
                assert!((m_hi / hf - 1.0).abs() < 0.10, "mistuned {factor}: 50 Hz {m_hi} vs {hf}");
            }
        }
    }
}

/// The default `ThreeTermFit::BENCH` (fitted on Δx = ±0.06 m) overstates the small-signal
/// stiffness; "tuned" to it, the actual impedance is K_phys/K_BENCH (≈ 0.87 at 0.08 m) at every
/// frequency — the §3.2 "first source of error", not a control problem.
#[test]
fn bench_fit_mistunes_by_its_own_error() {
    let sp = amasc_control::SetpointParams { spring_fit: calibrated_pulley(), ..amasc_control::SetpointParams::default() };
    let k_bench = sp.k_eff_n_per_m(X3_M);
    let predicted = physical_k(X3_M) / k_bench;
    for f in [0.5, 5.0, 50.0] {
        let (mag, ph, _, _) = impedance_point(&sp, X3_M, k_bench, f, AMP_M);
        println!(
            "BENCH fit: K_eff = {k_bench:.1}, K_phys = {:.1}: {f} Hz |Z/Z*| = {mag:.4} (K_phys/K_BENCH = {predicted:.4}), phase {ph:+.2} deg",
            physical_k(X3_M)
        );
        assert!((mag / predicted - 1.0).abs() < 0.01);
    }
}

struct TrackResult {
    x3_m: f64,
    status: SetpointStatus,
}

/// Scheduler + set-point law + plant (free leg at x2* = 0) for `secs`.
fn run_schedule(sched_p: &SchedulerParams, rig: &mut Rig, sched: &mut StiffnessScheduler, secs: f64) -> TrackResult {
    let mut status = SetpointStatus::Tuned;
    let mut prev_target: Option<f64> = None;
    for _ in 0..(secs / DT_CTRL_S).round() as usize {
        let m = rig.measurement();
        let s = sched.step(m.pretension_m, sched_p, DT_CTRL_S).unwrap();
        assert!(s.pretension_target_m >= sched_p.pretension_range_m[0]);
        assert!(s.pretension_target_m <= sched_p.pretension_range_m[1]);
        if let Some(p) = prev_target {
            assert!((s.pretension_target_m - p).abs() <= sched_p.pretension_rate_limit_m_per_s * DT_CTRL_S + 1e-12);
        }
        prev_target = Some(s.pretension_target_m);
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: s.stiffness_n_per_m,
            damping_n_s_per_m: s.damping_n_s_per_m,
            setpoint_m: s.setpoint_m,
            setpoint_velocity_m_per_s: s.setpoint_velocity_m_per_s,
            pretension_target_m: s.pretension_target_m,
        };
        status = rig.tick(&cmd, Leg::Free, |_, _, _| {}).status;
    }
    TrackResult { x3_m: rig.plant.state().pretension_m, status }
}

/// K* stepped across the achievable range: physical small-signal stiffness at the settled x3
/// within 5% of K*, closed-form (3-term) and numerical (eq. 11) inversions; beyond the range
/// the set-point law emulates, and the 0.5 Hz impedance matches K* within 5%.
#[test]
fn stiffness_tracking_closed_form_and_numerical() {
    for inversion in [InversionMethod::ClosedForm, InversionMethod::Numerical] {
        let sp = params(inversion.k_eff_model());
        let sched_p = SchedulerParams {
            k_eff_fit: sp.k_eff_fit,
            spring_fit: sp.spring_fit.clone(),
            inversion,
            pretension_range_m: RANGE_M,
            ..SchedulerParams::default()
        };
        sched_p.validate().unwrap();
        let [k_lo, k_hi] = sched_p.stiffness_range_n_per_m();
        let mut rig = Rig::new(sp.clone(), RANGE_M[0], Leg::Free);
        let mut sched = StiffnessScheduler::new();
        let mut worst = 0.0f64;
        println!("{inversion:?}: reachable [{k_lo:.1}, {k_hi:.1}] N/m");
        for k_star in [600.0, 900.0, 1300.0, 1800.0, 2000.0, 1100.0, 700.0] {
            sched
                .request(
                    &StiffnessRequest {
                        joint: "knee".into(),
                        stiffness_n_per_m: k_star,
                        damping_n_s_per_m: sp.leg_damping_n_s_per_m(),
                        setpoint_m: 0.0,
                        ramp_time_s: 0.2,
                    },
                    &sched_p,
                )
                .unwrap();
            let r = run_schedule(&sched_p, &mut rig, &mut sched, 1.2);
            let k_phys = physical_k(r.x3_m);
            let err = k_phys / k_star - 1.0;
            worst = worst.max(err.abs());
            println!(
                "  K* = {k_star:6.1}: x3 = {:.5} m, K_phys = {k_phys:7.1} N/m, error {:+.3}%, status {:?}",
                r.x3_m,
                100.0 * err,
                r.status
            );
            assert!(err.abs() < 0.05, "{inversion:?} K* {k_star}: {err}");
            assert!(matches!(r.status, SetpointStatus::Tuned), "settled ⇒ tuned: {:?}", r.status);
        }
        println!("  {inversion:?}: worst |K_phys/K* − 1| = {:.3}%", 100.0 * worst);
        if inversion == InversionMethod::Numerical {
            assert!(worst < 0.005, "eq. (11) inversion is near exact: {worst}");
        }

        // Beyond the range: pretension clamped, the law emulates the rest.
        for k_star in [0.6 * k_lo, 1.5 * k_hi] {
            sched
                .request(
                    &StiffnessRequest {
                        joint: "knee".into(),
                        stiffness_n_per_m: k_star,
                        damping_n_s_per_m: sp.leg_damping_n_s_per_m(),
                        setpoint_m: 0.0,
                        ramp_time_s: 0.0,
                    },
                    &sched_p,
                )
                .unwrap();
            let r = run_schedule(&sched_p, &mut rig, &mut sched, 1.0);
            let bound = if k_star < k_lo { RANGE_M[0] } else { RANGE_M[1] };
            assert!((r.x3_m - bound).abs() < 1e-12, "x3 clamped: {}", r.x3_m);
            let SetpointStatus::Emulating { achievable_n_per_m, requested_n_per_m } = r.status else {
                panic!("expected Emulating, got {:?}", r.status);
            };
            let (mag, ph, _, _) = impedance_point(&sp, r.x3_m, k_star, 0.5, AMP_M);
            println!(
                "  K* = {k_star:.1} beyond range: x3 = {:.3}, Emulating {{ achievable {achievable_n_per_m:.1}, requested {requested_n_per_m:.1} }}, \
                 0.5 Hz |Z/Z*| = {mag:.4}, phase {ph:+.2} deg",
                r.x3_m
            );
            assert!((mag - 1.0).abs() < 0.05, "emulated low-frequency impedance: {mag}");
        }
    }
}

/// Seed 000 §III-B: "in the ideal setting, the motor will have to do very little work".
/// Leg imposed at 3 Hz, 5 mm; net and gross motor work per cycle, tuned vs mistuned.
#[test]
fn motor_work_per_cycle_tuned_vs_mistuned() {
    let sp = params(KEffModel::ThreeTerm);
    let k_eff = sp.k_eff_n_per_m(X3_M);
    let spring_energy = 0.5 * k_eff * AMP_M * AMP_M;
    let plant_p = sim_plant::amasc::AmascParams::default();
    // b1 = B1/r1² ≈ 2300 N s/m: moving x1 at all costs π b1 ω A1² per cycle of amplitude A1.
    let b1 = plant_p.motor_damping_n_m_s_per_rad / (plant_p.motor_radius_m * plant_p.motor_radius_m);
    let w = std::f64::consts::TAU * 3.0;
    let mut gross = Vec::new();
    for factor in [1.0, 2.0, 0.5] {
        let (mag, _, net, g) = impedance_point(&sp, X3_M, factor * k_eff, 3.0, AMP_M);
        // Low-frequency emulation: x1 ≈ (1 − K*/K_eff) x2.
        let a1 = (1.0 - factor).abs() * AMP_M;
        let friction = std::f64::consts::PI * b1 * w * a1 * a1;
        println!(
            "3 Hz, K* = {factor} K_eff: motor work per cycle net {net:+.3e} J, gross {g:.3e} J \
             (B1 friction π b1 ω A1² = {friction:.3e} J; peak spring energy ½K_eff A² = {spring_energy:.3e} J), |Z/Z*| = {mag:.4}"
        );
        if factor != 1.0 {
            assert!((net / friction - 1.0).abs() < 0.1, "mistuned work is B1 friction: {net} vs {friction}");
        }
        gross.push(g);
    }
    assert!(gross[0] < 0.02 * gross[1], "tuned motor does very little work");
    assert!(gross[0] < 0.02 * gross[2], "tuned motor does very little work");
    assert!(gross[0] < 0.01 * spring_energy);
}

/// Eq. (7)'s damping term: b* = b2 + 200 N s/m at K* = K_eff. The motor moves
/// `x1* = −(b* − b2)/K_eff ẋ2`; at low frequency the leg sees `Z* = K* + jω(b* − b2)`.
#[test]
fn commanded_damping_is_emulated_at_low_frequency() {
    let sp = params(KEffModel::PulleySmallSignal);
    let k_eff = sp.k_eff_n_per_m(X3_M);
    let b_star = sp.leg_damping_n_s_per_m() + 200.0;
    for f in [0.5, 1.0, 2.0, 5.0] {
        let (mag, ph, net, _) = impedance_point_damped(&sp, X3_M, k_eff, b_star, f, AMP_M);
        println!(
            "b* − b2 = 200 N s/m, K* = K_eff = {k_eff:.1}: {f} Hz |Z/Z*| = {mag:.4}, phase {ph:+.2} deg, \
             net motor work/cycle {net:+.3e} J"
        );
        if f <= 1.0 {
            assert!((mag - 1.0).abs() < 0.05 && ph.abs() < 3.0, "{f} Hz: {mag} {ph}");
        }
    }
}

/// §3.2 pretension feed-forward: the law's holding force (eq. 11 fit) matches the force the
/// plant's pretension actuator holds, `F_z(x3+Δx) + F_z(x3−Δx)`, along a mistuned sine run.
#[test]
fn pretension_feedforward_matches_plant_holding_force() {
    let sp = params(KEffModel::ThreeTerm);
    let k_star = 2.0 * sp.k_eff_n_per_m(X3_M);
    let leg = Leg::Sine { amp_m: 0.01, freq_hz: 2.0 };
    let mut rig = Rig::new(sp.clone(), X3_M, leg);
    let cmd = ImpedanceCommand {
        stiffness_n_per_m: k_star,
        damping_n_s_per_m: sp.leg_damping_n_s_per_m(),
        setpoint_m: 0.0,
        setpoint_velocity_m_per_s: 0.0,
        pretension_target_m: X3_M,
    };
    let (mut worst, mut hold_max) = (0.0f64, 0.0f64);
    for _ in 0..1000 {
        let truth = rig.plant.pretension_holding_force_n();
        let out = rig.tick(&cmd, leg, |_, _, _| {});
        worst = worst.max((out.pretension.holding_feedforward_n - truth).abs());
        hold_max = hold_max.max(truth);
        // Kinematic pretension in the plant: x3 stays on target, so F3 = feed-forward.
        assert!((out.pretension.force_n - out.pretension.holding_feedforward_n).abs() < 1e-6);
    }
    println!("pretension feed-forward vs plant holding force: worst |error| {worst:.3} N (max holding force {hold_max:.1} N)");
    assert!(worst < 0.01 * hold_max);
}
