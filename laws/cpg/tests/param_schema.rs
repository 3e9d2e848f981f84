//! The declared CPG parameter ranges (schema) are exactly `CpgParams::validate`'s: every declared
//! bound probed at its edge, every undeclared side at ±1e9.

use cpg::{CpgParams, MAX_FREQUENCY_HZ, MAX_PHASE_COUPLING_GAIN_PER_S};
use tendon_contract::schema::{declarations, range_mismatches, Bound};

#[test]
fn cpg_ranges_are_validate_s() {
    let v = |p: &CpgParams| p.validate().map_err(|e| e.to_string());
    assert_eq!(range_mismatches(&CpgParams::default(), v), Ok(vec![]));
    let d = declarations(&CpgParams::default()).unwrap_or_default();
    let get = |n: &str| d.iter().find(|d| d.name == n).cloned().unwrap_or_else(|| panic!("{n}"));
    let incl = |v: f64| Some(Bound { value: v, exclusive: false });
    // α_φ in [0, 10] 1/s: RK4 on eq. (1) stays stable (4 α_φ dt <= 2 at dt <= 0.05 s).
    let g = get("phase_coupling_gain_per_s");
    assert_eq!((g.min, g.max, g.unit.as_deref()), (incl(0.0), incl(MAX_PHASE_COUPLING_GAIN_PER_S), Some("1/s")));
    assert_eq!(MAX_PHASE_COUPLING_GAIN_PER_S, 10.0);
    assert_eq!(get("frequency_hz").max, incl(MAX_FREQUENCY_HZ));
    assert_eq!(get("smoothing_rate_per_s").range_text(), "[0.001, 1000000]");
    assert_eq!(get("duty_factor").range_text(), "[0.01, 0.99]");
    // Per-leg values: the hips in ±π/2, the knees in ±π, each leg.
    for leg in ["front_left", "front_right", "rear_left", "rear_right"] {
        assert_eq!(get(&format!("hip_amplitude_rad.{leg}")).max, incl(std::f64::consts::FRAC_PI_2));
        assert_eq!(get(&format!("hip_offset_rad.{leg}")).min, incl(-std::f64::consts::FRAC_PI_2));
        assert_eq!(get(&format!("knee_offset_rad.{leg}")).max, incl(std::f64::consts::PI));
        assert_eq!(get(&format!("knee_amplitude_rad.{leg}")).unit.as_deref(), Some("rad"));
    }
}
