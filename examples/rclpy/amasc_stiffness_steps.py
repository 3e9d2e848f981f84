#!/usr/bin/env python3
"""Step the AMASC stiffness K* from plain rclpy (issue 4, experiment 4) and print what was sent.

Publishes tendon_msgs/msg/StiffnessCommand on <ns>/stiffness_command (the stiffness scheduler's input) at
simulated times read from /clock (rosgraph_msgs/msg/Clock), so the steps land at the same simulated times
whether the lockstep plant runs faster or slower than real time. Announces itself on /tendon/ready once its
publisher is matched, so a lockstep plant started with lockstep.startup_min_ready counting it waits for it.
Out-of-range values are accepted by the scheduler, clamped to the pretension range (logged) and emulated by
the set-point law; NaN/inf or negative values are refused with a logged reason.

    scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/amasc_bench.yaml sim_duration_s:=6 \
        -p plant:lockstep.startup_min_ready=3 & python3 examples/rclpy/amasc_stiffness_steps.py \
        --steps 600,1000,1500,2000,800 --hold-s 1.0; wait'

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
from tendon_msgs.msg import StiffnessCommand


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--namespace", default="/amasc")
    ap.add_argument("--joint", default="knee")
    ap.add_argument("--steps", default="600,1000,1500,2000,800", help="K* values, N/m, comma separated")
    ap.add_argument("--hold-s", type=float, default=1.0, help="simulated time per step, s (step i at i * hold)")
    ap.add_argument("--damping-n-s-per-m", type=float, default=38.0, help="b* (38 = Table 3's b2: none added)")
    ap.add_argument("--setpoint-m", type=float, default=0.0)
    ap.add_argument("--timeout-s", type=float, default=120.0, help="give up after this much wall time, s")
    a = ap.parse_args()
    steps = [float(s) for s in a.steps.split(",") if s.strip()]
    ns = a.namespace.rstrip("/")

    rclpy.init()
    node = Node("amasc_stiffness_steps")
    pub = node.create_publisher(StiffnessCommand, f"{ns}/stiffness_command", 10)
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
    ready.publish(String(data=node.get_fully_qualified_name()))
    sent = []
    for i, k in enumerate(steps):
        due = i * a.hold_s
        while now["t"] < due and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.005)
        msg = StiffnessCommand(joint=a.joint, stiffness_n_per_m=k, damping_n_s_per_m=a.damping_n_s_per_m,
                               setpoint_m=a.setpoint_m, ramp_time_s=0.0)
        msg.header.stamp.sec = int(max(now["t"], 0.0))
        msg.header.stamp.nanosec = int((max(now["t"], 0.0) % 1.0) * 1e9)
        pub.publish(msg)
        sent.append({"k_star_n_per_m": k, "due_s": due, "sim_time_s": now["t"]})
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
