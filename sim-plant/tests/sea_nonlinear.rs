//! The §4.2 nonlinearities of seed 003 in the SEA plant: capstan (bend-angle) friction,
//! regularised Stribeck stiction, motor power saturation and the current-loop lag.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::sea::{BOWDEN_FRICTION_COEFFICIENT, BOWDEN_PRETENSION_N, CURRENT_LOOP_TIME_CONSTANT_S, JOINT_POWER_LIMIT_W};
use sim_plant::{CableCourse, SeaEffects, SeaError, SeaLoad, SeaParams, SeaParamsError, SeaPlant};

const DT: f64 = 2e-4;

/// Capstan law numbers of the two presets: F_C = (e^{μθ} − 1)(T_0 + |F_a|).
#[test]
fn capstan_friction_grows_with_bend_angle_and_tension() {
    let s = SeaEffects::bowden_standard_course();
    let e = SeaEffects::bowden_excessive_course();
    let g90 = (BOWDEN_FRICTION_COEFFICIENT * std::f64::consts::FRAC_PI_2).exp() - 1.0;
    let g180 = (BOWDEN_FRICTION_COEFFICIENT * std::f64::consts::PI).exp() - 1.0;
    eprintln!(
        "capstan factor 90°: {:.4}, 180°: {:.4}; F_C(0) = {:.2} / {:.2} N; F_C(200 N) = {:.2} / {:.2} N",
        s.capstan_factor(),
        e.capstan_factor(),
        s.coulomb_level_n(0.0),
        e.coulomb_level_n(0.0),
        s.coulomb_level_n(200.0),
        e.coulomb_level_n(200.0)
    );
    assert!((s.capstan_factor() - g90).abs() < 1e-12);
    assert!((e.capstan_factor() - g180).abs() < 1e-12);
    // |F_a| is smoothed over 1 N: F_C(0) = g (T_0 + 1).
    assert!((s.coulomb_level_n(0.0) - g90 * (BOWDEN_PRETENSION_N + 1.0)).abs() < 1e-9);
    let exact_200 = g90 * (BOWDEN_PRETENSION_N + 200.0);
    assert!((s.coulomb_level_n(200.0) - exact_200).abs() < 0.01);
    assert!(e.coulomb_level_n(0.0) > 2.0 * s.coulomb_level_n(0.0));
    assert_eq!(SeaEffects::default().coulomb_level_n(500.0), 0.0);
    assert_eq!(CableCourse::EXCESSIVE.bend_radius_m, 0.4);
}

/// Stribeck: the friction peaks above the Coulomb level at low speed (break-away ≈ r_s F_C)
/// and falls back to F_C at speeds ≫ v_s; odd in v.
#[test]
fn stiction_exceeds_coulomb_at_low_speed_and_decays_to_it() {
    let e = SeaEffects::bowden_standard_course();
    let fc = e.coulomb_level_n(0.0);
    let peak = (1..2000).map(|k| e.friction_force_n(k as f64 * 1e-5, 0.0)).fold(0.0, f64::max);
    let fast = e.friction_force_n(10.0 * e.stribeck_velocity_m_per_s, 0.0);
    eprintln!("F_C = {fc:.2} N, peak F_f = {peak:.2} N ({:.2} F_C), F_f(10 v_s) = {fast:.3} N", peak / fc);
    assert!(peak > 1.2 * fc && peak < 1.3 * fc, "peak {peak}");
    assert!((fast / fc - 1.0).abs() < 1e-3);
    assert_eq!(e.friction_force_n(-0.003, 0.0), -e.friction_force_n(0.003, 0.0));
}

fn step_response(effects: SeaEffects, f_n: f64, t_end: f64) -> Vec<f64> {
    let p = SeaParams { effects, ..SeaParams::default() };
    let mut pl = SeaPlant::new(p).unwrap();
    let u = f_n / p.motor_gain_n_per_v;
    let n = (t_end / DT).round() as usize;
    (0..n)
        .map(|_| {
            pl.step(u, None, DT).unwrap();
            pl.state().force_n
        })
        .collect()
}

