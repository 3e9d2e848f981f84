//! Physics checks of the SEA IPM (seed 003 §4.1) against closed forms and conservation laws.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use sim_plant::{SeaEffects, SeaLoad, SeaParams, SeaPlant, SeaPlantState, SpringSet};

fn plant(p: SeaParams) -> SeaPlant {
    SeaPlant::new(p).expect("valid params")
}

fn displaced(p: SeaParams, x1_m: f64) -> SeaPlant {
    let mut pl = plant(p);
    pl.set_state(SeaPlantState { x1_m, ..SeaPlantState::default() });
    pl
}

/// Free response of the clamped, undamped plant: frequency from zero crossings over ≥ 40 periods
/// equals sqrt(c_tot/M) within 1 %, for every Table 1 spring.
#[test]
fn clamped_free_response_frequency_equals_sqrt_ctot_over_m_for_each_spring() {
    let dt = 2e-4;
    for s in SpringSet::ALL {
        let p = SeaParams { damping_n_s_per_m: 0.0, ..SeaParams::with_spring(s) };
        let w = p.eigenfrequency_rad_per_s();
        let mut pl = displaced(p, 1e-3);
        let n = ((40.0 * 2.0 * std::f64::consts::PI / w) / dt).ceil() as usize + 10;
        let mut crossings = Vec::new();
        let mut prev = pl.state().x1_m;
        for k in 1..=n {
            pl.step(0.0, None, dt).unwrap();
            let x = pl.state().x1_m;
            if prev.signum() != x.signum() && x != 0.0 {
                // Linear interpolation of the crossing time inside the step.
                crossings.push((k as f64 - 1.0 + prev / (prev - x)) * dt);
            }
            prev = x;
        }
        assert!(crossings.len() >= 80, "{s:?}: only {} crossings", crossings.len());
        let (first, last) = (crossings[0], crossings[crossings.len() - 1]);
        let periods = (crossings.len() - 1) as f64 / 2.0;
        let f_meas = periods / (last - first);
        let f_model = w / (2.0 * std::f64::consts::PI);
        eprintln!(
            "{s:?}: c_s = {:.1} kN/m, c_tot = {:.1} kN/m, model {:.3} Hz ({:.1} rad/s), measured {:.4} Hz, Table 2 model {:.1} rad/s",
            p.c_s() / 1e3,
            p.c_tot() / 1e3,
            f_model,
            w,
            f_meas,
            s.table2_model_eigenfrequency_rad_per_s()
        );
        assert!((f_meas / f_model - 1.0).abs() < 0.01, "{s:?}: {f_meas} Hz vs {f_model} Hz");
    }
}

/// d = 0, no friction: energy conserved to 1e-6 relative over 10 s at dt = 0.2 ms.
#[test]
fn undamped_energy_is_conserved_over_10_s() {
    let dt = 2e-4;
    for s in SpringSet::ALL {
        let p = SeaParams { damping_n_s_per_m: 0.0, ..SeaParams::with_spring(s) };
        let mut pl = displaced(p, 2e-3);
        let e0 = pl.energy_j();
        let mut worst: f64 = 0.0;
        for _ in 0..50_000 {
            pl.step(0.0, None, dt).unwrap();
            worst = worst.max((pl.energy_j() / e0 - 1.0).abs());
        }
        eprintln!("{s:?}: worst relative energy drift over 10 s = {worst:.2e}");
        assert!(worst < 1e-6, "{s:?}: drift {worst}");
    }
}

/// With damping: E(0) − E(T) equals ∫ d x1'² dt within 1e-4 relative, the integral taken
/// independently by the trapezoid rule on the sampled velocity, and by the plant's own account.
#[test]
fn damped_energy_loss_equals_integral_of_d_v_squared() {
    let dt = 2e-4;
    let p = SeaParams::default();
    let d = p.damping_n_s_per_m;
    let mut pl = displaced(p, 2e-3);
    let e0 = pl.energy_j();
    let mut diss = 0.0;
    let mut v_prev = pl.state().v1_m_per_s;
    for _ in 0..10_000 {
        pl.step(0.0, None, dt).unwrap();
        let v = pl.state().v1_m_per_s;
        diss += 0.5 * dt * d * (v_prev * v_prev + v * v);
        v_prev = v;
    }
    let lost = e0 - pl.energy_j();
    let rel = (lost / diss - 1.0).abs();
    let rel_own = (lost / pl.dissipated_energy_j() - 1.0).abs();
    eprintln!("energy lost {lost:.6e} J, ∫dv²dt trapezoid {diss:.6e} J (rel {rel:.1e}), plant account rel {rel_own:.1e}");
    assert!(lost > 0.99 * e0, "2 s at ζ = 0.45 should dissipate nearly all: lost {lost} of {e0}");
    assert!(rel < 1e-4, "trapezoid balance off by {rel}");
    assert!(rel_own < 1e-6, "plant account off by {rel_own}");
}

/// Energy balance E(T) − E(0) = W_in − D for driven, loaded, imposed and frictional cases.
#[test]
fn energy_balance_holds_for_every_load_and_friction() {
    let dt = 2e-4;
    let cases = [
        (
            "clamped+friction",
            SeaParams { effects: SeaEffects { coulomb_friction_n: 15.0, ..SeaEffects::default() }, ..SeaParams::default() },
        ),
        (
            "second_order",
            SeaParams {
                load: SeaLoad::SecondOrder { mass_kg: 3.0, damping_n_s_per_m: 30.0, stiffness_n_per_m: 8e3 },
                ..SeaParams::default()
            },
        ),
        ("imposed", SeaParams { load: SeaLoad::Imposed, ..SeaParams::default() }),
    ];
    for (name, p) in cases {
        let mut pl = plant(p);
        let e0 = pl.energy_j();
        let mut scale: f64 = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let u = 3.0 * (2.0 * std::f64::consts::PI * 3.0 * t).sin();
            let w = 2.0 * std::f64::consts::PI * 1.5;
            let imposed = Some((0.01 * (w * t).sin(), 0.01 * w * (w * t).cos()));
            pl.step(u, imposed, dt).unwrap();
            scale = scale.max(pl.input_work_j().abs()).max(pl.dissipated_energy_j());
        }
        let residual = pl.energy_j() - e0 - (pl.input_work_j() - pl.dissipated_energy_j());
        eprintln!("{name}: residual {residual:.2e} J of scale {scale:.3e} J");
        assert!(scale > 1e-3, "{name}: trivial run");
        assert!(residual.abs() < 1e-6 * scale, "{name}: residual {residual} J");
    }
}

