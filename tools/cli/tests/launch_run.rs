//! Running launches: the process contract, output forwarding, summaries and every way to stop.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::*;
use tendon_launch::{self as launch, ExitKind, LaunchOptions, StopReason};

const T: Duration = Duration::from_secs(20);

#[test]
fn params_file_and_command_line_follow_the_contract() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // Dumps argv (one per line), the params file it was given and two env vars, then exits 0.
    script(
        d.path(),
        "dump.sh",
        &format!(
            r#"out={out}
for a in "$@"; do printf '%s\n' "$a"; done > "$out/argv"
prev=""
for a in "$@"; do
  if [ "$prev" = "--params-file" ]; then cat "$a" > "$out/params"; echo "$a" > "$out/params_path"; fi
  prev="$a"
done
echo "$TENDON_LAUNCH_ID" > "$out/launch_id"
echo "$RUST_LOG" > "$out/rust_log"
"#,
            out = out.display()
        ),
    );
    write(d.path(), "params/plant.yaml", "/**:\n  ros__parameters:\n    plant:\n      damping_n_s_per_m: 0.5\n      mass_kg: 1.0\n");
    let cfg = write(
        d.path(),
        "cfg.yaml",
        r#"
launch:
  - arg: {name: seed, default: "1"}
  - node:
      pkg: tendon
      exec: ./dump.sh
      name: plant
      namespace: /sea
      on_exit: shutdown
      param:
        - {name: use_sim_time, value: true}
        - {from: params/plant.yaml}
        - {name: plant, value: {mass_kg: 14.0}}
        - {name: seed, value: $(var seed)}
      remap:
        - {from: command, to: /sea/command}
        - {from: state, to: /sea/state}
      env: {RUST_LOG: info}
"#,
    );
    let r = run_tendon(&["launch", cfg.to_str().unwrap(), "seed:=7"], T);
    assert!(r.status.success(), "stderr: {}", r.stderr);

    let argv = std::fs::read_to_string(out.join("argv")).unwrap();
    let params_path = std::fs::read_to_string(out.join("params_path")).unwrap();
    let params_path = params_path.trim();
    let expected_argv = [
        "--ros-args",
        "-r",
        "__node:=plant",
        "-r",
        "__ns:=/sea",
        "--params-file",
        params_path,
        "-r",
        "command:=/sea/command",
        "-r",
        "state:=/sea/state",
    ];
    assert_eq!(argv.lines().collect::<Vec<_>>(), expected_argv);
    assert!(params_path.ends_with("/sea.plant.yaml"), "{params_path}");
    // The private params dir is removed at the end.
    assert!(!std::path::Path::new(params_path).exists());

    let params = std::fs::read_to_string(out.join("params")).unwrap();
    assert_eq!(
        params,
        "/sea/plant:\n  ros__parameters:\n    use_sim_time: true\n    plant:\n      damping_n_s_per_m: 0.5\n      mass_kg: 14.0\n    seed: 7\n"
    );
    let id = std::fs::read_to_string(out.join("launch_id")).unwrap();
    assert!(id.trim().len() > 8, "launch id '{id}'");
    assert_eq!(std::fs::read_to_string(out.join("rust_log")).unwrap(), "info\n");
}

#[test]
fn dry_run_prints_commands_and_params_without_starting() {
    let d = tempfile::tempdir().unwrap();
    let marker = d.path().join("started");
    script(d.path(), "n.sh", &format!("touch {}", marker.display()));
    let cfg =
        write(d.path(), "cfg.yaml", "launch:\n  - node: {exec: ./n.sh, name: ctl, namespace: sea, param: [{name: gain, value: 2.5}]}\n");
    let r = run_tendon(&["launch", "--dry-run", cfg.to_str().unwrap(), "-p", "ctl:limits.max_n=40"], T);
    assert!(r.status.success(), "stderr: {}", r.stderr);
    assert!(r.stdout.contains("n.sh --ros-args -r __node:=ctl -r __ns:=/sea --params-file '<params-dir>/sea.ctl.yaml'"), "{}", r.stdout);
    assert!(r.stdout.contains("/sea/ctl:\n  ros__parameters:\n    gain: 2.5\n    limits:\n      max_n: 40\n"), "{}", r.stdout);
    std::thread::sleep(Duration::from_millis(200));
    assert!(!marker.exists(), "dry run started a process");
}

