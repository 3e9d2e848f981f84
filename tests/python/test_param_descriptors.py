"""Parameters as a schema, seen from rclpy: a running Tendon node answers describe_parameters with the
description, range, read-only flag and unit its parameter struct declares, get_parameter_types with
the right codes, and refuses an out-of-range or read-only set with the reason (rclpy's
SetParametersResult.reason), leaving the value as it was.

The stack is launch-configs/default.yaml (SEA plant + sea_controller) in one private network
namespace (`netns` fixture), as in test_ros_interop.py.
"""

from __future__ import annotations

import json
from pathlib import Path

from conftest import REPO_ROOT

SCRIPTS = Path(__file__).parent / "rclpy_scripts"
DEFAULT = REPO_ROOT / "launch-configs" / "default.yaml"
# rcl_interfaces/msg/ParameterType
BOOL, INTEGER, DOUBLE, STRING = 1, 2, 3, 4


def last_json(text: str) -> dict:
    lines = [l for l in text.splitlines() if l.startswith("{")]
    assert lines, f"no JSON line in:\n{text}"
    return json.loads(lines[-1])


def describe(netns, python_exe, node, names, sets=()):
    cmd = [python_exe, SCRIPTS / "param_describe.py", "--node", node, "--names", *names, "--timeout-s", "90"]
    for s in sets:
        cmd += ["--set", *s]
    return last_json(netns.run(cmd, timeout=120).stdout)


def test_describe_parameters_returns_the_declaration_and_refuses_what_it_forbids(netns, tendon_bin, python_exe):
    netns.popen("launch", [tendon_bin, "launch", DEFAULT, "record:=false", "sim_duration_s:=0", "--duration-s", "150"])
    names = ["force_loop.kp_v_per_m", "force_loop.command_limit_v", "rate_hz", "lockstep", "mode",
             "impedance.stiffness_n_per_m", "use_sim_time"]
    r = describe(netns, python_exe, "/sea/sea_controller", names, sets=[
        ("force_loop.kp_v_per_m", "double", "-1.0"),    # below its range >= 0
        ("max_force_n", "double", "0.0"),              # its range is > 0
        ("lockstep", "bool", "false"),                 # read-only
        ("mode", "string", "fast"),                    # not one of the four modes
        ("force_loop.kp_v_per_m", "double", "1500.0"), # inside: accepted
    ])
    print(json.dumps(r))
    d = r["descriptors"]

    # sea_control::ForceLoopParams: K_p >= 0 V/m (validate's check(.., false)), |u| limit > 0 V.
    kp = d["force_loop.kp_v_per_m"]
    assert kp["type"] == DOUBLE and kp["description"].startswith("K_p, V per m of spring-length error"), kp
    assert kp["floating_point_range"] == [[0.0, "inf", 0.0]], kp
    assert "unit: V/m" in kp["additional_constraints"] and not kp["read_only"], kp
    lim = d["force_loop.command_limit_v"]
    assert lim["floating_point_range"] == [[0.0, "inf", 0.0]], lim
    assert "range > 0" in lim["additional_constraints"], lim  # the exclusive end, said in words
    # rate_hz: (0, 2e9] Hz (period_ns: a whole number of ns, at least 1); the runtime's (RunParams),
    # settable: the engine takes a new period from the next tick.
    rate = d["rate_hz"]
    assert rate["floating_point_range"] == [[0.0, 2e9, 0.0]] and not rate["read_only"], rate
    assert "unit: Hz" in rate["additional_constraints"] and rate["description"].startswith("Control rate, Hz"), rate
    # lockstep: read-only (the QoS is fixed at start), a boolean, no range.
    lock = d["lockstep"]
    assert lock["type"] == BOOL and lock["read_only"] and lock["floating_point_range"] == [], lock
    # mode: a string with its four names.
    assert d["mode"]["type"] == STRING, d["mode"]
    assert "one of: force, stiffness, zero_force, open_loop" in d["mode"]["additional_constraints"], d["mode"]
    # A cross-field rule is said in words (K_d <= the rendered-stiffness limit).
    assert "<= max_stiffness_n_per_m" in d["impedance.stiffness_n_per_m"]["additional_constraints"]
    assert d["use_sim_time"]["read_only"] and d["use_sim_time"]["description"], d["use_sim_time"]
    assert all(x["description"] and x["description"] != "(description missing, not implemented)" for x in d.values()), d

    # get_parameter_types: the stored types, NOT_SET (0) for an unknown name.
    assert r["types"] == [DOUBLE, DOUBLE, DOUBLE, BOOL, STRING, DOUBLE, BOOL, 0], r["types"]

    sets = {(s["name"], s["value"]): s for s in r["sets"]}
    neg = sets[("force_loop.kp_v_per_m", "-1.0")]
    assert not neg["successful"], neg
    assert neg["reason"] == "force_loop.kp_v_per_m = -1 V/m is outside its range >= 0 V/m", neg
    assert neg["after"] == neg["before"], neg
    zero = sets[("max_force_n", "0.0")]
    assert not zero["successful"] and zero["reason"] == "max_force_n = 0 N is outside its range > 0 N", zero
    ro = sets[("lockstep", "false")]
    assert not ro["successful"] and ro["reason"].startswith("lockstep is read-only"), ro
    assert ro["after"] is True, ro
    mode = sets[("mode", "fast")]
    assert not mode["successful"] and mode["reason"] == "mode = 'fast' is not one of: force, stiffness, zero_force, open_loop", mode
    ok = sets[("force_loop.kp_v_per_m", "1500.0")]
    assert ok["successful"] and ok["reason"] == "" and ok["after"] == 1500.0, ok

    # The plant reads its parameters once: every one is read-only, and says so.
    p = describe(netns, python_exe, "/sea/plant", ["plant_rate_hz", "sea.mass_kg"], sets=[("sea.mass_kg", "double", "15.0")])
    print(json.dumps(p))
    assert p["descriptors"]["plant_rate_hz"]["read_only"] and p["descriptors"]["sea.mass_kg"]["read_only"], p
    assert p["descriptors"]["sea.mass_kg"]["floating_point_range"] == [[0.0, "inf", 0.0]], p
    assert not p["sets"][0]["successful"] and "read-only" in p["sets"][0]["reason"], p


def test_tendon_param_describe_reads_a_binary_and_a_running_node_alike(netns, tendon_bin, release_bin_dir):
    # From the binary (no DDS): ros2 param describe's layout.
    out = netns.run([tendon_bin, "param", "describe", release_bin_dir / "sea_impedance_node", "force_loop.kp_v_per_m"]).stdout
    assert out.startswith("Parameter name: force_loop.kp_v_per_m\n  Type: double\n  Description: K_p"), out
    assert "    Min value: 0.0\n    Max value: inf\n" in out, out
    # The same text from the running node.
    netns.popen("launch", [tendon_bin, "launch", DEFAULT, "record:=false", "sim_duration_s:=0", "--duration-s", "120"])
    live = netns.run([tendon_bin, "param", "describe", "/sea/sea_controller", "force_loop.kp_v_per_m", "--timeout", "60"],
                     timeout=90).stdout
    assert live == out, (live, out)
