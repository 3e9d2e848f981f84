//! The declared Raibert parameter ranges (schema) are exactly `RaibertParams::validate`'s: every
//! declared bound probed at its edge, every undeclared side at ±1e9.

use raibert::{RaibertParams, ScheduleParams};
use tendon_contract::schema::{declarations, range_mismatches, Bound};

#[test]
fn raibert_ranges_are_validate_s() {
    let v = |p: &RaibertParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&RaibertParams::default(), v), Ok(vec![]));
    let d = declarations(&RaibertParams::default()).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    assert_eq!(get("hip_torque_limit_n_m").min, Some(Bound { value: 0.0, exclusive: true }));
    assert_eq!(get("hip_torque_limit_n_m").unit.as_deref(), Some("N m"));
    assert_eq!(get("speed_gain_s").min, Some(Bound { value: 0.0, exclusive: false }));
    assert_eq!(get("attitude_rate_gain_n_m_s_per_rad").unit.as_deref(), Some("N m s/rad"));
    // The terrain schedule inside: update weight in (0, 1].
    assert_eq!(get("schedule.update_weight").range_text(), "(0, 1]");
}

#[test]
fn terrain_schedule_ranges_are_validate_s() {
    let v = |p: &ScheduleParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&ScheduleParams::default(), v), Ok(vec![]));
}
