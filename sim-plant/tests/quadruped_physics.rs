//! Physics of the seed 002 quadruped plant with numbers: energy conservation when passive,
//! standing sag from the series spring, servo torque–speed limit, Coulomb friction 0.39,
//! variant stiffness effects, determinism. `-- --nocapture` prints the figures.

use sim_plant::quadruped::*;

const G: f64 = 9.81;

fn plant_at(p: QuadrupedParams, commands: [f64; 8]) -> QuadrupedPlant {
    match QuadrupedPlant::with_state(p, QuadrupedState::standing(&p, &commands)) {
        Ok(q) => q,
        Err(e) => panic!("valid params refused: {e}"),
    }
}

fn hold(commands: [f64; 8]) -> QuadrupedInput {
    QuadrupedInput { joint_commands_rad: commands, external_force_n: [0.0; 2] }
}

fn advance(q: &mut QuadrupedPlant, input: &QuadrupedInput, t: f64) {
    if let Err(e) = q.advance(input, t) {
        panic!("step failed: {e}");
    }
}

/// Servos as pure springs (no saturation, no back-EMF, no D, no friction), no damping anywhere,
/// frictionless ground: a conservative system.
fn passive(variant: LegVariant) -> QuadrupedParams {
    let mut p = QuadrupedParams::with_variant(variant);
    for s in [&mut p.hip_servo, &mut p.knee_servo] {
        s.damping_gain_nm_s_per_rad = 0.0;
        s.stall_torque_nm = 100.0;
        s.no_load_speed_rad_per_s = 1e9; // back-EMF damping τ/ω₀ = 1e-7
        s.static_friction_nm = 0.0;
    }
    p.springs.series_damping_nm_s_per_rad = 0.0;
    p.springs.parallel_damping_nm_s_per_rad = 0.0;
    p.leg.cable_friction_nm = 0.0;
    p.leg.limit_damping_nm_s_per_rad = 0.0;
    p.contact.normal_damping_n_s_per_m = 0.0;
    p.contact.tangential_damping_n_s_per_m = 0.0;
    p.contact.friction_coefficient = 0.0;
    p
}

#[test]
fn passive_drop_conserves_energy() {
    // Semi-implicit Euler is symplectic for the smooth parts; the error comes from the contact
    // and joint-limit switches and shrinks with the step (first order).
    for (variant, dt, bound) in
        [(LegVariant::S1, 1e-4, 0.02), (LegVariant::S2, 1e-4, 0.02), (LegVariant::S3, 1e-4, 0.02), (LegVariant::S1, 2.5e-5, 0.005)]
    {
        let mut p = passive(variant);
        p.time_step_s = dt;
        let cmd = [0.0, 0.0, 0.0, 0.0, -0.5, -0.5, -0.5, -0.5];
        let mut q = plant_at(p, cmd);
        let mut s = *q.state();
        s.body_z_m += 0.02; // 2 cm drop
        s.body_pitch_rate_rad_per_s = 1.0; // and a spin, so pitch and hips are excited
        q.set_state(s);
        // The servo "springs" k_p (θ_cmd − θ)² / 2 are part of the conservative system.
        let servo_energy = |q: &QuadrupedPlant| {
            let th = q.state().joint_positions_rad(&p);
            (0..8)
                .map(|j| {
                    let k = if j < 4 { p.hip_servo.position_gain_nm_per_rad } else { p.knee_servo.position_gain_nm_per_rad };
                    0.5 * k * (cmd[j] - th[j]).powi(2)
                })
                .sum::<f64>()
        };
        let total = |q: &QuadrupedPlant| q.energy().total_j() + servo_energy(q);
        let e0 = total(&q);
        let scale = p.body.mass_kg * G * 0.02;
        let mut worst: f64 = 0.0;
        let mut min_z = f64::INFINITY;
        for _ in 0..1000 {
            advance(&mut q, &hold(cmd), 1e-3);
            worst = worst.max((total(&q) - e0).abs());
            min_z = min_z.min(q.state().body_z_m);
        }
        println!(
            "{variant:?}, dt {dt:e} s: passive 1 s after a 2 cm drop: max |E − E0| = {:.2e} J = {:.3} % of m g h (lowest hip {:.4} m)",
            worst,
            100.0 * worst / scale,
            min_z
        );
        assert!(worst <= bound * scale, "{variant:?} dt {dt}: {worst} J");
    }
}

