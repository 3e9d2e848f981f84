"""The rclpy side of the `tendon topic pub/echo/hz` round trip: publishes std_msgs/String
"rclpy-<i>" on /roundtrip/from_rclpy at --rate-hz for --seconds, while recording what arrives on
/roundtrip/from_tendon (std_msgs/String) and /roundtrip/stiffness (tendon_msgs/StiffnessCommand).
Prints one JSON line at the end."""

import argparse
import json
import time

import rclpy
from std_msgs.msg import String
from tendon_msgs.msg import StiffnessCommand

ap = argparse.ArgumentParser()
ap.add_argument("--rate-hz", type=float, default=50.0)
ap.add_argument("--seconds", type=float, default=20.0)
ap.add_argument("--expect", type=int, default=3, help="stop early once this many of each arrived")
a = ap.parse_args()

rclpy.init()
node = rclpy.create_node("roundtrip")
pub = node.create_publisher(String, "/roundtrip/from_rclpy", 10)
strings, stiff = [], []
node.create_subscription(String, "/roundtrip/from_tendon", lambda m: strings.append(m.data), 10)
node.create_subscription(StiffnessCommand, "/roundtrip/stiffness", lambda m: stiff.append(
    {"joint": m.joint, "stiffness_n_per_m": m.stiffness_n_per_m, "damping_n_s_per_m": m.damping_n_s_per_m,
     "setpoint_m": m.setpoint_m, "ramp_time_s": m.ramp_time_s, "frame_id": m.header.frame_id,
     "sec": m.header.stamp.sec}), 10)
print("STARTED", flush=True)
t0 = time.monotonic()
period = 1.0 / a.rate_hz
i = 0
next_t = t0
while time.monotonic() - t0 < a.seconds:  # bounded
    if time.monotonic() >= next_t:
        pub.publish(String(data=f"rclpy-{i}"))
        i += 1
        next_t += period
    rclpy.spin_once(node, timeout_sec=max(0.0, min(period, next_t - time.monotonic())))
    if len(strings) >= a.expect and len(stiff) >= 1:
        break
print(json.dumps({"published": i, "from_tendon": strings, "stiffness": stiff}), flush=True)
node.destroy_node()
rclpy.shutdown()
