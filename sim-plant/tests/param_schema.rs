//! The declared parameter ranges (schema) of the plant models are exactly their `validate()`'s:
//! every declared bound probed at its edge, every undeclared side at ±1e9.

use sim_plant::{quadruped::QuadrupedParams, virtual_leg::VirtualLegParams, SeaLoad, SeaParams};
use tendon_contract::schema::{declarations, range_mismatches, Bound};

#[test]
fn sea_ranges_are_validate_s() {
    let v = |p: &SeaParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&SeaParams::default(), v), Ok(vec![]));
    // The 4th-order load's fields are validated only with that load: probe them there.
    let loaded =
        SeaParams { load: SeaLoad::SecondOrder { mass_kg: 2.0, damping_n_s_per_m: 10.0, stiffness_n_per_m: 0.0 }, ..SeaParams::default() };
    assert_eq!(range_mismatches(&loaded, v), Ok(vec![]));
    let d = declarations(&loaded).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    assert_eq!(get("mass_kg").min, Some(Bound { value: 0.0, exclusive: true }));
    assert_eq!(get("effects.static_friction_ratio").min, Some(Bound { value: 1.0, exclusive: false }));
    assert_eq!(get("load.kind").choices.iter().map(|c| c.value.as_str()).collect::<Vec<_>>(), ["clamped", "imposed", "second_order"]);
    assert_eq!(get("load.stiffness_n_per_m").range_text(), ">= 0");
}

#[test]
fn quadruped_ranges_are_validate_s() {
    let v = |p: &QuadrupedParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&QuadrupedParams::default(), v), Ok(vec![]));
    let d = declarations(&QuadrupedParams::default()).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    // The numbers of QuadrupedParams::validate's check(name, v, min, max) calls.
    assert_eq!(get("hip_servo.gear_ratio").range_text(), "[1, 10000]");
    assert_eq!(get("knee_servo.stall_torque_nm").range_text(), "[0.000000001, 100]");
    assert_eq!(get("knee_servo.stall_torque_nm").unit.as_deref(), Some("N m"));
    assert_eq!(get("leg.crank_travel_rad").max, Some(Bound { value: std::f64::consts::PI, exclusive: false }));
    assert_eq!(get("time_step_s").range_text(), "[0.000000001, 0.001]");
    assert_eq!(get("contact.friction_coefficient").range_text(), "[0, 10]");
}

#[test]
fn virtual_leg_ranges_are_validate_s() {
    let v = |p: &VirtualLegParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&VirtualLegParams::default(), v), Ok(vec![]));
    let d = declarations(&VirtualLegParams::default()).unwrap_or_default();
    // legs: an integer >= 1 (validate refuses 0), as an integer range.
    let legs = d.iter().find(|d| d.name == "legs").cloned().unwrap_or_else(|| panic!("legs"));
    assert_eq!((legs.kind, legs.min), (tendon_contract::ParamKind::Integer, Some(Bound { value: 1.0, exclusive: false })));
}
