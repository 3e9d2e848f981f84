//! AMASC bench: one hidden effect at a time, none, two at once. Excitation: motor-angle chirps
//! 0.5–5 Hz, 4 rad (≈ 19 mm of cable at r1), at pretensions 60, 90 and 120 mm (seed 001 §4.2 /
//! Fig. 11), 1 kHz; noise σ = 0.2 mrad on θ2.

mod common;
use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_plant::effects::EffectSpec;

const LEVELS: &[f64] = &[0.06, 0.09, 0.12];
const AMP: f64 = 4.0;

fn pick(seed: u64, lo: f64, hi: f64) -> f64 {
    ChaCha8Rng::seed_from_u64(seed).gen_range(lo..hi)
}

fn one(effect: &str, acts_on: &str, param: &str, value: f64, seed: u64) {
    let e = EffectSpec::new(effect, acts_on, &[(param, value)]);
    let d = run(&amasc_model(), &amasc_truth(&[e], LEVELS, AMP, seed));
    check(&d, &[effect], &[(effect, param, value)]);
}

#[test]
fn clean_data_gives_found_empty() {
    let d = run(&amasc_model(), &amasc_truth(&[], LEVELS, AMP, 31));
    check(&d, &[], &[]);
}

#[test]
fn coulomb_friction() {
    one("coulomb_friction", "deflection", "force_n", pick(32, 1.5, 6.0), 32);
}

#[test]
fn stiction() {
    let (fs, fc, vs) = (pick(33, 5.0, 8.0), pick(34, 2.0, 3.5), pick(35, 0.005, 0.02));
    let e = EffectSpec::new("stiction", "deflection", &[("static_n", fs), ("coulomb_n", fc), ("stribeck_velocity_m_per_s", vs)]);
    let d = run(&amasc_model(), &amasc_truth(&[e], LEVELS, AMP, 33));
    check(&d, &["stiction"], &[("stiction", "static_n", fs), ("stiction", "coulomb_n", fc)]);
}

#[test]
fn pretension_friction() {
    one("pretension_friction", "deflection", "force_per_pretension_n_per_m", pick(36, 30.0, 120.0), 36);
}

#[test]
fn viscous_damping() {
    one("viscous_damping", "theta2", "damping_n_m_s_per_rad", pick(37, 0.1, 0.5), 37);
}

#[test]
fn spring_nonlinearity() {
    one("spring_nonlinearity", "fiberglass_spring", "cubic_n_per_m3", pick(38, 2e4, 6e4), 38);
}

#[test]
fn backlash() {
    one("backlash", "deflection", "width_m", pick(39, 1e-3, 4e-3), 39);
}

#[test]
fn time_delay() {
    one("time_delay", "theta1", "delay_s", pick(40, 3e-3, 12e-3), 40);
}

#[test]
fn sensor_offset() {
    one("sensor_offset", "theta2", "offset", pick(41, 0.005, 0.03), 41);
}

#[test]
fn two_effects_at_once() {
    let (c, tau) = (pick(42, 40.0, 100.0), pick(43, 4e-3, 10e-3));
    let e = [
        EffectSpec::new("pretension_friction", "deflection", &[("force_per_pretension_n_per_m", c)]),
        EffectSpec::new("time_delay", "theta1", &[("delay_s", tau)]),
    ];
    let d = run(&amasc_model(), &amasc_truth(&e, LEVELS, AMP, 42));
    check(
        &d,
        &["pretension_friction", "time_delay"],
        &[("pretension_friction", "force_per_pretension_n_per_m", c), ("time_delay", "delay_s", tau)],
    );
}
