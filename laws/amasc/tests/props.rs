//! Property tests, named by the invariant.
#![allow(clippy::unwrap_used)]

use amasc_control::{
    AmascMeasurement, ImpedanceCommand, InversionMethod, SchedulerParams, SetpointController, SetpointParams, StiffnessRequest,
    StiffnessScheduler,
};
use proptest::prelude::*;

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![-1e9f64..1e9, -10.0f64..10.0, Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(0.0),]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// Finite measurements inside the mechanism and any command (NaN/inf included): the law
    /// returns finite outputs, a pretension target in range, and |F_com| within the limit.
    #[test]
    fn setpoint_outputs_finite_and_pretension_in_range(
        x1 in -0.1f64..0.1, v1 in -2.0f64..2.0, dx in -0.08f64..0.08, v2 in -2.0f64..2.0,
        x3 in 0.0f64..0.13, v3 in -0.2f64..0.2,
        k in wild(), b in wild(), x2s in wild(), v2s in wild(), x3s in wild(),
        steps in 1usize..5, dt in 1e-4f64..1e-2,
    ) {
        let p = SetpointParams::default();
        let mut c = SetpointController::new();
        let m = AmascMeasurement {
            motor_position_m: x1, motor_velocity_m_per_s: v1,
            leg_position_m: x1 + dx, leg_velocity_m_per_s: v2,
            leg_acceleration_m_per_s2: None,
            pretension_m: x3, pretension_velocity_m_per_s: v3,
        };
        let cmd = ImpedanceCommand {
            stiffness_n_per_m: k, damping_n_s_per_m: b, setpoint_m: x2s,
            setpoint_velocity_m_per_s: v2s, pretension_target_m: x3s,
        };
        for _ in 0..steps {
            let out = c.step(&m, &cmd, &p, dt).unwrap();
            prop_assert!(out.motor_force_n.is_finite() && out.motor_torque_n_m.is_finite());
            prop_assert!(out.motor_position_target_m.is_finite());
            prop_assert!(out.motor_velocity_target_m_per_s.is_finite());
            prop_assert!(out.motor_force_n.abs() <= p.motor_force_limit_n);
            prop_assert!(out.pretension.force_n.is_finite());
            prop_assert!(out.pretension.target_m >= p.pretension_range_m[0]);
            prop_assert!(out.pretension.target_m <= p.pretension_range_m[1]);
            prop_assert!(out.applied_stiffness_n_per_m >= p.min_stiffness_n_per_m);
            prop_assert!(out.applied_stiffness_n_per_m <= p.max_stiffness_ratio * out.k_eff_n_per_m * (1.0 + 1e-12));
        }
    }

    /// Any sequence of requests (valid or not), measured pretensions and time steps: the target is
    /// always in range, moves at most rate·dt per step, and every output is finite.
    #[test]
    fn scheduler_target_in_range_and_rate_limited(
        numerical in any::<bool>(),
        ops in proptest::collection::vec(
            (wild(), wild(), wild(), -1.0f64..2.0, 0.0f64..0.15, 1e-4f64..0.05, any::<bool>()), 1..40),
    ) {
        let p = SchedulerParams {
            inversion: if numerical { InversionMethod::Numerical } else { InversionMethod::ClosedForm },
            ..SchedulerParams::default()
        };
        let mut s = StiffnessScheduler::new();
        let mut prev: Option<f64> = None;
        for (k, b, x2, ramp, x3m, dt, send) in ops {
            if send || s.snapshot().is_none() {
                let _ = s.request(&StiffnessRequest {
                    joint: "knee".into(), stiffness_n_per_m: k, damping_n_s_per_m: b,
                    setpoint_m: x2, ramp_time_s: ramp,
                }, &p);
            }
            let Ok(out) = s.step(x3m, &p, dt) else {
                prop_assert!(s.snapshot().is_none());
                continue;
            };
            prop_assert!(out.pretension_target_m >= p.pretension_range_m[0]);
            prop_assert!(out.pretension_target_m <= p.pretension_range_m[1]);
            prop_assert!(out.pretension_goal_m >= p.pretension_range_m[0]);
            prop_assert!(out.pretension_goal_m <= p.pretension_range_m[1]);
            if let Some(q) = prev {
                prop_assert!((out.pretension_target_m - q).abs() <= p.pretension_rate_limit_m_per_s * dt + 1e-12);
            }
            prev = Some(out.pretension_target_m);
            for v in [out.stiffness_n_per_m, out.damping_n_s_per_m, out.setpoint_m,
                      out.setpoint_velocity_m_per_s, out.scheduled_stiffness_n_per_m,
                      out.achieved_stiffness_n_per_m, out.ramp_progress] {
                prop_assert!(v.is_finite());
            }
            prop_assert!(out.stiffness_n_per_m > 0.0 && out.damping_n_s_per_m >= 0.0);
        }
    }

    /// Inversion round trip: for K* in the reachable range, the model stiffness at the goal is K*.
    #[test]
    fn inversion_realises_k_star_in_model(numerical in any::<bool>(), u in 0.0f64..1.0) {
        let p = SchedulerParams {
            inversion: if numerical { InversionMethod::Numerical } else { InversionMethod::ClosedForm },
            ..SchedulerParams::default()
        };
        let [lo, hi] = p.stiffness_range_n_per_m();
        let k = lo + u * (hi - lo);
        let mut s = StiffnessScheduler::new();
        s.request(&StiffnessRequest { joint: "knee".into(), stiffness_n_per_m: k,
            damping_n_s_per_m: 0.0, setpoint_m: 0.0, ramp_time_s: 0.0 }, &p).unwrap();
        let out = s.step(0.08, &p, 1e-3).unwrap();
        let kg = p.model_stiffness_n_per_m(out.pretension_goal_m);
        prop_assert!((kg / k - 1.0).abs() < 1e-6, "{} vs {}", kg, k);
    }
}
