//! Seed 004 virtual leg: Appendix 1/2 kinematics, VSEU, static stance of a 70 kg body.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::virtual_leg::*;

fn deg(d: f64) -> f64 {
    d.to_radians()
}

/// x_d that makes a virtual spring K hold the body at rest (bisection on T_sea = T_des).
fn x_d_for(p: &VirtualLegParams, k: f64) -> (f64, f64, f64) {
    let g = &p.geometry;
    let f = p.body_mass_kg * GRAVITY_M_PER_S2 / p.legs as f64;
    let l = g.rest_leg_length_m() - f / k;
    let a = g.knee_angle_for_leg_length_rad(l).unwrap();
    let t_des = g.desired_torque_n_m(a, k);
    let (mut lo, mut hi) = (0.0, g.actuator_stroke_m);
    let h = |x: f64| g.sea_torque_n_m(&p.vseu, a, x).unwrap() - t_des;
    assert!(h(lo).signum() != h(hi).signum(), "K {k}: T_sea − T_des {} .. {}", h(lo), h(hi));
    for _ in 0..80 {
        let m = 0.5 * (lo + hi);
        if h(m).signum() == h(lo).signum() {
            lo = m;
        } else {
            hi = m;
        }
    }
    let xd = 0.5 * (lo + hi);
    (xd, a, g.vseu_length_m(a, xd).unwrap())
}

/// The chosen link lengths keep the stance of K = 5–20 kN/m inside the VSEU's 310–380 mm,
/// the actuator stroke and Table 1's knee range.
#[test]
fn chosen_geometry_covers_5_to_20_kn_per_m_inside_table2_ranges() {
    let p = VirtualLegParams::default();
    for k in [5e3, 7.5e3, 10e3, 15e3, 20e3] {
        let (xd, a, xl) = x_d_for(&p, k);
        eprintln!(
            "K {:>5.1} kN/m: knee {:.1}°, x_d {:.1} mm, x_l {:.1} mm, F_sea {:.0} N",
            k / 1e3,
            a.to_degrees(),
            xd * 1e3,
            xl * 1e3,
            p.vseu.force_n(xl)
        );
        assert!(p.vseu.in_range(xl));
        assert!(a > deg(10.0) && a < deg(80.0));
    }
}

/// Appendix 2 inverts Appendix 1: α(x_l(α, x_d), x_d) = α over the knee and stroke range.
#[test]
fn appendix_2_inverts_appendix_1() {
    let g = KneeGeometry::default();
    let mut worst: f64 = 0.0;
    for ai in 0..=10 {
        for xi in 0..=6 {
            let a = deg(10.0 + 5.0 * ai as f64);
            let xd = 0.01 * xi as f64;
            let xl = g.vseu_length_m(a, xd).unwrap();
            worst = worst.max((g.knee_angle_rad(xl, xd).unwrap() - a).abs());
        }
    }
    assert!(worst < 1e-12, "{worst}");
}

/// Eq. (3) is virtual work: T_sea = F_sea · (−∂x_l/∂α) and T_des = F · (−∂l/∂α).
#[test]
fn knee_torques_equal_the_virtual_work_of_the_forces() {
    let g = KneeGeometry::default();
    let v = Vseu::default();
    let h = 1e-6;
    for a in [15.0, 30.0, 45.0, 60.0].map(deg) {
        let xd = 0.025;
        let dxl = (g.vseu_length_m(a + h, xd).unwrap() - g.vseu_length_m(a - h, xd).unwrap()) / (2.0 * h);
        let xl = g.vseu_length_m(a, xd).unwrap();
        let t = g.sea_torque_n_m(&v, a, xd).unwrap();
        assert!((t - v.force_n(xl) * -dxl).abs() < 1e-6 * t.abs().max(1.0), "{t} vs {}", v.force_n(xl) * -dxl);
        let dl = (g.leg_length_m(a + h) - g.leg_length_m(a - h)) / (2.0 * h);
        let f = 300.0;
        assert!((f * g.shank_m * (0.5 * a).sin() - f * -dl).abs() < 1e-6);
    }
}

