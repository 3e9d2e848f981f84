"""Smoke tests of the test environment: the namespace really isolates, and real rclpy (from PyPI)
publishes and receives inside it, with std_msgs and with the project's own tendon_msgs."""

from __future__ import annotations

import json
import textwrap

import pytest

N_MESSAGES = 5

# Runs inside the namespace. Refuses to open a participant unless lo is the only interface.
PUBSUB_SCRIPT = textwrap.dedent(
    """
    import json, socket, sys, time
    ifs = sorted(n for _, n in socket.if_nameindex())
    if ifs != ["lo"]:
        sys.exit(f"not in a private namespace: {ifs}")
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    kind, n = sys.argv[1], int(sys.argv[2])
    if kind == "string":
        from std_msgs.msg import String as T
        make = lambda i: T(data=f"tendon-{i}")
        key = lambda m: m.data
    else:
        from tendon_msgs.msg import StiffnessCommand as T
        make = lambda i: T(joint=f"knee-{i}", stiffness_n_per_m=1000.0 + i, damping_n_s_per_m=0.5 * i,
                           setpoint_m=-0.01 * i, ramp_time_s=0.25)
        key = lambda m: [m.joint, m.stiffness_n_per_m, m.damping_n_s_per_m, m.setpoint_m, m.ramp_time_s]
    rclpy.init()
    node = rclpy.create_node("tendon_env_check")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    got = []
    node.create_subscription(T, "/env_check", lambda m: got.append(key(m)), qos)
    pub = node.create_publisher(T, "/env_check", qos)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    matched = pub.get_subscription_count()
    sent = []
    for i in range(n):  # bounded
        m = make(i)
        pub.publish(m)
        sent.append(key(m))
        rclpy.spin_once(node, timeout_sec=0.01)
    deadline = time.monotonic() + 10.0
    while len(got) < n and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"matched": matched, "sent": sent, "got": got}))
    node.destroy_node()
    rclpy.shutdown()
    """
)


def test_namespace_has_only_loopback(in_netns):
    links = in_netns(["ip", "-o", "link"]).stdout.splitlines()
    names = [line.split(": ")[1].split("@")[0] for line in links]
    assert names == ["lo"]
    assert "MULTICAST" in links[0] and "UP" in links[0]
    routes = in_netns(["ip", "route", "get", "239.255.0.1"]).stdout
    assert "dev lo" in routes, routes
    env = in_netns(["sh", "-c", "echo $ROS_AUTOMATIC_DISCOVERY_RANGE $TENDON_ONLY_LOOPBACK"]).stdout.split()
    assert env == ["LOCALHOST", "1"]


@pytest.mark.parametrize("kind", ["string", "tendon_stiffness"])
def test_rclpy_pubsub_inside_namespace(in_netns, python_exe, tmp_path, kind):
    script = tmp_path / "pubsub.py"
    script.write_text(PUBSUB_SCRIPT)
    res = in_netns([python_exe, "-u", str(script), kind, str(N_MESSAGES)], timeout=60)
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["matched"] == 1, res.stderr
    assert len(out["sent"]) == N_MESSAGES
    assert out["got"] == out["sent"], f"sent {out['sent']}\ngot {out['got']}\n{res.stderr}"


def test_tendon_msgs_serialise_to_cdr():
    # No participant: serialisation alone, so it may run in the pytest process itself.
    from rclpy.serialization import deserialize_message, serialize_message
    from tendon_msgs.msg import SeaState

    m = SeaState(joint="ankle", force_n=12.5, spring_deflection_m=0.0025)
    b = serialize_message(m)
    assert b[:4] == b"\x00\x01\x00\x00"  # CDR little-endian header
    back = deserialize_message(b, SeaState)
    assert (back.joint, back.force_n, back.spring_deflection_m) == ("ankle", 12.5, 0.0025)