#[test]
fn output_is_prefixed_per_line_and_summaries_are_collected() {
    let d = tempfile::tempdir().unwrap();
    script(
        d.path(),
        "talker.sh",
        r#"i=0
while [ $i -lt 300 ]; do echo "line talker $i abcdefghijklmnopqrstuvwxyz0123456789"; i=$((i+1)); done
echo "to stderr" >&2
echo 'TENDON_SUMMARY {"rms_error_m": 0.0012345678, "steps": 3000}'
printf 'no newline at end'"#,
    );
    script(
        d.path(),
        "other.sh",
        r#"i=0
while [ $i -lt 300 ]; do echo "line other $i abcdefghijklmnopqrstuvwxyz0123456789"; i=$((i+1)); done
echo 'TENDON_SUMMARY {"settle_s": 0.25}'
echo 'TENDON_SUMMARY {"peak_n": 123456.789}'"#,
    );
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./talker.sh, name: talker, required: false}\n  - node: {exec: ./other.sh, name: other, required: false}\n",
    );
    let logs = d.path().join("logs");
    let r = run_tendon(&["launch", cfg.to_str().unwrap(), "--log-dir", logs.to_str().unwrap()], T);
    assert!(r.status.success(), "stderr: {}", r.stderr);
    let mut counts = [0usize; 2];
    for line in r.stdout.lines() {
        if let Some(rest) = line.strip_prefix("[talker] line talker ") {
            assert!(rest.ends_with(" abcdefghijklmnopqrstuvwxyz0123456789"), "mixed line: {line}");
            counts[0] += 1;
        } else if let Some(rest) = line.strip_prefix("[other] line other ") {
            assert!(rest.ends_with(" abcdefghijklmnopqrstuvwxyz0123456789"), "mixed line: {line}");
            counts[1] += 1;
        }
    }
    assert_eq!(counts, [300, 300]);
    assert!(r.stdout.contains("[talker] no newline at end\n"));
    assert!(r.stderr.contains("[talker] to stderr\n"), "{}", r.stderr);
    assert!(!r.stdout.contains("TENDON_SUMMARY"), "summary forwarded raw");
    let block = r.stdout.split_once("== summary ==\n").map(|(_, b)| b).unwrap();
    assert_eq!(block, "talker: rms_error_m = 0.00123457\ntalker: steps = 3000\nother: settle_s = 0.25\nother: peak_n = 123457\n");
    // The log file keeps the raw lines, summary included.
    let log = std::fs::read_to_string(logs.join("talker.log")).unwrap();
    assert!(log.contains("TENDON_SUMMARY {\"rms_error_m\""));
    assert_eq!(log.lines().filter(|l| l.starts_with("line talker ")).count(), 300);

    // Same through the library.
    let cfg = launch::load(&cfg, &[]).unwrap();
    let opts = LaunchOptions { quiet: true, ..LaunchOptions::default() };
    let o = launch::run(&cfg, &opts).unwrap();
    assert!(o.success(), "{:?}", o.problems);
    assert_eq!(o.stop_reason, StopReason::AllExited);
    let expected: Vec<(String, serde_json::Value)> = vec![
        ("talker".into(), serde_json::json!({"rms_error_m": 0.0012345678, "steps": 3000})),
        ("other".into(), serde_json::json!({"settle_s": 0.25})),
        ("other".into(), serde_json::json!({"peak_n": 123456.789})),
    ];
    assert_eq!(o.summaries, expected);
}

#[test]
fn on_exit_shutdown_node_ends_the_launch_cleanly() {
    let d = tempfile::tempdir().unwrap();
    script(d.path(), "plant.sh", "sleep 0.3; exit 0");
    trap_node(d.path(), "ctl");
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./plant.sh, name: plant, on_exit: shutdown}\n  - node: {exec: ./ctl.sh, name: ctl}\n",
    );
    let r = run_tendon(&["launch", cfg.to_str().unwrap()], T);
    assert_eq!(r.status.code(), Some(0), "stderr: {}", r.stderr);
    assert!(r.stdout.contains("[ctl] got SIGINT"), "{}", r.stdout);
    assert!(r.elapsed < Duration::from_secs(4), "took {:?}", r.elapsed);

    let cfg = launch::load(&cfg, &[]).unwrap();
    let o = launch::run(&cfg, &LaunchOptions { quiet: true, ..Default::default() }).unwrap();
    assert_eq!(o.stop_reason, StopReason::NodeShutdown { node: "plant".into() });
    assert!(o.success());
    assert_eq!(o.exit[0].status, ExitKind::Code(0));
    assert!(o.exit[0].before_stop);
    assert_eq!(o.exit[1].status, ExitKind::Code(0));
    assert!(!o.exit[1].before_stop);
}

