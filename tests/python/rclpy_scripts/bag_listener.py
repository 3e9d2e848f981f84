"""Subscribes to std_msgs/String on --topic and prints each message's data as one JSON line when it
has --count messages or after --timeout-s. Prints READY once its subscription exists."""

import argparse
import json
import time

import rclpy
from std_msgs.msg import String

ap = argparse.ArgumentParser()
ap.add_argument("--topic", default="/topic")
ap.add_argument("--count", type=int, required=True)
ap.add_argument("--timeout-s", type=float, default=30.0)
a = ap.parse_args()
rclpy.init()
node = rclpy.create_node("bag_listener")
got = []
node.create_subscription(String, a.topic, lambda m: got.append(m.data), 10)
print("READY", flush=True)
t0 = time.monotonic()
while len(got) < a.count and time.monotonic() - t0 < a.timeout_s:
    rclpy.spin_once(node, timeout_sec=0.05)
print(json.dumps({"got": got}), flush=True)
node.destroy_node()
rclpy.shutdown()
