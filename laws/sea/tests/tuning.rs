//! Ziegler–Nichols ultimate cycle on the model (seed 003 §4.3.2), checked against the
//! eigenvalues of the exact zero-order-hold discretisation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Matrix3, Vector2};
use sea_control::{ultimate_cycle, MEDIUM_SPRING_ULTIMATE_CYCLE};
use sim_plant::{SeaParams, SpringSet};

/// Spectral radius and dominant-pole angle of the P loop x_{k+1} = (Φ − Γ K_p (c_tot/c_s) k_m [1 0]) x_k,
/// with Φ, Γ from the matrix exponential of [[A, B], [0, 0]] Δt (exact ZOH).
fn discrete_p_loop(p: &SeaParams, kp: f64, dt: f64) -> (f64, f64) {
    let (m, d, c) = (p.mass_kg, p.damping_n_s_per_m, p.c_tot());
    #[rustfmt::skip]
    let aug = Matrix3::new(
        0.0, 1.0, 0.0,
        -c / m, -d / m, 1.0 / m,
        0.0, 0.0, 0.0,
    ) * dt;
    let e = aug.exp();
    let phi = e.fixed_view::<2, 2>(0, 0).into_owned();
    let gamma: Vector2<f64> = e.fixed_view::<2, 1>(0, 2).into_owned();
    let k_row = nalgebra::RowVector2::new(kp * p.motor_gain_n_per_v * c / p.c_s(), 0.0);
    let acl = phi - gamma * k_row;
    let eig = acl.complex_eigenvalues();
    let dom = eig.iter().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap();
    (dom.norm(), dom.arg().abs())
}

#[test]
fn ultimate_cycle_matches_discrete_eigenvalues_and_documented_constant() {
    let dt = 1e-3;
    for s in SpringSet::ALL {
        let p = SeaParams::with_spring(s);
        let uc = ultimate_cycle(&p, dt, 5).unwrap();
        // Eigenvalue check: bisection on spectral radius = 1.
        let (mut lo, mut hi) = (0.0, 10.0 * uc.ku_v_per_m);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if discrete_p_loop(&p, mid, dt).0 > 1.0 {
                hi = mid
            } else {
                lo = mid
            }
        }
        let ku_eig = 0.5 * (lo + hi);
        let (_, angle) = discrete_p_loop(&p, ku_eig, dt);
        let tu_eig = 2.0 * std::f64::consts::PI / angle * dt;
        eprintln!(
            "{s:?}: K_u = {:.1} V/m ({:.4} V/N), T_u = {:.3} ms (f_u = {:.1} Hz); eigenvalues: K_u = {:.1} V/m, T_u = {:.3} ms",
            uc.ku_v_per_m,
            uc.ku_v_per_m / p.c_s(),
            uc.tu_s * 1e3,
            1.0 / uc.tu_s,
            ku_eig,
            tu_eig * 1e3
        );
        assert!((uc.ku_v_per_m / ku_eig - 1.0).abs() < 0.01, "{s:?}: K_u {} vs {ku_eig}", uc.ku_v_per_m);
        assert!((uc.tu_s / tu_eig - 1.0).abs() < 0.01, "{s:?}: T_u {} vs {tu_eig}", uc.tu_s);
        if s == SpringSet::Medium {
            let c = MEDIUM_SPRING_ULTIMATE_CYCLE;
            assert!((c.ku_v_per_m / uc.ku_v_per_m - 1.0).abs() < 1e-3, "documented K_u {} vs {}", c.ku_v_per_m, uc.ku_v_per_m);
            assert!((c.tu_s / uc.tu_s - 1.0).abs() < 1e-3, "documented T_u {} vs {}", c.tu_s, uc.tu_s);
        }
    }
}