#[test]
fn duration_stops_the_launch_cleanly() {
    let d = tempfile::tempdir().unwrap();
    trap_node(d.path(), "a");
    trap_node(d.path(), "b");
    let cfg =
        write(d.path(), "cfg.yaml", "launch:\n  - node: {exec: ./a.sh, name: a}\n  - node: {exec: ./b.sh, name: b}\nduration_s: 0.6\n");
    let r = run_tendon(&["launch", cfg.to_str().unwrap()], T);
    assert_eq!(r.status.code(), Some(0), "stderr: {}", r.stderr);
    assert!(r.elapsed >= Duration::from_millis(600), "took {:?}", r.elapsed);
    assert!(r.elapsed < Duration::from_secs(4), "took {:?}", r.elapsed);
    assert!(r.stdout.contains("[a] got SIGINT") && r.stdout.contains("[b] got SIGINT"));

    // The option overrides the file.
    let cfg = launch::load(&cfg, &[]).unwrap();
    let start = std::time::Instant::now();
    let o = launch::run(&cfg, &LaunchOptions { quiet: true, duration_s: Some(0.2), ..Default::default() }).unwrap();
    assert_eq!(o.stop_reason, StopReason::Duration { duration_s: 0.2 });
    assert!(start.elapsed() < Duration::from_millis(1500), "{:?}", start.elapsed());
    assert!(o.success(), "{:?}", o.problems);
}

#[test]
fn sigint_to_the_launcher_stops_all_children_cleanly() {
    let d = tempfile::tempdir().unwrap();
    trap_node(d.path(), "a");
    trap_node(d.path(), "b");
    let cfg = write(d.path(), "cfg.yaml", "launch:\n  - node: {exec: ./a.sh, name: a}\n  - node: {exec: ./b.sh, name: b}\n");
    let run = spawn_tendon(&["launch", cfg.to_str().unwrap()]);
    let pa = read_pid(&d.path().join("a.pid"), T);
    let pb = read_pid(&d.path().join("b.pid"), T);
    let launcher = nix::unistd::Pid::from_raw(run.child.id() as i32);
    nix::sys::signal::kill(launcher, nix::sys::signal::Signal::SIGINT).unwrap();
    let r = run.finish(T);
    assert_eq!(r.status.code(), Some(0), "stderr: {}", r.stderr);
    assert!(r.stdout.contains("[a] got SIGINT") && r.stdout.contains("[b] got SIGINT"));
    assert!(!pid_alive(pa) && !pid_alive(pb));
}

#[test]
fn required_node_exiting_early_fails_the_launch_and_stops_the_others() {
    let d = tempfile::tempdir().unwrap();
    script(d.path(), "bad.sh", "sleep 0.3; exit 3");
    trap_node(d.path(), "ctl");
    let cfg = write(d.path(), "cfg.yaml", "launch:\n  - node: {exec: ./ctl.sh, name: ctl}\n  - node: {exec: ./bad.sh, name: estimator}\n");
    let r = run_tendon(&["launch", cfg.to_str().unwrap()], T);
    assert_eq!(r.status.code(), Some(1), "stderr: {}", r.stderr);
    assert!(r.stderr.contains("required node 'estimator' (/estimator) exited with status 3 before shutdown was requested"), "{}", r.stderr);
    assert!(r.stdout.contains("[ctl] got SIGINT"));
    assert!(!pid_alive(read_pid(&d.path().join("ctl.pid"), T)));

    let cfg = launch::load(&cfg, &[]).unwrap();
    let o = launch::run(&cfg, &LaunchOptions { quiet: true, ..Default::default() }).unwrap();
    assert_eq!(o.failed_node.as_deref(), Some("estimator"));
    assert_eq!(o.stop_reason, StopReason::RequiredNodeExited { node: "estimator".into() });
    assert_eq!(o.exit[1].status, ExitKind::Code(3));
    assert_eq!(o.exit[0].status, ExitKind::Code(0));
}