/// Stick: after a 200 N motor-force step the clamped output force stays short of 200 N for
/// a long time with friction (creep through the regularisation), while without friction it
/// settles within 0.3 s.
#[test]
fn friction_holds_the_force_away_from_the_command_after_a_step() {
    let lin = step_response(SeaEffects::default(), 200.0, 0.6);
    let fr = step_response(SeaEffects::bowden_standard_course(), 200.0, 0.6);
    let ex = step_response(SeaEffects::bowden_excessive_course(), 200.0, 0.6);
    let at = |v: &[f64], t: f64| v[(t / DT) as usize - 1];
    eprintln!(
        "F_a at 0.3 s: linear {:.2} N, 90° {:.2} N, 180° {:.2} N; at 0.6 s: {:.2} / {:.2} / {:.2} N",
        at(&lin, 0.3),
        at(&fr, 0.3),
        at(&ex, 0.3),
        at(&lin, 0.6),
        at(&fr, 0.6),
        at(&ex, 0.6)
    );
    assert!((at(&lin, 0.3) - 200.0).abs() < 0.5);
    assert!(200.0 - at(&fr, 0.3) > 10.0);
    assert!(200.0 - at(&ex, 0.3) > 200.0 - at(&fr, 0.3));
}

/// |F_m x1'| ≤ P_max at every step end, and the bound binds (without it the same run
/// exceeds 250 W by far).
#[test]
fn motor_power_never_exceeds_the_limit_and_binds() {
    let run = |effects: SeaEffects| {
        let p = SeaParams {
            effects,
            load: SeaLoad::SecondOrder { mass_kg: 2.0, damping_n_s_per_m: 5.0, stiffness_n_per_m: 0.0 },
            ..SeaParams::default()
        };
        let mut pl = SeaPlant::new(p).unwrap();
        let mut pmax: f64 = 0.0;
        for k in 0..2500 {
            // ±600 N bang-bang at 2 Hz: the free load lets x1 reach > 1 m/s.
            let u = if (k / 1250) % 2 == 0 { 10.0 } else { -10.0 };
            pl.step(u, None, DT).unwrap();
            let s = pl.state();
            pmax = pmax.max((s.motor_force_n * s.v1_m_per_s).abs());
        }
        pmax
    };
    let free = run(SeaEffects::default());
    let lim = run(SeaEffects::default().with_power_limit(JOINT_POWER_LIMIT_W));
    eprintln!("peak |F_m x1'|: unlimited {free:.1} W, limited {lim:.3} W");
    assert!(free > 2.0 * JOINT_POWER_LIMIT_W);
    assert!(lim <= JOINT_POWER_LIMIT_W * (1.0 + 1e-9));
    assert!(lim > 0.99 * JOINT_POWER_LIMIT_W);
}

/// First-order current loop: F_m(τ) = (1 − e^{−1}) of a step command (±0.5 %), F_m(5τ) > 99 %;
/// without the lag F_m is the command at once. Steps beyond 2.5 τ are refused.
#[test]
fn current_loop_lag_is_first_order_with_its_time_constant() {
    let tau = CURRENT_LOOP_TIME_CONSTANT_S;
    let p = SeaParams { effects: SeaEffects::default().with_current_loop(tau), ..SeaParams::default() };
    let mut pl = SeaPlant::new(p).unwrap();
    let h = tau / 50.0;
    let mut at_tau = 0.0;
    for k in 1..=250 {
        pl.step(5.0, None, h).unwrap();
        if k == 50 {
            at_tau = pl.state().motor_force_n;
        }
    }
    let at_5tau = pl.state().motor_force_n;
    let cmd = 5.0 * p.motor_gain_n_per_v;
    let expect = cmd * (1.0 - (-1.0f64).exp());
    eprintln!("F_m(τ) = {at_tau:.3} N (expect {expect:.3}), F_m(5τ) = {at_5tau:.3} N of {cmd} N");
    assert!((at_tau / expect - 1.0).abs() < 5e-3);
    assert!(at_5tau > 0.99 * cmd);
    let mut pure = SeaPlant::new(SeaParams::default()).unwrap();
    pure.step(5.0, None, h).unwrap();
    assert_eq!(pure.state().motor_force_n, cmd);
    assert!(matches!(pl.step(1.0, None, 3.0 * tau), Err(SeaError::CurrentLoopTooFastForStep { .. })));
}

/// E(T) − E(0) = W_in − D with every effect on (friction, stiction, power limit, lag),
/// driven by a sine with the output imposed.
#[test]
fn energy_balance_holds_with_every_effect_on() {
    for effects in [
        SeaEffects::bowden_standard_course(),
        SeaEffects::bowden_excessive_course().with_power_limit(JOINT_POWER_LIMIT_W).with_current_loop(CURRENT_LOOP_TIME_CONSTANT_S),
    ] {
        let p = SeaParams { effects, load: SeaLoad::Imposed, ..SeaParams::default() };
        let mut pl = SeaPlant::new(p).unwrap();
        let e0 = pl.energy_j();
        let w = 2.0 * std::f64::consts::PI * 3.0;
        for k in 0..10_000 {
            let t = k as f64 * DT;
            let u = 3.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
            pl.step(u, Some((0.004 * (w * t).sin(), 0.004 * w * (w * t).cos())), DT).unwrap();
        }
        let lhs = pl.energy_j() - e0;
        let rhs = pl.input_work_j() - pl.dissipated_energy_j();
        eprintln!("ΔE {lhs:.6} J, W − D {rhs:.6} J (W {:.3}, D {:.3})", pl.input_work_j(), pl.dissipated_energy_j());
        assert!((lhs - rhs).abs() < 1e-6 * pl.dissipated_energy_j().max(1.0));
        assert!(pl.dissipated_energy_j() > 0.0);
    }
}

