//! Parameters as a schema, from the outside: `docs/parameters.md` is what the node binaries declare
//! (`scripts/gen-param-docs.sh --check`), every binary's declared ranges agree with its `validate()`
//! (`--describe-params=check`), and the declaration a binary prints carries the numbers of its law.
//! `--describe-params` exits before any DDS participant exists; the binaries still run inside a
//! private network namespace (the project's rule for node binaries).

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;
use tendon_tests::{bin, profile_dir, repo_root, Netns, Proc, TestDir};

/// Every node binary (the list `scripts/gen-param-docs.sh` documents).
const NODE_BINS: [&str; 12] = [
    "sea_impedance_node",
    "force_reference_node",
    "virtual_leg_node",
    "amasc_setpoint_node",
    "stiffness_scheduler_node",
    "raibert_node",
    "cpg_node",
    "plant_simulator",
    "amasc_plant",
    "virtual_leg_plant",
    "hopper_plant",
    "quadruped_plant",
];

fn run(ns: &Netns, dir: &TestDir, name: &str, exe: &std::path::Path, args: &[&str]) -> Result<(Option<i32>, String, String)> {
    let mut cmd = ns.command(exe);
    cmd.args(args);
    let mut p = Proc::spawn(dir, name, cmd)?;
    let st = p.wait_timeout(Duration::from_secs(60))?;
    Ok((st.code(), p.stdout()?, p.stderr()?))
}

#[test]
fn docs_parameters_md_is_what_the_binaries_declare() -> Result<()> {
    let dir = TestDir::new("param_docs")?;
    let ns = Netns::new("paramdocs")?;
    for b in NODE_BINS {
        bin(b); // builds the workspace binaries if one is missing
    }
    let script = repo_root().join("scripts/gen-param-docs.sh");
    let mut cmd = ns.command("bash");
    cmd.arg(&script).arg("--check");
    // Already inside a namespace; binaries from this test's profile.
    cmd.env("TENDON_PARAM_DOCS_IN_NETNS", "1").env("TENDON_BIN_DIR", profile_dir()?);
    let mut p = Proc::spawn(&dir, "gen_param_docs", cmd)?;
    let st = p.wait_timeout(Duration::from_secs(120))?;
    ensure!(st.success(), "docs/parameters.md is stale (regenerate: scripts/gen-param-docs.sh):\n{}\n{}", p.stdout()?, p.stderr()?);
    Ok(())
}

#[test]
fn every_binary_s_declared_ranges_agree_with_its_validate() -> Result<()> {
    let dir = TestDir::new("param_ranges")?;
    let ns = Netns::new("paramranges")?;
    let mut failures = Vec::new();
    for b in NODE_BINS {
        let (code, out, err) = run(&ns, &dir, b, &bin(b), &["--describe-params=check"])?;
        // Notes (a value only the schema refuses, an edge a declared cross-field rule refuses) are
        // printed for review; errors fail.
        print!("{out}");
        if code != Some(0) {
            failures.push(format!("{b} (exit {code:?}):\n{out}{err}"));
        }
    }
    ensure!(failures.is_empty(), "declared ranges disagree with validate():\n{}", failures.join("\n"));
    Ok(())
}

fn decl<'a>(decls: &'a [Value], name: &str) -> Result<&'a Value> {
    decls.iter().find(|d| d["name"] == name).with_context(|| format!("no parameter {name}"))
}

#[test]
fn a_binary_s_declaration_carries_its_law_s_numbers() -> Result<()> {
    let dir = TestDir::new("param_json")?;
    let ns = Netns::new("paramjson")?;
    let (code, out, err) = run(&ns, &dir, "sea", &bin("sea_impedance_node"), &["--describe-params=json"])?;
    ensure!(code == Some(0), "sea_impedance_node --describe-params=json: {err}");
    let sea: Vec<Value> = serde_json::from_str(&out)?;
    // sea_control::ForceLoopParams::validate: gains >= 0, limits > 0 (check(.., false/true)).
    let kp = decl(&sea, "force_loop.kp_v_per_m")?;
    ensure!(kp["min"] == serde_json::json!({"value": 0.0, "exclusive": false}) && kp["max"].is_null(), "{kp}");
    ensure!(kp["unit"] == "V/m" && kp["kind"] == "double" && kp["read_only"] == false, "{kp}");
    ensure!(kp["description"].as_str().is_some_and(|d| d.starts_with("K_p")), "{kp}");
    let lim = decl(&sea, "force_loop.command_limit_v")?;
    ensure!(lim["min"] == serde_json::json!({"value": 0.0, "exclusive": true}), "{lim}");
    // lockstep: read-only (the QoS is fixed at start); mode: the four names resolve() accepts.
    ensure!(decl(&sea, "lockstep")?["read_only"] == true);
    let modes: Vec<&str> = decl(&sea, "mode")?["choices"].as_array().into_iter().flatten().filter_map(|c| c["value"].as_str()).collect();
    ensure!(modes == ["force", "stiffness", "zero_force", "open_loop"], "{modes:?}");
    // rate_hz: (0, 2e9] Hz, period_ns's limits (a whole number of ns, at least 1).
    let rate = decl(&sea, "rate_hz")?;
    ensure!(rate["min"]["exclusive"] == true && rate["max"]["value"] == 2e9 && rate["unit"] == "Hz", "{rate}");

    let (code, out, err) = run(&ns, &dir, "cpg", &bin("cpg_node"), &["--describe-params=json"])?;
    ensure!(code == Some(0), "cpg_node --describe-params=json: {err}");
    let cpg: Vec<Value> = serde_json::from_str(&out)?;
    // cpg::CpgParams::validate: α_φ in [0, MAX_PHASE_COUPLING_GAIN_PER_S = 10] 1/s.
    let a = decl(&cpg, "cpg.phase_coupling_gain_per_s")?;
    ensure!(a["min"]["value"] == 0.0 && a["max"]["value"] == 10.0 && a["unit"] == "1/s", "{a}");
    // The node's rate: at least 1 / MAX_DT_S = 20 Hz (the CPG's longest step, 0.05 s).
    ensure!(decl(&cpg, "rate_hz")?["min"] == serde_json::json!({"value": 20.0, "exclusive": false}));
    Ok(())
}
