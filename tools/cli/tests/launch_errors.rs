//! Bad launch files: each is rejected before anything starts, with a message that names the
//! problem and where it is, and a non-zero exit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

const T: Duration = Duration::from_secs(20);

/// Runs `tendon launch` on `yaml` (with a valid `ok.sh` node executable available) and returns
/// stderr after asserting a non-zero exit with nothing started.
fn rejected(yaml: &str, extra: &[&str]) -> String {
    let d = tempfile::tempdir().unwrap();
    rejected_in(d.path(), yaml, extra)
}

fn rejected_in(dir: &Path, yaml: &str, extra: &[&str]) -> String {
    let marker = dir.join("started");
    script(dir, "ok.sh", &format!("touch {}\nsleep 5", marker.display()));
    let cfg = write(dir, "cfg.yaml", yaml);
    let mut args = vec!["launch", cfg.to_str().unwrap()];
    args.extend_from_slice(extra);
    let r = run_tendon(&args, T);
    assert_eq!(r.status.code(), Some(2), "stdout: {}\nstderr: {}", r.stdout, r.stderr);
    assert!(r.stderr.contains("cfg.yaml") || r.stderr.contains("unknown node executable"), "{}", r.stderr);
    std::thread::sleep(Duration::from_millis(100));
    assert!(!marker.exists(), "a node was started despite the error");
    r.stderr
}

fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message lacks '{p}':\n{msg}");
    }
}

#[test]
fn malformed_yaml_reports_line_and_column() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\n  - node: {exec: ./ok.sh, name: b\n", &[]);
    assert_has(&msg, &["malformed YAML"]);
    // serde_yaml_ng points at the end of the unclosed flow mapping: line 4, column 1.
    assert!(msg.contains("cfg.yaml:4:1:"), "{msg}");
}

#[test]
fn unknown_key_is_named_with_its_node() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a, output: screen}\n", &[]);
    assert_has(&msg, &["launch[0].node (node 'a')", "unknown key 'output'", "allowed: pkg, exec"]);
}

#[test]
fn bad_record_sections_are_refused_before_anything_starts() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\nrecord: {topics: [/x], bogus: 1}\n", &[]);
    assert_has(&msg, &["record", "unknown key 'bogus'"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\nrecord: {}\n", &[]);
    assert_has(&msg, &["record", "'all: true'"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\nrecord: {regex: '('}\n", &[]);
    assert_has(&msg, &["record.regex", "not a valid regex"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\nrecord: {all: true, max_bag_duration_s: -1}\n", &[]);
    assert_has(&msg, &["record.max_bag_duration_s", "positive"]);
}

#[test]
fn missing_exec_is_named() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\n  - node: {name: b}\n", &[]);
    assert_has(&msg, &["launch[1].node (node 'b')", "missing required key 'exec'"]);
}

#[test]
fn missing_name_is_named() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh}\n", &[]);
    assert_has(&msg, &["launch[0].node", "missing required key 'name'"]);
}

#[test]
fn duplicate_fully_qualified_names_are_rejected() {
    let msg = rejected(
        "launch:\n  - node: {exec: ./ok.sh, name: plant, namespace: /sea}\n  - node: {exec: ./ok.sh, name: plant, namespace: sea}\n",
        &[],
    );
    assert_has(&msg, &["duplicate node '/sea/plant'", "launch[1].node", "first defined at launch[0].node"]);
    // Same name in different namespaces is fine (checked through the library).
    let d = tempfile::tempdir().unwrap();
    script(d.path(), "ok.sh", "exit 0");
    let cfg = write(
        d.path(),
        "cfg.yaml",
        "launch:\n  - node: {exec: ./ok.sh, name: plant, namespace: /a}\n  - node: {exec: ./ok.sh, name: plant, namespace: /b}\n",
    );
    let cfg = tendon_launch::load(&cfg, &[]).unwrap();
    let labels: Vec<_> = cfg.nodes.iter().map(|n| n.label.as_str()).collect();
    assert_eq!(labels, ["/a/plant", "/b/plant"]);
}

#[test]
fn invalid_node_name_and_namespace_are_rejected() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: 2plant}\n", &[]);
    assert_has(&msg, &["launch[0].node.name", "invalid node name '2plant'", "must start with a letter"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: plant, namespace: /sea//x}\n", &[]);
    assert_has(&msg, &["namespace", "invalid namespace '/sea//x'"]);
}

#[test]
fn wrong_types_are_rejected() {
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a, required: maybe}\n", &[]);
    assert_has(&msg, &["launch[0].node (node 'a').required", "expected a bool, found a string"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a, param: {x: 1}}\n", &[]);
    assert_has(&msg, &["launch[0].node (node 'a').param", "expected a list, found a map"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\nduration_s: soon\n", &[]);
    assert_has(&msg, &["duration_s", "expected a number of seconds"]);
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a, param: [{name: g, value: [1, [2]]}]}\n", &[]);
    assert_has(&msg, &["param[0].value[1]", "list elements must be bool, int, float or string"]);
}

#[test]
fn unknown_executable_is_named_before_anything_starts() {
    // The first node is valid: it must not be started either (no partial start).
    let msg = rejected("launch:\n  - node: {exec: ./ok.sh, name: a}\n  - node: {exec: no_such_node_exe_xyz, name: bar}\n", &[]);
    let dir = Path::new(tendon()).parent().unwrap();
    assert_has(&msg, &[&format!("unknown node executable 'no_such_node_exe_xyz' for node 'bar' (looked in {} and PATH)", dir.display())]);
    let msg = rejected("launch:\n  - node: {exec: ./missing.sh, name: bar}\n", &[]);
    assert_has(&msg, &["unknown node executable './missing.sh' for node 'bar'", "missing.sh"]);
}

#[test]
fn unknown_var_is_named() {
    let msg = rejected(
        "launch:\n  - arg: {name: seed, default: 1}\n  - node: {exec: ./ok.sh, name: a, param: [{name: s, value: $(var sede)}]}\n",
        &[],
    );
    assert_has(&msg, &["launch[1].node (node 'a').param[0].value", "$(var sede)", "declared: seed"]);
    let msg = rejected("launch:\n  - arg: {name: seed, default: 1}\n  - node: {exec: ./ok.sh, name: a}\n", &["sed:=3"]);
    assert_has(&msg, &["unknown launch argument 'sed'", "declared: seed"]);
    let msg = rejected("launch:\n  - arg: {name: seed}\n  - node: {exec: ./ok.sh, name: a}\n", &[]);
    assert_has(&msg, &["launch argument 'seed' has no default", "seed:=VALUE"]);
}

#[test]
fn missing_params_file_is_named() {
    let d = tempfile::tempdir().unwrap();
    let msg = rejected_in(d.path(), "launch:\n  - node: {exec: ./ok.sh, name: a, param: [{from: params/nope.yaml}]}\n", &[]);
    let expected = d.path().join("params/nope.yaml");
    assert_has(&msg, &["launch[0].node (node 'a').param[0].from", &expected.display().to_string(), "does not exist"]);
}

#[test]
fn params_file_without_a_section_for_the_node_is_rejected() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "p.yaml", "/other:\n  ros__parameters:\n    x: 1\n");
    let msg = rejected_in(d.path(), "launch:\n  - node: {exec: ./ok.sh, name: a, param: [{from: p.yaml}]}\n", &[]);
    assert_has(&msg, &["has no section for node '/a'", "sections: /other"]);
}
