"""Asks a running node, through rclpy's own service clients, for its parameter descriptors
(describe_parameters) and types (get_parameter_types), and tries sets that must be refused (out of
range, read-only) and one that must be accepted. Prints one JSON line."""

import argparse
import json
import math
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameterTypes, GetParameters, SetParameters

ap = argparse.ArgumentParser()
ap.add_argument("--node", required=True)
ap.add_argument("--names", nargs="+", required=True)
ap.add_argument("--set", nargs=3, action="append", default=[], metavar=("NAME", "TYPE", "VALUE"),
                help="TYPE: double | bool | string")
ap.add_argument("--timeout-s", type=float, default=60.0)
a = ap.parse_args()

rclpy.init()
node = rclpy.create_node("param_describe")
deadline = time.monotonic() + a.timeout_s


def spin_until(cond, what):
    while not cond():
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}")
        rclpy.spin_once(node, timeout_sec=0.02)


clients = {
    "describe": node.create_client(DescribeParameters, f"{a.node}/describe_parameters"),
    "types": node.create_client(GetParameterTypes, f"{a.node}/get_parameter_types"),
    "get": node.create_client(GetParameters, f"{a.node}/get_parameters"),
    "set": node.create_client(SetParameters, f"{a.node}/set_parameters"),
}
spin_until(lambda: all(c.service_is_ready() for c in clients.values()), "parameter services")
t = time.monotonic()
spin_until(lambda: time.monotonic() - t > 0.2, "pause")  # NOTES pitfall 4


def call(cli, req):
    f = cli.call_async(req)
    spin_until(f.done, f"{cli.srv_name} answer")
    return f.result()


def num(x):
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def value(kind, text):
    if kind == "double":
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(text))
    if kind == "bool":
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=text == "true")
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def scalar(v):
    return {ParameterType.PARAMETER_DOUBLE: v.double_value, ParameterType.PARAMETER_BOOL: v.bool_value,
            ParameterType.PARAMETER_STRING: v.string_value, ParameterType.PARAMETER_INTEGER: v.integer_value}.get(v.type)


descs = call(clients["describe"], DescribeParameters.Request(names=a.names)).descriptors
types = call(clients["types"], GetParameterTypes.Request(names=a.names + ["no_such_parameter"])).types
out = {"descriptors": {}, "types": list(types), "sets": []}
for d in descs:
    out["descriptors"][d.name] = {
        "type": d.type, "description": d.description, "additional_constraints": d.additional_constraints,
        "read_only": d.read_only,
        "floating_point_range": [[num(r.from_value), num(r.to_value), r.step] for r in d.floating_point_range],
        "integer_range": [[r.from_value, r.to_value, r.step] for r in d.integer_range],
    }
for name, kind, text in a.set:
    before = scalar(call(clients["get"], GetParameters.Request(names=[name])).values[0])
    r = call(clients["set"], SetParameters.Request(parameters=[Parameter(name=name, value=value(kind, text))])).results[0]
    after = scalar(call(clients["get"], GetParameters.Request(names=[name])).values[0])
    out["sets"].append({"name": name, "value": text, "successful": r.successful, "reason": r.reason,
                        "before": before, "after": after})
print(json.dumps(out), flush=True)
node.destroy_node()
rclpy.shutdown()
