#!/usr/bin/env python3
"""Step the AMASC stiffness K* from plain rclpy (issue 4, experiment 4) and print what was sent.

Publishes tendon_msgs/msg/StiffnessCommand on <ns>/stiffness_command (the stiffness scheduler's input),
each stamped with the simulated time it is for (step i at i * hold). The scheduler applies a command at the
first tick at or after its stamp, so the script sends every step ahead, before the run starts: it waits until
the scheduler has acknowledged them (reliable QoS), and only then announces itself on /tendon/ready, so a
lockstep plant started with lockstep.startup_min_ready counting it waits for it. The steps then land on the
same ticks in every run, however late DDS delivers them (NOTES: first samples from rclpy can come ~1 s late).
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
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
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
    deadline = time.monotonic() + a.timeout_s
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    # Let the match settle both ways (NOTES.md: first samples can be late).
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    sent = []
    for i, k in enumerate(steps):
        due = i * a.hold_s
        msg = StiffnessCommand(joint=a.joint, stiffness_n_per_m=k, damping_n_s_per_m=a.damping_n_s_per_m,
                               setpoint_m=a.setpoint_m, ramp_time_s=0.0)
        due_ns = round(due * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(due_ns, 1_000_000_000)
        pub.publish(msg)
        sent.append({"k_star_n_per_m": k, "due_s": due, "stamp_ns": due_ns})
    # Every step is in the scheduler's queue before the plant may start.
    acked = pub.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 0.0)))
    ready.publish(String(data=node.get_fully_qualified_name()))
    # Keep the participant alive briefly so reliable delivery completes.
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"sent": sent, "acknowledged": bool(acked)}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
