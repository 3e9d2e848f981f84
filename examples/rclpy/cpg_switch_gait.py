#!/usr/bin/env python3
"""Switch the running quadruped's CPG from pronking to trotting with plain rclpy, and watch it lock.

What it does, in order:
  1. waits for <ns>/cpg_state (tendon_msgs/msg/CpgState) to report the current gait (pronk);
  2. publishes one tendon_msgs/msg/GaitCommand on <ns>/gait_command: gait trot with Table I's preset
     at --frequency-hz for --legs (fields it does not set carry the "keep" value -1);
  3. watches <ns>/cpg_state until the four phases hold the trot pattern (psi_trot, seed 002 eq. 1)
     within --tolerance-rad, timing it with the header stamps (simulated time in lockstep, wall in real time);
  4. prints one JSON line: when the switch was seen, how long the phases took to lock, and the
     smoothed frequency and duty factor (eq. 6) at the end.

Run it next to the stack, inside the same private network namespace (the project's network rule); the
plant in real time so the switch lands while it runs:

    scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/quadruped_pronk.yaml \
        frequency_hz:=2.0 sim_duration_s:=30 record:=false -p plant:mode=realtime -p cpg:lockstep=false & \
        sleep 3; python3 examples/rclpy/cpg_switch_gait.py --frequency-hz 2.0'

Needs rclpy and the tendon_msgs Python package (scripts/setup-venv.sh builds both into .venv).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import rclpy
from rclpy.node import Node
from tendon_msgs.msg import CpgState, GaitCommand

# Per-leg offsets theta (psi_ij = theta_j - theta_i), legs FL, FR, RL, RR: the paper's psi_trot.
TROT_THETA = [0.0, -math.pi, -math.pi, 0.0]


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def phase_error(phases, theta) -> float:
    worst = 0.0
    for i in range(4):
        for j in range(4):
            d = phases[j] - phases[i] - (theta[j] - theta[i])
            d = (d + math.pi) % (2 * math.pi) - math.pi
            worst = max(worst, abs(d))
    return worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--namespace", default="/quadruped")
    ap.add_argument("--frequency-hz", type=float, default=2.0, help="trot frequency (Table I: 1, 2, 3 or 4 Hz)")
    ap.add_argument("--legs", default="S1", help="leg variant for Table I's o_r (S1, S2, S3)")
    ap.add_argument("--tolerance-rad", type=float, default=0.05, help="phase-lock tolerance, rad")
    ap.add_argument("--hold-s", type=float, default=0.5, help="stay within tolerance this long (stamp time), s")
    ap.add_argument("--timeout-s", type=float, default=60.0, help="give up after this much wall time, s")
    a = ap.parse_args()
    ns = a.namespace.rstrip("/")

    rclpy.init()
    node = Node("cpg_switch_gait")
    # rclpy's default QoS (reliable, volatile, keep-last 10) matches Tendon's command QoS.
    cmd_pub = node.create_publisher(GaitCommand, f"{ns}/gait_command", 10)
    seen = {"last": None, "sent_at": None, "locked_since": None, "result": None}

    def on_state(msg: CpgState) -> None:
        seen["last"] = msg
        if seen["sent_at"] is None or msg.gait != "trot":
            return
        t = stamp_s(msg)
        if phase_error(msg.phases_rad, TROT_THETA) <= a.tolerance_rad:
            if seen["locked_since"] is None:
                seen["locked_since"] = t
            elif t - seen["locked_since"] >= a.hold_s and seen["result"] is None:
                seen["result"] = msg
        else:
            seen["locked_since"] = None

    node.create_subscription(CpgState, f"{ns}/cpg_state", on_state, 10)
    deadline = time.monotonic() + a.timeout_s
    while time.monotonic() < deadline and (seen["last"] is None or cmd_pub.get_subscription_count() < 1):
        rclpy.spin_once(node, timeout_sec=0.05)
    if seen["last"] is None:
        print(json.dumps({"error": f"no {ns}/cpg_state within {a.timeout_s} s"}))
        return 1
    before = seen["last"].gait

    cmd = GaitCommand()
    cmd.header.stamp = node.get_clock().now().to_msg()
    cmd.gait = "trot"
    cmd.use_table_i = True
    cmd.leg_variant = a.legs
    cmd.frequency_hz = a.frequency_hz
    cmd.duty_factor = -1.0  # keep (Table I's preset sets it)
    cmd.knee_retraction_timing_fraction = -1.0
    cmd.set_joint_shape = False
    cmd_pub.publish(cmd)
    seen["sent_at"] = stamp_s(seen["last"])

    switch_seen = None
    while time.monotonic() < deadline and seen["result"] is None:
        rclpy.spin_once(node, timeout_sec=0.05)
        last = seen["last"]
        if switch_seen is None and last is not None and last.gait == "trot":
            switch_seen = stamp_s(last)
    res = seen["result"]
    out = {
        "gait_before": before,
        "switch_seen_at_s": switch_seen,
        "locked": res is not None,
        "lock_time_s": None if res is None or switch_seen is None else seen["locked_since"] - switch_seen,
        "final_frequency_hz": None if res is None else res.frequency_hz,
        "final_duty_factor": None if res is None else res.duty_factor,
        "final_phase_error_rad": None if res is None else phase_error(res.phases_rad, TROT_THETA),
    }
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()
    return 0 if res is not None else 1


if __name__ == "__main__":
    sys.exit(main())
