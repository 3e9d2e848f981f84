//! `tendon experiment <name>` as a test step: runs it in its own private network namespace, prints
//! every figure, and fails naming each figure that does not hold.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use serde_json::Value;

use crate::{bin, Netns, Proc, TestDir};

/// Runs `tendon experiment <name> --out DIR` (bounded by `timeout`) and returns its results.json
/// once every figure holds and the exit is 0.
pub fn run_experiment(name: &str, timeout: Duration) -> Result<Value> {
    let dir = TestDir::new(name)?;
    let ns = Netns::new(name)?;
    ns.assert_isolated()?;
    let out = dir.path().join("out");
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(["experiment", name, "--out"]).arg(&out);
    let mut p = Proc::spawn(&dir, name, cmd)?;
    let status = p.wait_timeout(timeout)?;
    let text =
        std::fs::read_to_string(out.join("results.json")).with_context(|| format!("{name}: no results.json ({status}); {}", p.tails()))?;
    let results: Value = serde_json::from_str(&text)?;
    let figures = results["figures"].as_array().context("figures")?;
    ensure!(!figures.is_empty(), "{name}: no figures");
    for f in figures {
        let holds = if f["holds"] == true { "holds" } else { "FAILS" };
        eprintln!("{name}: {} = {} {} (target {}) {holds}", f["name"], f["value"], f["unit"].as_str().unwrap_or(""), f["target"]);
    }
    let failing: Vec<String> =
        figures.iter().filter(|f| f["holds"] != true).map(|f| format!("{} = {} (target {})", f["name"], f["value"], f["target"])).collect();
    ensure!(failing.is_empty(), "{name}: figures that do not hold: {failing:#?}; {}", p.tails());
    ensure!(status.success(), "{name}: exit {status} although every figure holds; {}", p.tails());
    Ok(results)
}

/// The value of the first figure whose name starts with `prefix`.
pub fn figure(results: &Value, prefix: &str) -> Result<f64> {
    results["figures"]
        .as_array()
        .and_then(|fs| fs.iter().find(|f| f["name"].as_str().is_some_and(|n| n.starts_with(prefix))))
        .and_then(|f| f["value"].as_f64())
        .with_context(|| format!("no figure starting with {prefix:?}"))
}
