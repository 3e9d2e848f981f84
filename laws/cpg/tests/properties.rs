//! Property tests named by the invariant they guarantee.

use cpg::*;
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

fn per_leg(range: std::ops::RangeInclusive<f64>) -> impl Strategy<Value = PerLeg> {
    prop::array::uniform4(range).prop_map(PerLeg::from_array)
}

prop_compose! {
    fn params()(
        frequency_hz in 0.0..=MAX_FREQUENCY_HZ,
        duty_factor in 0.01..=0.99f64,
        o_r in 0.0..=1.0f64,
        a_h in per_leg(-FRAC_PI_2..=FRAC_PI_2),
        o_h in per_leg(-FRAC_PI_2..=FRAC_PI_2),
        a_k in per_leg(-PI..=PI),
        o_k in per_leg(-PI..=PI),
        alpha_phi in 0.0..=MAX_PHASE_COUPLING_GAIN_PER_S,
        alpha_p in 0.001..=1000.0f64,
    ) -> CpgParams {
        CpgParams {
            frequency_hz, duty_factor, knee_retraction_timing_fraction: o_r,
            hip_amplitude_rad: a_h, hip_offset_rad: o_h, knee_amplitude_rad: a_k, knee_offset_rad: o_k,
            phase_coupling_gain_per_s: alpha_phi, smoothing_rate_per_s: alpha_p,
        }
    }
}

fn gait() -> impl Strategy<Value = Gait> {
    prop::sample::select(Gait::ALL.to_vec())
}

proptest! {
    #[test]
    fn cpg_phase_stays_in_0_2pi(
        p0 in params(), p1 in params(), g0 in gait(), g1 in gait(),
        phases in prop::array::uniform4(-1e3..1e3f64),
        dt_s in 1e-4..=MAX_DT_S, steps in 1usize..300,
    ) {
        let Ok(mut c) = Cpg::with_phases(&p0, &GaitCommand { gait: g0 }, phases) else {
            return Err(TestCaseError::fail("valid start refused"));
        };
        for ph in c.phases_rad() { prop_assert!((0.0..TAU).contains(&ph)); }
        for k in 0..steps {
            let (p, g) = if k % 97 < 50 { (&p1, g1) } else { (&p0, g0) };
            let out = c.step(p, &GaitCommand { gait: g }, dt_s);
            for ph in out.phases_rad { prop_assert!((0.0..TAU).contains(&ph), "{ph}"); }
        }
    }

    #[test]
    fn joint_commands_stay_within_amplitude_bounds(
        p0 in params(), p1 in params(), g in gait(), steps in 1usize..300,
    ) {
        let Ok(mut c) = Cpg::new(&p0, &GaitCommand { gait: g }) else {
            return Err(TestCaseError::fail("valid start refused"));
        };
        let (h0, h1) = (p0.hip_offset_rad.to_array(), p1.hip_offset_rad.to_array());
        let (ah0, ah1) = (p0.hip_amplitude_rad.to_array(), p1.hip_amplitude_rad.to_array());
        let (k0, k1) = (p0.knee_offset_rad.to_array(), p1.knee_offset_rad.to_array());
        let (ak0, ak1) = (p0.knee_amplitude_rad.to_array(), p1.knee_amplitude_rad.to_array());
        for _ in 0..steps {
            let out = c.step(&p1, &GaitCommand { gait: g }, PAPER_DT_S);
            let s = c.smoothed();
            let (o, a) = (s.hip_offset_rad.to_array(), s.hip_amplitude_rad.to_array());
            let (ok, ak) = (s.knee_offset_rad.to_array(), s.knee_amplitude_rad.to_array());
            for i in 0..4 {
                // Eq. (2) against the smoothed p of this step ...
                prop_assert!((out.hip_rad[i] - o[i]).abs() <= a[i].abs() + 1e-12);
                // ... and against the hull of the old and new targets (smoothing never overshoots).
                let lo = (h0[i] - ah0[i].abs()).min(h1[i] - ah1[i].abs());
                let hi = (h0[i] + ah0[i].abs()).max(h1[i] + ah1[i].abs());
                prop_assert!(out.hip_rad[i] >= lo - 1e-12 && out.hip_rad[i] <= hi + 1e-12);
                // Eq. (4): the knee command is o^k or o^k + a^k.
                let kn = out.knee_rad[i];
                prop_assert!(kn == ok[i] || kn == ak[i] + ok[i], "{kn} vs {} / {}", ok[i], ak[i] + ok[i]);
                let klo = (k0[i].min(k0[i] + ak0[i])).min(k1[i].min(k1[i] + ak1[i]));
                let khi = (k0[i].max(k0[i] + ak0[i])).max(k1[i].max(k1[i] + ak1[i]));
                prop_assert!(kn >= klo - 1e-12 && kn <= khi + 1e-12);
            }
        }
    }
}

proptest! {
    #[test]
    fn phase_increment_per_step_is_bounded_by_frequency_plus_coupling(
        p0 in params(), p1 in params(), g0 in gait(), g1 in gait(),
        dt_s in 1e-4..=MAX_DT_S, steps in 1usize..200,
    ) {
        let Ok(mut c) = Cpg::new(&p0, &GaitCommand { gait: g0 }) else {
            return Err(TestCaseError::fail("valid start refused"));
        };
        // f(t) stays between the two targets, |Σ_j sin| ≤ 3, and RK4 averages rates.
        let f_max = p0.frequency_hz.max(p1.frequency_hz);
        let bound = (TAU * f_max + 3.0 * p1.phase_coupling_gain_per_s) * dt_s;
        let mut prev = c.phases_rad();
        for _ in 0..steps {
            let out = c.step(&p1, &GaitCommand { gait: g1 }, dt_s);
            for (now, before) in out.phases_rad.iter().zip(prev) {
                // Compare unwrapped only when the bound is below π (else wrapping hides it).
                if bound < PI {
                    prop_assert!(wrap_pi(now - before).abs() <= bound + 1e-9, "{} > {bound}", wrap_pi(now - before));
                }
            }
            prev = out.phases_rad;
        }
    }
}
