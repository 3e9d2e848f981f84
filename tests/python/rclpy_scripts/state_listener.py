"""Subscribes to /sea/state (reliable, transient-local, deep history: the lockstep QoS), announces
itself on /tendon/ready once matched so the lockstep plant waits for it, and writes every message
as one JSON line (fields as the .msg names them) until --count messages or --timeout-s."""

import argparse
import json
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tendon_msgs.msg import SeaState

ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
ap.add_argument("--count", type=int, required=True)
ap.add_argument("--timeout-s", type=float, default=60.0)
a = ap.parse_args()

rclpy.init()
node = rclpy.create_node("state_listener")
got = []


def to_dict(m: SeaState) -> dict:
    return {
        "header": {"stamp": {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec}, "frame_id": m.header.frame_id},
        "joint": m.joint,
        **{f: getattr(m, f) for f in (
            "motor_position_m", "motor_velocity_m_per_s", "output_position_m", "output_velocity_m_per_s",
            "spring_deflection_m", "force_n", "motor_force_n", "motor_command_v")},
    }


lockstep = QoSProfile(depth=20000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
sub = node.create_subscription(SeaState, "/sea/state", lambda m: got.append(to_dict(m)), lockstep)
ready_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
ready = node.create_publisher(String, "/tendon/ready", ready_qos)
t0 = time.monotonic()
while sub.get_publisher_count() < 1 and time.monotonic() - t0 < a.timeout_s:
    rclpy.spin_once(node, timeout_sec=0.05)
ready.publish(String(data=node.get_fully_qualified_name()))
while len(got) < a.count and time.monotonic() - t0 < a.timeout_s:
    rclpy.spin_once(node, timeout_sec=0.05)
with open(a.out, "w") as f:
    for m in got:
        f.write(json.dumps(m) + "\n")
print(json.dumps({"received": len(got), "elapsed_s": time.monotonic() - t0}), flush=True)
node.destroy_node()
rclpy.shutdown()
