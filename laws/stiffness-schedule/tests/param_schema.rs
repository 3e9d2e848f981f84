//! The declared stiffness-schedule parameter ranges (schema) are exactly the profiles' `validate()`s:
//! every declared bound probed at its edge, every undeclared side at ±1e9.

use stiffness_schedule::{direct::DirectParams, phase::PhaseProfileParams};
use tendon_contract::schema::{declarations, range_mismatches, Bound};

#[test]
fn phase_profile_ranges_are_validate_s() {
    let v = |p: &PhaseProfileParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&PhaseProfileParams::default(), v), Ok(vec![]));
    let d = declarations(&PhaseProfileParams::default()).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    assert_eq!(get("ramp_duration_s").min, Some(Bound { value: 0.0, exclusive: true }));
    assert_eq!(get("hold_s").min, Some(Bound { value: 0.0, exclusive: false }));
    // contact > liftoff >= 0: contact's own bound is > 0, the rest is the cross-field rule.
    assert_eq!(get("contact_force_threshold_n").constraints, "> liftoff_force_threshold_n");
}

#[test]
fn direct_list_elements_are_checked_like_validate() {
    let d = declarations(&DirectParams::default()).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    // Array elements: >= 0, as validate's `t < 0 || k < 0 || b < 0 || r < 0` refusal.
    for n in ["time_s", "stiffness_n_per_m", "damping_n_s_per_m", "ramp_time_s"] {
        let decl = get(n);
        assert_eq!(decl.min, Some(Bound { value: 0.0, exclusive: false }), "{n}");
        assert!(decl.check(&serde_json::json!([-1e-6])).is_err(), "{n}");
        let mut p = DirectParams::default();
        match n {
            "time_s" => p.time_s = vec![-1e-6],
            "stiffness_n_per_m" => p.stiffness_n_per_m = vec![-1e-6],
            "damping_n_s_per_m" => p.damping_n_s_per_m = vec![-1e-6],
            _ => p.ramp_time_s = vec![-1e-6],
        }
        assert!(p.validate().is_err(), "{n}");
    }
    assert!(get("setpoint_m").min.is_none());
}
