"""Tendon and real ROS 2 (rclpy, Fast DDS) in one graph: graph introspection both ways, values on
the wire, commands from rclpy, parameter services, and the `tendon topic`/`node`/`param` tools.

Each test gets ONE private network namespace (`netns` fixture): the stack, the tools and the rclpy
scripts all run inside it. The stack is launch-configs/default.yaml with `record:=false`.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import REPO_ROOT

SCRIPTS = Path(__file__).parent / "rclpy_scripts"
DEFAULT = REPO_ROOT / "launch-configs" / "default.yaml"
EXAMPLE = REPO_ROOT / "examples" / "rclpy" / "command_loop.py"

# What `ros2 topic list -t` must show for default.yaml. /clock carries two types: the plant
# publishes rosgraph_msgs/msg/Clock, and ros2-client's Spinner always creates a /clock reader typed
# builtin_interfaces/msg/Time in every Tendon node (NOTES pitfall 5; not avoidable without forking it).
DEFAULT_TOPICS = {
    "/sea/state": ["tendon_msgs/msg/SeaState"],
    "/sea/command": ["tendon_msgs/msg/SeaCommand"],
    "/sea/force_command": ["tendon_msgs/msg/ForceCommand"],
    "/diagnostics": ["diagnostic_msgs/msg/DiagnosticArray"],
    "/clock": ["builtin_interfaces/msg/Time", "rosgraph_msgs/msg/Clock"],
    "/rosout": ["rcl_interfaces/msg/Log"],
    "/parameter_events": ["rcl_interfaces/msg/ParameterEvent"],
    "/tendon/ready": ["std_msgs/msg/String"],
}
DEFAULT_NODES = ["/sea/plant", "/sea/sea_controller"]


def launch(netns, tendon_bin, *args, name="launch", duration_s=120):
    return netns.popen(name, [tendon_bin, "launch", DEFAULT, "record:=false", *args, "--duration-s", str(duration_s)])


def last_json(text: str) -> dict:
    lines = [l for l in text.splitlines() if l.startswith("{")]
    assert lines, f"no JSON line in:\n{text}"
    return json.loads(lines[-1])


def test_graph_seen_both_ways(netns, tendon_bin, python_exe):
    launch(netns, tendon_bin, "sim_duration_s:=0")
    check = netns.popen("graph_check", [python_exe, SCRIPTS / "graph_check.py", "--nodes", *DEFAULT_NODES,
                                        "--topics", *DEFAULT_TOPICS, "--hold-s", "60"])
    netns.wait_for_output("graph_check", "}", timeout=40)
    seen = last_json(netns.output("graph_check"))
    # rclpy (what ros2 node list / ros2 topic list -t show) sees every Tendon node, topic and type.
    for n in DEFAULT_NODES:
        assert n in seen["nodes"], seen
    for topic, types in DEFAULT_TOPICS.items():
        assert seen["topics"].get(topic) == types, (topic, seen["topics"].get(topic))

    # And the Tendon tools see rclpy's node and topic, and agree with rclpy on every type.
    nodes = netns.run([tendon_bin, "node", "list"]).stdout.split()
    assert set(DEFAULT_NODES) | {"/tendon_graph_check"} <= set(nodes), nodes
    assert not any(n.startswith("/_tendon_cli") for n in nodes), "the tool's own hidden node is listed"
    listed = netns.run([tendon_bin, "topic", "list", "-t"]).stdout.splitlines()
    tendon_topics = {}
    for line in listed:
        name, _, types = line.partition(" ")
        tendon_topics[name] = [t.strip() for t in types.strip("[]").split(",")]
    assert tendon_topics.get("/rclpy_check/chatter") == ["std_msgs/msg/String"], listed
    for topic, types in seen["topics"].items():
        assert tendon_topics.get(topic) == types, (topic, types, tendon_topics.get(topic))
    count = netns.run([tendon_bin, "topic", "list", "-c"]).stdout.strip()
    assert int(count) == len(tendon_topics)
    netns.stop(check)


def test_rclpy_receives_the_plant_state_unchanged(netns, tendon_bin, python_exe, tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    sim_s = 3.0
    n = int(sim_s * 1000) + 1  # states at 1 kHz from t = 0 to sim_s inclusive
    rclpy_out = tmp_path / "rclpy.jsonl"
    bag = tmp_path / "state_bag"
    # The plant starts once the controller, the rclpy listener and the recorder (counted by the
    # launcher) said they are ready, so neither reader misses t = 0.
    listener = netns.popen("listener", [python_exe, SCRIPTS / "state_listener.py", "--out", rclpy_out,
                                        "--count", n, "--timeout-s", "90"])
    stack = netns.popen("launch", [tendon_bin, "launch", DEFAULT, "record:=true", f"bag_dir:={bag}",
                                   f"sim_duration_s:={sim_s}", "-p", "plant:lockstep.startup_min_ready=2",
                                   "--duration-s", "120"])
    netns.wait("launch", stack, timeout=150)
    summary = last_json(netns.wait("listener", listener, timeout=30))
    got = [json.loads(l) for l in rclpy_out.read_text().splitlines()]
    assert summary["received"] == len(got) == n, f"rclpy received {len(got)} of {n}"
    # rclpy got every tick once, in order: stamps 0, 1, ..., n-1 ms.
    stamp_ms = [m["header"]["stamp"]["sec"] * 1000 + m["header"]["stamp"]["nanosec"] // 1_000_000 for m in got]
    assert stamp_ms == list(range(n))
    # What the plant published, as the recorder stored it (read back by the mcap-ros2 reference
    # reader): the same n messages, field by field, bit-equal floats.
    files = sorted(bag.glob("*.mcap"))
    assert files, f"no bag in {bag}"
    recorded = []
    for f in files:
        for m in read_ros2_messages(str(f), topics=["/sea/state"]):
            r = m.ros_msg
            recorded.append({
                "header": {"stamp": {"sec": r.header.stamp.sec, "nanosec": r.header.stamp.nanosec},
                           "frame_id": r.header.frame_id},
                "joint": r.joint,
                **{k: getattr(r, k) for k in got[0] if k not in ("header", "joint")},
            })
    print(json.dumps({"n": n, "rclpy": len(got), "bag": len(recorded)}))
    assert len(recorded) == n, f"bag has {len(recorded)} of {n}"
    assert got == recorded
    forces = [m["force_n"] for m in got]
    assert max(forces) > 50.0, "the 100 N step should be under way by then"


def test_rclpy_commands_the_loop(netns, tendon_bin, python_exe):
    launch(netns, tendon_bin, "sim_duration_s:=0")
    echo = netns.popen("echo", [tendon_bin, "topic", "echo", "/sea/stiffness_command", "tendon_msgs/msg/StiffnessCommand",
                                "--once", "--format", "json", "--timeout", "60"])
    force_n = 60.0
    out = netns.run([python_exe, EXAMPLE, "--force-n", force_n, "--settle-s", "3", "--window-s", "1",
                     "--timeout-s", "90"], timeout=120)
    r = last_json(out.stdout)
    assert r["ok"], r
    echoed = json.loads(netns.wait("echo", echo, timeout=30).strip().splitlines()[-1])
    # The custom type arrived through the dynamic decoder with equal field values.
    sent = r["stiffness_command"]
    for k, v in sent.items():
        assert echoed[k] == v, (k, echoed[k], v)
    assert echoed["header"]["frame_id"] == sent["joint"]
    # The loop followed the force command: within 3 % of it, 2..3 s (simulated) after the switch.
    print(json.dumps(r))
    assert r["window_samples"] >= 20, r
    assert r["error_pct"] < 3.0, r
    assert abs(r["window_max_force_n"] - force_n) < 0.1 * force_n, r


def test_gain_change_through_parameter_services(netns, tendon_bin, python_exe):
    launch(netns, tendon_bin, "sim_duration_s:=0")
    out = netns.run([python_exe, SCRIPTS / "param_check.py", "--kp", "100.0", "--timeout-s", "90"], timeout=120)
    r = last_json(out.stdout)
    print(json.dumps(r))
    # Invalid values are refused, with the parameter named in the reason, and not applied.
    assert r["refused_negative"]["successful"] is False
    assert "kp_v_per_m" in r["refused_negative"]["reason"], r["refused_negative"]
    assert r["refused_type"]["successful"] is False
    assert "kp_v_per_m" in r["refused_type"]["reason"], r["refused_type"]
    assert all(a["successful"] for a in r["accepted"]), r["accepted"]
    assert r["gains_before"][0] > 1000.0 and r["gains_after"] == [100.0, 0.0], r
    # With the default gains the force tracks its set-point; with kp 100 V/m and no integral action
    # it does not (the change is in the physics, not only in the parameter store).
    assert r["before"]["error_pct"] < 3.0, r["before"]
    assert r["after"]["error_pct"] > 20.0, r["after"]
    assert any("kp 1.0000e2" in m for m in r["logs"]), r["logs"]


def test_tendon_topic_tools_round_trip_with_rclpy(netns, tendon_bin, python_exe):
    rt = netns.popen("roundtrip", [python_exe, SCRIPTS / "roundtrip.py", "--rate-hz", "50", "--seconds", "40"])
    netns.wait_for_output("roundtrip", "STARTED", timeout=30)
    # echo: rclpy's strings, decoded from the installed std_msgs definition.
    echoed = netns.run([tendon_bin, "topic", "echo", "/roundtrip/from_rclpy", "--count", "5", "--format", "json",
                        "--timeout", "20"], timeout=40).stdout.splitlines()
    datas = [json.loads(l)["data"] for l in echoed]
    assert len(datas) == 5 and all(d.startswith("rclpy-") for d in datas), datas
    idx = [int(d.split("-")[1]) for d in datas]
    assert idx == sorted(idx), idx
    yaml_out = netns.run([tendon_bin, "topic", "echo", "/roundtrip/from_rclpy", "--once", "--timeout", "20"]).stdout
    assert yaml_out.startswith("data: rclpy-") and yaml_out.rstrip().endswith("---"), yaml_out
    # hz: 50 Hz within 10 %.
    hz = netns.run([tendon_bin, "topic", "hz", "/roundtrip/from_rclpy", "--duration-s", "3", "--timeout", "20"],
                   timeout=40).stdout
    rates = [float(l.split(":")[1]) for l in hz.splitlines() if l.startswith("average rate:")]
    assert rates and abs(rates[-1] - 50.0) < 5.0, hz
    # param: the same client works against rclpy's own parameter services (Fast DDS, Enhanced mapping).
    assert netns.run([tendon_bin, "param", "get", "/roundtrip", "use_sim_time"]).stdout.strip() == "Boolean value is: False"
    assert "Set parameter successful" in netns.run([tendon_bin, "param", "set", "/roundtrip", "use_sim_time", "true"]).stdout
    assert netns.run([tendon_bin, "param", "get", "/roundtrip", "use_sim_time"]).stdout.strip() == "Boolean value is: True"
    refused = netns.run([tendon_bin, "param", "set", "/roundtrip", "use_sim_time", "3"], check=False)
    assert refused.returncode == 1 and "'use_sim_time'" in refused.stderr and "Wrong parameter type" in refused.stderr, refused
    # pub: a std_msgs/String three times, and the custom tendon_msgs type once.
    netns.run([tendon_bin, "topic", "pub", "/roundtrip/from_tendon", "std_msgs/msg/String", "{data: hi-from-tendon}",
               "--times", "3", "--rate", "10"], timeout=40)
    netns.run([tendon_bin, "topic", "pub", "/roundtrip/stiffness", "tendon_msgs/msg/StiffnessCommand",
               "{header: {stamp: {sec: 7}, frame_id: ankle}, joint: ankle, stiffness_n_per_m: 2500.5, "
               "damping_n_s_per_m: 3.25, setpoint_m: -0.01, ramp_time_s: 0.5}", "--once"], timeout=40)
    r = last_json(netns.wait("roundtrip", rt, timeout=60))
    assert r["from_tendon"] == ["hi-from-tendon"] * 3, r
    assert r["stiffness"] == [{"joint": "ankle", "stiffness_n_per_m": 2500.5, "damping_n_s_per_m": 3.25,
                               "setpoint_m": -0.01, "ramp_time_s": 0.5, "frame_id": "ankle", "sec": 7}], r
    # Bad input is refused before anything is published, with exit code 2 and the reason.
    bad = netns.run([tendon_bin, "topic", "pub", "/roundtrip/from_tendon", "std_msgs/msg/String", "{nope: 1}", "--once"],
                    check=False)
    assert bad.returncode == 2 and "nope" in bad.stderr, bad


BAG = Path("/work/shared/rosbag2-bags/talker")


@pytest.mark.skipif(not BAG.is_dir(), reason=f"{BAG} not on this machine")
def test_bag_play_reaches_rclpy(netns, tendon_bin, python_exe):
    from mcap_ros2.reader import read_ros2_messages

    expected = [m.ros_msg.data for m in read_ros2_messages(str(next(BAG.glob("*.mcap"))), topics=["/topic"])]
    assert expected, "the talker bag has messages on /topic"
    help_text = netns.run([tendon_bin, "bag", "--help"], check=False).stdout
    if "play" not in help_text:
        pytest.fail("tendon bag play is not available")
    listener = netns.popen("bag_listener", [python_exe, SCRIPTS / "bag_listener.py", "--topic", "/topic",
                                            "--count", len(expected), "--timeout-s", "60"])
    netns.wait_for_output("bag_listener", "READY", timeout=30)
    # As with `ros2 bag play`, a player that starts before its reader must wait for it; the extra
    # half second lets the reader match the writer from its side too (NOTES pitfall 3).
    netns.run([tendon_bin, "bag", "play", BAG, "--wait-for-subscribers", "1", "--delay-s", "0.5",
               "--rate", "5", "--topics", "/topic"], timeout=90)
    got = last_json(netns.wait("bag_listener", listener, timeout=70))["got"]
    assert got == expected, f"sent {expected}\ngot {got}"
