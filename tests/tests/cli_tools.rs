//! `tendon topic|node|param` from the outside: bad input is refused with exit code 2 and a reason that
//! names the culprit; an absent graph gives exit code 1 after the bounded wait; and a Tendon-to-Tendon
//! `topic pub` → `topic echo` round trip of the custom tendon_msgs type keeps every value.
//! Every command runs inside a private network namespace (they may open a DDS participant).

use std::{process::ExitStatus, time::Duration, time::Instant};

use anyhow::{ensure, Result};
use serde_json::Value;
use tendon_tests::{bin, Netns, Proc, TestDir};

/// Runs `tendon <args>` in `ns` to completion (at most `timeout`).
fn tendon(ns: &Netns, dir: &TestDir, name: &str, args: &[&str], timeout: Duration) -> Result<(ExitStatus, String, String)> {
    let mut cmd = ns.command(bin("tendon"));
    cmd.args(args);
    let mut p = Proc::spawn(dir, name, cmd)?;
    let status = p.wait_timeout(timeout)?;
    Ok((status, p.stdout()?, p.stderr()?))
}

/// Expects exit code `code` and every `needles` in stderr.
fn expect(r: &(ExitStatus, String, String), code: i32, needles: &[&str], what: &str) -> Result<()> {
    let (status, out, err) = r;
    ensure!(status.code() == Some(code), "{what}: exit {status}, want {code}\nstdout: {out}\nstderr: {err}");
    for n in needles {
        ensure!(err.contains(n), "{what}: stderr lacks '{n}': {err}");
    }
    Ok(())
}

#[test]
fn bad_input_is_refused_with_exit_2_and_the_reason() -> Result<()> {
    let dir = TestDir::new("cli_bad_input")?;
    let ns = Netns::new("cli-bad")?;
    ns.assert_isolated()?;
    let t = Duration::from_secs(20);
    let cases: &[(&[&str], &[&str])] = &[
        // Malformed YAML, unknown field, wrong field type, unknown and malformed type names.
        (&["topic", "pub", "/x", "std_msgs/msg/String", "{data: [unclosed"], &["YAML"]),
        (&["topic", "pub", "/x", "std_msgs/msg/String", "{nope: 1}", "--once"], &["nope"]),
        (&["topic", "pub", "/x", "tendon_msgs/msg/StiffnessCommand", "{stiffness_n_per_m: stiff}"], &["stiffness_n_per_m"]),
        (&["topic", "pub", "/x", "no_such_pkg/msg/Nope", "{}"], &["no definition for no_such_pkg/msg/Nope"]),
        (&["topic", "pub", "/x", "String", "{}"], &["not a message type name"]),
        (&["topic", "echo", "/x", "no_such_pkg/msg/Nope", "--once"], &["no_such_pkg/msg/Nope"]),
        // Bad numbers.
        (&["topic", "pub", "/x", "std_msgs/msg/String", "{}", "--rate", "0"], &["--rate"]),
        (&["topic", "pub", "/x", "std_msgs/msg/String", "{}", "--times", "0"], &["--times"]),
        (&["topic", "hz", "/x", "--window", "0"], &["--window"]),
        (&["node", "list", "--spin-time=-1"], &["--spin-time"]),
        (&["topic", "echo", "/x", "--timeout=nan"], &["--timeout"]),
        // Parameters: a value that is no parameter, a node name that is no name.
        (&["param", "set", "/sea/sea_controller", "rate_hz", "{a: 1}"], &["rate_hz", "not a parameter value"]),
        (&["param", "get", "/sea/9bad node", "rate_hz"], &["not a fully qualified node name"]),
        // clap's own refusals.
        (&["topic", "pub", "/x"], &["TYPE"]),
        (&["param", "frobnicate"], &["frobnicate"]),
    ];
    for (i, (args, needles)) in cases.iter().enumerate() {
        let r = tendon(&ns, &dir, &format!("case{i}"), args, t)?;
        expect(&r, 2, needles, &args.join(" "))?;
    }
    Ok(())
}