#[test]
fn sigkilled_launcher_leaves_no_children_behind() {
    let d = tempfile::tempdir().unwrap();
    for name in ["a", "b", "c"] {
        script(d.path(), &format!("{name}.sh"), &format!("echo $$ > {}/{name}.pid\nwhile true; do sleep 0.05; done", d.path().display()));
    }
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./a.sh, name: a}\n  - node: {exec: ./b.sh, name: b}\n  - node: {exec: ./c.sh, name: c}\n",
    );
    let mut run = spawn_tendon(&["launch", cfg.to_str().unwrap()]);
    let pids: Vec<u32> = ["a", "b", "c"].iter().map(|n| read_pid(&d.path().join(format!("{n}.pid")), T)).collect();
    assert!(pids.iter().all(|&p| pid_alive(p)));
    // A SIGKILLed launcher cannot remove its params dir; find it from a child's argv to clean up.
    let cmdline = std::fs::read(format!("/proc/{}/cmdline", pids[0])).unwrap();
    let params_dir = cmdline
        .split(|&b| b == 0)
        .map(|a| std::path::PathBuf::from(String::from_utf8_lossy(a).into_owned()))
        .find(|a| a.extension().is_some_and(|e| e == "yaml"))
        .and_then(|f| f.parent().map(|p| p.to_path_buf()))
        .unwrap();
    run.child.kill().unwrap(); // SIGKILL
    let _ = run.child.wait();
    assert!(
        wait_for(Duration::from_secs(2), || pids.iter().all(|&p| !pid_alive(p))),
        "children still alive 2 s after the launcher was SIGKILLed: {:?}",
        pids.iter().filter(|&&p| pid_alive(p)).collect::<Vec<_>>()
    );
    assert!(params_dir.starts_with(std::env::temp_dir()), "{}", params_dir.display());
    std::fs::remove_dir_all(&params_dir).unwrap();
}

#[test]
fn child_ignoring_sigint_is_killed_after_the_grace_period_and_reported() {
    let d = tempfile::tempdir().unwrap();
    script(
        d.path(),
        "stubborn.sh",
        &format!("trap '' INT\necho $$ > {}/stubborn.pid\nwhile true; do sleep 0.05; done", d.path().display()),
    );
    trap_node(d.path(), "ok");
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./stubborn.sh, name: stubborn}\n  - node: {exec: ./ok.sh, name: ok}\nduration_s: 0.3\n",
    );
    let r = run_tendon(&["launch", cfg.to_str().unwrap(), "--grace-s", "0.5"], T);
    assert_eq!(r.status.code(), Some(1), "stderr: {}", r.stderr);
    assert!(
        r.stderr.contains("node 'stubborn' (/stubborn) did not exit within 0.5 s after SIGINT and was killed with SIGKILL"),
        "{}",
        r.stderr
    );
    assert!(r.elapsed >= Duration::from_millis(800), "{:?}", r.elapsed);
    assert!(r.elapsed < Duration::from_secs(4), "{:?}", r.elapsed);
    assert!(!pid_alive(read_pid(&d.path().join("stubborn.pid"), T)));

    let cfg = launch::load(&cfg, &[]).unwrap();
    let o = launch::run(&cfg, &LaunchOptions { quiet: true, grace_s: 0.3, ..Default::default() }).unwrap();
    assert_eq!(o.failed_node.as_deref(), Some("stubborn"));
    assert!(o.exit[0].killed_after_grace);
    assert_eq!(o.exit[0].status, ExitKind::Signal(9));
    assert!(!o.exit[1].killed_after_grace);
    assert_eq!(o.exit[1].status, ExitKind::Code(0));
}

#[test]
fn node_that_dies_of_sigint_instead_of_exiting_zero_is_a_failure() {
    // `sleep` has no handler: SIGINT kills it, which is not the clean exit 0 the contract asks for.
    let d = tempfile::tempdir().unwrap();
    script(d.path(), "sleeper.sh", "exec sleep 30");
    let cfg = write(d.path(), "cfg.yaml", "launch:\n  - node: {exec: ./sleeper.sh, name: sleeper}\nduration_s: 0.2\n");
    let cfg = launch::load(&cfg, &[]).unwrap();
    let o = launch::run(&cfg, &LaunchOptions { quiet: true, ..Default::default() }).unwrap();
    assert_eq!(o.exit[0].status, ExitKind::Signal(2));
    assert_eq!(o.failed_node.as_deref(), Some("sleeper"));
    assert!(o.problems[0].contains("signal 2 (SIGINT) after being asked to stop"), "{:?}", o.problems);
}

