//! Dynamics of the rotational AMASC model (seed 001 Fig. 4(a), Table 3).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use sim_plant::amasc::{AmascError, AmascInput, AmascParams, AmascPlant, AmascState, PlantMode, ThreeTermFit};

fn undamped() -> AmascParams {
    AmascParams { motor_damping_n_m_s_per_rad: 0.0, leg_damping_n_m_s_per_rad: 0.0, ..AmascParams::default() }
}

/// Energy drift over 10 s of free oscillation, Full mode, B1 = B2 = 0, no effects.
fn energy_drift(params: AmascParams, dt_s: f64, x3_m: f64, leg_angle_rad: f64) -> (f64, f64) {
    let mut plant = AmascPlant::new(params).unwrap();
    plant.set_state(AmascState { leg_angle_rad, pretension_m: x3_m, ..AmascState::default() }).unwrap();
    let e0 = plant.energy_j();
    let input = AmascInput { pretension_command_m: x3_m, ..AmascInput::default() };
    let steps = (10.0 / dt_s).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        plant.step(&input, dt_s).unwrap();
        worst = worst.max((plant.energy_j() - e0).abs() / e0);
    }
    (e0, worst)
}

#[test]
fn energy_is_conserved_to_1e6_over_10_s_without_damping() {
    // dt = 1 ms: the fastest mode is ≈ 10 rad/s (M1 = 59.6 kg, M2 = 8.5 kg, K_eff ≈ 770 N/m), ω dt = 0.01.
    let (e0, drift) = energy_drift(undamped(), 1e-3, 0.06, 0.2);
    println!("bench springs: E0 = {e0:.6} J, max relative drift over 10 s = {drift:.3e} (dt = 1 ms)");
    assert!(e0 > 0.1, "initial deflection must store energy: {e0}");
    assert!(drift < 1e-6, "relative energy drift {drift}");
    // Running springs (10×, ω ≈ 32 rad/s): still 1e-6 at dt = 1 ms.
    let mut run = AmascParams::running();
    run.motor_damping_n_m_s_per_rad = 0.0;
    run.leg_damping_n_m_s_per_rad = 0.0;
    let (e0, drift) = energy_drift(run, 1e-3, 0.06, 0.2);
    println!("running springs: E0 = {e0:.6} J, max relative drift = {drift:.3e} (dt = 1 ms)");
    assert!(drift < 1e-6, "relative energy drift {drift}");
}

#[test]
fn energy_drift_shows_rk4_order() {
    // RK4: halving dt cuts the drift by ~2⁴ (a check that the test above can fail for a bad integrator).
    let (_, d1) = energy_drift(undamped(), 8e-3, 0.06, 0.2);
    let (_, d2) = energy_drift(undamped(), 4e-3, 0.06, 0.2);
    println!("drift dt=8ms {d1:.3e}, dt=4ms {d2:.3e}, ratio {:.1}", d1 / d2);
    assert!(d1 / d2 > 10.0, "ratio {}", d1 / d2);
}

#[test]
fn damping_removes_energy_at_the_viscous_rate() {
    // With B1, B2 on, dE/dt = −B1 ω1² − B2 ω2² exactly; compare over 2 s.
    let p = AmascParams::default();
    let mut plant = AmascPlant::new(p).unwrap();
    plant.set_state(AmascState { leg_angle_rad: 0.2, pretension_m: 0.06, ..AmascState::default() }).unwrap();
    let input = AmascInput { pretension_command_m: 0.06, ..AmascInput::default() };
    let dt = 1e-3;
    let e0 = plant.energy_j();
    let mut dissipated = 0.0;
    let power = |s: &AmascState| {
        p.motor_damping_n_m_s_per_rad * s.motor_velocity_rad_per_s.powi(2) + p.leg_damping_n_m_s_per_rad * s.leg_velocity_rad_per_s.powi(2)
    };
    for _ in 0..2000 {
        let before = power(plant.state());
        plant.step(&input, dt).unwrap();
        dissipated += 0.5 * dt * (before + power(plant.state()));
    }
    let e1 = plant.energy_j();
    println!("E0 {e0:.5} J, E1 {e1:.5} J, ∫P dt {dissipated:.5} J");
    assert!(((e0 - e1) - dissipated).abs() < 1e-4 * e0);
}

