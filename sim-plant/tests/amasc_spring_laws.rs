//! Spring-law invariants of seed 001 §3.1: eq. (1) oddness, the quadratic example, slack cables.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use sim_plant::amasc::{CableSpring, PulleyGeometry, SpringLaw};

fn bench() -> CableSpring {
    CableSpring::new(SpringLaw::default())
}

proptest! {
    /// §3.1: F_eff is odd in Δx for any pretension, for the pulley law (with or without the cubic
    /// plate term) and for the quadratic law.
    #[test]
    fn f_eff_is_odd_in_deflection_for_any_pretension(
        x3 in 0.0f64..0.15,
        dx in -0.15f64..0.15,
        cubic in 0.0f64..1.0e5,
        k in 1.0f64..1.0e5,
    ) {
        let laws = [
            bench(),
            CableSpring { cubic_n_per_m3: cubic, ..bench() },
            CableSpring::new(SpringLaw::Quadratic { k_n_per_m2: k }),
        ];
        for s in laws {
            let (fp, fm) = (s.f_eff_n(x3, dx), s.f_eff_n(x3, -dx));
            prop_assert!((fp + fm).abs() <= 1e-12 * (1.0 + fp.abs()), "F({dx}) = {fp}, F({}) = {fm}", -dx);
            // and K_eff = ∂F_eff/∂Δx is even
            let (kp, km) = (s.k_eff_n_per_m(x3, dx), s.k_eff_n_per_m(x3, -dx));
            prop_assert!((kp - km).abs() <= 1e-12 * (1.0 + kp.abs()));
        }
    }

    /// With F_z = K z², F_eff = 4 K x3 Δx exactly while both cables are taut (|Δx| ≤ x3).
    #[test]
    fn quadratic_law_gives_4_k_x3_dx(k in 1.0f64..1.0e6, x3 in 0.0f64..0.2, frac in -1.0f64..1.0) {
        let dx = frac * x3;
        let s = CableSpring::new(SpringLaw::Quadratic { k_n_per_m2: k });
        let f = s.f_eff_n(x3, dx);
        let exact = 4.0 * k * x3 * dx;
        // rounding of (x3±Δx)² cancels ~K x3² ⇒ scale the tolerance by it
        prop_assert!((f - exact).abs() <= 8.0 * f64::EPSILON * k * (x3 + dx.abs()).powi(2), "{f} vs {exact}");
        let kk = s.k_eff_n_per_m(x3, dx);
        prop_assert!((kk - 4.0 * k * x3).abs() <= 8.0 * f64::EPSILON * k * (x3 + dx.abs()));
    }

    /// For |Δx| > x3 one cable is slack: it carries no force, and F_eff is the taut cable alone.
    #[test]
    fn slack_cable_carries_no_force(x3 in 0.0f64..0.12, extra in 1e-4f64..0.1, positive in any::<bool>()) {
        let s = bench();
        let dx = if positive { x3 + extra } else { -(x3 + extra) };
        let slack_z = x3 - dx.abs();
        prop_assert!(slack_z < 0.0);
        prop_assert_eq!(s.force_n(slack_z), 0.0);
        prop_assert_eq!(s.stiffness_n_per_m(slack_z), 0.0);
        prop_assert_eq!(s.energy_j(slack_z), 0.0);
        let taut = s.force_n(x3 + dx.abs());
        prop_assert!(taut > 0.0);
        prop_assert_eq!(s.f_eff_n(x3, dx), dx.signum() * taut);
        prop_assert_eq!(s.holding_force_n(x3, dx), taut);
    }
}

#[test]
fn quadratic_law_breaks_4_k_x3_dx_once_slack() {
    // Beyond |Δx| = x3 the slack cable stops pulling, so F_eff = K (x3+Δx)², no longer 4 K x3 Δx.
    let k = 1000.0;
    let s = CableSpring::new(SpringLaw::Quadratic { k_n_per_m2: k });
    let (x3, dx) = (0.02, 0.05);
    assert_eq!(s.f_eff_n(x3, dx), k * (x3 + dx) * (x3 + dx));
    assert!((s.f_eff_n(x3, dx) - 4.0 * k * x3 * dx).abs() > 0.5);
}

#[test]
fn pulley_force_derivative_matches_finite_difference_over_the_range() {
    let s = CableSpring { cubic_n_per_m3: 3.0e4, ..bench() };
    let zmax = PulleyGeometry::TABLE_2.max_cable_extension_m();
    let mut worst: f64 = 0.0;
    for i in 1..100 {
        let z = 0.3 * f64::from(i) / 100.0;
        let h = 1e-6;
        let fd = (s.force_n(z + h) - s.force_n(z - h)) / (2.0 * h);
        let an = s.stiffness_n_per_m(z);
        worst = worst.max((fd - an).abs() / an.abs().max(1.0));
    }
    assert!(worst < 1e-6, "worst relative dF/dz mismatch {worst}");
    assert!(zmax > 0.3);
}
