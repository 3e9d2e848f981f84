//! Impedance modes in closed loop with an imposed output motion (seed 003 §4.3.3, §5.2.3):
//! medium spring, plant at 5 kHz, law at 1 kHz, default gains.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sea_control::default_gains_medium_spring;
use sea_control::impedance::*;
use sim_plant::sea::{DISK_RADIUS_M, PEAK_TORQUE_N_M};
use sim_plant::{SeaEffects, SeaLoad, SeaParams, SeaPlant};

const DT: f64 = 1e-3;
const SUB: usize = 5;
/// Hand motion amplitude on the disk: 5 mm ≈ 6.1° at the joint (r = 47 mm).
const AMP_M: f64 = 5e-3;
const HAND_BAND_HZ: [f64; 5] = [0.7, 1.0, 2.0, 3.0, 4.0];

fn z(p: &SeaParams, act: Actuation<'_>, f: f64, amp: f64) -> ImpedancePoint {
    impedance_sine_test(p, act, amp, f, 3, 4, DT, SUB).unwrap()
}

/// Zero-force mode: |F_a/x3| at least 10 dB below the uncontrolled (u = 0) actuator over
/// 0.7–4 Hz (paper: 10–13 dB), with and without the D-term correction reported.
#[test]
fn zero_force_mode_reduces_output_impedance_by_10_db_over_hand_band() {
    let g = default_gains_medium_spring();
    let p = SeaParams::default();
    let opts = ImpedanceOptions::default();
    let plain = ImpedanceOptions { d_term_on_spring_rate: false };
    for f in HAND_BAND_HZ {
        let open = z(&p, Actuation::Uncontrolled, f, AMP_M);
        let ctrl = z(&p, Actuation::Controlled { mode: &ImpedanceMode::ZeroForce, options: &opts, loop_params: &g }, f, AMP_M);
        let ctrl_plain = z(&p, Actuation::Controlled { mode: &ImpedanceMode::ZeroForce, options: &plain, loop_params: &g }, f, AMP_M);
        let db = 20.0 * (open.magnitude_n_per_m / ctrl.magnitude_n_per_m).log10();
        let db_plain = 20.0 * (open.magnitude_n_per_m / ctrl_plain.magnitude_n_per_m).log10();
        // eq. (3) closed form for the uncontrolled plant.
        let w = 2.0 * std::f64::consts::PI * f;
        let s = num(w);
        let (m, d, c) = (p.mass_kg, p.damping_n_s_per_m, p.c_tot());
        let z3 = c * cabs(mul(s, add(s, (d / m, 0.0)))) / cabs(add(mul(s, add(s, (d / m, 0.0))), (c / m, 0.0)));
        eprintln!(
            "{f:.1} Hz: |Z| u=0 {:.0} N/m (eq. 3: {z3:.0}), zero-force {:.0} N/m → −{db:.1} dB (plain D on x1': {:.0} N/m, −{db_plain:.1} dB)",
            open.magnitude_n_per_m, ctrl.magnitude_n_per_m, ctrl_plain.magnitude_n_per_m
        );
        assert!((open.magnitude_n_per_m / z3 - 1.0).abs() < 0.01, "eq. (3) mismatch");
        assert!(db >= 10.0, "{f} Hz: only {db:.1} dB");
    }
}

fn num(w: f64) -> (f64, f64) {
    (0.0, w)
}
fn add(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 + b.0, a.1 + b.1)
}
fn mul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}
fn cabs(a: (f64, f64)) -> f64 {
    a.0.hypot(a.1)
}

/// With the 90° Bowden stick friction on, the zero-force output force under 4 Hz imposed
/// motion stays below 2.5 % of the maximum output force (30 N m / 0.047 m = 638 N → 16 N,
/// i.e. 0.75 N m; paper: ≈ 0.7 N m peaks at 4 Hz).
#[test]
fn stick_friction_force_peaks_under_4_hz_motion_stay_below_2_5_percent_of_max_force() {
    let g = default_gains_medium_spring();
    let f_max = PEAK_TORQUE_N_M / DISK_RADIUS_M;
    for (name, eff) in [("90°/0.8 m", SeaEffects::bowden_standard_course()), ("180°/0.4 m", SeaEffects::bowden_excessive_course())] {
        let p = SeaParams { effects: eff, ..SeaParams::default() };
        let open = z(&p, Actuation::Uncontrolled, 4.0, AMP_M);
        let ctrl = z(
            &p,
            Actuation::Controlled { mode: &ImpedanceMode::ZeroForce, options: &ImpedanceOptions::default(), loop_params: &g },
            4.0,
            AMP_M,
        );
        let pct = 100.0 * ctrl.peak_force_n / f_max;
        eprintln!(
            "{name} 4 Hz ±{} mm: peak |F_a| u=0 {:.1} N, zero-force {:.2} N = {:.3} N m = {pct:.2} % of {f_max:.0} N",
            AMP_M * 1e3,
            open.peak_force_n,
            ctrl.peak_force_n,
            ctrl.peak_force_n * DISK_RADIUS_M
        );
        if name.starts_with("90") {
            assert!(pct < 2.5, "{pct} %");
        }
        assert!(ctrl.peak_force_n < 0.2 * open.peak_force_n);
    }
}