#[test]
fn standing_sag_matches_the_series_spring() {
    // Hips vertical, knees at 0: each foot carries m g / 4 along the leg, so the series spring
    // deflects δ = (m g / 4) r / k_s and the body sinks r δ + F / k_n below the commanded length.
    let mut heights = Vec::new();
    for variant in LegVariant::ALL {
        let p = QuadrupedParams::with_variant(variant);
        let cmd = [0.0; 8];
        let mut q = plant_at(p, cmd);
        advance(&mut q, &hold(cmd), 2.0);
        let s = *q.state();
        let r = p.leg.length_per_crank_rad_m();
        let f = p.body.mass_kg * G / 4.0;
        let expected_defl = f * r / p.springs.series_stiffness_nm_per_rad;
        for i in 0..4 {
            let defl = s.crank_rad[i] - s.knee_input_rad[i];
            assert!((defl - expected_defl).abs() <= 0.03 * expected_defl, "{variant:?} leg {i}: {defl} vs {expected_defl}");
            assert!((s.foot_force_n[i][1] - f).abs() <= 0.01 * f);
        }
        let z_expected = p.leg.leg_length_m(s.crank_rad[0]) - f / p.contact.normal_stiffness_n_per_m;
        assert!((s.body_z_m - z_expected).abs() < 1e-4, "{} vs {z_expected}", s.body_z_m);
        println!(
            "{variant:?}: standing at knee 0: series deflection {:.4} rad (m g r / 4 k_s = {expected_defl:.4}), hip height {:.4} m, knee servo error {:.4} rad",
            s.crank_rad[0] - s.knee_input_rad[0],
            s.body_z_m,
            -s.knee_input_rad[0] / p.leg.cable_ratio
        );
        heights.push(s.body_z_m);
    }
    // S2's springs are half of S1's: it sags about twice as much.
    let stroke_s1 = 0.09 - 0.0517 * 0.375 - heights[0];
    let stroke_s2 = 0.09 - 0.0517 * 0.375 - heights[1];
    println!("sag below the unloaded leg: S1 {stroke_s1:.4} m, S2 {stroke_s2:.4} m");
    assert!(stroke_s2 > 1.8 * stroke_s1 && stroke_s2 < 2.2 * stroke_s1);
}

#[test]
fn knee_servo_follows_its_torque_speed_line() {
    // Body held in the air (gravity off, feet clear): a 1.5 rad knee step, the pronk span.
    let mut p = QuadrupedParams::with_variant(LegVariant::S3);
    p.gravity_m_per_s2 = 0.0;
    let start = [0.0, 0.0, 0.0, 0.0, -0.5, -0.5, -0.5, -0.5];
    let mut q = plant_at(p, start);
    let mut s = *q.state();
    s.body_z_m += 0.05;
    q.set_state(s);
    let step = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
    let (mut peak, mut t90) = (0.0f64, None);
    let omega0 = p.knee_servo.no_load_speed_rad_per_s;
    for k in 1..=5000 {
        advance(&mut q, &hold(step), 1e-4);
        let w = q.state().joint_velocities_rad_per_s(&p)[4];
        peak = peak.max(w);
        let th = q.state().joint_positions_rad(&p)[4];
        if t90.is_none() && th >= -0.5 + 0.9 * 1.5 {
            t90 = Some(k as f64 * 1e-4);
        }
    }
    let t90 = t90.unwrap_or(f64::INFINITY);
    println!(
        "knee servo 1.5 rad step, unloaded: peak speed {peak:.2} rad/s (no-load {omega0:.2}), 90 % in {t90:.3} s (≥ 1.35/ω₀ = {:.3} s)",
        1.35 / omega0
    );
    assert!(peak <= omega0 && peak >= 0.8 * omega0);
    assert!(t90 >= 1.35 / omega0 && t90 <= 1.6 * 1.35 / omega0);
    // Stall: the servo torque never exceeds τ_stall.
    assert!(q.state().servo_torque_nm.iter().all(|t| t.abs() <= p.knee_servo.stall_torque_nm + 1e-12));
}

