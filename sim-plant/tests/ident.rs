//! Identification of the SEA plant from simulated multisine data (seed 003 §4.1, §5.1,
//! Tables 2 and 3): crest-optimised multisine → clamped plant (RK4, 5 kHz) → F_a sampled at
//! 1 kHz → H1 FRF → LM fit of eq. (1).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use sim_plant::ident::*;
use sim_plant::{SeaEffects, SeaParams, SeaPlant, SpringSet};

const FS: f64 = 1000.0;
const SUB: usize = 5;

/// Drive the clamped plant with `periods` periods of `ms` (ZOH at FS), return (u, F_a) of
/// all but the first period.
fn run(p: SeaParams, ms: &Multisine, periods: usize) -> (Vec<f64>, Vec<f64>) {
    let mut pl = SeaPlant::new(p).unwrap();
    let n = ms.samples.len();
    let (mut u, mut y) = (Vec::new(), Vec::new());
    for k in 0..periods * n {
        let uk = ms.at(k);
        if k >= n {
            u.push(uk);
            y.push(pl.state().force_n);
        }
        for _ in 0..SUB {
            pl.step(uk, None, 1.0 / FS / SUB as f64).unwrap();
        }
    }
    (u, y)
}

/// Identify (FRF fit; the measured output is at the sample instant, the ZOH adds half a
/// sample of delay, which is given to the fit as known).
fn identify(p: SeaParams, rms_v: f64) -> (FitReport, f64, f64) {
    let ms = multisine(&MultisineSpec::band_0p1_to_20_hz(rms_v)).unwrap();
    let (u, y) = run(p, &ms, 4);
    let frf = frf_h1(&u, &y, FS, ms.samples.len(), 0, Window::Rectangular, Some(&ms.excited_bins)).unwrap();
    let fit = fit_second_order_frf(&frf, 0.0, 0.5 / FS).unwrap();
    let yh = simulate_second_order(&fit.model, &u, 1.0 / FS);
    let skip = ms.samples.len();
    let vaf = vaf_percent(&y[skip..], &yh[skip..]).unwrap();
    let min_coh = frf.iter().map(|p| p.coherence).fold(1.0, f64::min);
    (fit, vaf, min_coh)
}

#[test]
fn multisine_is_crest_optimised_and_excites_the_band() {
    for spec in [MultisineSpec::band_0p1_to_20_hz(1.0), MultisineSpec::band_0p1_to_30_hz(1.0)] {
        let ms = multisine(&spec).unwrap();
        let f = ms.frequencies_hz();
        let rms = (ms.samples.iter().map(|v| v * v).sum::<f64>() / ms.samples.len() as f64).sqrt();
        eprintln!(
            "multisine {}–{} Hz: {} lines, crest factor Schroeder {:.3} → optimised {:.3}",
            spec.f_min_hz,
            spec.f_max_hz,
            f.len(),
            ms.schroeder_crest_factor,
            ms.crest_factor
        );
        assert!((f[0] - 0.1).abs() < 1e-9 && (f[f.len() - 1] - spec.f_max_hz).abs() < 1e-9);
        assert!((rms - 1.0).abs() < 1e-9);
        assert!(ms.crest_factor <= ms.schroeder_crest_factor);
        // A random-phase multisine has crest ≈ 3–4; Schroeder/optimised must be far below.
        assert!(ms.crest_factor < 2.0, "crest {}", ms.crest_factor);
    }
}

#[test]
fn frf_of_linear_plant_has_unit_coherence_and_matches_eq1() {
    let p = SeaParams::default();
    let (fit, vaf, min_coh) = identify(p, 1.5);
    eprintln!("medium, linear: {fit:?}, VAF {vaf:.2} %, min γ² {min_coh:.6}");
    assert!(min_coh > 0.999, "γ² {min_coh}");
    assert!(vaf > 99.0, "VAF {vaf}");
    assert!((fit.model.gain / p.motor_gain_n_per_v - 1.0).abs() < 0.02);
    assert!((fit.model.damping_ratio / p.damping_ratio() - 1.0).abs() < 0.02);
}

/// Table 2 without friction: ω̂_e within 2 % of sqrt(c_tot/M) for every spring, rising with
/// stiffness.
#[test]
fn fitted_eigenfrequency_within_2_percent_of_model_and_rises_with_spring_stiffness() {
    let mut prev = 0.0;
    for s in SpringSet::ALL {
        let p = SeaParams::with_spring(s);
        let (fit, vaf, _) = identify(p, 1.5);
        let w_model = p.eigenfrequency_rad_per_s();
        let rel = fit.model.eigenfrequency_rad_per_s / w_model - 1.0;
        eprintln!(
            "{s:?}: K̂_H {:.2} N/V, ω̂_e {:.2} rad/s (model {:.2}, {:+.3} %), ζ̂ {:.3} (model {:.3}), VAF {:.2} %  [Table 2: {} rad/s]",
            fit.model.gain,
            fit.model.eigenfrequency_rad_per_s,
            w_model,
            100.0 * rel,
            fit.model.damping_ratio,
            p.damping_ratio(),
            vaf,
            s.table2_model_eigenfrequency_rad_per_s()
        );
        assert!(rel.abs() < 0.02, "{s:?}: {rel}");
        assert!(fit.model.eigenfrequency_rad_per_s > prev);
        prev = fit.model.eigenfrequency_rad_per_s;
    }
}

