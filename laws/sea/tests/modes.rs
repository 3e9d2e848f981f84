//! The node's mode logic (`sea_control::modes`): names, validation, clamping, the saturation
//! guarantee, and that force mode is exactly the §4.3.2 loop.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use sea_control::impedance::{ImpedanceMode, ImpedanceOptions};
use sea_control::modes::*;
use sea_control::{default_gains_medium_spring, ForceLoop, ForceLoopParams, SeaMeasurement};

fn req(mode: &str, k: f64, b: f64) -> ModeRequest<'_> {
    ModeRequest { mode, stiffness_n_per_m: k, damping_n_s_per_m: b, rest_position_m: 0.0 }
}

#[test]
fn unknown_mode_names_are_refused_with_the_valid_list() {
    let l = ModeLimits::default();
    for bad in ["", "Stiffness", "zero-force", "position", "force "] {
        let e = resolve(&req(bad, 1e3, 10.0), &l).unwrap_err();
        assert!(matches!(e, ModeError::UnknownMode { .. }), "{bad:?}: {e}");
        assert!(e.to_string().contains("zero_force"), "{e}");
    }
    for good in MODE_NAMES {
        assert_eq!(resolve(&req(good, 1e3, 10.0), &l).unwrap().0.name(), good);
    }
}

#[test]
fn non_finite_commands_are_refused_and_out_of_range_ones_clamped() {
    let l = ModeLimits::default();
    for (k, b) in [(f64::NAN, 1.0), (1.0, f64::INFINITY), (f64::NEG_INFINITY, 0.0)] {
        assert!(matches!(resolve(&req("stiffness", k, b), &l), Err(ModeError::NonFinite { .. })));
    }
    // NaN stiffness is irrelevant to zero_force: accepted.
    assert!(resolve(&req("zero_force", f64::NAN, f64::NAN), &l).is_ok());
    let (m, clamps) = resolve(&req("stiffness", 1e9, -5.0), &l).unwrap();
    assert_eq!(clamps.len(), 2);
    assert_eq!(
        m,
        ActiveMode::Impedance(ImpedanceMode::Stiffness {
            stiffness_n_per_m: l.max_stiffness_n_per_m,
            damping_n_s_per_m: 0.0,
            rest_position_m: 0.0
        })
    );
    assert_eq!(clamps[0].field, "stiffness_n_per_m");
    assert_eq!(clamps[0].requested, 1e9);
    assert_eq!(clamps[0].applied, 50e3);
}

#[test]
fn force_mode_is_bit_exact_the_force_loop() {
    let g = default_gains_medium_spring();
    let mut c = SeaController::new(ActiveMode::Force);
    let mut f = ForceLoop::default();
    for k in 0..2000 {
        let l = 1e-3 * ((k as f64) * 0.01).sin();
        let v = 0.02 * ((k as f64) * 0.013).cos();
        let r = SeaReading { spring_deflection_m: l, motor_velocity_m_per_s: v, output_position_m: 0.3, output_velocity_m_per_s: 0.1 };
        let f_ref = 100.0 * ((k as f64) * 0.004).sin();
        let a = c.step(&r, f_ref, &g, &ImpedanceOptions::default(), 638.0, 1e-3).unwrap();
        let b = f.step(&SeaMeasurement { spring_deflection_m: l, motor_velocity_m_per_s: v }, f_ref, &g, 1e-3).unwrap();
        assert_eq!(a.motor_command_v.to_bits(), b.motor_command_v.to_bits());
    }
}