/// Closed form of the clamped damped free response from x1(0) = x0, x1'(0) = 0.
fn closed_form_x1(p: &SeaParams, x0: f64, t: f64) -> f64 {
    let w = p.eigenfrequency_rad_per_s();
    let z = p.damping_ratio();
    let wd = w * (1.0 - z * z).sqrt();
    (-z * w * t).exp() * x0 * ((wd * t).cos() + z * w / wd * (wd * t).sin())
}

/// RK4 global error order ≈ 4: halving dt divides the error at T = 0.5 s by ≈ 16.
#[test]
fn rk4_convergence_order_is_four_against_closed_form() {
    let p = SeaParams::with_spring(SpringSet::Low); // stiffest: largest h ω
    let (x0, t_end) = (1e-3, 0.5);
    let mut errs = Vec::new();
    for n in [125usize, 250, 500, 1000] {
        let dt = t_end / n as f64;
        let mut pl = displaced(p, x0);
        for _ in 0..n {
            pl.step(0.0, None, dt).unwrap();
        }
        errs.push((dt, (pl.state().x1_m - closed_form_x1(&p, x0, t_end)).abs()));
    }
    for w in errs.windows(2) {
        let ratio = w[0].1 / w[1].1;
        let order = ratio.log2();
        eprintln!("dt {:.1e} → {:.1e}: err {:.3e} → {:.3e}, ratio {ratio:.2}, order {order:.3}", w[0].0, w[1].0, w[0].1, w[1].1);
        assert!((order - 4.0).abs() < 0.15, "observed order {order}");
    }
}

/// A constant command settles at x1 = k_m u / c_tot, F_a = k_m u (eq. (1) DC gain K_H = k_m).
#[test]
fn constant_command_settles_at_dc_gain() {
    let p = SeaParams::default();
    let mut pl = plant(p);
    for _ in 0..10_000 {
        pl.step(2.0, None, 2e-4).unwrap();
    }
    let s = pl.state();
    assert!((s.force_n - 120.0).abs() < 1e-6, "F_a = {}", s.force_n);
    assert!((s.spring_deflection_m - 120.0 / p.c_s()).abs() < 1e-10);
    assert!((s.x1_m - s.x2_m - 120.0 / p.cable_stiffness_n_per_m).abs() < 1e-12, "cable stretch");
}

#[test]
fn saturation_clamps_motor_force_to_the_limit() {
    let p = SeaParams::default();
    let mut pl = plant(p);
    pl.step(1e3, None, 2e-4).unwrap();
    assert_eq!(pl.state().motor_force_n, p.motor_force_limit_n);
    pl.step(-1e3, None, 2e-4).unwrap();
    assert_eq!(pl.state().motor_force_n, -p.motor_force_limit_n);
}

fn load_strategy() -> impl Strategy<Value = SeaLoad> {
    prop_oneof![
        Just(SeaLoad::Clamped),
        Just(SeaLoad::Imposed),
        (0.1f64..20.0, 0.0f64..200.0, 0.0f64..5e4).prop_map(|(m, d, c)| SeaLoad::SecondOrder {
            mass_kg: m,
            damping_n_s_per_m: d,
            stiffness_n_per_m: c
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::WithSource("regressions"))), ..ProptestConfig::default() })]

    /// Total: for finite commands and steps in range, the state never becomes NaN/inf, and
    /// the applied motor force never exceeds the saturation limit.
    #[test]
    fn step_never_returns_nan_state_and_motor_force_never_exceeds_limit(
        spring in prop_oneof![Just(SpringSet::High), Just(SpringSet::Medium), Just(SpringSet::Low)],
        load in load_strategy(),
        friction in 0.0f64..40.0,
        damping in 0.0f64..2000.0,
        dt in 1e-5f64..1e-3,
        cmds in proptest::collection::vec(-1e3f64..1e3, 1..50),
        hold in 1usize..40,
        x3_amp in 0.0f64..0.05,
    ) {
        let p = SeaParams {
            damping_n_s_per_m: damping,
            load,
            effects: SeaEffects { coulomb_friction_n: friction, ..SeaEffects::default() },
            ..SeaParams::with_spring(spring)
        };
        let mut pl = SeaPlant::new(p).unwrap();
        let mut k = 0usize;
        for &u in &cmds {
            for _ in 0..hold {
                let t = k as f64 * dt;
                let imposed = Some((x3_amp * (10.0 * t).sin(), 10.0 * x3_amp * (10.0 * t).cos()));
                pl.step(u, imposed, dt).unwrap();
                let s = pl.state();
                prop_assert!([s.x1_m, s.v1_m_per_s, s.x2_m, s.x3_m, s.v3_m_per_s, s.force_n, s.spring_deflection_m].iter().all(|v| v.is_finite()), "{s:?}");
                prop_assert!(s.motor_force_n.abs() <= p.motor_force_limit_n, "{}", s.motor_force_n);
                k += 1;
            }
        }
    }
}