/// Steady-state amplitude ratio |x2| / |x1| at `freq_hz`, Bench mode, x1 amplitude 1 mm.
fn bench_gain(x3_m: f64, freq_hz: f64) -> f64 {
    let params = AmascParams { mode: PlantMode::Bench, ..AmascParams::default() };
    let (r1, r2) = (params.motor_radius_m, params.leg_radius_m);
    let mut plant = AmascPlant::new(params).unwrap();
    plant.set_state(AmascState { pretension_m: x3_m, ..AmascState::default() }).unwrap();
    let w = std::f64::consts::TAU * freq_hz;
    let amp_rad = 0.001 / r1;
    let dt = 1e-3;
    let period = 1.0 / freq_hz;
    let settle = (6.0 / period).ceil() * period; // ≥ 6 s: decay time 1/(ζ ω) < 0.7 s
    let measure = (10.0 * period).max(4.0 * period);
    let n_settle = (settle / dt).round() as usize;
    let n_meas = (measure / dt).round() as usize;
    let (mut s, mut c) = (0.0, 0.0);
    for i in 0..n_settle + n_meas {
        let t = i as f64 * dt;
        let input = AmascInput {
            motor_angle_rad: amp_rad * (w * t).sin(),
            motor_velocity_rad_per_s: amp_rad * w * (w * t).cos(),
            pretension_command_m: x3_m,
            ..AmascInput::default()
        };
        plant.step(&input, dt).unwrap();
        if i >= n_settle {
            let t1 = t + dt;
            let x2 = plant.state().leg_angle_rad * r2;
            s += x2 * (w * t1).sin();
            c += x2 * (w * t1).cos();
        }
    }
    let n = n_meas as f64;
    2.0 * (s * s + c * c).sqrt() / n / 0.001
}

#[test]
fn bench_leg_resonance_is_sqrt_keff_over_m2() {
    // Linearised leg: M2 x2'' + (B2/r2²) x2' + K_eff (x2 − x1) = 0 with M2 = J2/r2²,
    // ω_n = sqrt(K_eff r2² / J2); |x2/x1| peaks at ω_n sqrt(1 − 2ζ²), ζ = B2/r2² / (2 sqrt(K_eff M2)).
    let p = AmascParams::default();
    let spring = p.cable_spring();
    let m2 = p.leg_mass_kg();
    let b = p.leg_damping_n_m_s_per_rad / p.leg_radius_m.powi(2);
    // At x3 = 0.06 m, ζ = 0.235 puts the damped peak 5.7% below ω_n: there only the damped-peak check
    // applies; the 5% claim of Fig. 13(b) is checked at the three higher pretensions.
    for x3 in [0.06, 0.08, 0.10, 0.12] {
        let k = spring.k_eff_n_per_m(x3, 0.0);
        let wn = (k * p.leg_radius_m.powi(2) / p.leg_inertia_kg_m2).sqrt();
        let fn_hz = wn / std::f64::consts::TAU;
        let zeta = b / (2.0 * (k * m2).sqrt());
        let f_peak_lin = fn_hz * (1.0 - 2.0 * zeta * zeta).sqrt();
        // sweep 0.80 … 1.10 f_n in 2% steps, parabolic interpolation around the maximum
        let fs: Vec<f64> = (0..16).map(|i| fn_hz * (0.80 + 0.02 * f64::from(i))).collect();
        let gains: Vec<f64> = fs.iter().map(|&f| bench_gain(x3, f)).collect();
        let (imax, _) = gains.iter().enumerate().fold((0, 0.0), |a, (i, &g)| if g > a.1 { (i, g) } else { a });
        assert!(imax > 0 && imax < fs.len() - 1, "peak at the sweep edge: {gains:?}");
        let (g0, g1, g2) = (gains[imax - 1], gains[imax], gains[imax + 1]);
        let shift = 0.5 * (g0 - g2) / (g0 - 2.0 * g1 + g2);
        let f_peak = fs[imax] + shift * (fs[1] - fs[0]);
        let err_n = (f_peak - fn_hz).abs() / fn_hz;
        let err_lin = (f_peak - f_peak_lin).abs() / f_peak_lin;
        println!(
            "x3 = {x3} m: K_eff = {k:.1} N/m, sqrt(K r2²/J2) = {fn_hz:.4} Hz, ζ = {zeta:.3}, damped peak {f_peak_lin:.4} Hz, \
             simulated peak {f_peak:.4} Hz (gain {g1:.2}); error vs ω_n {:.2}%, vs damped {:.2}%",
            100.0 * err_n,
            100.0 * err_lin
        );
        assert!(x3 < 0.07 || err_n < 0.05, "peak {f_peak} Hz vs sqrt(K_eff/M2) {fn_hz} Hz");
        assert!(err_lin < 0.01, "peak {f_peak} Hz vs linear damped peak {f_peak_lin} Hz");
        // peak gain of the linear model, 1 / (2ζ sqrt(1−ζ²))
        let g_lin = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        assert!((g1 - g_lin).abs() / g_lin < 0.03, "peak gain {g1} vs {g_lin}");
    }
}

