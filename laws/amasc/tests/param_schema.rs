//! The declared AMASC law parameter ranges (schema) are exactly the laws' `validate()`s: every
//! declared bound probed at its edge, every undeclared side at ±1e9.

use amasc_control::{SchedulerParams, SetpointParams};
use tendon_contract::schema::{declarations, range_mismatches, Bound};

#[test]
fn setpoint_ranges_are_validate_s() {
    let v = |p: &SetpointParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&SetpointParams::default(), v), Ok(vec![]));
    let d = declarations(&SetpointParams::default()).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    // K*/K_eff is at least 1 (x1 moves at least as far as the leg); K* > 0.
    assert_eq!(get("max_stiffness_ratio").min, Some(Bound { value: 1.0, exclusive: false }));
    assert_eq!(get("min_stiffness_n_per_m").min, Some(Bound { value: 0.0, exclusive: true }));
    assert_eq!(get("leg_damping_n_m_s_per_rad").unit.as_deref(), Some("N m s/rad"));
    assert_eq!(get("pretension.integral_gain_n_per_m_s").unit.as_deref(), Some("N/(m s)"));
    assert_eq!(get("k_eff_model").choices.iter().map(|c| c.value.as_str()).collect::<Vec<_>>(), ["three_term", "pulley_small_signal"]);
}

#[test]
fn scheduler_ranges_are_validate_s() {
    let v = |p: &SchedulerParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&SchedulerParams::default(), v), Ok(vec![]));
}