#[test]
fn stiffness_mode_reference_is_minus_k_x_minus_b_v_and_clamped() {
    let g = default_gains_medium_spring();
    let mode = ActiveMode::Impedance(ImpedanceMode::Stiffness { stiffness_n_per_m: 10e3, damping_n_s_per_m: 100.0, rest_position_m: 0.01 });
    let mut c = SeaController::new(mode);
    let r = SeaReading { output_position_m: 0.02, output_velocity_m_per_s: -0.1, ..SeaReading::default() };
    let o = c.step(&r, 0.0, &g, &ImpedanceOptions::default(), 638.0, 1e-3).unwrap();
    assert!((o.force_reference_n - (-10e3 * 0.01 + 100.0 * 0.1)).abs() < 1e-9);
    assert!(!o.force_clamped);
    let far = SeaReading { output_position_m: 1.0, ..r };
    let o = c.step(&far, 0.0, &g, &ImpedanceOptions::default(), 638.0, 1e-3).unwrap();
    assert_eq!(o.force_reference_n, -638.0);
    assert!(o.force_clamped);
    // Zero force mode: F_ref = 0 whatever the motion.
    c.mode = ActiveMode::Impedance(ImpedanceMode::ZeroForce);
    let o = c.step(&far, 123.0, &g, &ImpedanceOptions::default(), 638.0, 1e-3).unwrap();
    assert_eq!(o.force_reference_n, 0.0);
}

#[test]
fn excitation_multisine_is_its_table_on_the_grid() {
    let p = ExcitationParams {
        kind: "multisine".into(),
        target: "motor_command".into(),
        rms: 1.5,
        start_s: 0.5,
        ..ExcitationParams::default()
    };
    let e = p.build().unwrap().unwrap();
    assert_eq!(e.target, ExcitationTarget::MotorCommand);
    let ms = e.multisine().unwrap();
    assert_eq!(e.at(0.2), 0.0);
    for k in [0usize, 1, 17, 9999, 10_000, 12_345] {
        assert_eq!(e.at(0.5 + k as f64 * 1e-3), ms.at(k));
    }
    assert!(ExcitationParams { kind: "chirp".into(), ..p.clone() }.build().is_err());
    assert!(ExcitationParams { target: "x".into(), ..p }.build().is_err());
}

fn any_mode() -> impl Strategy<Value = ActiveMode> {
    prop_oneof![
        Just(ActiveMode::Force),
        Just(ActiveMode::OpenLoop),
        Just(ActiveMode::Impedance(ImpedanceMode::ZeroForce)),
        (0.0f64..1e6, 0.0f64..1e5, -1.0f64..1.0).prop_map(|(k, b, x0)| ActiveMode::Impedance(ImpedanceMode::Stiffness {
            stiffness_n_per_m: k,
            damping_n_s_per_m: b,
            rest_position_m: x0
        })),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// Soundness: whatever the mode sequence, measurements, references and gains, |u| never
    /// exceeds the command limit (the saturation the plant's k_m u must stay inside), and a
    /// refused tick leaves the controller unchanged.
    #[test]
    fn motor_command_never_exceeds_saturation(
        steps in proptest::collection::vec((any_mode(), -1e3f64..1e3, -1e2f64..1e2, -10.0f64..10.0, -1e2f64..1e2, -1e7f64..1e7), 1..150),
        kp in 0.0f64..1e6, ki in 0.0f64..1e8, kd in 0.0f64..1e4, ulim in 0.01f64..100.0, fmax in 1.0f64..1e4,
        spring_rate in any::<bool>(),
    ) {
        let g = ForceLoopParams {
            kp_v_per_m: kp, ki_v_per_m_s: ki, kd_v_s_per_m: kd,
            command_limit_v: ulim, integrator_limit_v: ulim,
            ..default_gains_medium_spring()
        };
        let opts = ImpedanceOptions { d_term_on_spring_rate: spring_rate };
        let mut c = SeaController::new(ActiveMode::Force);
        for (mode, l, v1, x3, v3, reference) in steps {
            c.mode = mode;
            let r = SeaReading { spring_deflection_m: l * 1e-3, motor_velocity_m_per_s: v1, output_position_m: x3, output_velocity_m_per_s: v3 };
            let o = c.step(&r, reference, &g, &opts, fmax, 1e-3).unwrap();
            prop_assert!(o.motor_command_v.abs() <= ulim, "u = {} > {ulim}", o.motor_command_v);
            prop_assert!(o.force_reference_n.abs() <= fmax);
            let before = c;
            let bad = SeaReading { spring_deflection_m: f64::NAN, ..r };
            prop_assert!(c.step(&bad, reference, &g, &opts, fmax, 1e-3).is_err());
            prop_assert!(c.step(&r, f64::INFINITY, &g, &opts, fmax, 1e-3).is_err());
            prop_assert_eq!(c, before);
        }
    }
}
