//! Bad input gets an error naming the problem (never a panic): missing/misnamed columns,
//! non-monotonic time, NaNs, a model that does not parse, a record too short to fit. And the
//! whole `run` on a CSV writes report.json in the schema and a loadable augmented model.

mod common;
use common::*;
use sim_plant::effects::EffectSpec;
use tendon_gap::{GapError, ModelFile, Options, Record};

fn csv_of(rec: &Record) -> String {
    rec.to_csv(&sea_model())
}

fn small_record() -> Record {
    let mut r = sea_truth(&[], &[1.0], 5);
    r.time.truncate(2000);
    r.inputs[0].truncate(2000);
    for o in &mut r.outputs {
        o.truncate(2000);
    }
    r
}

fn err_of(text: &str) -> String {
    let m = sea_model();
    match tendon_gap::record::parse_csv(&m, text, "lab.csv").and_then(|r| r.validate(&m, "lab.csv").map(|_| r)) {
        Ok(_) => panic!("accepted bad input"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn missing_column_is_named() {
    let text = csv_of(&small_record()).replacen("time,u,x1,f_a", "time,u,x1,force", 1);
    let e = err_of(&text);
    assert!(e.contains("column `f_a` missing") && e.contains("force"), "{e}");
}

#[test]
fn time_must_come_first() {
    let text = csv_of(&small_record()).replacen("time,u,x1,f_a", "t,u,x1,f_a", 1);
    let e = err_of(&text);
    assert!(e.contains("first column must be `time`"), "{e}");
}

#[test]
fn non_monotonic_time_is_named_with_the_row() {
    let mut r = small_record();
    r.time[700] = r.time[698];
    let e = err_of(&csv_of(&r));
    assert!(e.contains("not strictly increasing at data row 700"), "{e}");
}

#[test]
fn nan_is_named_with_column_and_row() {
    let mut r = small_record();
    r.outputs[1][123] = f64::NAN;
    let e = err_of(&csv_of(&r));
    assert!(e.contains("column `f_a`") && e.contains("row 123"), "{e}");
    let text = csv_of(&small_record()).replacen("\n0.001000000,", "\n0.001000000,abc", 1);
    let e = err_of(&text);
    assert!(e.contains("is not a number"), "{e}");
}

#[test]
fn too_short_record_is_refused() {
    let mut r = small_record();
    r.time.truncate(100);
    r.inputs[0].truncate(100);
    for o in &mut r.outputs {
        o.truncate(100);
    }
    let e = err_of(&csv_of(&r));
    assert!(e.contains("too short to fit: 100 samples"), "{e}");
}

#[test]
fn unparsable_and_invalid_models_are_named() {
    let e = ModelFile::from_yaml("name: x\nplant: [1, 2\n", "m.yaml").err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("m.yaml does not parse"), "{e}");
    let good = std::fs::read_to_string(models_dir().join("sea_bench.yaml")).unwrap_or_default();
    let bad = good.replace("mass_kg: 14.0", "mass: 14.0");
    let e = ModelFile::from_yaml(&bad, "m.yaml").err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("does not parse") && e.contains("mass"), "{e}");
    let bad = good.replace("effects: []", "effects:\n  - {effect: magic_friction, acts_on: x1, params: {force_n: 1.0}}");
    let e = ModelFile::from_yaml(&bad, "m.yaml").err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("unknown effect `magic_friction`"), "{e}");
    let bad = good.replace("interpolation: zoh", "");
    let e = ModelFile::from_yaml(&bad, "m.yaml").err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("interpolation"), "{e}");
}

#[test]
fn run_writes_schema_and_augmented_model_that_closes_the_gap() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let rec = sea_truth(&[EffectSpec::new("coulomb_friction", "x1", &[("force_n", 12.0)])], &[0.5, 1.5, 3.0], 7);
    let csv = dir.path().join("lab.csv");
    std::fs::write(&csv, csv_of(&rec)).unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("gap");
    let rep = tendon_gap::run(&models_dir().join("sea_bench.yaml"), &csv, &out, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rep.found.len(), 1);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap_or_default()).unwrap_or_default();
    for k in ["model", "measured", "gap_before", "gap_after", "found", "candidates", "regimes"] {
        assert!(j.get(k).is_some(), "report.json lacks {k}");
    }
    assert!(j["gap_before"]["nrmse"]["f_a"].is_number() && j["gap_after"]["vaf_percent"]["x1"].is_number());
    let f = &j["found"][0];
    assert_eq!(f["effect"], "coulomb_friction");
    for k in ["acts_on", "params", "ci95", "heldout_improvement_percent", "evidence"] {
        assert!(f.get(k).is_some(), "found[0] lacks {k}");
    }
    let ci = f["ci95"]["force_n"].as_array().cloned().unwrap_or_default();
    let v = f["params"]["force_n"].as_f64().unwrap_or(0.0);
    assert!(ci.len() == 2 && ci[0].as_f64().unwrap_or(1e9) <= v && v <= ci[1].as_f64().unwrap_or(-1e9), "{ci:?} {v}");
    let c = &j["candidates"][0];
    assert!(c["effect"].is_string() && c["heldout_nrmse"].is_object() && c["aic"].is_number());
    let r = &j["regimes"][0];
    assert!(r["name"].is_string() && r["nrmse_before"].is_object() && r["nrmse_after"].is_object());
    assert!(out.join("report.md").exists() && out.join("time_f_a.png").exists());
    // The augmented model replays the record with the gap at the noise floor.
    let aug = ModelFile::load(&out.join("model.augmented.yaml")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(aug.effects.len(), 1);
    let b = aug.bench(&aug.effects).unwrap_or_else(|e| panic!("{e}"));
    let y = tendon_gap::replay::simulate(&aug, &b, &rec).unwrap_or_else(|e| panic!("{e}"));
    let n = tendon_gap::metrics::nrmse(&rec.outputs[1], &y[1], None);
    assert!(n < 0.005, "augmented model NRMSE f_a = {n}");
    assert!(matches!(tendon_gap::run(&models_dir().join("nope.yaml"), &csv, &out, &Options::default()), Err(GapError::Io { .. })));
}