/// Robot in charge: rendered |F/x| within 10 % of K_d at 0.2 Hz for K_d = 5, 10, 20 kN/m,
/// phase ≈ ±180° (a spring, F = −K x).
#[test]
fn rendered_stiffness_matches_k_d_within_10_percent_at_low_frequency() {
    let g = default_gains_medium_spring();
    let p = SeaParams::default();
    for k in [5e3, 10e3, 20e3] {
        let mode = ImpedanceMode::Stiffness { stiffness_n_per_m: k, damping_n_s_per_m: 0.0, rest_position_m: 0.0 };
        let r = z(&p, Actuation::Controlled { mode: &mode, options: &ImpedanceOptions::default(), loop_params: &g }, 0.2, AMP_M);
        let rel = r.magnitude_n_per_m / k - 1.0;
        eprintln!(
            "K_d {:.0} kN/m: rendered {:.0} N/m ({:+.2} %), phase {:.1}°",
            k / 1e3,
            r.magnitude_n_per_m,
            100.0 * rel,
            r.phase_rad.to_degrees()
        );
        assert!(rel.abs() < 0.10);
        assert!(r.phase_rad.abs() > 170f64.to_radians());
    }
}

#[test]
fn mode_validation_refuses_unknown_nan_and_negative_with_reasons() {
    assert!(matches!(
        ImpedanceMode::from_name("position", 1.0, 0.0, 0.0),
        Err(ImpedanceError::UnknownMode { name }) if name == "position"
    ));
    let e = ImpedanceMode::from_name("stiffness", -5.0, 0.0, 0.0).unwrap_err();
    assert_eq!(e, ImpedanceError::Negative { name: "stiffness_n_per_m", value: -5.0 });
    assert!(e.to_string().contains("active"));
    assert!(matches!(
        ImpedanceMode::from_name("stiffness", 1.0, f64::NAN, 0.0),
        Err(ImpedanceError::NonFinite { name: "damping_n_s_per_m", .. })
    ));
    assert_eq!(ImpedanceMode::from_name("zero_force", f64::NAN, -1.0, 0.0).unwrap(), ImpedanceMode::ZeroForce);
    let m: ImpedanceMode =
        serde_json::from_str(r#"{"mode":"stiffness","stiffness_n_per_m":1e4,"damping_n_s_per_m":20.0,"rest_position_m":0.01}"#).unwrap();
    assert!((m.force_reference_n(0.02, 0.5) - (-1e4 * 0.01 - 20.0 * 0.5)).abs() < 1e-12);
    assert!(serde_json::from_str::<ImpedanceMode>(r#"{"mode":"admittance"}"#).is_err());
    assert!(serde_json::from_str::<ImpedanceMode>(
        r#"{"mode":"stiffness","stiffness_n_per_m":1e4,"damping_n_s_per_m":0.0,"rest_position_m":0.0,"k":1}"#
    )
    .is_err());
    // A bad mode at step time is an error and leaves the loop state untouched.
    let mut law = ImpedanceLaw::default();
    let before = law.force_loop.snapshot();
    let bad = ImpedanceMode::Stiffness { stiffness_n_per_m: f64::INFINITY, damping_n_s_per_m: 0.0, rest_position_m: 0.0 };
    let meas = ImpedanceMeasurement {
        spring_deflection_m: 1e-3,
        motor_velocity_m_per_s: 0.0,
        output_position_m: 0.0,
        output_velocity_m_per_s: 0.0,
    };
    assert!(law.step(&meas, &bad, &ImpedanceOptions::default(), &default_gains_medium_spring(), DT).is_err());
    assert_eq!(law.force_loop.snapshot(), before);
}

/// The harness refuses a non-Imposed plant and drives a hand-like 0.7–4 Hz sum of sines.
#[test]
fn harness_runs_a_hand_like_band_and_refuses_other_loads() {
    let g = default_gains_medium_spring();
    let mut clamped = SeaPlant::new(SeaParams::default()).unwrap();
    let motion = ImposedMotion::SumOfSines { components: vec![(3e-3, 0.7, 0.0), (2e-3, 1.9, 1.0), (1e-3, 4.0, 2.0)] };
    assert_eq!(
        simulate_imposed_motion(&mut clamped, &mut ImpedanceLaw::default(), Actuation::Uncontrolled, &motion, 1.0, DT, SUB),
        Err(ImposedHarnessError::NotImposed)
    );
    let p = SeaParams { load: SeaLoad::Imposed, effects: SeaEffects::bowden_standard_course(), ..SeaParams::default() };
    let run = |act: Actuation<'_>| {
        let mut pl = SeaPlant::new(p).unwrap();
        let s = simulate_imposed_motion(&mut pl, &mut ImpedanceLaw::default(), act, &motion, 5.0, DT, SUB).unwrap();
        let tail = &s[1000..];
        (tail.iter().map(|x| x.force_n * x.force_n).sum::<f64>() / tail.len() as f64).sqrt()
    };
    let open = run(Actuation::Uncontrolled);
    let ctrl = run(Actuation::Controlled { mode: &ImpedanceMode::ZeroForce, options: &ImpedanceOptions::default(), loop_params: &g });
    eprintln!("hand band 0.7–4 Hz, 90° friction: RMS F_a u=0 {open:.2} N, zero-force {ctrl:.2} N ({:.1} dB)", 20.0 * (open / ctrl).log10());
    assert!(open / ctrl > 3.16);
}