#[test]
fn extra_params_override_file_params() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("params.out");
    script(
        d.path(),
        "dump.sh",
        &format!(
            "prev=\"\"\nfor a in \"$@\"; do [ \"$prev\" = \"--params-file\" ] && cat \"$a\" > {}; prev=\"$a\"; done\nexit 0",
            out.display()
        ),
    );
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./dump.sh, name: plant, on_exit: shutdown, param: [{name: plant, value: {mass_kg: 14.0, k_n_per_m: 100}}]}\n",
    );
    let cfg = launch::load(&cfg, &[]).unwrap();
    let opts = LaunchOptions {
        quiet: true,
        extra_params: vec![("plant".into(), "plant.mass_kg".into(), serde_yaml_ng::Value::from(15.5))],
        ..Default::default()
    };
    let o = launch::run(&cfg, &opts).unwrap();
    assert!(o.success(), "{:?}", o.problems);
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "/plant:\n  ros__parameters:\n    plant:\n      mass_kg: 15.5\n      k_n_per_m: 100\n"
    );
    let bad = LaunchOptions { extra_params: vec![("nobody".into(), "x".into(), serde_yaml_ng::Value::from(1))], ..Default::default() };
    let err = launch::run(&cfg, &bad).unwrap_err().to_string();
    assert!(err.contains("'nobody'") && err.contains("/plant"), "{err}");
}

/// `respawn: true` + `respawn_delay` (ROS 2 launch's names): a node that dies before shutdown —
/// here it exits 3 twice, then is SIGKILLed — is started again after the delay, each time, and the
/// launch ends cleanly at its duration with the respawns counted. A stop cancels a pending respawn.
#[test]
fn respawn_restarts_a_dead_node_after_its_delay_until_the_launch_stops() {
    let d = tempfile::tempdir().unwrap();
    let runs = d.path().join("runs");
    let pidfile = d.path().join("flaky.pid");
    script(
        d.path(),
        "flaky.sh",
        &format!(
            "n=$(cat {runs} 2>/dev/null || echo 0); n=$((n+1)); echo $n > {runs}; echo \"run $n\"\n\
             if [ $n -lt 3 ]; then exit 3; fi\n\
             trap 'echo got SIGINT; exit 0' INT\necho $$ > {pid}.tmp; mv {pid}.tmp {pid}\nwhile true; do sleep 0.05; done",
            runs = runs.display(),
            pid = pidfile.display()
        ),
    );
    trap_node(d.path(), "plant");
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./plant.sh, name: plant}\n  - node: {exec: ./flaky.sh, name: flaky, respawn: true, respawn_delay: 0.2}\n",
    );
    let cfg = launch::load(&cfg, &[]).unwrap();
    assert!(cfg.nodes[1].respawn && !cfg.nodes[0].respawn);
    assert_eq!(cfg.nodes[1].respawn_delay_s, 0.2);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let opts = LaunchOptions { quiet: true, stop: Some(stop.clone()), ..Default::default() };
    let started = std::time::Instant::now();
    let run = std::thread::spawn(move || launch::run(&cfg, &opts).unwrap());
    // Third run: it traps SIGINT and stays up. Kill it hard: it must come back as run 4.
    let pid3 = read_pid(&pidfile, T);
    let after_two = started.elapsed();
    assert!(after_two >= Duration::from_millis(400), "two exits, each restarted after 0.2 s: run 3 up after {after_two:?}");
    std::fs::remove_file(&pidfile).unwrap();
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid3 as i32), nix::sys::signal::Signal::SIGKILL).unwrap();
    let killed = std::time::Instant::now();
    let pid4 = read_pid(&pidfile, T);
    let back = killed.elapsed();
    assert_ne!(pid3, pid4);
    assert!(back >= Duration::from_millis(200), "respawned {back:?} after SIGKILL, before its 0.2 s delay");
    assert_eq!(std::fs::read_to_string(&runs).unwrap().trim(), "4");
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let o = run.join().unwrap();
    assert_eq!(o.stop_reason, StopReason::Requested);
    assert!(o.success(), "{:?}", o.problems);
    assert_eq!(o.exit[1].respawns, 3, "{:?}", o.exit[1]);
    assert_eq!(o.exit[1].pid, pid4);
    assert_eq!(o.exit[1].status, ExitKind::Code(0));
    assert!(!o.exit[1].before_stop);
    assert_eq!(o.exit[0].respawns, 0);
}

