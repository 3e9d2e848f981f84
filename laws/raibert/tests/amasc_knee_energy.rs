//! The AMASC knee against the linear knee model `½ K_small Δx²` that the Raibert law assumed before
//! `step_with_knee` (issue 6, the Fig. 16 regression): at the bottom of a 1 m/s running stance the
//! pulley pair stores more than the linear model says, and a set-point step adds more. Pure
//! `sim_plant::amasc`; the per-hop closed-loop traces are `examples/hop_diagnostics.rs`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::amasc::AmascParams;

/// `(x3, Δx, set-point step δ)` at three running bottoms (m), from `hop_diagnostics -- fig16`
/// (γ = 0, linear knee model): the states the law saw, not expected values.
const BOTTOMS: [(f64, f64, f64); 3] = [(0.0767, -0.0956, 0.0105), (0.1005, -0.064, 0.0155), (0.0544, -0.1112, 0.0121)];

/// ∫_a^b f by composite Simpson, n (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n).map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
    h / 3.0 * (f(a) + inner + f(b))
}

/// Energy is the integral of the force the plant applies (independent quadrature), the tangent
/// stiffness its derivative; the pair hardens (K_t ≥ K_small over the stroke), so the true energy
/// and the energy a set-point step adds both exceed the linear model's — why the linear law
/// over-inserted with the AMASC.
#[test]
fn amasc_pair_hardens_so_the_linear_knee_model_underestimates_its_energy() {
    let sp = AmascParams::running().cable_spring();
    for (x3, dx, delta) in BOTTOMS {
        let u = |d: f64| sp.pair_energy_j(x3, d) - sp.pair_energy_j(x3, 0.0);
        let f = |d: f64| sp.f_eff_n(x3, d);
        let k0 = sp.k_eff_n_per_m(x3, 0.0);
        // U(Δx) − U(0) = ∫₀^Δx F_eff (F_eff = ∂U/∂Δx).
        let quad = simpson(f, 0.0, dx, 4000);
        assert!((u(dx) - quad).abs() <= 1e-6 * u(dx).abs(), "x3 {x3}: U {} vs ∫F {quad}", u(dx));
        // K_t = ∂F_eff/∂Δx (central difference, h = 1 µm) and K_t ≥ K_small along the stroke.
        let mut k_min = f64::INFINITY;
        for i in 0..=200 {
            let s = (dx - delta) * i as f64 / 200.0;
            let h = 1e-6;
            let fd = (f(s + h) - f(s - h)) / (2.0 * h);
            let kt = sp.k_eff_n_per_m(x3, s);
            assert!((fd - kt).abs() <= 1e-4 * kt.abs().max(1.0), "x3 {x3} Δx {s}: dF/dΔx {fd} vs K_t {kt}");
            k_min = k_min.min(kt);
        }
        assert!(k_min >= k0 * (1.0 - 1e-9), "x3 {x3}: K_t drops to {k_min} < K_small {k0}");
        let (true_u, lin_u) = (u(dx), 0.5 * k0 * dx * dx);
        let true_step = u(dx - delta) - u(dx);
        let lin_step = 0.5 * k0 * ((dx - delta).powi(2) - dx * dx);
        println!(
            "x3 {x3} Δx {dx} δ {delta}: K_small {k0:.0} N/m, K_t {:.0} N/m; U {true_u:.1} J vs linear {lin_u:.1} J; step ΔU {true_step:.2} J vs linear {lin_step:.2} J",
            sp.k_eff_n_per_m(x3, dx)
        );
        assert!(true_u > lin_u && true_step > lin_step, "x3 {x3}: U {true_u}/{lin_u}, step {true_step}/{lin_step}");
    }
}
