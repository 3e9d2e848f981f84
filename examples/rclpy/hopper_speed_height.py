#!/usr/bin/env python3
"""Change the Raibert hopper's desired speed and apex height from plain rclpy while it runs (issue 6, experiment 2).

Publishes tendon_msgs/msg/HopCommand on <ns>/hop_command (the raibert_node's input) at simulated times read
from /clock (rosgraph_msgs/msg/Clock), so the changes land at the same simulated times whether the lockstep
plant runs faster or slower than real time. Announces itself on /tendon/ready once its publisher is matched, so
a lockstep plant started with lockstep.startup_min_ready counting it waits for it. Change i takes effect at
simulated time i * hold_s (the first at t = 0): it is stamped with that time and sent --lead-s earlier, and the
raibert_node applies a command at the first tick at or after its stamp, so the change lands on the same tick in
every run however loaded the machine is. A non-finite value or an apex not above the leg is refused by the node
with a logged reason.

    scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/running.yaml sim_duration_s:=30 \
        -p plant:lockstep.startup_min_ready=3 & .venv/bin/python3 examples/rclpy/hopper_speed_height.py \
        --speeds 1.0,0.5,1.5 --hold-s 10; wait'

Needs rclpy and the tendon_msgs Python package (scripts/setup-venv.sh builds both into .venv).
"""

from __future__ import annotations

import argparse
import json
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from tendon_msgs.msg import HopCommand


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--namespace", default="/hopper")
    ap.add_argument("--speeds", default="1.0,0.5,1.5", help="desired forward speeds, m/s, comma separated")
    ap.add_argument("--apex-heights", default="1.1", help="desired apex heights, m (one value, or one per speed)")
    ap.add_argument("--hold-s", type=float, default=10.0, help="simulated time per change, s (change i at i * hold)")
    ap.add_argument("--lead-s", type=float, default=1.0, help="send each change this much simulated time before it is due, s")
    ap.add_argument("--timeout-s", type=float, default=300.0, help="give up after this much wall time, s")
    a = ap.parse_args()
    speeds = [float(s) for s in a.speeds.split(",") if s.strip()]
    apexes = [float(s) for s in a.apex_heights.split(",") if s.strip()]
    if len(apexes) == 1:
        apexes = apexes * len(speeds)
    if len(apexes) != len(speeds):
        ap.error("--apex-heights needs one value or one per speed")
    ns = a.namespace.rstrip("/")

    rclpy.init()
    node = Node("hopper_speed_height")
    pub = node.create_publisher(HopCommand, f"{ns}/hop_command", 10)
    ready_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ready = node.create_publisher(String, "/tendon/ready", ready_qos)
    now = {"t": -1.0}

    def on_clock(m: Clock) -> None:
        now["t"] = m.clock.sec + m.clock.nanosec * 1e-9

    node.create_subscription(Clock, "/clock", on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    deadline = time.monotonic() + a.timeout_s
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    # Let the match settle both ways before the plant may start (NOTES.md: first samples can be late).
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    sent = []

    def send(v: float, h: float, due: float) -> None:
        msg = HopCommand(forward_speed_m_per_s=v, apex_height_m=h)
        due_ns = round(due * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(due_ns, 1_000_000_000)
        pub.publish(msg)
        sent.append({"speed_m_per_s": v, "apex_height_m": h, "due_s": due, "sent_at_sim_s": now["t"]})

    plan = [(v, h, i * a.hold_s) for i, (v, h) in enumerate(zip(speeds, apexes))]
    # What is due before the plant starts goes out before the ready announcement.
    while plan and plan[0][2] - a.lead_s <= 0.0:
        send(*plan.pop(0))
    ready.publish(String(data=node.get_fully_qualified_name()))
    for v, h, due in plan:
        while now["t"] < due - a.lead_s and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.002)
        send(v, h, due)
    # Keep the participant alive briefly so reliable delivery completes.
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"sent": sent}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
