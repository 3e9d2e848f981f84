//! `scripts/install.sh PREFIX` makes a Tendon that runs without the checkout: install into a temporary
//! prefix, move the prefix to another folder outside the checkout, and run from there with an environment
//! that knows nothing of the checkout (only `PREFIX/setup.sh`): `tendon launch` of the installed
//! `default.yaml` for 1 s (its summary numbers follow from the config's rates and its 100 N step, and
//! equal a run of the checkout's own config), and an rclpy publisher of the installed `tendon_msgs`
//! heard by the installed `tendon topic echo`. Every DDS process runs in a private network namespace.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use anyhow::{ensure, Context, Result};
use tendon_tests::{bin, profile_dir, repo_root, venv_dir, venv_python, Netns, Proc, TestDir};

/// A folder under the system temp dir (outside the checkout, unlike `TestDir`), removed on drop.
struct Outside(PathBuf);

impl Outside {
    fn new(tag: &str) -> Result<Outside> {
        static N: AtomicU32 = AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!("tendon-install-{tag}-{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)));
        if p.exists() {
            std::fs::remove_dir_all(&p)?;
        }
        std::fs::create_dir_all(&p)?;
        let root = std::fs::canonicalize(repo_root())?;
        let canon = std::fs::canonicalize(&p)?;
        ensure!(!canon.starts_with(&root), "{} is inside the checkout {}", canon.display(), root.display());
        Ok(Outside(canon))
    }
}

impl Drop for Outside {
    fn drop(&mut self) {
        if std::env::var_os("TENDON_KEEP_LOGS").is_none_or(|v| v != "1") {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Installs into `<outside>/staged` from this test's binaries, then moves it to `<outside>/moved`.
fn install_and_move(dir: &TestDir, outside: &Outside, python: &str) -> Result<PathBuf> {
    let staged = outside.0.join("staged");
    let mut c = Command::new(repo_root().join("scripts/install.sh"));
    c.arg(&staged).args(["--no-build", "--python", python, "--bin-dir"]).arg(profile_dir()?);
    if python == "yes" {
        c.env("TENDON_VENV", venv_dir());
    }
    // The rclpy build runs CMake over the rosidl generators: minutes on a loaded machine.
    Proc::spawn(dir, "install", c)?.wait_success(Duration::from_secs(900))?;
    let moved = outside.0.join("moved");
    std::fs::rename(&staged, &moved).context("moving the prefix")?;
    ensure!(!staged.exists() && moved.join("setup.sh").is_file(), "the prefix did not move");
    Ok(moved)
}

/// `bash -c '. PREFIX/setup.sh && cd PREFIX && <shell>'` inside `ns` with an environment emptied of
/// everything but a system PATH: what the installed tools find, they find through the prefix.
fn in_prefix(ns: &Netns, prefix: &Path, shell: &str) -> Command {
    let mut cmd = ns.command("env");
    cmd.args(["-i", "PATH=/usr/bin:/bin", "HOME=/tmp", "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST", "TENDON_ONLY_LOOPBACK=1", "bash", "-c"])
        .arg(format!(". '{p}/setup.sh' && cd '{p}' && {shell}", p = prefix.display()));
    cmd
}

/// `node: key = value` lines of `tendon launch`'s summary.
fn summary(stdout: &str) -> BTreeMap<String, String> {
    stdout
        .lines()
        .filter_map(|l| {
            let (node, rest) = l.split_once(": ")?;
            let (k, v) = rest.split_once(" = ")?;
            Some((format!("{node}.{k}"), v.trim().to_string()))
        })
        .collect()
}

fn number(s: &BTreeMap<String, String>, key: &str) -> Result<f64> {
    s.get(key).with_context(|| format!("summary has no {key}: {s:?}"))?.parse::<f64>().with_context(|| format!("{key} is not a number"))
}

#[test]
fn installed_prefix_moved_outside_the_checkout_runs_the_default_launch() -> Result<()> {
    let dir = TestDir::new("install_launch")?;
    let outside = Outside::new("launch")?;
    let prefix = install_and_move(&dir, &outside, "no")?;
    for f in [
        "bin/tendon",
        "bin/plant_simulator",
        "bin/sea_impedance_node",
        "bin/bag_recorder",
        "share/tendon/launch-configs/default.yaml",
        "share/tendon/models/sea_bench.yaml",
        "share/tendon/sweep-tables/sweep_table.json",
        "share/tendon_msgs/msg/SeaState.msg",
    ] {
        ensure!(prefix.join(f).is_file(), "{f} not installed");
    }
    let ns = Netns::new("install")?;
    ns.assert_isolated()?;
    let cfg = prefix.join("share/tendon/launch-configs/default.yaml");
    let launch = format!("exec tendon launch '{}' sim_duration_s:=1 record:=false -q", cfg.display());
    let mut p = Proc::spawn(&dir, "installed_launch", in_prefix(&ns, &prefix, &launch))?;
    p.wait_success(Duration::from_secs(120))?;
    let s = summary(&p.stdout()?);

    // default.yaml: command_rate_hz = 1000, so 1 s is 1000 control ticks; the controller answers
    // t_0 … t_1000 (1001 commands); no command missed or refused.
    ensure!(number(&s, "plant.control_ticks")? == 1000.0, "control ticks {:?}", s.get("plant.control_ticks"));
    ensure!(number(&s, "plant.simulated_s")? == 1.0);
    ensure!(number(&s, "sea_controller.commands_sent")? == 1001.0);
    ensure!(number(&s, "plant.command_timeouts")? == 0.0 && number(&s, "plant.rejected_commands")? == 0.0);
    // The reference steps 0 → 100 N at 0.5 s while the spring force is still 0: the largest error is
    // that step, 100 N; a tracking loop never errs by more than its step.
    let max_err = number(&s, "plant.force_tracking_max_error_n")?;
    ensure!((max_err - 100.0).abs() < 1e-3, "max tracking error {max_err} N, expected the 100 N step");

    // The checkout's binaries on the checkout's config give the same deterministic run.
    let mut c = ns.command(bin("tendon"));
    c.arg("launch").arg(repo_root().join("launch-configs/default.yaml")).args(["sim_duration_s:=1", "record:=false", "-q"]);
    let mut q = Proc::spawn(&dir, "checkout_launch", c)?;
    q.wait_success(Duration::from_secs(120))?;
    let t = summary(&q.stdout()?);
    for k in ["plant.control_ticks", "plant.force_tracking_rms_error_n", "plant.force_tracking_max_error_n", "sea_controller.commands_sent"]
    {
        ensure!(s.get(k) == t.get(k), "{k}: installed {:?} vs checkout {:?}", s.get(k), t.get(k));
    }
    Ok(())
}

/// rclpy from the venv, with the prefix's `tendon_msgs` (its `lib/python3*/site-packages` first on
/// PYTHONPATH), publishes a StiffnessCommand; the installed `tendon topic echo` receives it.
#[test]
fn installed_tendon_msgs_for_rclpy_talk_to_the_installed_tendon() -> Result<()> {
    let Some(py) = venv_python() else {
        ensure!(std::env::var_os("TENDON_REQUIRE_VENV").is_none(), "TENDON_REQUIRE_VENV=1 but no venv at {}", venv_dir().display());
        eprintln!("skipped: no venv (scripts/setup-venv.sh)");
        return Ok(());
    };
    let dir = TestDir::new("install_rclpy")?;
    let outside = Outside::new("rclpy")?;
    let prefix = install_and_move(&dir, &outside, "yes")?;
    let script = outside.0.join("pub.py");
    std::fs::write(
        &script,
        "import sys, time, rclpy, tendon_msgs\n\
         from tendon_msgs.msg import StiffnessCommand\n\
         assert tendon_msgs.__file__.startswith(sys.argv[1]), tendon_msgs.__file__\n\
         rclpy.init()\n\
         node = rclpy.create_node('installed_publisher')\n\
         pub = node.create_publisher(StiffnessCommand, '/install_check', 10)\n\
         end = time.time() + 40.0\n\
         while time.time() < end:\n\
         \x20   pub.publish(StiffnessCommand(joint='knee', stiffness_n_per_m=1234.5))\n\
         \x20   time.sleep(0.1)\n",
    )?;
    let ns = Netns::new("install-py")?;
    ns.assert_isolated()?;
    let echo = "exec tendon topic echo /install_check tendon_msgs/msg/StiffnessCommand --once --format json --timeout 40";
    let mut e = Proc::spawn(&dir, "echo", in_prefix(&ns, &prefix, echo))?;
    let publisher = format!("exec '{}' -u '{}' '{}'", py.display(), script.display(), prefix.display());
    let mut pubp = Proc::spawn(&dir, "publisher", in_prefix(&ns, &prefix, &publisher))?;
    e.wait_success(Duration::from_secs(60))?;
    let out = e.stdout()?;
    let v: serde_json::Value = serde_json::from_str(out.lines().find(|l| l.trim_start().starts_with('{')).unwrap_or("null"))
        .with_context(|| format!("echo printed {out:?}"))?;
    ensure!(v["joint"] == "knee" && v["stiffness_n_per_m"].as_f64() == Some(1234.5), "echoed {v}");
    pubp.interrupt()?;
    let _ = pubp.wait_timeout(Duration::from_secs(10));
    Ok(())
}