#[test]
fn respawn_delay_must_be_seconds() {
    let d = tempfile::tempdir().unwrap();
    for bad in ["-1", "forever", ".nan"] {
        let cfg =
            write(d.path(), "cfg.yaml", &format!("launch:\n  - node: {{exec: ./x.sh, name: x, respawn: true, respawn_delay: {bad}}}\n"));
        let e = launch::load(&cfg, &[]).unwrap_err().to_string();
        assert!(e.contains("respawn_delay") && e.contains("[0, 3600]"), "{bad}: {e}");
    }
}

/// `host:` places nodes (and the recorder) on hosts; `--host NAME` starts only that host's part.
/// Without `--host` the same file runs every node here, which is the single-host reference run.
#[test]
fn host_selects_the_nodes_a_host_starts() {
    let d = tempfile::tempdir().unwrap();
    for s in ["p.sh", "c.sh", "bag_recorder"] {
        script(d.path(), s, "exit 0");
    }
    // `record:` runs `bag_recorder`, looked up beside the running binary (here the test's) and then on
    // PATH: put the stub first on PATH (no other test of this binary records).
    let path = std::env::var_os("PATH").unwrap_or_default();
    let dirs = std::iter::once(d.path().to_path_buf()).chain(std::env::split_paths(&path));
    std::env::set_var("PATH", std::env::join_paths(dirs).unwrap());
    let text = "launch:\n  - node: {exec: ./p.sh, name: plant, namespace: /sea, host: robot}\n  - node: {exec: ./c.sh, name: ctrl, namespace: /sea, host: pc-2}\n\
                record: {topics: [/sea/state], host: laptop.lab}\n";
    let file = write(d.path(), "cfg.yaml", text);
    let cfg = launch::load(&file, &[]).unwrap();
    assert_eq!(cfg.hosts(), ["laptop.lab", "pc-2", "robot"]);
    let on = |host: &str, params: Vec<(String, String, serde_yaml_ng::Value)>| {
        let opts = LaunchOptions { host: Some(host.into()), extra_params: params, ..Default::default() };
        launch::dry_run(&cfg, &opts)
    };
    let robot = on("robot", vec![("ctrl".into(), "rate_hz".into(), 500.0.into()), ("plant".into(), "mass_kg".into(), 2.0.into())]).unwrap();
    assert!(robot.contains("# node plant (/sea/plant)") && robot.contains("host: robot"), "{robot}");
    assert!(!robot.contains("/sea/ctrl") && !robot.contains("bag_recorder"), "{robot}");
    assert!(robot.contains("mass_kg: 2.0") && !robot.contains("rate_hz"), "only this host's extra params: {robot}");
    // The plant waits for the recorder, wherever it runs.
    assert!(robot.contains("TENDON_EXTRA_READY=1"), "{robot}");
    let laptop = on("laptop.lab", vec![]).unwrap();
    assert!(laptop.contains("# node bag_recorder") && !laptop.contains("/sea/plant"), "{laptop}");
    assert_eq!(cfg.for_host("laptop.lab").unwrap().recorder, Some(0));
    // A misspelt node is an error on every host, also one it is not on.
    let e = on("pc-2", vec![("plnat".into(), "x".into(), 1.into())]).unwrap_err().to_string();
    assert!(e.contains("plnat"), "{e}");
    let e = on("nas", vec![]).unwrap_err().to_string();
    assert!(e.contains("no node runs on host 'nas'") && e.contains("laptop.lab, pc-2, robot"), "{e}");
    // Every node on the full run.
    let all = launch::dry_run(&cfg, &LaunchOptions::default()).unwrap();
    assert!(all.contains("/sea/plant") && all.contains("/sea/ctrl") && all.contains("bag_recorder"), "{all}");

    let half =
        write(d.path(), "half.yaml", "launch:\n  - node: {exec: ./p.sh, name: plant, host: robot}\n  - node: {exec: ./c.sh, name: ctrl}\n");
    let half = launch::load(&half, &[]).unwrap();
    let e = launch::dry_run(&half, &LaunchOptions { host: Some("robot".into()), ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("without `host:`") && e.contains("ctrl"), "{e}");
    let e = launch::load(&write(d.path(), "bad.yaml", "launch:\n  - node: {exec: ./p.sh, name: plant, host: 'a b'}\n"), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("invalid host 'a b'"), "{e}");
}
