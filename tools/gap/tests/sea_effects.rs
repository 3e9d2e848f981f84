//! SEA bench: one hidden effect at a time (random parameters in plausible ranges), none, two at
//! once, and friction shapes unlike the candidates (sim-plant's capstan/Stribeck laws, a smooth
//! friction). Excitation: 0.1–20 Hz multisines at 0.5, 1.5 and 3 V RMS (seed 003 §4.3.2), 1 kHz,
//! sensor noise σ = 2 µm on x1 and 0.3 N on f_a.

mod common;
use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_plant::effects::EffectSpec;
use sim_plant::sea::{CableCourse, SeaEffects};

const AMPS: &[f64] = &[0.5, 1.5, 3.0];

fn pick(seed: u64, lo: f64, hi: f64) -> f64 {
    ChaCha8Rng::seed_from_u64(seed).gen_range(lo..hi)
}

fn one(effect: &str, acts_on: &str, param: &str, value: f64, seed: u64) {
    let e = EffectSpec::new(effect, acts_on, &[(param, value)]);
    let d = run(&sea_model(), &sea_truth(&[e], AMPS, seed));
    check(&d, &[effect], &[(effect, param, value)]);
}

#[test]
fn clean_data_gives_found_empty() {
    for seed in [1, 2] {
        let d = run(&sea_model(), &sea_truth(&[], AMPS, seed));
        check(&d, &[], &[]);
    }
}

#[test]
fn coulomb_friction() {
    one("coulomb_friction", "x1", "force_n", pick(11, 5.0, 30.0), 11);
}

#[test]
fn stiction() {
    let (fs, fc, vs) = (pick(12, 20.0, 35.0), pick(13, 8.0, 15.0), pick(14, 0.01, 0.04));
    let e = EffectSpec::new("stiction", "x1", &[("static_n", fs), ("coulomb_n", fc), ("stribeck_velocity_m_per_s", vs)]);
    let d = run(&sea_model(), &sea_truth(&[e], AMPS, 12));
    check(&d, &["stiction"], &[("stiction", "static_n", fs), ("stiction", "coulomb_n", fc)]);
}

#[test]
fn viscous_damping() {
    one("viscous_damping", "x1", "damping_n_s_per_m", pick(15, 100.0, 400.0), 15);
}

#[test]
fn backlash() {
    one("backlash", "x1", "width_m", pick(16, 0.2e-3, 1.0e-3), 16);
}

#[test]
fn saturation() {
    // Peak |k_m u| of the 3 V RMS multisine is ≈ 270 N; limit at 45–75 % of it.
    one("saturation", "motor_force", "force_limit_n", pick(17, 120.0, 200.0), 17);
}

#[test]
fn time_delay() {
    one("time_delay", "u", "delay_s", pick(18, 2e-3, 10e-3), 18);
}

#[test]
fn series_compliance() {
    one("series_compliance", "x3", "stiffness_n_per_m", pick(19, 80e3, 300e3), 19);
}

#[test]
fn spring_nonlinearity() {
    one("spring_nonlinearity", "spring", "cubic_n_per_m3", pick(20, 0.8e8, 2.5e8), 20);
}

#[test]
fn sensor_offsets() {
    one("sensor_offset", "f_a", "offset", pick(21, 2.0, 6.0), 21);
    one("sensor_offset", "x1", "offset", pick(22, 30e-6, 100e-6), 22);
}

#[test]
fn two_effects_at_once() {
    let (f, tau) = (pick(23, 8.0, 20.0), pick(24, 3e-3, 8e-3));
    let e = [EffectSpec::new("coulomb_friction", "x1", &[("force_n", f)]), EffectSpec::new("time_delay", "u", &[("delay_s", tau)])];
    let d = run(&sea_model(), &sea_truth(&e, AMPS, 23));
    check(&d, &["coulomb_friction", "time_delay"], &[("coulomb_friction", "force_n", f), ("time_delay", "delay_s", tau)]);
}

/// sim-plant's Bowden friction (capstan law: F_C = 24.9 N + 0.207 |F_a| on the 90° course,
/// Stribeck peak 1.3 F_C): not the shape of any candidate. A friction law must be named and
/// the gap halved.
#[test]
fn capstan_friction_shape_is_named_friction() {
    let d = run(&sea_model(), &sea_truth_native(SeaEffects::bowden(CableCourse::STANDARD), AMPS, 25));
    let names = d.found_names();
    assert!(names.first().is_some_and(|n| n == "coulomb_friction" || n == "stiction"), "first found {names:?}");
    let held = Some(d.heldout.as_slice());
    let (b, a) = (d.nrmse_map(&d.before, held), d.nrmse_map(&d.after, held));
    for (o, v) in &b {
        eprintln!("  {o}: {v:.4} -> {:.4}", a[o]);
        assert!(a[o] <= 0.5 * v, "{o}: {v} -> {}", a[o]);
    }
}

/// Smooth friction, F = F_c tanh(v / 20 mm/s) (ten times softer than the candidate's
/// regularisation): Coulomb friction named with F_c within 15 %.
#[test]
fn smooth_friction_shape_is_named_coulomb() {
    let fc = 18.0;
    let fx = SeaEffects { coulomb_friction_n: fc, coulomb_velocity_scale_m_per_s: 0.02, ..SeaEffects::default() };
    let d = run(&sea_model(), &sea_truth_native(fx, AMPS, 26));
    check(&d, &["coulomb_friction"], &[("coulomb_friction", "force_n", fc)]);
}

/// Stribeck friction from sim-plant's own law with v_ε = 1 mm/s (the candidate uses 2 mm/s).
#[test]
fn native_stribeck_shape_is_named_stiction() {
    let fx = SeaEffects {
        coulomb_friction_n: 12.0,
        static_friction_ratio: 2.0,
        stribeck_velocity_m_per_s: 0.02,
        coulomb_velocity_scale_m_per_s: 1e-3,
        ..SeaEffects::default()
    };
    let d = run(&sea_model(), &sea_truth_native(fx, AMPS, 27));
    check(&d, &["stiction"], &[("stiction", "static_n", 24.0), ("stiction", "coulomb_n", 12.0)]);
}
