"""Changes the SEA controller's gains through its standard parameter services (rclpy's own
SetParameters client), and measures what that does to the loop.

Phase 1: command --force-n; over the last 0.5 s of --phase-s simulated seconds, the force error.
Then: a negative kp and a string kp must be refused (with their reasons); kp := --kp, ki := 0 must be
accepted. Phase 2: command --force2-n and measure the same way. Prints one JSON line."""

import argparse
import json
import time

import rclpy
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from tendon_msgs.msg import ForceCommand, SeaCommand, SeaState

ap = argparse.ArgumentParser()
ap.add_argument("--node", default="/sea/sea_controller")
ap.add_argument("--force-n", type=float, default=80.0)
ap.add_argument("--force2-n", type=float, default=40.0)
ap.add_argument("--kp", type=float, default=100.0)
ap.add_argument("--phase-s", type=float, default=2.0)
ap.add_argument("--timeout-s", type=float, default=60.0)
a = ap.parse_args()

rclpy.init()
node = rclpy.create_node("param_check")
deadline = time.monotonic() + a.timeout_s


def spin_until(cond, what):
    while not cond():
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}")
        rclpy.spin_once(node, timeout_sec=0.02)


def pause(s):
    t = time.monotonic()
    spin_until(lambda: time.monotonic() - t > s, "pause")


watch = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
states = []
node.create_subscription(SeaState, "/sea/state",
                         lambda m: states.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.force_n)), watch)
cmds = []
node.create_subscription(SeaCommand, "/sea/command", lambda m: cmds.append(m), watch)
logs = []
rosout_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
node.create_subscription(Log, "/rosout", lambda m: logs.append((m.name, m.msg)), rosout_qos)
force_pub = node.create_publisher(ForceCommand, "/sea/force_command", 10)
set_cli = node.create_client(SetParameters, f"{a.node}/set_parameters")
get_cli = node.create_client(GetParameters, f"{a.node}/get_parameters")


def call(cli, req):
    f = cli.call_async(req)
    spin_until(f.done, f"{cli.srv_name} answer")
    return f.result()


def dval(x):
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(x))


def set_one(name, value):
    r = call(set_cli, SetParameters.Request(parameters=[Parameter(name=name, value=value)]))
    return {"successful": r.results[0].successful, "reason": r.results[0].reason}


def phase(force):
    """Commands `force`, waits until the controller tracks it and --phase-s sim seconds passed."""
    force_pub.publish(ForceCommand(joint="knee", force_n=force))
    spin_until(lambda: cmds and cmds[-1].force_reference_n == force, f"controller tracking {force} N")
    t_switch = cmds[-1].header.stamp.sec + cmds[-1].header.stamp.nanosec * 1e-9
    states.clear()
    spin_until(lambda: states and states[-1][0] >= t_switch + a.phase_s, "phase end")
    window = [f for t, f in states if t >= t_switch + a.phase_s - 0.5]
    mean = sum(window) / len(window)
    return {"force_n": force, "mean_force_n": mean, "error_pct": 100.0 * abs(mean - force) / abs(force),
            "samples": len(window)}


spin_until(lambda: set_cli.service_is_ready() and get_cli.service_is_ready(), "parameter services")
pause(0.2)  # NOTES pitfall 4
spin_until(lambda: force_pub.get_subscription_count() >= 1 and cmds, "controller")
pause(0.5)
before = phase(a.force_n)
r_kp = call(get_cli, GetParameters.Request(names=["force_loop.kp_v_per_m", "force_loop.ki_v_per_m_s"]))
gains_before = [v.double_value for v in r_kp.values]
refused_negative = set_one("force_loop.kp_v_per_m", dval(-1.0))
refused_type = set_one("force_loop.kp_v_per_m", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="x"))
t_set = time.monotonic()
accepted = [set_one("force_loop.kp_v_per_m", dval(a.kp)), set_one("force_loop.ki_v_per_m_s", dval(0.0))]
r_kp = call(get_cli, GetParameters.Request(names=["force_loop.kp_v_per_m", "force_loop.ki_v_per_m_s"]))
gains_after = [v.double_value for v in r_kp.values]
after = phase(a.force2_n)
spin_until(lambda: any("parameters updated" in m and n.endswith("sea_controller") for n, m in logs) or time.monotonic() - t_set > 5, "log")
print(json.dumps({
    "before": before, "after": after, "gains_before": gains_before, "gains_after": gains_after,
    "refused_negative": refused_negative, "refused_type": refused_type, "accepted": accepted,
    "logs": [m for n, m in logs if "parameters updated" in m],
}), flush=True)
node.destroy_node()
rclpy.shutdown()
