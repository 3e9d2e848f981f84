#!/usr/bin/env python3
"""Switch the running quadruped's CPG from pronking to trotting with plain rclpy, and watch it lock.

What it does, in order:
  1. waits until its GaitCommand publisher is matched and <ns>/cpg_state (tendon_msgs/msg/CpgState)
     arrives or, with --announce-ready, announces itself on /tendon/ready so a lockstep plant started
     with lockstep.startup_min_ready counting it waits for it before t = 0;
  2. once the cpg_state stamps have advanced --at-s past the first one it saw (simulated time in
     lockstep, wall time in real time), publishes one tendon_msgs/msg/GaitCommand on <ns>/gait_command:
     gait trot with Table I's preset at --frequency-hz for --legs (the other fields carry "keep" = -1);
  3. watches <ns>/cpg_state until the four phases hold the trot pattern (psi_trot, seed 002 eq. 1)
     within --tolerance-rad for --hold-s (stamp time);
  4. prints one JSON line: when the command was sent and the switch seen, the phase error to psi_pronk
     just before it, how long the phases took to lock, and the smoothed f and d (eq. 6) at the end.

Real time (the plant paces itself by the wall clock; start the script after the stack):

    scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/quadruped_pronk.yaml \
        frequency_hz:=2.0 sim_duration_s:=10 record:=false -p plant:mode=realtime -p cpg:lockstep=false & \
        sleep 3; python3 examples/rclpy/cpg_switch_gait.py --frequency-hz 2.0; wait'

Lockstep (deterministic stamps; the plant waits for this script; `tendon experiment cpg_gait_switch`
runs it this way and checks the bag):

    scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/quadruped_pronk.yaml \
        frequency_hz:=2.0 sim_duration_s:=6 record:=false -p plant:lockstep.startup_min_ready=2 & \
        python3 examples/rclpy/cpg_switch_gait.py --announce-ready --at-s 2.0; wait'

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
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tendon_msgs.msg import CpgState, GaitCommand

# Per-leg offsets theta (psi_ij = theta_j - theta_i), legs FL, FR, RL, RR: the paper's psi matrices.
PRONK_THETA = [0.0, 0.0, 0.0, 0.0]
TROT_THETA = [0.0, -math.pi, -math.pi, 0.0]


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def phase_error(phases, theta) -> float:
    """max over pairs |wrap(phi_j - phi_i - psi_ij)|, rad."""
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
    ap.add_argument("--at-s", type=float, default=0.0, help="send when the stamps advanced this far past the first, s")
    ap.add_argument("--announce-ready", action="store_true", help="announce on /tendon/ready (lockstep start)")
    ap.add_argument("--tolerance-rad", type=float, default=0.05, help="phase-lock tolerance, rad")
    ap.add_argument("--hold-s", type=float, default=0.5, help="stay within tolerance this long (stamp time), s")
    ap.add_argument("--timeout-s", type=float, default=60.0, help="give up after this much wall time, s")
    a = ap.parse_args()
    ns = a.namespace.rstrip("/")

    rclpy.init()
    node = Node("cpg_switch_gait")
    # rclpy's default QoS (reliable, volatile, keep-last 10) matches Tendon's command QoS; cpg_state is
    # published reliable in lockstep and with the command QoS in real time, so a reliable reader matches both.
    cmd_pub = node.create_publisher(GaitCommand, f"{ns}/gait_command", 10)
    seen = {"first": None, "last": None, "last_pronk": None, "sent_at": None, "switch_seen": None,
            "locked_since": None, "result": None}

    def on_state(msg: CpgState) -> None:
        t = stamp_s(msg)
        if seen["first"] is None:
            seen["first"] = t
        seen["last"] = msg
        if msg.gait == "pronk":
            seen["last_pronk"] = msg
        if seen["sent_at"] is None or msg.gait != "trot":
            return
        if seen["switch_seen"] is None:
            seen["switch_seen"] = t
        if phase_error(msg.phases_rad, TROT_THETA) <= a.tolerance_rad:
            if seen["locked_since"] is None:
                seen["locked_since"] = t
            elif t - seen["locked_since"] >= a.hold_s and seen["result"] is None:
                seen["result"] = msg
        else:
            seen["locked_since"] = None

    node.create_subscription(CpgState, f"{ns}/cpg_state", on_state, 100)
    deadline = time.monotonic() + a.timeout_s
    while time.monotonic() < deadline and cmd_pub.get_subscription_count() < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
    if cmd_pub.get_subscription_count() < 1:
        print(json.dumps({"error": f"no subscriber on {ns}/gait_command within {a.timeout_s} s"}), flush=True)
        return 1
    if a.announce_ready:
        # Let the matches settle both ways before the plant may start (NOTES.md: first samples can be late).
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            rclpy.spin_once(node, timeout_sec=0.05)
        ready_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        ready = node.create_publisher(String, "/tendon/ready", ready_qos)
        ready.publish(String(data=node.get_fully_qualified_name()))
    while time.monotonic() < deadline and (seen["last"] is None or stamp_s(seen["last"]) - seen["first"] < a.at_s):
        rclpy.spin_once(node, timeout_sec=0.005)
    if seen["last"] is None:
        print(json.dumps({"error": f"no {ns}/cpg_state within {a.timeout_s} s"}), flush=True)
        return 1
    before = seen["last"].gait

    cmd = GaitCommand()
    cmd.header.stamp = seen["last"].header.stamp
    cmd.gait = "trot"
    cmd.use_table_i = True
    cmd.leg_variant = a.legs
    cmd.frequency_hz = a.frequency_hz
    cmd.duty_factor = -1.0  # keep (Table I's preset sets it)
    cmd.knee_retraction_timing_fraction = -1.0
    cmd.set_joint_shape = False
    cmd_pub.publish(cmd)
    seen["sent_at"] = stamp_s(seen["last"])

    while time.monotonic() < deadline and seen["result"] is None:
        rclpy.spin_once(node, timeout_sec=0.05)
    res = seen["result"]
    pronk = seen["last_pronk"]
    t0 = seen["first"]
    out = {
        "gait_before": before,
        "sent_at_s": seen["sent_at"] - t0,
        "switch_seen_at_s": None if seen["switch_seen"] is None else seen["switch_seen"] - t0,
        "pronk_phase_error_before_switch_rad": None if pronk is None else phase_error(pronk.phases_rad, PRONK_THETA),
        "locked": res is not None,
        "lock_time_s": None if res is None else seen["locked_since"] - seen["switch_seen"],
        "final_frequency_hz": None if res is None else res.frequency_hz,
        "final_duty_factor": None if res is None else res.duty_factor,
        "final_phase_error_rad": None if res is None else phase_error(res.phases_rad, TROT_THETA),
    }
    print(json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if res is not None else 1


if __name__ == "__main__":
    sys.exit(main())
