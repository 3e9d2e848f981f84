"""rclpy's view of the graph (what `ros2 node list` / `ros2 topic list -t` show): waits until the
nodes and topics given on the command line are visible, prints one JSON line, then keeps its own
node (and a publisher on /rclpy_check/chatter) alive until SIGINT or --hold-s. With --set NODE NAME VALUE
it also sets a double parameter through the node's standard SetParameters service and reads it back
(`ros2 param set` / `ros2 param get`), reported under "set" in the JSON line."""

import argparse
import json
import signal
import sys
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from std_msgs.msg import String

ap = argparse.ArgumentParser()
ap.add_argument("--nodes", nargs="*", default=[])
ap.add_argument("--topics", nargs="*", default=[])
ap.add_argument("--timeout-s", type=float, default=20.0)
ap.add_argument("--hold-s", type=float, default=60.0)
ap.add_argument("--set", nargs=3, metavar=("NODE", "NAME", "VALUE"))
a = ap.parse_args()

rclpy.init()
node = rclpy.create_node("tendon_graph_check")
pub = node.create_publisher(String, "/rclpy_check/chatter", 10)
stop = False


def on_signal(*_):
    global stop
    stop = True


signal.signal(signal.SIGINT, on_signal)
signal.signal(signal.SIGTERM, on_signal)

t0 = time.monotonic()
seen_at = None
while time.monotonic() - t0 < a.timeout_s:
    rclpy.spin_once(node, timeout_sec=0.05)
    nodes = {f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()}
    topics = dict(node.get_topic_names_and_types())
    if all(n in nodes for n in a.nodes) and all(t in topics for t in a.topics):
        if seen_at is None:
            seen_at = time.monotonic()
        elif time.monotonic() - seen_at > 1.0:  # let the rest of discovery settle
            break
found = {
    "elapsed_s": time.monotonic() - t0,
    "nodes": sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()),
    "topics": {t: sorted(ty) for t, ty in node.get_topic_names_and_types()},
}


def call(srv_type, service, req, timeout_s=10.0):
    cli = node.create_client(srv_type, service)
    if not cli.wait_for_service(timeout_sec=timeout_s):
        return None
    t = time.monotonic()
    while time.monotonic() - t < 0.1:  # NOTES: spin a little after wait_for_service
        rclpy.spin_once(node, timeout_sec=0.02)
    fut = cli.call_async(req)
    t = time.monotonic()
    while not fut.done() and time.monotonic() - t < timeout_s:
        rclpy.spin_once(node, timeout_sec=0.02)
    return fut.result() if fut.done() else None


if a.set:
    target, name, value = a.set[0], a.set[1], float(a.set[2])
    req = SetParameters.Request()
    req.parameters = [Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))]
    res = call(SetParameters, f"{target}/set_parameters", req)
    got = call(GetParameters, f"{target}/get_parameters", GetParameters.Request(names=[name]))
    found["set"] = {
        "answered": res is not None,
        "successful": bool(res and res.results and res.results[0].successful),
        "reason": res.results[0].reason if res and res.results else None,
        "got": got.values[0].double_value if got and got.values else None,
    }
print(json.dumps(found), flush=True)
t1 = time.monotonic()
while not stop and time.monotonic() - t1 < a.hold_s:  # bounded
    pub.publish(String(data="hello from rclpy"))
    rclpy.spin_once(node, timeout_sec=0.1)
print("DONE", flush=True)
node.destroy_node()
rclpy.shutdown()
sys.exit(0)