/// Table 3's trend with the Bowden friction presets (medium spring): ζ̂ rises as the RMS
/// command falls, and the 180° course is much worse than the 90° one at the same amplitude.
#[test]
fn stick_friction_raises_fitted_damping_at_small_amplitude_and_with_180_degree_course() {
    let mut z90 = Vec::new();
    for (name, eff) in [("90°/0.8 m", SeaEffects::bowden_standard_course()), ("180°/0.4 m", SeaEffects::bowden_excessive_course())] {
        let mut zs = Vec::new();
        for rms in [1.0, 1.5, 2.0] {
            let p = SeaParams { effects: eff, ..SeaParams::default() };
            let (fit, vaf, coh) = identify(p, rms);
            eprintln!(
                "{name}, RMS u {rms}: K̂_H {:.2} N/V, ω̂_e {:.1} rad/s, ζ̂ {:.3}, VAF {:.1} %, min γ² {:.3}",
                fit.model.gain, fit.model.eigenfrequency_rad_per_s, fit.model.damping_ratio, vaf, coh
            );
            zs.push(fit.model.damping_ratio);
        }
        assert!(zs[0] > zs[1] && zs[1] > zs[2], "{name}: ζ̂ not falling with amplitude: {zs:?}");
        if z90.is_empty() {
            z90 = zs;
        } else {
            for (a, b) in z90.iter().zip(&zs) {
                assert!(*b > 1.3 * a, "180° ζ̂ {b} not well above 90° ζ̂ {a}");
            }
        }
    }
}

#[test]
fn vaf_and_fidelity_follow_eqs_5_and_6() {
    let t: Vec<f64> = (0..2000).map(|k| k as f64 * 1e-3).collect();
    let w = 2.0 * std::f64::consts::PI * 2.0;
    let y: Vec<f64> = t.iter().map(|&t| 3.0 * (w * t + 0.4).sin() + 1.0).collect();
    // Perfect sine: fidelity 100 % whatever its gain/phase/offset.
    assert!((fidelity_percent(&t, &y, 2.0).unwrap() - 100.0).abs() < 1e-9);
    // Add a 3rd harmonic of amplitude 0.3: var ratio = 0.045/4.5 → fidelity 99 %.
    let yd: Vec<f64> = t.iter().zip(&y).map(|(&t, &v)| v + 0.3 * (3.0 * w * t).sin()).collect();
    let fid = fidelity_percent(&t, &yd, 2.0).unwrap();
    assert!((fid - (1.0 - 0.045 / (4.5 + 0.045)) * 100.0).abs() < 1e-6, "{fid}");
    // VAF of y against 0.5·y: var(0.5 y)/var(y) = 0.25 → 75 %.
    let half: Vec<f64> = y.iter().map(|v| 0.5 * v).collect();
    assert!((vaf_percent(&y, &half).unwrap() - 75.0).abs() < 1e-9);
    assert!(vaf_percent(&[1.0, 1.0], &[0.0, 0.0]).is_err());
}

#[test]
fn time_domain_fit_recovers_the_model_from_its_own_output() {
    let truth = SecondOrderModel { gain: 60.0, eigenfrequency_rad_per_s: 54.4, damping_ratio: 0.45 };
    let ms = multisine(&MultisineSpec { period_s: 4.0, ..MultisineSpec::band_0p1_to_20_hz(1.0) }).unwrap();
    let u: Vec<f64> = (0..8000).map(|k| ms.at(k)).collect();
    let y = simulate_second_order(&truth, &u, 1e-3);
    let start = SecondOrderModel { gain: 40.0, eigenfrequency_rad_per_s: 40.0, damping_ratio: 0.8 };
    let fit = fit_second_order_time(&u, &y, 1e-3, start, 0).unwrap();
    eprintln!("time fit: {fit:?}");
    assert!((fit.model.eigenfrequency_rad_per_s / 54.4 - 1.0).abs() < 1e-4);
    assert!((fit.model.damping_ratio / 0.45 - 1.0).abs() < 1e-4);
    assert!((fit.model.gain / 60.0 - 1.0).abs() < 1e-4);
}

/// With measurement noise on F_a (σ = 5 N, seeded), the coherence drops below 1 where the
/// response is small (high frequencies), the H1 average over 6 periods still gives ω̂_e
/// within 2 %, and lines are screened by γ².
#[test]
fn coherence_flags_noisy_lines_and_the_fit_survives_noise() {
    use rand::{Rng, SeedableRng};
    let p = SeaParams::default();
    let ms = multisine(&MultisineSpec::band_0p1_to_30_hz(1.0)).unwrap();
    let (u, y) = run(p, &ms, 7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    // Sum of 12 uniforms − 6: unit-variance, near-Gaussian, no extra dependency.
    let y: Vec<f64> = y.iter().map(|v| v + 5.0 * ((0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0)).collect();
    let frf = frf_h1(&u, &y, FS, ms.samples.len(), 0, Window::Rectangular, Some(&ms.excited_bins)).unwrap();
    let lo: f64 = frf.iter().filter(|q| q.frequency_hz < 5.0).map(|q| q.coherence).fold(1.0, f64::min);
    let hi: f64 = frf.iter().filter(|q| q.frequency_hz > 25.0).map(|q| q.coherence).fold(1.0, f64::min);
    let fit = fit_second_order_frf(&frf, 0.8, 0.5 / FS).unwrap();
    let rel = fit.model.eigenfrequency_rad_per_s / p.eigenfrequency_rad_per_s() - 1.0;
    eprintln!(
        "noisy: min γ² below 5 Hz {lo:.4}, above 25 Hz {hi:.4}; fit on {} of {} lines: ω̂_e {:.2} rad/s ({:+.2} %), ζ̂ {:.3}",
        fit.residuals / 2,
        frf.len(),
        fit.model.eigenfrequency_rad_per_s,
        100.0 * rel,
        fit.model.damping_ratio
    );
    assert!(hi < lo && hi < 0.99, "coherence does not see the noise: {hi}");
    assert!(rel.abs() < 0.02);
}
