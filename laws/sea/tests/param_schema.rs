//! The declared parameter ranges (schema) are exactly `validate()`'s: every declared bound is probed
//! at its edge, and every undeclared side at ±1e9 (`tendon_contract::schema::range_mismatches`).

use sea_control::{default_gains_medium_spring, modes::ExcitationParams, ForceLoopParams};
use tendon_contract::schema::{declarations, range_mismatches, Bound};

#[test]
fn force_loop_ranges_are_validate_s() {
    let base = default_gains_medium_spring();
    assert_eq!(range_mismatches(&base, |p: &ForceLoopParams| p.validate().map_err(|e| e.to_string())), Ok(vec![]));
    let d = declarations(&base).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    // Gains: >= 0 (check(.., false)); stiffnesses and limits: > 0 (check(.., true)).
    assert_eq!(get("kp_v_per_m").min, Some(Bound { value: 0.0, exclusive: false }));
    assert_eq!(get("kp_v_per_m").unit.as_deref(), Some("V/m"));
    assert_eq!(get("ki_v_per_m_s").unit.as_deref(), Some("V/(m s)"));
    assert_eq!(get("kd_v_s_per_m").unit.as_deref(), Some("V s/m"));
    assert_eq!(get("command_limit_v").min, Some(Bound { value: 0.0, exclusive: true }));
    assert_eq!(get("spring_stiffness_n_per_m").range_text(), "> 0");
    assert!(d.iter().all(|d| d.max.is_none()));
}

#[test]
fn excitation_kind_and_target_are_the_names_build_accepts() {
    let d = declarations(&ExcitationParams::default()).unwrap_or_default();
    let names = |n: &str| -> Vec<String> {
        d.iter().find(|d| d.name == n).map(|d| d.choices.iter().map(|c| c.value.clone()).collect()).unwrap_or_default()
    };
    assert_eq!(names("kind"), ["none", "multisine", "sine", "stepped_sine"]);
    assert_eq!(names("target"), ["force_reference", "motor_command"]);
    // Each declared name builds (with its defaults), and a name outside the list does not.
    for kind in names("kind") {
        let p = ExcitationParams { kind: kind.clone(), ..ExcitationParams::default() };
        assert!(p.build().is_ok(), "{kind}: {:?}", p.build().err());
    }
    assert!(ExcitationParams { kind: "chirp".into(), ..ExcitationParams::default() }.build().is_err());
}