#[test]
fn an_absent_graph_gives_exit_1_after_the_bounded_wait() -> Result<()> {
    let dir = TestDir::new("cli_absent")?;
    let ns = Netns::new("cli-absent")?;
    let t = Duration::from_secs(30);
    let start = Instant::now();
    let r = tendon(&ns, &dir, "echo", &["topic", "echo", "/nobody", "--once", "--timeout", "1"], t)?;
    expect(&r, 1, &["no publisher on /nobody"], "echo")?;
    let r = tendon(&ns, &dir, "hz", &["topic", "hz", "/nobody", "--timeout", "1"], t)?;
    expect(&r, 1, &["no publisher on /nobody"], "hz")?;
    let r = tendon(&ns, &dir, "get", &["param", "get", "/no_such_node", "x", "--timeout", "1"], t)?;
    expect(&r, 1, &["/no_such_node", "no get_parameters service"], "param get")?;
    let r =
        tendon(&ns, &dir, "pub", &["topic", "pub", "/nobody", "std_msgs/msg/String", "{data: x}", "--once", "--max-wait-time-s", "1"], t)?;
    expect(&r, 1, &["0 of 1 subscriptions matched"], "pub")?;
    // Four 1 s waits plus four participant start-ups; a wait that ignored its bound would take ≥ 10 s.
    ensure!(start.elapsed() < Duration::from_secs(20), "took {:?}", start.elapsed());
    // An empty graph lists nothing but the tool's own hidden node (with -a).
    let r = tendon(&ns, &dir, "nodes", &["node", "list", "--spin-time", "0.5"], t)?;
    ensure!(r.0.success() && r.1.trim().is_empty(), "node list in an empty graph: {r:?}");
    let r = tendon(&ns, &dir, "nodes_all", &["node", "list", "-a", "--spin-time", "0.5"], t)?;
    ensure!(r.0.success() && r.1.trim().starts_with("/_tendon_cli_"), "node list -a: {r:?}");
    Ok(())
}

#[test]
fn pub_to_echo_keeps_every_field_of_a_tendon_message() -> Result<()> {
    let dir = TestDir::new("cli_roundtrip")?;
    let ns = Netns::new("cli-rt")?;
    ns.assert_isolated()?;
    let yaml = "{header: {stamp: {sec: 3, nanosec: 250}, frame_id: knee}, joint: knee, \
                stiffness_n_per_m: 1234.5678, damping_n_s_per_m: 0.1, setpoint_m: -0.03125, ramp_time_s: 2.0}";
    // The publisher waits for the echo's reader, publishes 3 times at 20 Hz; the echo prints 2.
    let mut pub_cmd = ns.command(bin("tendon"));
    pub_cmd.args(["topic", "pub", "/cli_rt/stiffness", "tendon_msgs/msg/StiffnessCommand", yaml, "--times", "3", "--rate", "20"]);
    let mut publisher = Proc::spawn(&dir, "pub", pub_cmd)?;
    let mut echo_cmd = ns.command(bin("tendon"));
    echo_cmd.args(["topic", "echo", "/cli_rt/stiffness", "--count", "2", "--format", "json", "--timeout", "20"]);
    let mut echo = Proc::spawn(&dir, "echo", echo_cmd)?;
    echo.wait_success(Duration::from_secs(30))?;
    publisher.wait_success(Duration::from_secs(30))?;
    let lines: Vec<Value> = echo.stdout()?.lines().map(serde_json::from_str).collect::<Result<_, _>>()?;
    ensure!(lines.len() == 2, "{lines:?}");
    let want = serde_json::json!({
        "header": {"stamp": {"sec": 3, "nanosec": 250}, "frame_id": "knee"},
        "joint": "knee", "stiffness_n_per_m": 1234.5678, "damping_n_s_per_m": 0.1,
        "setpoint_m": -0.03125, "ramp_time_s": 2.0
    });
    for l in &lines {
        ensure!(*l == want, "echoed {l}\nwant {want}");
    }
    ensure!(publisher.stdout()?.matches("publishing #").count() == 3, "{}", publisher.stdout()?);
    Ok(())
}