#[test]
fn body_slides_only_above_coulomb_limit() {
    let p = QuadrupedParams::with_variant(LegVariant::S1);
    let cmd = [0.0; 8];
    let limit = p.contact.friction_coefficient * p.body.mass_kg * G;
    let mut settled = plant_at(p, cmd);
    advance(&mut settled, &hold(cmd), 1.0);
    for (ratio, slides) in [(0.8, false), (1.5, true)] {
        let mut q = settled.clone();
        let x0 = q.state().body_x_m;
        let push = QuadrupedInput { joint_commands_rad: cmd, external_force_n: [ratio * limit, 0.0] };
        advance(&mut q, &push, 0.3);
        let (x1, v1) = (q.state().body_x_m, q.state().body_vx_m_per_s);
        advance(&mut q, &push, 0.2);
        let (x2, v2) = (q.state().body_x_m, q.state().body_vx_m_per_s);
        let accel = (v2 - v1) / 0.2;
        let expected = (ratio - 1.0) * limit / p.body.mass_kg;
        println!(
            "push {ratio} μ m g = {:.3} N: moved {:.4} m in 0.5 s, acceleration {accel:.3} m/s² (sliding (F − μ m g)/m = {expected:.3})",
            ratio * limit,
            x2 - x0
        );
        if slides {
            assert!((accel - expected).abs() <= 0.1 * expected, "{accel} vs {expected}");
        } else {
            assert!((x2 - x1).abs() < 1e-4, "crept {} m", x2 - x1);
            assert!((x2 - x0).abs() < 0.01);
        }
    }
}

#[test]
fn restart_from_state_is_bit_exact() {
    let p = QuadrupedParams::with_variant(LegVariant::S2);
    let cmd = [0.3, -0.3, -0.3, 0.3, 0.8, 0.0, 0.0, 0.8];
    let mut a = plant_at(p, [0.0; 8]);
    advance(&mut a, &hold(cmd), 0.3);
    let state = *a.state();
    advance(&mut a, &hold(cmd), 0.2);
    let mut b = match QuadrupedPlant::with_state(p, state) {
        Ok(b) => b,
        Err(e) => panic!("{e}"),
    };
    advance(&mut b, &hold(cmd), 0.2);
    assert_eq!(a.state(), b.state());
}

#[test]
fn bad_input_and_params_are_refused() {
    let mut q = plant_at(QuadrupedParams::default(), [0.0; 8]);
    let before = *q.state();
    let mut bad = hold([0.0; 8]);
    bad.joint_commands_rad[5] = f64::NAN;
    assert!(matches!(q.step(&bad), Err(QuadrupedError::NonFiniteInput { index: 5, .. })));
    assert_eq!(*q.state(), before);
    let mut p = QuadrupedParams::default();
    p.contact.friction_coefficient = -0.1;
    assert!(matches!(
        QuadrupedPlant::new(p),
        Err(QuadrupedError::InvalidParams(QuadrupedParamsError::OutOfRange { name: "contact.friction_coefficient", .. }))
    ));
    let mut p = QuadrupedParams::default();
    p.knee_servo.stall_torque_nm = f64::INFINITY;
    assert!(matches!(
        QuadrupedPlant::new(p),
        Err(QuadrupedError::InvalidParams(QuadrupedParamsError::OutOfRange { name: "knee_servo.stall_torque_nm", .. }))
    ));
}