#[test]
fn linear_mode_matches_full_mode_for_small_deflections() {
    // Fig. 4(b) vs 4(a): same free response to 5% when Δx ≪ x3 and the Linear K_eff equals the
    // tangent stiffness of the pulley law at that x3 (the default 3-term fit is a secant over ±6 cm
    // and is ~10% stiffer at x3 = 0.09 m, so it is not used here).
    let run = |mode| {
        let mut plant = AmascPlant::new(AmascParams { mode, ..AmascParams::default() }).unwrap();
        plant.set_state(AmascState { leg_angle_rad: 0.01, pretension_m: 0.09, ..AmascState::default() }).unwrap();
        let input = AmascInput { pretension_command_m: 0.09, ..AmascInput::default() };
        let mut peak: f64 = 0.0;
        let mut trace = vec![];
        for _ in 0..1500 {
            plant.step(&input, 1e-3).unwrap();
            trace.push(plant.state().leg_angle_rad);
            peak = peak.max(plant.state().leg_angle_rad.abs());
        }
        (trace, peak)
    };
    let (full, _) = run(PlantMode::Full);
    let k = AmascParams::default().cable_spring().k_eff_n_per_m(0.09, 0.0);
    let k_eff = ThreeTermFit { a0_n_per_m: k, a1_n_per_m2: 0.0, a2_n_per_m3: 0.0 };
    let (lin, peak) = run(PlantMode::Linear { k_eff });
    let worst = full.iter().zip(&lin).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("max |θ2 full − θ2 linear| = {worst:.2e} rad over 1.5 s (peak {peak:.3} rad)");
    assert!(worst < 0.05 * peak, "{worst}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The pretension actuator never leaves its range and never moves faster than its rate limit;
    /// an out-of-range command is refused and leaves the state untouched.
    #[test]
    fn pretension_respects_range_and_rate_limit(
        commands in prop::collection::vec((-0.05f64..0.2, 1e-4f64..0.05), 1..40),
        rate in 0.01f64..1.0,
    ) {
        let params = AmascParams { pretension_rate_limit_m_per_s: rate, ..AmascParams::default() };
        let [min_m, max_m] = params.pretension_range_m;
        let mut plant = AmascPlant::new(params).unwrap();
        for (cmd, dt) in commands {
            let before = *plant.state();
            let input = AmascInput { pretension_command_m: cmd, ..AmascInput::default() };
            match plant.step(&input, dt) {
                Ok(()) => {
                    let x3 = plant.state().pretension_m;
                    prop_assert!((min_m..=max_m).contains(&x3), "x3 {x3}");
                    let moved = (x3 - before.pretension_m).abs();
                    prop_assert!(moved <= rate * dt * (1.0 + 1e-12), "moved {moved} > {}", rate * dt);
                    // it moves at full rate until the command is reached
                    let want = (cmd - before.pretension_m).abs();
                    prop_assert!((moved - want.min(rate * dt)).abs() < 1e-12);
                    prop_assert!(plant.state().pretension_velocity_m_per_s.abs() <= rate * (1.0 + 1e-12));
                }
                Err(AmascError::PretensionOutOfRange { requested_m, .. }) => {
                    prop_assert!(!(min_m..=max_m).contains(&cmd));
                    prop_assert_eq!(requested_m, cmd);
                    prop_assert_eq!(*plant.state(), before);
                }
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }
    }
}

/// Quasi-static Bench cycle with the leg on a stiff load cell: force at Δx ≈ 0 on the way up and
/// on the way down, N.
fn load_cell_loop_width_n(params: AmascParams, x3_m: f64) -> f64 {
    let (r1, r2) = (params.motor_radius_m, params.leg_radius_m);
    let mut plant = AmascPlant::new(AmascParams { mode: PlantMode::Bench, ..params }).unwrap();
    plant.set_state(AmascState { pretension_m: x3_m, ..AmascState::default() }).unwrap();
    // load cell: 1e5 N/m at x2, critically damped against M2 = 8.5 kg
    let k_rot = 1.0e5 * r2 * r2;
    let c_rot = 2.0 * (1.0e5 * plant.params().leg_mass_kg()).sqrt() * r2 * r2;
    let (amp_m, speed) = (0.04, 0.02); // x1 triangle ±4 cm at 2 cm/s, period 8 s
    let dt = 1e-3;
    let period = 4.0 * amp_m / speed;
    let (mut up, mut down) = (f64::NAN, f64::NAN);
    let mut last_x1: f64 = 0.0;
    for i in 0..(2.6 * period / dt) as usize {
        let t = i as f64 * dt;
        let ph = (t / period).fract();
        // triangle starting at 0 going up
        let (x1, v1) = if ph < 0.25 {
            (speed * ph * period, speed)
        } else if ph < 0.75 {
            (amp_m - speed * (ph - 0.25) * period, -speed)
        } else {
            (-amp_m + speed * (ph - 0.75) * period, speed)
        };
        let s = *plant.state();
        let tau = -k_rot * s.leg_angle_rad - c_rot * s.leg_velocity_rad_per_s;
        let input = AmascInput {
            motor_angle_rad: x1 / r1,
            motor_velocity_rad_per_s: v1 / r1,
            pretension_command_m: x3_m,
            external_torque_n_m: tau,
            ..AmascInput::default()
        };
        plant.step(&input, dt).unwrap();
        // second cycle only, zero crossings of x1
        if t > period {
            // load-cell force: spring and damper of the cell
            let s = plant.state();
            let f = (k_rot * s.leg_angle_rad + c_rot * s.leg_velocity_rad_per_s) / r2;
            if last_x1 < 0.0 && x1 >= 0.0 {
                up = f;
            }
            if last_x1 > 0.0 && x1 <= 0.0 {
                down = f;
            }
        }
        last_x1 = x1;
    }
    (up - down).abs()
}

#[test]
fn pretension_friction_gives_the_fig11_loop_width() {
    // Default c = 75 N/m: loop width 2 c x3 = 18 N = 10% of 180 N at x3 = 0.12 m; 9 N at 0.06 m.
    let mut p = AmascParams::default();
    p.effects.pretension_friction.enabled = true;
    for (x3, want) in [(0.06, 9.0), (0.12, 18.0)] {
        let w = load_cell_loop_width_n(p, x3);
        let off = load_cell_loop_width_n(AmascParams::default(), x3);
        println!("x3 = {x3} m: loop width with pretension friction {w:.3} N (2 c x3 = {want} N), without {off:.3} N");
        // B2 adds a little viscous width (the leg creeps ~0.2 mm/s on the load cell)
        assert!((w - want).abs() < 0.02 * want, "{w} vs {want}");
        assert!(off < 0.2, "{off}");
    }
}

/// LegImposed (Fig. 14 test rig): the leg follows the input exactly (linear within a step) and the
/// motor feels `+r1 F_eff`; energy flows only through the imposed leg.
#[test]
fn leg_imposed_mode_moves_the_leg_as_commanded() {
    let params = AmascParams { mode: PlantMode::LegImposed, ..AmascParams::default() };
    let mut plant = AmascPlant::new(params).unwrap();
    plant.set_state(AmascState { pretension_m: 0.08, ..AmascState::default() }).unwrap();
    let dt = 2e-4;
    let (th, w) = (0.05, 0.3);
    let input = AmascInput { leg_angle_rad: th, leg_velocity_rad_per_s: w, pretension_command_m: 0.08, ..AmascInput::default() };
    plant.step(&input, dt).unwrap();
    let s = *plant.state();
    assert!((s.leg_angle_rad - (th + w * dt)).abs() < 1e-15, "{}", s.leg_angle_rad);
    assert!((s.leg_velocity_rad_per_s - w).abs() < 1e-15);
    // Motor starts at rest: ω1 ≈ r1 F_eff dt / J1 (F_eff ≈ K_eff Δx, Δx = r2 θ2).
    let p = plant.params();
    let f = plant.cable_spring().f_eff_n(0.08, th * p.leg_radius_m);
    let expect = p.motor_radius_m * f / p.motor_inertia_kg_m2 * dt;
    assert!((s.motor_velocity_rad_per_s / expect - 1.0).abs() < 0.02, "{} vs {expect}", s.motor_velocity_rad_per_s);
}
