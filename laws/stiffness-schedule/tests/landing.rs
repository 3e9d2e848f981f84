//! Landing (seed 004 §4.2) on the pure model: the phase profile (touchdown 10 kN/m → ramp →
//! 20 kN/m, started by contact) against a position-controlled leg.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::virtual_leg::{VirtualLegParams, VirtualLegPlant};
use stiffness_schedule::phase::{PhaseProfile, PhaseProfileParams};
use virtual_leg::{StiffnessLaw, TorqueBalance};

fn run(p: VirtualLegParams, controlled: bool, x0: f64, clearance: f64) -> Vec<(f64, f64, f64, f64)> {
    let tba = TorqueBalance::fit(&p.geometry, &p.vseu).unwrap();
    let mut pl = VirtualLegPlant::new_dropped(p, x0, clearance).unwrap();
    let mut prof = PhaseProfile::default();
    let pp = PhaseProfileParams::default();
    let mut out = Vec::new();
    let mut xd = x0;
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let s = pl.state().unwrap();
        if controlled {
            let kk = prof.step(&pp, t, s.ground_force_n).stiffness_n_per_m;
            if let Ok(x) = StiffnessLaw::TorqueBalance(&tba).x_d_star_m(kk, &s) {
                xd = x;
            }
        }
        out.push((t, s.ground_force_n, s.hip_height_m, s.actuator_m));
        for _ in 0..5 {
            pl.step(xd, 2e-4).unwrap();
        }
    }
    out
}

/// Seed 004 §4.2 / Fig. 14 on the model (the stack run is `tendon experiment virtual_leg_landing`):
/// dropped 3 cm onto both legs, the phase-profiled TBA leg has a lower peak GRF and a lower peak
/// dGRF/dt than the leg whose actuator is held at x_d = 0.04 m (stiff passive leg).
#[test]
fn phase_profile_landing_has_lower_grf_peak_and_rate_than_position_control() {
    let p = VirtualLegParams::default();
    let stats = |r: &[(f64, f64, f64, f64)]| {
        let peak = r.iter().map(|x| x.1).fold(0.0, f64::max);
        let rate = r.windows(2).map(|w| (w[1].1 - w[0].1) / 1e-3).fold(0.0, f64::max);
        (peak, rate, r.last().map_or(f64::NAN, |x| x.1))
    };
    let (pk_pos, rt_pos, end_pos) = stats(&run(p, false, 0.04, 0.03));
    let (pk_var, rt_var, end_var) = stats(&run(p, true, 0.03, 0.03));
    eprintln!(
        "position x_d 0.04: peak GRF {pk_pos:.0} N, max dGRF/dt {rt_pos:.0} N/s; TBA + phase profile: {pk_var:.0} N, {rt_var:.0} N/s"
    );
    let w = p.body_mass_kg * 9.81;
    assert!((end_pos - w).abs() < 0.02 * w && (end_var - w).abs() < 0.02 * w, "both end standing: {end_pos} / {end_var} N");
    assert!(pk_var < 0.9 * pk_pos, "peak GRF {pk_var} vs {pk_pos}");
    assert!(rt_var < 0.9 * rt_pos, "dGRF/dt {rt_var} vs {rt_pos}");
}