#[test]
fn effects_config_defaults_missing_fields_and_rejects_bad_ones() {
    let p: SeaParams = serde_json::from_str(r#"{"effects": {"cable_bend_angle_rad": 3.14159, "static_friction_ratio": 1.5}}"#).unwrap();
    assert_eq!(p.effects.cable_pretension_n, BOWDEN_PRETENSION_N);
    assert_eq!(p.effects.motor_power_limit_w, 0.0);
    assert!(p.validate().is_ok());
    assert!(serde_json::from_str::<SeaParams>(r#"{"effects": {"capstan": 1.0}}"#).is_err());
    let bad = SeaParams { effects: SeaEffects { static_friction_ratio: 0.5, ..SeaEffects::default() }, ..SeaParams::default() };
    assert_eq!(bad.validate(), Err(SeaParamsError::BelowOne { name: "effects.static_friction_ratio", value: 0.5 }));
    let bad = SeaParams { effects: SeaEffects::default().with_power_limit(-1.0), ..SeaParams::default() };
    assert!(matches!(bad.validate(), Err(SeaParamsError::Negative { .. })));
    // A stiff friction level is refused per step at the current load, not silently run.
    let p = SeaParams { effects: SeaEffects::bowden_excessive_course(), ..SeaParams::default() };
    let mut pl = SeaPlant::new(p).unwrap();
    let max = p.max_friction_step_s();
    assert!(matches!(pl.step(0.0, None, 1.01 * max), Err(SeaError::FrictionTooStiffForStep { .. })));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 48, failure_persistence: None, ..proptest::prelude::ProptestConfig::default() })]

    /// Total: with every effect on, any finite command sequence keeps the state finite,
    /// |F_m| ≤ F_max and |F_m x1'| ≤ P_max at every step end, and energy stays balanced.
    #[test]
    fn with_all_effects_state_stays_finite_and_motor_force_and_power_stay_bounded(
        excessive in proptest::bool::ANY,
        p_max in 50.0f64..400.0,
        cmds in proptest::collection::vec(-12.0f64..12.0, 1..30),
        hold in 1usize..60,
    ) {
        let course = if excessive { CableCourse::EXCESSIVE } else { CableCourse::STANDARD };
        let p = SeaParams {
            effects: SeaEffects::bowden(course)
                .with_power_limit(p_max)
                .with_current_loop(CURRENT_LOOP_TIME_CONSTANT_S),
            load: SeaLoad::SecondOrder { mass_kg: 1.0, damping_n_s_per_m: 10.0, stiffness_n_per_m: 2e3 },
            ..SeaParams::default()
        };
        let mut pl = SeaPlant::new(p).unwrap();
        let e0 = pl.energy_j();
        for &u in &cmds {
            for _ in 0..hold {
                // Stiff friction at high load on the 180° course is refused, not integrated.
                match pl.step(u, None, 1e-4) {
                    Ok(()) => {}
                    Err(SeaError::FrictionTooStiffForStep { .. }) => break,
                    Err(e) => panic!("{e}"),
                }
                let s = pl.state();
                proptest::prop_assert!([s.x1_m, s.v1_m_per_s, s.x3_m, s.v3_m_per_s, s.force_n].iter().all(|v| v.is_finite()));
                proptest::prop_assert!(s.motor_force_n.abs() <= p.motor_force_limit_n + 1e-9);
                proptest::prop_assert!((s.motor_force_n * s.v1_m_per_s).abs() <= p_max * (1.0 + 1e-9));
            }
        }
        let bal = pl.energy_j() - e0 - (pl.input_work_j() - pl.dissipated_energy_j());
        // The residual is RK4 truncation through the steep regularised stiction and the
        // power-limit kink: 1.2e-6 J on 0.22 J of throughput at this step, 16× less per
        // halving of it, ≤ 1.6e-6 J over 3000 random runs. A missing or wrong power term
        // is of the order of the throughput, so a bound of 1e-5 (1 J + throughput) still
        // catches it.
        let throughput = pl.input_work_j().abs() + pl.dissipated_energy_j();
        proptest::prop_assert!(bal.abs() < 1e-5 * (1.0 + throughput), "{bal} J on {throughput} J");
    }
}
