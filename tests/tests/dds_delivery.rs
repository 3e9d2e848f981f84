//! DDS delivery the recorder depends on (issue 3): samples a reader has received stay readable after
//! their writer is gone. rustdds 0.15.1 made every received-but-untaken sample of a lost reliable
//! writer unreadable (third_party/rustdds/TENDON_PATCH.md): a recorder lagging 0.5 s behind a plant
//! that then exited lost the bag's last 1 900 states and reported 0 drops.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use tendon_tests::{bin, Netns, Proc, TestDir};

#[test]
fn a_lagging_reader_keeps_what_it_received_after_the_writer_is_gone() -> Result<()> {
    let dir = TestDir::new("dds_lost_writer")?;
    let ns = Netns::new("ddslost")?;
    ns.assert_isolated()?;
    let out = dir.path().join("probe.jsonl");
    let topic = "/lost_writer/stiffness";
    // The reader takes nothing for 3 s; the writer publishes 5 samples, waits 0.3 s and exits.
    let mut sub = ns.command(bin("tendon_probe"));
    sub.arg("--out").arg(&out).args(["--hold-s", "3", "--min-count", "5", "--timeout-s", "20", &format!("{topic}:StiffnessCommand")]);
    let mut sub = Proc::spawn(&dir, "probe_sub", sub)?;
    let mut publ = ns.command(bin("tendon_probe"));
    publ.args([
        "--pub",
        &format!("{topic}:StiffnessCommand"),
        "{stiffness_n_per_m: 1.0e4}",
        "--count",
        "5",
        "--interval-s",
        "0.05",
        "--linger-s",
        "0.3",
    ]);
    let mut publ = Proc::spawn(&dir, "probe_pub", publ)?;
    publ.wait_success(Duration::from_secs(40))?;
    sub.wait_success(Duration::from_secs(40))?;
    let err = sub.stderr()?;
    // The case under test: the writer was already gone (unmatched) when the reader took.
    ensure!(err.contains("publishers now [0]"), "the writer was still matched after the hold: {}", sub.tails());
    let lines = std::fs::read_to_string(&out).with_context(|| out.display().to_string())?.lines().count();
    ensure!(lines == 5, "reader got {lines} of 5 samples after the writer left\n{}", sub.tails());
    Ok(())
}