#[test]
fn vseu_is_asymmetric_35_and_100_n_per_mm() {
    let v = Vseu::default();
    assert!((v.force_n(0.335) - 350.0).abs() < 1e-9);
    assert!((v.force_n(0.355) + 1000.0).abs() < 1e-9);
    for f in [-800.0, 0.0, 500.0] {
        assert!((v.force_n(v.length_for_force_m(f)) - f).abs() < 1e-9);
    }
    assert!(v.in_range(0.31) && v.in_range(0.38) && !v.in_range(0.305));
}

/// A 70 kg body on two legs at fixed x_d settles where 2 F_virtual = m g and the knee
/// torques balance (T_sea = F GI sin ε), from 2 cm above that height.
#[test]
fn seventy_kg_body_stands_in_static_equilibrium() {
    let p = VirtualLegParams::default();
    let xd = 0.0243;
    let mut pl = VirtualLegPlant::new_at_rest(p, xd).unwrap();
    let s0 = pl.state().unwrap();
    let w = p.body_mass_kg * GRAVITY_M_PER_S2;
    eprintln!(
        "x_d {xd} m: hip {:.4} m, knee {:.2}°, x_l {:.2} mm, F_sea {:.1} N, 2F {:.3} N vs m g {w:.3} N, K_virtual {:.0} N/m",
        s0.hip_height_m,
        s0.knee_angle_rad.to_degrees(),
        s0.vseu_length_m * 1e3,
        s0.vseu_force_n,
        2.0 * s0.foot_force_n,
        s0.k_virtual_n_per_m
    );
    assert!((2.0 * s0.foot_force_n / w - 1.0).abs() < 1e-9);
    let g = &p.geometry;
    let t_sea = g.sea_torque_n_m(&p.vseu, s0.knee_angle_rad, xd).unwrap();
    let t_des = s0.foot_force_n * g.shank_m * (0.5 * s0.knee_angle_rad).sin();
    assert!((t_sea - t_des).abs() < 1e-9 * t_sea);
    // Disturb: drive the actuator 10 mm out for 0.5 s (the body rises), then back; the body
    // must settle to the same equilibrium.
    for _ in 0..500 {
        pl.step(xd + 0.01, 1e-3).unwrap();
    }
    let moved = pl.state().unwrap().hip_height_m - s0.hip_height_m;
    for _ in 0..3000 {
        pl.step(xd, 1e-3).unwrap();
    }
    let s1 = pl.state().unwrap();
    eprintln!("excursion moved the hip {:.2} mm", moved * 1e3);
    assert!(moved.abs() > 1e-3);
    eprintln!(
        "after a 0.5 s actuator excursion: hip {:.6} m (rest {:.6}), v {:.2e} m/s",
        s1.hip_height_m, s0.hip_height_m, s1.hip_velocity_m_per_s
    );
    assert!((s1.hip_height_m - s0.hip_height_m).abs() < 1e-5);
    assert!((2.0 * s1.foot_force_n / w - 1.0).abs() < 1e-3);
}

/// Seed 004 §4.2 drop: no ground force in flight (free fall, touchdown at sqrt(2 c / g)), then the
/// legs carry the body (GRF → m g).
#[test]
fn dropped_body_falls_freely_then_lands_on_the_legs() {
    let p = VirtualLegParams::default();
    let (xd, c) = (0.03, 0.03);
    let mut pl = VirtualLegPlant::new_dropped(p, xd, c).unwrap();
    let free = p.geometry.free_leg_length_m(&p.vseu, xd).unwrap();
    assert!((pl.state().unwrap().hip_height_m - (free + c)).abs() < 1e-12);
    let dt = 2e-4;
    let mut touchdown = None;
    for k in 0..10_000 {
        let s = pl.state().unwrap();
        if touchdown.is_none() {
            if s.in_contact {
                touchdown = Some(k as f64 * dt);
            } else {
                assert_eq!(s.ground_force_n, 0.0);
                assert_eq!(s.vseu_length_m, p.vseu.rest_length_m);
            }
        }
        pl.step(xd, dt).unwrap();
    }
    let t_td = touchdown.unwrap();
    let expect = (2.0 * c / 9.81).sqrt();
    assert!((t_td - expect).abs() < 2.0 * dt, "touchdown at {t_td} s, free fall predicts {expect} s");
    let s = pl.state().unwrap();
    let w = p.body_mass_kg * 9.81;
    assert!((s.ground_force_n - w).abs() < 0.01 * w, "GRF {} N vs m g {w} N", s.ground_force_n);
    assert!(s.in_contact && s.vseu_in_range);
}
