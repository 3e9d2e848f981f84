//! Seed 004 §4.1 on the model: a 70 kg body standing on two virtual legs, K_virtual
//! commanded 20 → 5 → 20 kN/m, TBA vs SFA.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::virtual_leg::*;
use virtual_leg::*;

const DT: f64 = 1e-3;

fn laws() -> (TorqueBalance, SurfaceFit) {
    let p = VirtualLegParams::default();
    (TorqueBalance::fit(&p.geometry, &p.vseu).unwrap(), SurfaceFit::fit(&p.geometry, &p.vseu).unwrap())
}

/// Steady-state K_virtual (eq. 2, from foot force and leg length) for a constant command.
fn steady_k(law: StiffnessLaw<'_>, k: f64) -> VirtualLegState {
    let p = VirtualLegParams::default();
    let mut pl = VirtualLegPlant::new_at_rest(p, 0.024).unwrap();
    let s = simulate_virtual_leg(&mut pl, law, &|_| k, 3.0, DT, 1).unwrap();
    s.last().unwrap().state
}

/// Error curves of both algorithms over 5–20 kN/m; both within 10 % below 10 kN/m.
#[test]
fn both_algorithms_track_k_virtual_within_10_percent_below_10_kn_per_m() {
    let (tba, sfa) = laws();
    eprintln!("SFA fitted on {} samples of Ω", sfa.samples);
    eprintln!(" K_des kN/m | TBA K kN/m  err %  | SFA K kN/m  err %");
    let (mut tba_hi, mut sfa_hi) = (0.0f64, 0.0f64);
    for ki in 0..=15 {
        let k = 5e3 + 1e3 * ki as f64;
        let a = steady_k(StiffnessLaw::TorqueBalance(&tba), k);
        let b = steady_k(StiffnessLaw::SurfaceFit(&sfa), k);
        let ea = 100.0 * (a.k_virtual_n_per_m / k - 1.0);
        let eb = 100.0 * (b.k_virtual_n_per_m / k - 1.0);
        eprintln!(
            "   {:5.1}    |  {:6.2}   {:+6.2}  |  {:6.2}   {:+6.2}   (knee {:.1}° / {:.1}°, x_l {:.1} / {:.1} mm)",
            k / 1e3,
            a.k_virtual_n_per_m / 1e3,
            ea,
            b.k_virtual_n_per_m / 1e3,
            eb,
            a.knee_angle_rad.to_degrees(),
            b.knee_angle_rad.to_degrees(),
            a.vseu_length_m * 1e3,
            b.vseu_length_m * 1e3
        );
        if k <= 10e3 {
            assert!(ea.abs() < 10.0, "TBA at {k}: {ea} %");
            assert!(eb.abs() < 10.0, "SFA at {k}: {eb} %");
        }
        if k >= 15e3 {
            tba_hi = tba_hi.max(ea.abs());
            sfa_hi = sfa_hi.max(eb.abs());
        }
        // Standing: the two feet carry the body.
        assert!((2.0 * a.foot_force_n / (70.0 * GRAVITY_M_PER_S2) - 1.0).abs() < 1e-3);
    }
    eprintln!("max |error| 15–20 kN/m: TBA {tba_hi:.2} %, SFA {sfa_hi:.2} %");
}

/// The command profile of §4.1: 20 kN/m, down to 5 kN/m, back to 20 kN/m.
#[test]
fn commanded_20_5_20_profile_is_tracked_by_both_algorithms() {
    let (tba, sfa) = laws();
    let profile = |t: f64| -> f64 {
        match t {
            t if t < 1.0 => 20e3,
            t if t < 4.0 => 20e3 - 15e3 * (t - 1.0) / 3.0,
            t if t < 6.0 => 5e3,
            t if t < 9.0 => 5e3 + 15e3 * (t - 6.0) / 3.0,
            _ => 20e3,
        }
    };
    for (name, law) in [("TBA", StiffnessLaw::TorqueBalance(&tba)), ("SFA", StiffnessLaw::SurfaceFit(&sfa))] {
        let p = VirtualLegParams::default();
        let x0 = tba.x_d_star_m(20e3, 0.45).unwrap();
        let mut pl = VirtualLegPlant::new_at_rest(p, x0).unwrap();
        let s = simulate_virtual_leg(&mut pl, law, &profile, 11.0, DT, 1).unwrap();
        // Quasi-static tracking at the holds and mid-ramps (after 1 s of settling).
        let mut worst_low: f64 = 0.0;
        let mut line = String::new();
        for t in [2.5, 3.5, 5.0, 5.9, 7.0, 8.0, 10.9] {
            let x = &s[(t / DT) as usize];
            let kd = profile(t);
            let e = 100.0 * (x.state.k_virtual_n_per_m / kd - 1.0);
            line += &format!(" t {t}: {:.2}/{:.2} kN/m ({e:+.1} %);", x.state.k_virtual_n_per_m / 1e3, kd / 1e3);
            if kd <= 10e3 {
                worst_low = worst_low.max(e.abs());
            }
            assert!(x.state.vseu_in_range, "{name} t {t}: x_l {}", x.state.vseu_length_m);
        }
        eprintln!("{name}:{line}");
        assert!(worst_low < 10.0, "{name}: {worst_low} %");
    }
}

/// The paper fits Ω up to 60 kN/m (Fig. 8); on this geometry that range costs low-K accuracy.
#[test]
fn sfa_fit_range_trades_low_k_for_high_k_accuracy() {
    let p = VirtualLegParams::default();
    let paper = SurfaceFit::fit_up_to(&p.geometry, &p.vseu, SFA_PAPER_MAX_K_N_PER_M).unwrap();
    let ours = SurfaceFit::fit(&p.geometry, &p.vseu).unwrap();
    let mut line_p = String::new();
    let mut line_o = String::new();
    for k in [5e3, 10e3, 15e3, 20e3] {
        let a = steady_k(StiffnessLaw::SurfaceFit(&paper), k);
        let b = steady_k(StiffnessLaw::SurfaceFit(&ours), k);
        line_p += &format!(" {:.0}: {:+.1} %;", k / 1e3, 100.0 * (a.k_virtual_n_per_m / k - 1.0));
        line_o += &format!(" {:.0}: {:+.1} %;", k / 1e3, 100.0 * (b.k_virtual_n_per_m / k - 1.0));
    }
    eprintln!("SFA fitted to 60 kN/m ({} samples):{line_p}", paper.samples);
    eprintln!("SFA fitted to 30 kN/m ({} samples):{line_o}", ours.samples);
    let e5 = |f: &SurfaceFit| (steady_k(StiffnessLaw::SurfaceFit(f), 5e3).k_virtual_n_per_m / 5e3 - 1.0).abs();
    assert!(e5(&ours) < e5(&paper));
}
